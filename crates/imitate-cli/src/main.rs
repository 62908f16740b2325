//! `imitate`: the command line. Each command is one file in `commands/`, thin over
//! `imitate_experiments` (`bench` is `bench/`).

mod bench;
mod commands;
mod signals;

use anyhow::Result;
use clap::{ArgMatches, CommandFactory, FromArgMatches, Parser, Subcommand};
use commands::{demos, eval, expert, pipeline, report, reproduce, reproduce_run, train};

#[derive(Parser)]
#[command(
    name = "imitate",
    version = imitate_experiments::layout::VERSION,
    about = "GAIL with residual state normalization, BC and PPO experts, native in Rust"
)]
struct Cli {
    /// Matrix-product kernels: `native` (the fastest for this CPU; the same seed can give other
    /// numbers on another CPU) or `reproducible` (the same numbers on every x86-64 CPU; slower on
    /// wide networks). Default: the IMITATE_KERNELS environment variable, else `native`.
    #[arg(long, global = true, value_name = "PATH", value_parser = parse_kernels)]
    kernels: Option<imitate::nn::KernelPath>,
    /// Threads the networks may use (default 1, which keeps parallel runs independent): 2 runs
    /// SAC's twin Q-networks side by side, with the same numbers as 1. Default: the
    /// IMITATE_ENGINE_THREADS environment variable, else 1.
    #[arg(long, global = true, value_parser = clap::value_parser!(u16).range(1..=64))]
    threads: Option<u16>,
    #[command(subcommand)]
    command: Command,
}

/// The networks' threads: `--threads`, else `IMITATE_ENGINE_THREADS` (refused unless a positive
/// integer), else 1; the global thread pool gets as many, and child processes (`bench` items) the
/// same through the environment.
fn set_threads(flag: Option<u16>) -> Result<()> {
    use imitate::nn::engine::{self, THREADS_ENV};
    let n = match (flag, std::env::var(THREADS_ENV)) {
        (Some(n), _) => n as usize,
        (None, Ok(v)) => match v.trim().parse::<usize>() {
            Ok(n) if (1..=64).contains(&n) => n,
            _ => anyhow::bail!("{THREADS_ENV}=`{v}`: expected a whole number from 1 to 64"),
        },
        (None, Err(_)) => 1,
    };
    engine::set_threads(n);
    std::env::set_var(THREADS_ENV, n.to_string());
    if n > 1 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| anyhow::anyhow!("starting {n} threads: {e}"))?;
    }
    Ok(())
}

fn parse_kernels(s: &str) -> std::result::Result<imitate::nn::KernelPath, String> {
    imitate::nn::KernelPath::parse(s).ok_or_else(|| "expected `native` or `reproducible`".into())
}

#[derive(Subcommand)]
enum Command {
    /// Train an expert (PPO or SAC) on the environment's reward; resumable with --resume.
    Expert(expert::Args),
    /// Record expert demonstrations into a .npz file.
    Demos(demos::Args),
    /// Train an imitation learner on demonstrations: any method of the registry (bc, gail,
    /// gail-norm, ...), flags overriding single fields of its configuration.
    Train(train::Args),
    /// Evaluate a saved policy and print its normalized score.
    Eval(eval::Args),
    /// The whole pipeline: expert, 50 demonstrations, BC, GAIL, evaluation and a plot.
    Pipeline(pipeline::Args),
    /// Measure throughput: raw env steps/s, PPO and GAIL training, time to 0.95 normalized.
    Bench(bench::BenchArgs),
    /// Reproduce the paper's Figures 6, 7 and 8 over several seeds (resumable), then report.
    Reproduce(reproduce::Args),
    /// One run of a reproduction (what each Ray task of `reproduce --executor ray` runs).
    #[command(hide = true)]
    ReproduceRun(reproduce_run::Args),
    /// One run of `imitate reproduce offpolicy`, as its Ray executor's tasks run it.
    #[command(hide = true)]
    ReproduceOffpolicyRun(reproduce_run::RunArgs),
    /// Rebuild REPORT.md, runs.csv and the plots of a results directory from its finished runs.
    Report(report::Args),
}

fn main() {
    // Single-threaded tensor kernels unless the user says otherwise (see .cargo/config.toml).
    // Set before any thread starts.
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("IMITATE_LOG")
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    // The matches as well as the parsed flags: a resumed run refuses flags given explicitly.
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let sub = matches
        .subcommand()
        .map(|(_, m)| m.clone())
        .unwrap_or_default();
    if let Err(e) = run(cli, &sub) {
        eprintln!("error: {}", message(&e));
        let interrupted = signals::is_interrupted(&e);
        std::process::exit(if interrupted {
            signals::INTERRUPTED_EXIT
        } else {
            1
        });
    }
}

/// The error and its causes, `: `-separated, leaving out a cause whose text the message
/// already ends with (the library's errors print their cause themselves, so `{:#}` would
/// repeat an OS error: `x.npz: No such file (os error 2): No such file (os error 2)`).
fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.ends_with(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// Runs the command of `cli`; `sub` is its subcommand's matches.
fn run(cli: Cli, sub: &ArgMatches) -> Result<()> {
    match cli.kernels {
        Some(k) => imitate::nn::set_kernel_path(k),
        // Refuse a misspelt IMITATE_KERNELS before any work.
        None => drop(imitate::nn::kernel_path()?),
    }
    set_threads(cli.threads)?;
    match cli.command {
        Command::Expert(a) => {
            signals::stop_training_on_signals()?;
            expert::run(a, sub)
        }
        Command::Demos(a) => demos::run(a),
        Command::Train(a) => {
            signals::stop_training_on_signals()?;
            train::run(a, sub)
        }
        Command::Eval(a) => eval::run(a),
        Command::Pipeline(a) => pipeline::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::ReproduceRun(a) => {
            signals::stop_training_on_signals()?;
            reproduce_run::run(a)
        }
        Command::ReproduceOffpolicyRun(a) => {
            signals::stop_training_on_signals()?;
            reproduce_run::run_offpolicy(a)
        }
        Command::Report(a) => report::run(a),
    }
}
