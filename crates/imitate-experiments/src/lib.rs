//! `imitate-experiments`: the experiments layer over the `imitate` core.
//!
//! * [`dir_lock`]: the exclusive lock a run directory or a results directory is held by.
//! * [`clocks`]: a run's wall-clock and CPU time, carried across resumes.
//! * [`run`]: run directories (`config.json`, `metrics.csv`, atomic checkpoints) and the loop
//!   that drives any [`imitate::trainer::Trainer`] through them, resumably.
//! * [`pipeline`]: the `expert`, `demos`, `train` and `eval` jobs, end to end.
//! * [`layout`]: the results directory of `reproduce` and `report`, and the budgets file.
//! * [`reproduce`]: the paper's figures over several seeds, in parallel, resumable.
//! * [`report`]: `REPORT.md`, `runs.csv` and the plots from a results directory.
//! * [`offpolicy`]: `reproduce offpolicy`, BC, DAgger, GAIL, DAC and SQIL per step and per hour.
//! * [`plot`]: learning-curve and bar plots (PNG and SVG).

#![warn(missing_docs)]

pub mod clocks;
pub mod dir_lock;
pub mod layout;
pub mod offpolicy;
pub mod pipeline;
pub mod plot;
pub mod report;
pub mod reproduce;
pub mod run;

pub use imitate::{Error, Result};
