//! `imitate`: the command line. Every command is a thin layer over `imitate_experiments::pipeline`.

mod bench;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use imitate::imitation::bc::BcConfig;
use imitate::imitation::gail::GailConfig;
use imitate::rl::{PpoConfig, SacConfig};
use imitate_experiments::pipeline::{self, Algo, ExpertConfig, OutputMode, Tick, TrainConfig};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "imitate",
    version,
    about = "GAIL with residual state normalization, BC and PPO experts, native in Rust"
)]
struct Cli {
    /// Matrix-product kernels: `native` (the fastest for this CPU; the same seed can give other
    /// numbers on another CPU) or `reproducible` (the same numbers on every x86-64 CPU; slower on
    /// wide networks). Default: the IMITATE_KERNELS environment variable, else `native`.
    #[arg(long, global = true, value_name = "PATH", value_parser = parse_kernels)]
    kernels: Option<imitate::nn::KernelPath>,
    #[command(subcommand)]
    command: Command,
}

fn parse_kernels(s: &str) -> std::result::Result<imitate::nn::KernelPath, String> {
    imitate::nn::KernelPath::parse(s).ok_or_else(|| "expected `native` or `reproducible`".into())
}

#[derive(Subcommand)]
enum Command {
    /// Train an expert (PPO or SAC) on the environment's reward; resumable with --resume.
    Expert(ExpertArgs),
    /// Record expert demonstrations into a .npz file.
    Demos(DemosArgs),
    /// Train an imitation learner (BC or GAIL) on demonstrations.
    Train(TrainArgs),
    /// Evaluate a saved policy and print its normalized score.
    Eval(EvalArgs),
    /// The whole pipeline: expert, 50 demonstrations, BC, GAIL, evaluation and a plot.
    Pipeline(PipelineArgs),
    /// Measure throughput: raw env steps/s, PPO and GAIL training, time to 0.95 normalized.
    Bench(bench::BenchArgs),
    /// Reproduce the paper's Figures 6, 7 and 8 over several seeds (resumable), then report.
    Reproduce(ReproduceArgs),
    /// Rebuild REPORT.md, runs.csv and the plots of a results directory from its finished runs.
    Report(ReportArgs),
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum FigArg {
    /// GAIL against GAIL-norm on LunarLander-v3.
    Fig6,
    /// BC, GAIL and GAIL-norm on CartPole-v1, HalfCheetah-v5, Humanoid-v5.
    Fig7,
    /// GAIL-1, GAIL-2 and GAIL-norm (and GAIL) on the same tasks.
    Fig8,
    /// Not in the paper: GAIL, GAIL-norm, GAIL-norm without its mid-range step, and GAIL with
    /// the learner's running observation normalization, on all four tasks.
    Normalization,
    /// The three figures and the normalization check.
    All,
}

#[derive(Clone, Copy, ValueEnum)]
enum BudgetArg {
    /// The budgets of the config file's `full` entries.
    Full,
    /// Scaled down, for a smoke test in minutes.
    Quick,
}

#[derive(clap::Args)]
struct ReproduceArgs {
    /// Which figure.
    #[arg(value_enum)]
    figure: FigArg,
    /// Seeds per method and task (0..N).
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Budget.
    #[arg(long, value_enum, default_value = "full")]
    budget: BudgetArg,
    /// Runs in parallel (default: the number of cores), each single-threaded.
    #[arg(long)]
    jobs: Option<usize>,
    /// Results directory.
    #[arg(long, default_value = "results")]
    out: PathBuf,
    /// Budgets per task.
    #[arg(long, default_value = "experiments/budgets.toml")]
    config: PathBuf,
}

#[derive(clap::Args)]
struct ReportArgs {
    /// Results directory.
    #[arg(default_value = "results")]
    out: PathBuf,
    /// Budgets per task.
    #[arg(long, default_value = "experiments/budgets.toml")]
    config: PathBuf,
}

#[derive(Clone, Copy, ValueEnum)]
enum Preset {
    /// Tuned for fast CartPole learning (8 envs x 32 steps, 20 epochs, 64x64 tanh).
    Default,
    /// The paper's Table 1 (128 ReLU units, actor lr 1e-3, critic lr 1e-2, ...).
    Paper,
    /// RL-Baselines3-Zoo's LunarLander settings (16 envs x 1024 steps, gamma 0.999, ...).
    Lunar,
    /// CleanRL's MuJoCo settings (1 env x 2048 steps, 10 epochs, observation normalization).
    Mujoco,
}

impl Preset {
    fn ppo(self) -> PpoConfig {
        match self {
            Preset::Default => PpoConfig::default(),
            Preset::Paper => PpoConfig::paper(),
            Preset::Lunar => PpoConfig::lunar(),
            Preset::Mujoco => PpoConfig::mujoco(),
        }
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum ExpertAlgo {
    /// Proximal policy optimisation.
    Ppo,
    /// Soft actor-critic (CleanRL's settings).
    Sac,
}

#[derive(clap::Args)]
struct OutputArgs {
    /// Overwrite a run already in the output directory.
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// Continue the run in DIR (default: --out) from its last checkpoint, with its saved
    /// configuration (an expert's --steps, if given, becomes its budget).
    #[arg(long, value_name = "DIR", num_args = 0..=1)]
    resume: Option<Option<PathBuf>>,
    /// Iterations between checkpoints.
    #[arg(long, default_value_t = 50)]
    checkpoint_every: u64,
}

#[derive(clap::Args)]
struct ExpertArgs {
    /// Gymnasium environment id.
    #[arg(long, default_value = "CartPole-v1")]
    env: String,
    /// Learner: PPO, or SAC (continuous actions; the MuJoCo experts).
    #[arg(long, value_enum, default_value = "ppo")]
    algo: ExpertAlgo,
    /// Output directory (policy, config, metrics, checkpoint).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Environment-step budget [default: 150000]. With --resume it replaces the saved budget
    /// (larger: train on; smaller than what is done: stop there); without, the saved one holds.
    #[arg(long)]
    steps: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// PPO hyperparameters (with --algo ppo).
    #[arg(long, value_enum, default_value = "default")]
    preset: Preset,
    /// PPO: normalise observations with running statistics (saved with the policy).
    #[arg(long)]
    normalize_obs: bool,
    /// Episodes of the final evaluation.
    #[arg(long, default_value_t = 50)]
    eval_episodes: usize,
    #[command(flatten)]
    output: OutputArgs,
}

#[derive(clap::Args)]
struct DemosArgs {
    /// Directory of the expert policy.
    #[arg(long)]
    expert: PathBuf,
    /// Number of episodes.
    #[arg(long, default_value_t = 50)]
    episodes: usize,
    /// Seed of the first episode (episode k uses seed + k).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output .npz file.
    #[arg(long)]
    out: PathBuf,
    /// Sample the expert's actions instead of taking the most probable.
    #[arg(long)]
    stochastic: bool,
    /// Overwrite an existing file.
    #[arg(long)]
    force: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum AlgoArg {
    /// Behaviour cloning.
    Bc,
    /// GAIL with a PPO learner (plain unless --state-norm/--disc say otherwise).
    Gail,
    /// The paper's method: GAIL with residual `paper` normalization and the attention discriminator.
    GailNorm,
}

#[derive(Clone, Copy, ValueEnum)]
enum NormArg {
    /// No state normalization.
    None,
    /// (s - mean) / std.
    Zscore,
    /// (s - median) / IQR.
    Robust,
    /// ((s - median) / IQR) / mid-range, the paper's Eqs. 3-5.
    Paper,
}

#[derive(Clone, Copy, ValueEnum)]
enum MidRangeArg {
    /// One mid-range per feature.
    PerFeature,
    /// One mid-range over the whole state set.
    WholeSet,
}

#[derive(Clone, Copy, ValueEnum)]
enum DiscArg {
    /// An MLP on [s, one_hot(a)].
    Mlp,
    /// Self-attention over the episode's past states and actions.
    Attention,
}

#[derive(Clone, Copy, ValueEnum, PartialEq)]
enum NetArg {
    /// The policy.
    Policy,
    /// The value function.
    Value,
    /// The discriminator.
    Disc,
}

#[derive(clap::Args)]
struct MethodArgs {
    /// State normalization (default: none for gail, paper for gail-norm).
    #[arg(long, value_enum)]
    state_norm: Option<NormArg>,
    /// Feed norm(s) + s to the networks (the paper's residual connection; the default).
    #[arg(long, overrides_with = "no_residual")]
    residual: bool,
    /// Feed norm(s) alone.
    #[arg(long)]
    no_residual: bool,
    /// Scope of the paper mode's mid-range.
    #[arg(long, value_enum, default_value = "per-feature")]
    midrange: MidRangeArg,
    /// Divisors (std, IQR, mid-range) below this magnitude are replaced by 1.
    #[arg(long, default_value_t = 1e-6)]
    norm_eps: f64,
    /// Networks that get the normalized input (comma separated).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "policy,value,disc"
    )]
    norm_inputs: Vec<NetArg>,
    /// Discriminator (default: mlp for gail, attention for gail-norm).
    #[arg(long, value_enum)]
    disc: Option<DiscArg>,
    /// Past steps the attention discriminator attends to (default 4 with attention).
    #[arg(long)]
    history: Option<usize>,
    /// Discriminator minibatch steps per iteration (default 1).
    #[arg(long)]
    disc_updates: Option<usize>,
    /// Policy samples, and as many expert samples, per discriminator minibatch (default 256).
    #[arg(long)]
    disc_batch: Option<usize>,
    /// Discriminator learning rate (default 1e-3, the paper's Table 1).
    #[arg(long)]
    disc_lr: Option<f64>,
    /// Capacity of the replay buffer of policy samples (default 4096).
    #[arg(long)]
    replay_capacity: Option<usize>,
}

impl MethodArgs {
    fn gail_config(&self, algo: AlgoArg, ppo: PpoConfig) -> GailConfig {
        use imitate::imitation::discriminator::DiscKind;
        use imitate::imitation::residual_state_norm::{MidRange, NormInputs, NormMode};
        let mut g = match algo {
            AlgoArg::GailNorm => GailConfig::gail_norm(),
            _ => GailConfig::default(),
        };
        g.ppo = ppo;
        if let Some(m) = self.state_norm {
            g.state_norm.mode = match m {
                NormArg::None => NormMode::None,
                NormArg::Zscore => NormMode::Zscore,
                NormArg::Robust => NormMode::Robust,
                NormArg::Paper => NormMode::Paper,
            };
        }
        g.state_norm.residual = !self.no_residual;
        g.state_norm.midrange = match self.midrange {
            MidRangeArg::PerFeature => MidRange::PerFeature,
            MidRangeArg::WholeSet => MidRange::WholeSet,
        };
        g.state_norm.eps = self.norm_eps;
        g.state_norm.inputs = NormInputs {
            policy: self.norm_inputs.contains(&NetArg::Policy),
            value: self.norm_inputs.contains(&NetArg::Value),
            disc: self.norm_inputs.contains(&NetArg::Disc),
        };
        if let Some(d) = self.disc {
            g.disc = match d {
                DiscArg::Mlp => DiscKind::Mlp,
                DiscArg::Attention => DiscKind::Attention,
            };
        }
        g.disc_updates = self.disc_updates.unwrap_or(g.disc_updates);
        g.disc_batch_size = self.disc_batch.unwrap_or(g.disc_batch_size);
        g.disc_lr = self.disc_lr.unwrap_or(g.disc_lr);
        g.replay_capacity = self.replay_capacity.unwrap_or(g.replay_capacity);
        g.history = match (self.history, g.disc) {
            (Some(k), _) => k,
            (None, DiscKind::Attention) => imitate::imitation::gail::DEFAULT_HISTORY,
            (None, DiscKind::Mlp) => 0,
        };
        g
    }
}

#[derive(clap::Args)]
struct TrainArgs {
    /// Algorithm.
    #[arg(long, value_enum)]
    algo: AlgoArg,
    /// Gymnasium environment id.
    #[arg(long, default_value = "CartPole-v1")]
    env: String,
    /// Demonstrations (.npz from `imitate demos`).
    #[arg(long)]
    demos: PathBuf,
    /// Environment-step budget (GAIL; BC takes no environment steps).
    #[arg(long, default_value_t = 200_000)]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// PPO hyperparameters of GAIL's learner.
    #[arg(long, value_enum, default_value = "default")]
    preset: Preset,
    /// GAIL's learner normalizes its observations with running statistics (`true`/`false`).
    /// Default: as the preset (on for `mujoco`), but off when the state normalization maps
    /// the policy or value inputs (gail-norm, `--norm-inputs policy/value`), as in `imitate
    /// reproduce`, whose `gail` has it off and `gail-obsnorm` on.
    #[arg(long)]
    obs_norm: Option<bool>,
    /// Episodes of the final evaluation.
    #[arg(long, default_value_t = 100)]
    eval_episodes: usize,
    #[command(flatten)]
    method: MethodArgs,
    #[command(flatten)]
    output: OutputArgs,
}

#[derive(clap::Args)]
struct EvalArgs {
    /// Policy directory (an expert, BC or GAIL run).
    #[arg(long)]
    policy: PathBuf,
    /// Number of episodes.
    #[arg(long, default_value_t = 100)]
    episodes: usize,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Sample actions instead of taking the most probable.
    #[arg(long)]
    stochastic: bool,
    /// The expert's return (default: from the policy's metadata, i.e. the demonstrations).
    #[arg(long)]
    expert_return: Option<f64>,
    /// Episodes of the random baseline (at least 100; cached).
    #[arg(long, default_value_t = 100)]
    random_episodes: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
struct PipelineArgs {
    /// Output directory.
    #[arg(long, default_value = "runs/cartpole")]
    out: PathBuf,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Replace results already in the output directory.
    #[arg(long)]
    force: bool,
}

fn bar(label: &str) -> ProgressBar {
    let pb = if std::env::var_os("IMITATE_NO_PROGRESS").is_some() {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>18} [{bar:30}] {pos}/{len} {per_sec} ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    pb.set_prefix(label.to_string());
    pb
}

fn ticker<'a>(pb: &'a ProgressBar, what: &'static str) -> impl FnMut(Tick) + 'a {
    move |t: Tick| {
        pb.set_length(t.total);
        pb.set_position(t.done.min(t.total));
        if let Some(v) = t.latest {
            pb.set_message(format!("{what} {v:.2}"));
        }
    }
}

fn output_mode(o: &OutputArgs) -> OutputMode {
    OutputMode {
        force: o.force,
        resume: o.resume.is_some(),
    }
}

/// The run directory: `--out`, or the directory given to `--resume`.
fn out_dir(out: &Option<PathBuf>, o: &OutputArgs) -> Result<PathBuf> {
    match (out, &o.resume) {
        (Some(a), Some(Some(b))) if a != b => bail!(
            "--out {} and --resume {} name different directories; give one",
            a.display(),
            b.display()
        ),
        (Some(a), _) => Ok(a.clone()),
        (None, Some(Some(b))) => Ok(b.clone()),
        (None, _) => bail!("--out DIR is required (or --resume DIR to continue a run)"),
    }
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
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.kernels {
        Some(k) => imitate::nn::set_kernel_path(k),
        // Refuse a misspelt IMITATE_KERNELS before any work.
        None => drop(imitate::nn::kernel_path()?),
    }
    match cli.command {
        Command::Expert(a) => {
            let dir = out_dir(&a.out, &a.output)?;
            // On resume, 0 keeps the saved budget.
            let steps = match (a.steps, a.output.resume.is_some()) {
                (Some(n), _) => n,
                (None, true) => 0,
                (None, false) => 150_000,
            };
            let mut config = match a.algo {
                ExpertAlgo::Ppo => {
                    let mut ppo = a.preset.ppo();
                    ppo.normalize_obs |= a.normalize_obs;
                    ExpertConfig::ppo(&a.env, a.seed, steps, ppo)
                }
                ExpertAlgo::Sac => {
                    if a.normalize_obs {
                        bail!("--normalize-obs is a PPO option; SAC learns from raw observations");
                    }
                    ExpertConfig::sac(&a.env, a.seed, steps, SacConfig::default())
                }
            };
            config.eval_episodes = a.eval_episodes;
            config.checkpoint_every = a.output.checkpoint_every;
            let pb = bar(&format!("expert ({})", config.algo().to_uppercase()));
            let out = pipeline::train_expert(
                config,
                &dir,
                output_mode(&a.output),
                &mut ticker(&pb, "return"),
            )
            .with_context(|| format!("training an expert in {}", dir.display()))?;
            pb.finish_and_clear();
            println!(
                "expert saved in {}: {} env steps in {:.1} s; evaluation over {} episodes: {:.1} +- {:.1}",
                out.dir.display(),
                out.env_steps,
                out.wall_seconds,
                out.eval.episodes,
                out.eval.mean_return,
                out.eval.std_return
            );
        }
        Command::Demos(a) => {
            let d = pipeline::record_demos(
                &a.expert,
                a.episodes,
                a.seed,
                a.stochastic,
                &a.out,
                a.force,
            )
            .with_context(|| format!("recording demonstrations from {}", a.expert.display()))?;
            println!(
                "{} episodes ({} transitions) of {} written to {}: mean return {:.1} +- {:.1}",
                d.meta.episodes,
                d.len(),
                d.meta.env_id,
                a.out.display(),
                d.meta.expert_return,
                d.meta.expert_return_std
            );
        }
        Command::Train(a) => {
            let dir = out_dir(&a.out, &a.output)?;
            let ppo = a.preset.ppo();
            let (algo, bc, gail) = match a.algo {
                AlgoArg::Bc => (Algo::Bc, Some(BcConfig::default()), None),
                AlgoArg::Gail | AlgoArg::GailNorm => {
                    let mut g = a.method.gail_config(a.algo, ppo);
                    let maps_learner = g.state_norm.enabled()
                        && (g.state_norm.inputs.policy || g.state_norm.inputs.value);
                    g.ppo.normalize_obs =
                        a.obs_norm.unwrap_or(g.ppo.normalize_obs && !maps_learner);
                    g.validate().context("invalid method flags")?;
                    (Algo::Gail, None, Some(g))
                }
            };
            let config = TrainConfig {
                algo,
                env_id: a.env.clone(),
                demos: a.demos.clone(),
                seed: a.seed,
                total_steps: a.steps,
                eval_episodes: a.eval_episodes,
                checkpoint_every: a.output.checkpoint_every,
                bc,
                gail,
                imitate_version: imitate::VERSION.into(),
            };
            let (label, what) = match a.algo {
                AlgoArg::Bc => ("BC (epochs)", "val loss"),
                AlgoArg::Gail | AlgoArg::GailNorm => ("GAIL", "return"),
            };
            let pb = bar(label);
            let out = pipeline::train_imitation(
                config,
                &dir,
                output_mode(&a.output),
                &mut ticker(&pb, what),
            )
            .with_context(|| format!("training in {}", dir.display()))?;
            pb.finish_and_clear();
            println!(
                "policy saved in {}: {} env steps in {:.1} s; evaluation over {} episodes: {:.1} +- {:.1}",
                out.dir.display(),
                out.env_steps,
                out.wall_seconds,
                out.eval.episodes,
                out.eval.mean_return,
                out.eval.std_return
            );
        }
        Command::Eval(a) => {
            if a.episodes == 0 {
                bail!("--episodes must be at least 1");
            }
            let r = pipeline::evaluate_policy(
                &a.policy,
                a.episodes,
                a.seed,
                !a.stochastic,
                a.expert_return,
                a.random_episodes,
            )
            .with_context(|| format!("evaluating {}", a.policy.display()))?;
            if a.json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "{} ({}) on {}: {:.1} +- {:.1} over {} episodes; expert {:.1}, random {:.1}; normalized score {:.3}",
                    r.policy.display(),
                    r.algo,
                    r.env,
                    r.mean_return,
                    r.std_return,
                    r.episodes,
                    r.expert_return,
                    r.random_return,
                    r.normalized_score
                );
            }
        }
        Command::Pipeline(a) => {
            let config = pipeline::PipelineConfig {
                seed: a.seed,
                ..Default::default()
            };
            let pb = std::cell::RefCell::new(bar("starting"));
            let mut on_stage = |name: &str| {
                let mut b = pb.borrow_mut();
                b.finish_and_clear();
                *b = bar(name);
                eprintln!("== {name}");
            };
            let mut on_tick = |t: Tick| {
                let b = pb.borrow();
                b.set_length(t.total);
                b.set_position(t.done.min(t.total));
                if let Some(v) = t.latest {
                    b.set_message(format!("latest {v:.2}"));
                }
            };
            let s = pipeline::run_pipeline(&config, &a.out, a.force, &mut on_stage, &mut on_tick)
                .with_context(|| format!("running the pipeline in {}", a.out.display()))?;
            pb.borrow().finish_and_clear();
            println!(
                "{:<8} {:>10} {:>8} {:>10}",
                "policy", "return", "std", "normalized"
            );
            for r in &s.results {
                println!(
                    "{:<8} {:>10.1} {:>8.1} {:>10.3}",
                    r.algo, r.mean_return, r.std_return, r.normalized_score
                );
            }
            println!(
                "expert return {:.1}, random return {:.1} ({} episodes)",
                s.results[0].expert_return,
                s.results[0].random_return,
                s.results[0].random_episodes
            );
            let total: f64 = s.stage_seconds.iter().map(|(_, t)| t).sum();
            println!(
                "stages: {}",
                s.stage_seconds
                    .iter()
                    .map(|(n, t)| format!("{n} {t:.1}s"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            println!(
                "total {total:.1} s; summary in {}",
                a.out.join("summary.json").display()
            );
            println!("learning curves: {}", s.plot.display());
        }
        Command::Bench(a) => bench::run(a)?,
        Command::Reproduce(a) => {
            use imitate_experiments::layout::{Budget, Budgets};
            use imitate_experiments::reproduce::{self, Event, Figure};
            let budgets = Budgets::load(&a.config)?;
            let figures: Vec<Figure> = match a.figure {
                FigArg::Fig6 => vec![Figure::Fig6],
                FigArg::Fig7 => vec![Figure::Fig7],
                FigArg::Fig8 => vec![Figure::Fig8],
                FigArg::Normalization => vec![Figure::Normalization],
                FigArg::All => Figure::ALL.to_vec(),
            };
            if a.seeds == 0 {
                bail!("--seeds must be at least 1");
            }
            let budget = match a.budget {
                BudgetArg::Full => Budget::Full,
                BudgetArg::Quick => Budget::Quick,
            };
            let jobs = a.jobs.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            let on_event = |e: Event| {
                match e {
                Event::Skipped(task, why) => eprintln!("skipping {task}: {why}"),
                Event::Planned { done, todo } => eprintln!("{done} runs already finished, {todo} to run, {jobs} at a time"),
                Event::Finished { key, done, total, running, eta_seconds } => eprintln!(
                    "[{done}/{total} done, {running} running, {} remaining, ETA {:.0} s] finished {} {} seed {}",
                    total - done - running,
                    eta_seconds,
                    key.task,
                    key.method.name(),
                    key.seed
                ),
            }
            };
            let command = format!(
                "imitate reproduce {} --seeds {} --budget {} --jobs {jobs} --out {}",
                match a.figure {
                    FigArg::Fig6 => "fig6",
                    FigArg::Fig7 => "fig7",
                    FigArg::Fig8 => "fig8",
                    FigArg::Normalization => "normalization",
                    FigArg::All => "all",
                },
                a.seeds,
                budget.name(),
                a.out.display()
            );
            reproduce::reproduce(&figures, a.seeds, budget, jobs, &a.out, &budgets, &on_event)
                .with_context(|| format!("reproducing into {}", a.out.display()))?;
            // COMMAND keeps every distinct command that added runs, oldest first.
            let mut commands = std::fs::read_to_string(a.out.join("COMMAND")).unwrap_or_default();
            if commands.lines().last().map(str::trim) != Some(command.as_str()) {
                commands.push_str(&command);
                commands.push('\n');
                imitate::io::write_atomic(&a.out.join("COMMAND"), commands.as_bytes())?;
            }
            let r = imitate_experiments::report::report(&a.out, &budgets, &commands)?;
            println!(
                "{} runs; report: {}; raw numbers: {}",
                r.runs,
                r.report.display(),
                r.csv.display()
            );
        }
        Command::Report(a) => {
            let budgets = imitate_experiments::layout::Budgets::load(&a.config)?;
            // The commands that made the runs, as `reproduce` recorded them.
            let command = std::fs::read_to_string(a.out.join("COMMAND"))
                .unwrap_or_else(|_| "imitate reproduce (command not recorded)".into());
            let r = imitate_experiments::report::report(&a.out, &budgets, &command)
                .with_context(|| format!("reporting on {}", a.out.display()))?;
            println!(
                "{} runs; report: {}; raw numbers: {}",
                r.runs,
                r.report.display(),
                r.csv.display()
            );
        }
    }
    Ok(())
}
