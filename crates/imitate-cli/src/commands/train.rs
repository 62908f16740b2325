//! `imitate train`: trains an imitation learner on demonstrations: any method of the registry
//! ([`Method`]), its configuration overridden field by field by the flags given.

use super::bc_args::BcArgs;
use super::dagger_args::DaggerArgs;
use super::divergence::DivergenceArgs;
use super::off_policy_args::OffPolicyArgs;
use super::output::{
    bar, given_flags, out_dir, output_mode, print_outcome, resume_overrides, ticker, OutputArgs,
};
use anyhow::{anyhow, bail, Context, Result};
use clap::ArgMatches;
use imitate::eval::EPISODES;
use imitate::imitation::adversarial::RewardForm;
use imitate::imitation::dac::DacConfig;
use imitate::imitation::discriminator::DiscKind;
use imitate::imitation::gail::{GailConfig, DEFAULT_HISTORY};
use imitate::imitation::gail_config::HISTORY;
use imitate::imitation::residual_state_norm::{MidRange, NormInputs, NormMode, NormSource};
use imitate::imitation::sqil::SqilConfig;
use imitate::imitation::{tuned, Method};
use imitate::rl::PpoPreset;
use imitate::trainer::STEP_BUDGET;
use imitate_experiments::pipeline::{self, NewBudget, TrainConfig, IMITATION_STEPS};
use std::path::PathBuf;

/// A flag's help with the default of every method, read from [`GailConfig::default`].
pub(super) fn shared_default(what: &str, value: impl std::fmt::Display) -> String {
    format!("{what} [default: {value}]")
}

/// A flag's help with the on-policy methods' default ([`GailConfig::default`]) and DAC's
/// ([`DacConfig::default`]) where the two differ.
fn gail_dac_default<T: std::fmt::Display + PartialEq>(what: &str, gail: T, dac: T) -> String {
    match gail == dac {
        true => shared_default(what, gail),
        false => format!("{what} [default: {gail}; --algo dac: {dac}]"),
    }
}

/// A value's name on the command line.
pub(super) fn flag_value(v: impl clap::ValueEnum) -> String {
    v.to_possible_value()
        .map_or_else(String::new, |p| p.get_name().to_string())
}

/// The networks [`NormInputs::default`] normalizes, as `--norm-inputs` names them.
fn default_inputs() -> String {
    let d = NormInputs::default();
    [
        (d.policy, NetArg::Policy),
        (d.value, NetArg::Value),
        (d.disc, NetArg::Disc),
    ]
    .into_iter()
    .filter(|(on, _)| *on)
    .map(|(_, n)| flag_value(n))
    .collect::<Vec<_>>()
    .join(",")
}

/// A flag's help for a field whose default depends on the method.
fn method_default(what: &str) -> String {
    format!("{what} [default: the method's; see --print-config]")
}

#[derive(Clone, Copy, clap::ValueEnum, PartialEq)]
pub enum NetArg {
    /// The policy.
    Policy,
    /// The value function.
    Value,
    /// The discriminator.
    Disc,
}

/// Which discriminator settings the adversarial methods start from.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum DiscPreset {
    /// The method's own (the paper's Table 1 and GAIL's defaults).
    Paper,
    /// The settings a committed sweep chose for `--env` (README, "Tuning GAIL").
    Tuned,
}

/// Overrides of single fields of the method's adversarial configuration; a flag not given
/// leaves the method's value.
#[derive(clap::Args)]
pub struct MethodArgs {
    #[arg(long, value_enum, help = method_default(
        "State normalization (--algo dac: of the discriminator's states alone, with the \
         demonstrations' statistics, no residual)"
    ))]
    state_norm: Option<NormMode>,
    /// Feed norm(s) + s to the networks (the paper's residual connection; the default).
    #[arg(long, overrides_with = "no_residual")]
    residual: bool,
    /// Feed norm(s) alone.
    #[arg(long)]
    no_residual: bool,
    #[arg(long, value_enum, help = shared_default(
        "Scope of the paper mode's mid-range",
        flag_value(GailConfig::default().state_norm.midrange),
    ))]
    midrange: Option<MidRange>,
    #[arg(long, help = shared_default(
        "Divisors (std, IQR, mid-range) below this magnitude are replaced by 1",
        GailConfig::default().state_norm.eps,
    ))]
    norm_eps: Option<f64>,
    #[arg(long, value_enum, value_delimiter = ',', help = shared_default(
        "Networks that get the normalized input (comma separated)", default_inputs()))]
    norm_inputs: Option<Vec<NetArg>>,
    #[arg(long, value_enum, help = shared_default(
        "What the normalization's statistics are taken from",
        flag_value(GailConfig::default().state_norm.source),
    ))]
    norm_stats: Option<NormSource>,
    #[arg(long, value_enum, help = method_default("Discriminator"))]
    disc: Option<DiscKind>,
    #[arg(long, help = method_default(&format!(
        "Past steps the attention discriminator attends to, {} to {} (--disc attention alone: {})",
        HISTORY.min, HISTORY.max, DEFAULT_HISTORY)))]
    history: Option<usize>,
    #[arg(long, help = shared_default(
        "Discriminator minibatch steps per iteration", GailConfig::default().disc_updates))]
    disc_updates: Option<usize>,
    #[arg(long, help = shared_default(
        "Policy samples, and as many expert samples, per discriminator minibatch",
        GailConfig::default().disc_batch_size,
    ))]
    disc_batch: Option<usize>,
    #[arg(long, help = shared_default(
        "Discriminator learning rate (the paper's Table 1)", GailConfig::default().disc_lr))]
    disc_lr: Option<f64>,
    #[arg(long, help = shared_default(
        "Capacity of the replay buffer of policy samples", GailConfig::default().replay_capacity))]
    replay_capacity: Option<usize>,
    #[arg(long, value_enum, help = gail_dac_default(
        "How the discriminator's logits become rewards (see the README's table)",
        flag_value(GailConfig::default().reward),
        flag_value(DacConfig::default().reward),
    ))]
    reward_form: Option<RewardForm>,
    #[arg(long, help = gail_dac_default(
        "Weight of the gradient penalty on the discriminator's input gradient, at points \
         between policy and expert pairs (0: none)",
        GailConfig::default().grad_penalty,
        DacConfig::default().grad_penalty,
    ))]
    grad_penalty: Option<f64>,
    #[arg(long, help = shared_default(
        "Input-gradient norm the penalty pulls towards (1: Gulrajani et al.; 0: zero-centred)",
        GailConfig::default().grad_penalty_target,
    ))]
    grad_penalty_target: Option<f64>,
    #[arg(long, help = shared_default(
        "Spectral normalization of every discriminator layer (`true`/`false`; Miyato et al. \
         2018; the MLP discriminator)",
        GailConfig::default().spectral_norm,
    ))]
    spectral_norm: Option<bool>,
    #[arg(long, help = format!(
        "Terminal transitions lead to an absorbing state (`true`/`false`; Kostrikov et al. \
         2019) that the discriminator scores, or that SQIL rewards by the expert's share of \
         terminal transitions [default: {}; --algo dac: {}; --algo sqil: {}]",
        GailConfig::default().absorbing,
        DacConfig::default().absorbing,
        SqilConfig::default().absorbing,
    ))]
    absorbing: Option<bool>,
    #[arg(long, help = shared_default(
        "AIRL's reward of the state alone, g(s), rather than of the pair, g(s, a) \
         (`true`/`false`; --algo airl)",
        GailConfig::default().airl_state_only,
    ))]
    airl_state_only: Option<bool>,
    /// The learner normalizes its observations with running statistics (`true`/`false`)
    /// [default: the method's: on for gail-obsnorm only].
    #[arg(long)]
    obs_norm: Option<bool>,
    /// The learner's entropy bonus coefficient [default: the --preset's].
    #[arg(long)]
    ent_coef: Option<f64>,
}

impl MethodArgs {
    /// Whether any flag was given (BC takes none).
    fn any(&self) -> bool {
        self.any_but_absorbing() || self.absorbing.is_some()
    }

    /// Whether any flag but `--absorbing` (the one SQIL takes) was given.
    fn any_but_absorbing(&self) -> bool {
        self.state_norm.is_some()
            || self.residual
            || self.no_residual
            || self.midrange.is_some()
            || self.norm_eps.is_some()
            || self.norm_inputs.is_some()
            || self.norm_stats.is_some()
            || self.disc.is_some()
            || self.history.is_some()
            || self.disc_updates.is_some()
            || self.disc_batch.is_some()
            || self.disc_lr.is_some()
            || self.replay_capacity.is_some()
            || self.obs_norm.is_some()
            || self.ent_coef.is_some()
            || self.reward_form.is_some()
            || self.grad_penalty.is_some()
            || self.grad_penalty_target.is_some()
            || self.spectral_norm.is_some()
            || self.airl_state_only.is_some()
    }

    /// SQIL's `q` with `--absorbing` applied; the discriminator's flags are refused.
    fn apply_sqil(&self, q: &mut SqilConfig) -> Result<()> {
        if self.any_but_absorbing() {
            bail!(
                "the discriminator and normalization flags are for adversarial methods, not \
                 sqil (it takes --absorbing)"
            );
        }
        q.absorbing = self.absorbing.unwrap_or(q.absorbing);
        Ok(())
    }

    /// The first flag given that DAC does not take (its state normalization is the
    /// discriminator's, from the demonstrations, with no residual; it has no other
    /// discriminator, window, replay of its own, PPO learner or AIRL reward).
    fn not_for_dac(&self) -> Option<&'static str> {
        [
            (
                self.residual || self.no_residual,
                "--residual/--no-residual",
            ),
            (self.midrange.is_some(), "--midrange"),
            (self.norm_eps.is_some(), "--norm-eps"),
            (self.norm_inputs.is_some(), "--norm-inputs"),
            (self.norm_stats.is_some(), "--norm-stats"),
            (self.disc.is_some(), "--disc"),
            (self.history.is_some(), "--history"),
            (
                self.replay_capacity.is_some(),
                "--replay-capacity (DAC draws from SAC's: --sac-buffer)",
            ),
            (self.obs_norm.is_some(), "--obs-norm"),
            (
                self.ent_coef.is_some(),
                "--ent-coef (SAC tunes its temperature)",
            ),
            (self.airl_state_only.is_some(), "--airl-state-only"),
        ]
        .into_iter()
        .find_map(|(given, flag)| given.then_some(flag))
    }

    /// DAC's `d` with the discriminator flags given applied; any other is refused.
    fn apply_dac(&self, mut d: DacConfig) -> Result<DacConfig> {
        if let Some(flag) = self.not_for_dac() {
            bail!("{flag} is not a flag of --algo dac");
        }
        d.disc_updates = self.disc_updates.unwrap_or(d.disc_updates);
        d.disc_batch_size = self.disc_batch.unwrap_or(d.disc_batch_size);
        d.disc_lr = self.disc_lr.unwrap_or(d.disc_lr);
        d.reward = self.reward_form.unwrap_or(d.reward);
        d.grad_penalty = self.grad_penalty.unwrap_or(d.grad_penalty);
        d.grad_penalty_target = self.grad_penalty_target.unwrap_or(d.grad_penalty_target);
        d.spectral_norm = self.spectral_norm.unwrap_or(d.spectral_norm);
        d.absorbing = self.absorbing.unwrap_or(d.absorbing);
        d.state_norm = self.state_norm.unwrap_or(d.state_norm);
        Ok(d)
    }

    /// `g` with the flags given applied.
    fn apply(&self, mut g: GailConfig) -> GailConfig {
        let n = &mut g.state_norm;
        n.mode = self.state_norm.unwrap_or(n.mode);
        if self.residual || self.no_residual {
            n.residual = !self.no_residual;
        }
        n.midrange = self.midrange.unwrap_or(n.midrange);
        n.eps = self.norm_eps.unwrap_or(n.eps);
        n.source = self.norm_stats.unwrap_or(n.source);
        if let Some(nets) = &self.norm_inputs {
            n.inputs = NormInputs {
                policy: nets.contains(&NetArg::Policy),
                value: nets.contains(&NetArg::Value),
                disc: nets.contains(&NetArg::Disc),
            };
        }
        g.disc = self.disc.unwrap_or(g.disc);
        g.disc_updates = self.disc_updates.unwrap_or(g.disc_updates);
        g.disc_batch_size = self.disc_batch.unwrap_or(g.disc_batch_size);
        g.disc_lr = self.disc_lr.unwrap_or(g.disc_lr);
        g.replay_capacity = self.replay_capacity.unwrap_or(g.replay_capacity);
        g.ppo.normalize_obs = self.obs_norm.unwrap_or(g.ppo.normalize_obs);
        g.ppo.ent_coef = self.ent_coef.unwrap_or(g.ppo.ent_coef);
        g.reward = self.reward_form.unwrap_or(g.reward);
        g.grad_penalty = self.grad_penalty.unwrap_or(g.grad_penalty);
        g.grad_penalty_target = self.grad_penalty_target.unwrap_or(g.grad_penalty_target);
        g.spectral_norm = self.spectral_norm.unwrap_or(g.spectral_norm);
        g.absorbing = self.absorbing.unwrap_or(g.absorbing);
        g.airl_state_only = self.airl_state_only.unwrap_or(g.airl_state_only);
        // A discriminator changed by --disc gets the usual window unless --history says.
        g.history = match (self.history, g.disc) {
            (Some(k), _) => k,
            (None, DiscKind::Attention) if g.history == 0 => DEFAULT_HISTORY,
            (None, DiscKind::Mlp | DiscKind::Airl) => 0,
            (None, DiscKind::Attention) => g.history,
        };
        g
    }
}

#[derive(clap::Args)]
// `--disc-lr -1` is a value (refused by the checks, naming the flag), not a flag `-1`.
#[command(allow_negative_numbers = true)]
pub struct Args {
    /// The method (the registry's names; not with --resume, which keeps the saved one).
    #[arg(long, value_enum, required_unless_present = "resume")]
    algo: Option<Method>,
    /// Gymnasium environment id.
    #[arg(long, default_value = "CartPole-v1")]
    env: String,
    /// Demonstrations (.npz from `imitate demos`).
    #[arg(long, required_unless_present_any = ["print_config", "resume"])]
    demos: Option<PathBuf>,
    #[arg(long, default_value_t = IMITATION_STEPS, help = format!(
        "Environment-step budget, {} to {} (adversarial methods; BC takes no environment \
         steps); 0 is refused: a run of no steps would save its untrained initial policy",
        STEP_BUDGET.min, STEP_BUDGET.max))]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// PPO hyperparameters of the adversarial methods' learner.
    #[arg(long, value_enum, default_value = "default")]
    preset: PpoPreset,
    /// Discriminator settings the adversarial methods start from (the flags below override
    /// single fields of either).
    #[arg(long, value_enum, default_value = "paper")]
    disc_preset: DiscPreset,
    #[arg(long, default_value_t = pipeline::EVAL_EPISODES, help = format!(
        "Episodes of the final evaluation, {} to {} (may change at --resume)",
        EPISODES.min, EPISODES.max))]
    eval_episodes: usize,
    /// Print the resolved configuration (`config.json`'s content) and exit without training.
    #[arg(long)]
    print_config: bool,
    #[command(flatten)]
    method: MethodArgs,
    // Boxed: the arguments of `train` are the largest of any command.
    #[command(flatten)]
    dagger: Box<DaggerArgs>,
    #[command(flatten)]
    bc: Box<BcArgs>,
    #[command(flatten)]
    off_policy: Box<OffPolicyArgs>,
    #[command(flatten)]
    divergence: DivergenceArgs,
    #[command(flatten)]
    output: OutputArgs,
}

/// The run's configuration: the method's from the registry, with the flags given applied, and
/// checked.
fn config(a: &Args) -> Result<TrainConfig> {
    let algo = a.algo.ok_or_else(|| anyhow!("--algo is required"))?;
    let demos = a.demos.clone().unwrap_or_default();
    let mut config =
        TrainConfig::for_method(algo, &a.env, demos, a.seed, a.steps, a.preset.config());
    config.gail = match config.gail.take() {
        Some(g) if a.disc_preset == DiscPreset::Tuned => {
            Some(a.method.apply(tuned::for_task(&a.env)?.apply(g)))
        }
        Some(g) => Some(a.method.apply(g)),
        None if a.disc_preset == DiscPreset::Tuned => {
            bail!("--disc-preset is for adversarial methods, not {algo}")
        }
        None if a.method.any() && !matches!(algo, Method::Dac | Method::Sqil) => bail!(
            "the discriminator and normalization flags are for adversarial methods, not {algo}"
        ),
        None => None,
    };
    if let Some(d) = config.dac.take() {
        config.dac = Some(a.method.apply_dac(d)?);
    }
    if let Some(q) = config.sqil.as_mut() {
        a.method.apply_sqil(q)?;
    }
    a.off_policy
        .apply(config.dac.as_mut(), config.sqil.as_mut())?;
    if let Some(d) = a.dagger.config(algo)? {
        config.total_steps = d.total_steps();
        config.dagger = Some(d);
    } else {
        config.checkpoint_every = a.output.checkpoint_every;
    }
    a.bc.apply(config.bc_fit_mut())?;
    config.eval_episodes = a.eval_episodes;
    config.expert = a.dagger.expert();
    config.divergence = a
        .divergence
        .guard(algo.learns_reward(), "this method learns no reward")?;
    config.validate()?;
    Ok(config)
}

/// Runs `imitate train`; `m` is its matches (a resumed run refuses the flags that would change
/// its training).
pub fn run(a: Args, m: &ArgMatches) -> Result<()> {
    if a.output.resume.is_some() {
        return resume(&a, m);
    }
    let config = config(&a)?;
    if a.print_config {
        println!("{}", serde_json::to_string_pretty(&config)?);
        return Ok(());
    }
    let dir = out_dir(&a.out, &a.output)?;
    let (label, what) = match config.method {
        Method::Bc => ("BC (epochs)", "val loss"),
        m => (m.name(), "return"),
    };
    let pb = bar(label);
    let out =
        pipeline::train_imitation(config, &dir, output_mode(&a.output), &mut ticker(&pb, what))
            .with_context(|| format!("training in {}", dir.display()))?;
    pb.finish_and_clear();
    print_outcome("policy", &out);
    Ok(())
}

/// `imitate train --resume`: the saved run continues, with the evaluation settings and the
/// budget given.
fn resume(a: &Args, m: &ArgMatches) -> Result<()> {
    let dir = out_dir(&a.out, &a.output)?;
    let given = given_flags::<Args>(m);
    // A new budget: DAgger's rounds, the other methods' steps (each refused for the rest).
    let extra = ["rounds", "steps"];
    let overrides = resume_overrides(&given, &extra, a.eval_episodes, &a.output, &dir)?;
    let budget = match (a.dagger.rounds(), given.iter().any(|f| f == "steps")) {
        (Some(_), true) => bail!("--rounds and --steps cannot both be given"),
        (Some(n), false) => NewBudget::Rounds(n),
        (None, true) => NewBudget::Steps(a.steps),
        (None, false) => NewBudget::Saved,
    };
    let pb = bar("resumed");
    let out = pipeline::resume_imitation(&dir, budget, overrides, &mut ticker(&pb, "return"))
        .with_context(|| format!("resuming the run in {}", dir.display()))?;
    pb.finish_and_clear();
    print_outcome("policy", &out);
    Ok(())
}
