//! `imitate bench`: throughput figures, printed (never asserted). Each item runs in its own
//! child process so that its peak memory is its own.
//!
//! This file holds the options, the items and the dispatch; the items themselves live by group:
//! [`envs`] (raw CartPole stepping), [`training`] (PPO and GAIL on CartPole, time to 0.95),
//! [`lunar`] (LunarLander-v3), [`mujoco`] (HalfCheetah-v5, Humanoid-v5 and SAC) and
//! [`kernels`] (normalization statistics, the Adam step and matrix products); [`reference`] puts the
//! Python reference's timings beside imitate's.

mod envs;
mod kernels;
mod lunar;
mod mujoco;
mod reference;
mod training;

use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use imitate::imitation::gail::GailConfig;
use imitate::imitation::Method;
use imitate::nn::KernelPath;
use imitate::rl::PpoConfig;
use imitate::trainer::Trainer;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What to measure.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum, Debug)]
pub enum Item {
    /// Raw CartPole-v1 stepping with random actions (one env, then a vector of 8).
    Raw,
    /// PPO training on CartPole-v1 (default preset).
    Ppo,
    /// GAIL training on CartPole-v1 from 50 expert demonstrations.
    Gail,
    /// Behaviour cloning on CartPole-v1 from 50 expert demonstrations (default configuration).
    Bc,
    /// Wall time for GAIL to reach 0.95 normalised from 50 demonstrations.
    GailToScore,
    /// Residual-normalization statistics (paper mode) of 10^6 states x 400 features.
    NormStats,
    /// SAC training: 1000 gradient steps on HalfCheetah-v5 and on Humanoid-v5, then DAC and
    /// SQIL on the same schedule (needs the `mujoco` feature).
    Sac,
    /// One Adam step over SAC's Humanoid-v5 twin Q-networks (2 x 365-256-256-1), with every
    /// unit alive and with half the first layer's units dead.
    Adam,
    /// Matrix products of the networks' shapes (forward and both backward products of a
    /// layer) on the native and the reproducible kernel paths, in GFLOP/s.
    Kernels,
    /// LunarLander-v3: raw stepping (discrete and continuous), PPO and GAIL training.
    Lunar,
    /// HalfCheetah-v5 and Humanoid-v5 (needs the `mujoco` feature): raw stepping, PPO, GAIL,
    /// GAIL-norm and SAC training, and GAIL's throughput as a fraction of raw stepping.
    Mujoco,
    /// The Python reference beside imitate, from one run: SB3's SAC on HalfCheetah and the
    /// `imitation` library's GAIL on CartPole-v1 (needs `scripts/python_reference/setup.sh`).
    PythonReference,
}

/// The items a plain `imitate bench` runs, in order, each in a child process.
const DEFAULT_ITEMS: [Item; 8] = [
    Item::Raw,
    Item::Ppo,
    Item::Gail,
    Item::GailToScore,
    Item::Bc,
    Item::NormStats,
    Item::Adam,
    Item::Kernels,
];

/// Options of `imitate bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Measure only this item (default: all, each in a child process).
    #[arg(long, value_enum)]
    item: Option<Item>,
    /// Environment steps for the PPO and GAIL throughput items.
    #[arg(long, default_value_t = 200_000)]
    steps: u64,
    /// Demonstrations to use (default: train a CartPole expert and record 50 episodes).
    #[arg(long)]
    demos: Option<PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Scratch directory for the expert and demonstrations (default: a temporary directory).
    #[arg(long)]
    work_dir: Option<PathBuf>,
    /// The LunarLander-v3 expert whose demonstrations GAIL learns from in the `lunar` item.
    #[arg(long, default_value = "experts/LunarLander-v3")]
    lunar_expert: PathBuf,
}

impl BenchArgs {
    /// The `--demos` file, which the CartPole GAIL items need.
    fn demos_path(&self) -> Result<PathBuf> {
        self.demos
            .clone()
            .context("--demos is required with --item gail/gail-to-score/bc")
    }
}

/// Runs the benchmarks: the one `--item`, or every default item in a child process.
pub fn run(a: BenchArgs) -> Result<()> {
    match a.item {
        None => run_all(&a),
        Some(item) => run_item(item, &a),
    }
}

/// Measures `item` in this process.
fn run_item(item: Item, a: &BenchArgs) -> Result<()> {
    match item {
        Item::Mujoco => mujoco::run(a.seed),
        Item::Sac => mujoco::sac_item(a.seed),
        Item::Lunar => lunar::run(&a.lunar_expert, a.seed),
        Item::NormStats => kernels::norm_stats(a.seed),
        Item::Adam => kernels::adam(a.seed),
        Item::Kernels => kernels::matmul(a.seed),
        Item::Raw => envs::raw_cartpole(a.seed),
        Item::Ppo => training::ppo(a.steps, a.seed),
        Item::Gail => training::gail(&a.demos_path()?, a.steps, a.seed),
        Item::Bc => training::bc(&a.demos_path()?, a.seed),
        Item::GailToScore => training::gail_to_score(&a.demos_path()?, a.seed),
        Item::PythonReference => reference::run(a),
    }
}

/// Prints the header, makes the CartPole demonstrations unless `--demos` names them, and runs
/// each default item in a child process of this binary, with the kernel path in force.
fn run_all(a: &BenchArgs) -> Result<()> {
    let exe = std::env::current_exe().context("locating the imitate binary")?;
    let tmp = tempfile::tempdir().context("creating a scratch directory")?;
    let work = a
        .work_dir
        .clone()
        .unwrap_or_else(|| tmp.path().to_path_buf());
    let kernels = imitate::nn::kernel_path()?;
    println!(
        "imitate {} bench; RAYON_NUM_THREADS={}; {}",
        imitate::VERSION,
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default(),
        imitate::nn::ComputeInfo::current()?.summary()
    );
    let demos = match &a.demos {
        Some(d) => d.clone(),
        None => training::make_demos(&work, a.seed)?,
    };
    for item in DEFAULT_ITEMS {
        run_child(&exe, kernels, item, &demos, a)?;
    }
    Ok(())
}

/// Runs `imitate --kernels K bench --item ITEM ...` and fails if it does.
fn run_child(
    exe: &Path,
    kernels: KernelPath,
    item: Item,
    demos: &Path,
    a: &BenchArgs,
) -> Result<()> {
    let name = item
        .to_possible_value()
        .map(|v| v.get_name().to_string())
        .unwrap_or_default();
    let status = std::process::Command::new(exe)
        .args(["--kernels", kernels.name()])
        .args(["bench", "--item", &name, "--steps", &a.steps.to_string()])
        .args(["--seed", &a.seed.to_string(), "--demos"])
        .arg(demos)
        .arg("--lunar-expert")
        .arg(&a.lunar_expert)
        .status()
        .context("running a bench item")?;
    if !status.success() {
        bail!("bench item {name} failed");
    }
    Ok(())
}

/// Peak resident memory of this process (VmHWM), in MiB.
fn peak_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Prints one throughput line: `steps` environment steps in `secs`, the peak memory and `extra`.
fn report(name: &str, steps: u64, secs: f64, extra: &str) {
    println!(
        "{name:<32} {:>10.0} env steps/s  {steps:>9} steps  {secs:>7.2} s  peak {:>6.1} MiB  {extra}",
        steps as f64 / secs,
        peak_mib().unwrap_or(f64::NAN)
    );
}

/// Seconds `trainer` takes to run until it has taken `steps` more environment steps, and how many
/// it took.
fn time_until(trainer: &mut dyn Trainer, steps: u64) -> Result<(u64, f64)> {
    let (start, t) = (trainer.env_steps(), Instant::now());
    while trainer.env_steps() < start + steps {
        trainer.iterate()?;
    }
    Ok((trainer.env_steps() - start, t.elapsed().as_secs_f64()))
}

/// The registry's configuration of an adversarial `method` with `ppo` as its learner.
fn adversarial(method: Method, ppo: PpoConfig) -> Result<GailConfig> {
    method
        .gail_config(ppo)
        .with_context(|| format!("{method} is not adversarial"))
}
