//! One file per command of `imitate`, each an argument struct and a `run` over
//! `imitate_experiments`.

pub mod bc_args;
pub mod dagger_args;
pub mod demos;
pub mod demos_formats;
pub mod divergence;
pub mod eval;
pub mod expert;
pub mod off_policy_args;
pub mod output;
pub mod pipeline;
pub mod ray_executor;
pub mod report;
pub mod reproduce;
pub mod reproduce_run;
pub mod train;
