//! The `python-reference` item: the Python reference's timings beside imitate's, from one run on
//! the same machine. Stable-Baselines3's SAC (`scripts/python_reference/sac_speed.py`) against
//! imitate's SAC on HalfCheetah, then the `imitation` library's GAIL with its tutorial settings
//! (`scripts/python_reference/gail_speed.py`) against imitate's GAIL on CartPole-v1, both over
//! the whole process (a child process each) and to 0.95 normalised.
//!
//! Needs the virtual environment `.venv-reference` that `scripts/python_reference/setup.sh`
//! makes, and must run from the repository root. Torch gets as many threads as imitate's
//! `--threads` (1 unless set).

use super::{mujoco, training, BenchArgs, Item};
use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use imitate::nn::KernelPath;
use serde_json::Value;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The reference's interpreter, relative to the repository root.
const VENV_PYTHON: &str = ".venv-reference/bin/python";
/// The reference's scripts, relative to the repository root.
const SCRIPTS: &str = "scripts/python_reference";
/// SAC's timed steps on each side (after 1000 random ones; a multiple of imitate's 1000-step
/// iterations).
const SAC_STEPS: u64 = 2_000;
/// The score the to-score pair stops at.
const TO_SCORE: &str = "0.95";

/// Runs the item: the SAC pair, then the two GAIL pairs.
pub(super) fn run(a: &BenchArgs) -> Result<()> {
    let python = reference_python()?;
    let threads = threads()?;
    println!(
        "imitate {} (commit {}) against the Python reference; {threads} thread(s) each side; {}",
        imitate::VERSION,
        imitate_experiments::layout::commit(),
        imitate::nn::ComputeInfo::current()?.summary()
    );
    sac_pair(&python, threads, a.seed)?;
    let tmp = tempfile::tempdir().context("creating a scratch directory")?;
    let demos = match &a.demos {
        Some(d) => d.clone(),
        None => training::make_demos(a.work_dir.as_deref().unwrap_or(tmp.path()), a.seed)?,
    };
    let exe = std::env::current_exe().context("locating the imitate binary")?;
    let kernels = imitate::nn::kernel_path()?;
    let child = ImitateChild {
        exe: &exe,
        kernels,
        demos: &demos,
        a,
    };
    gail_pair(&python, threads, &child)?;
    to_score_pair(&python, threads, &child)
}

/// The reference's interpreter, or an error saying how to make it.
fn reference_python() -> Result<PathBuf> {
    let python = PathBuf::from(VENV_PYTHON);
    if !python.exists() {
        let here = std::env::current_dir().unwrap_or_default();
        bail!(
            "{VENV_PYTHON} not found under {}: run scripts/python_reference/setup.sh, and run \
             this item from the repository root",
            here.display()
        );
    }
    for script in ["sac_speed.py", "gail_speed.py"] {
        let path = Path::new(SCRIPTS).join(script);
        if !path.exists() {
            bail!(
                "{} not found: run this item from the repository root",
                path.display()
            );
        }
    }
    Ok(python)
}

/// The thread count both sides get: imitate's `--threads` (or `IMITATE_ENGINE_THREADS`), which
/// its child processes inherit; 1 unless set.
fn threads() -> Result<usize> {
    Ok(imitate::nn::engine::threads())
}

/// Runs `cmd` to completion, timing it from spawn to exit; returns its stdout and the seconds.
/// Fails, with the end of its stderr, if it does.
fn run_timed(cmd: &mut Command) -> Result<(String, f64)> {
    let t = Instant::now();
    let out = cmd.output().with_context(|| format!("running {cmd:?}"))?;
    let secs = t.elapsed().as_secs_f64();
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let skip = err.chars().count().saturating_sub(3000);
        let tail: String = err.chars().skip(skip).collect();
        bail!("{cmd:?} failed ({}):\n{tail}", out.status);
    }
    Ok((String::from_utf8_lossy(&out.stdout).into_owned(), secs))
}

/// Runs a reference script with `args` and returns the JSON line it prints and the process's
/// wall time (interpreter start-up and imports included).
fn python_json<S: AsRef<OsStr>>(python: &Path, script: &str, args: &[S]) -> Result<(Value, f64)> {
    let mut cmd = Command::new(python);
    cmd.arg(Path::new(SCRIPTS).join(script)).args(args);
    let (stdout, secs) = run_timed(&mut cmd)?;
    let line = stdout
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .with_context(|| format!("{script} printed nothing"))?;
    let json = serde_json::from_str(line).with_context(|| format!("{script} printed {line:?}"))?;
    Ok((json, secs))
}

/// The number `key` of a script's JSON line.
fn num(v: &Value, key: &str) -> Result<f64> {
    v.get(key)
        .and_then(Value::as_f64)
        .with_context(|| format!("no number {key:?} in {v}"))
}

/// The string `key` of a script's JSON line (`?` when absent).
fn text<'v>(v: &'v Value, key: &str) -> &'v str {
    v.get(key).and_then(Value::as_str).unwrap_or("?")
}

/// SB3's SAC on HalfCheetah-v4 against imitate's on HalfCheetah-v5 (the only version imitate
/// has; same 17-dimensional observation and 6-dimensional action), in env steps/s.
fn sac_pair(python: &Path, threads: usize, seed: u64) -> Result<()> {
    println!(
        "\nSAC on HalfCheetah: {SAC_STEPS} steps, one gradient step per env step, after 1000 \
         random steps; 256x256 networks, batch 256"
    );
    let (steps, threads_s, seed_s) = (SAC_STEPS.to_string(), threads.to_string(), seed.to_string());
    let args = [
        "--env",
        "HalfCheetah-v4",
        "--steps",
        &steps,
        "--threads",
        &threads_s,
        "--seed",
        &seed_s,
    ];
    let (py, _) = python_json(python, "sac_speed.py", &args)?;
    let py_rate = num(&py, "env_steps_per_s")?;
    println!(
        "  SB3 {} (torch {}), HalfCheetah-v4 (gymnasium 0.29.1, MuJoCo 3.1.6): {py_rate:.1} env steps/s",
        text(&py, "sb3"),
        text(&py, "torch")
    );
    if !cfg!(feature = "mujoco") {
        println!(
            "  imitate's SAC not measured: this binary was built without the `mujoco` feature \
             (scripts/setup_mujoco.sh, then build with --features mujoco)"
        );
        return Ok(());
    }
    let rate = mujoco::sac("HalfCheetah-v5", SAC_STEPS, seed)?;
    println!(
        "  imitate, HalfCheetah-v5 (MuJoCo 3.17.0): {rate:.1} env steps/s; imitate / SB3 = {:.2}",
        rate / py_rate
    );
    Ok(())
}

/// How to run an imitate bench item in a child process of this binary.
struct ImitateChild<'a> {
    exe: &'a Path,
    kernels: KernelPath,
    demos: &'a Path,
    a: &'a BenchArgs,
}

impl ImitateChild<'_> {
    /// Runs `imitate --kernels K bench --item ITEM ...`, echoing its output; returns the output
    /// and the process's wall time.
    fn run(&self, item: Item) -> Result<(String, f64)> {
        let name = item
            .to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default();
        let mut cmd = Command::new(self.exe);
        cmd.args(["--kernels", self.kernels.name(), "bench", "--item", &name])
            .args(["--steps", &self.a.steps.to_string()])
            .args(["--seed", &self.a.seed.to_string(), "--demos"])
            .arg(self.demos);
        let (out, secs) = run_timed(&mut cmd)?;
        out.lines().for_each(|l| println!("    {l}"));
        Ok((out, secs))
    }
}

/// The peak memory (MiB) in an imitate bench report line (`... peak 14.4 MiB ...`).
fn peak_in(report: &str) -> f64 {
    let mut words = report.split_whitespace();
    words.find(|w| *w == "peak");
    words
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or(f64::NAN)
}

/// imitation's GAIL (tutorial settings) against imitate's `gail` item on CartPole-v1, `--steps`
/// env steps, each timed as a whole process.
fn gail_pair(python: &Path, threads: usize, child: &ImitateChild) -> Result<()> {
    let steps = child.a.steps.to_string();
    println!("\nGAIL on CartPole-v1, --steps {steps}, whole process (each a child process)");
    let threads_s = threads.to_string();
    let args: [&OsStr; 6] = [
        "--demos".as_ref(),
        child.demos.as_os_str(),
        "--steps".as_ref(),
        steps.as_ref(),
        "--threads".as_ref(),
        threads_s.as_ref(),
    ];
    let (py, py_wall) = python_json(python, "gail_speed.py", &args)?;
    let (py_peak, py_train) = (num(&py, "peak_rss_mib")?, num(&py, "train_secs")?);
    println!(
        "  imitation {} (SB3 {}, torch {}): {} env steps, {py_wall:.1} s whole process, \
         training {py_train:.1} s, peak {py_peak:.0} MiB",
        text(&py, "imitation"),
        text(&py, "sb3"),
        text(&py, "torch"),
        num(&py, "steps")?
    );
    let (out, wall) = child.run(Item::Gail)?;
    let peak = peak_in(&out);
    println!("  imitate: {wall:.2} s whole process, peak {peak:.1} MiB");
    println!(
        "  imitation / imitate: whole process {:.1}x, peak memory {:.0}x",
        py_wall / wall,
        py_peak / peak
    );
    Ok(())
}

/// imitation's GAIL until 0.95 normalised (checked after each 16,384-step round) against
/// imitate's `gail-to-score` item (checked every 2,560 steps), each timed as a whole process and
/// given the same budget of env steps.
fn to_score_pair(python: &Path, threads: usize, child: &ImitateChild) -> Result<()> {
    let budget = training::TO_SCORE_BUDGET.to_string();
    println!(
        "\nGAIL on CartPole-v1 to {TO_SCORE} normalised within {budget} env steps, whole process"
    );
    let threads_s = threads.to_string();
    let args: [&OsStr; 8] = [
        "--demos".as_ref(),
        child.demos.as_os_str(),
        "--steps".as_ref(),
        budget.as_ref(),
        "--to-score".as_ref(),
        TO_SCORE.as_ref(),
        "--threads".as_ref(),
        threads_s.as_ref(),
    ];
    let (py, py_wall) = python_json(python, "gail_speed.py", &args)?;
    let py_reached = print_python_to_score(&py, py_wall)?;
    let (out, wall) = child.run(Item::GailToScore)?;
    let reached = !out.contains("did not reach");
    println!("  imitate: {wall:.2} s whole process");
    match (py_reached, reached) {
        (true, true) => println!(
            "  imitation / imitate: whole process {:.1}x",
            py_wall / wall
        ),
        (false, true) => println!(
            "  imitation / imitate: more than {:.1}x (imitation's whole budget against imitate's \
             time to the score)",
            py_wall / wall
        ),
        _ => println!("  no ratio: imitate did not reach {TO_SCORE}"),
    }
    Ok(())
}

/// Prints the Python side of the to-score pair; returns whether it reached the score.
fn print_python_to_score(py: &Value, py_wall: f64) -> Result<bool> {
    let reached = py.get("reached").and_then(Value::as_bool) == Some(true);
    let scores: Vec<f64> = py
        .get("checks")
        .and_then(Value::as_array)
        .map(|c| c.iter().filter_map(|c| c.get(1)?.as_f64()).collect())
        .unwrap_or_default();
    let scores: Vec<String> = scores.iter().map(|s| format!("{s:.2}")).collect();
    println!(
        "  imitation, random return {:.2}, scores after each round: {}",
        num(py, "random_return")?,
        scores.join(" ")
    );
    if reached {
        println!(
            "  imitation: reached it at {} env steps; {py_wall:.1} s whole process, training {:.1} s",
            num(py, "steps_to_score")?,
            num(py, "train_secs_to_score")?
        );
    } else {
        println!(
            "  imitation: did not reach {TO_SCORE} in {} env steps; {py_wall:.1} s whole process",
            num(py, "steps")?
        );
    }
    Ok(reached)
}
