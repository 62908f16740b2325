//! Behaviour cloning as in the paper's baseline (Section 5.1): the demonstrations are split by
//! episode into 70% training and 30% validation data, the policy is fit by maximum likelihood
//! with Adam on minibatches, and training stops once the validation loss has not improved for
//! `patience` epochs, restoring the best weights. The likelihood is the policy's: categorical
//! for discrete actions, the diagonal Gaussian (mean and state-independent log-std) for
//! continuous ones.

use super::Demonstrations;
use crate::distributions::categorical;
use crate::divergence::{At, DivergenceGuard, Vitals};
use crate::limits::{self, Count};
use crate::nn::engine::{self, Tape};
use crate::nn::{check_hidden, Activation, AdamConfig};
use crate::policy::{Actor, ActorSpec};
use crate::rl::ppo::shuffle;
use crate::rl::ppo::{PolicyEval, PpoPolicy};
use crate::trainer::Row;
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Behaviour cloning's hyperparameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BcConfig {
    /// Hidden widths of the policy.
    pub hidden: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
    /// Adam learning rate.
    pub lr: f64,
    /// Minibatch size.
    pub batch_size: usize,
    /// Upper bound on epochs.
    pub max_epochs: usize,
    /// Epochs without validation improvement before stopping.
    pub patience: usize,
    /// Fraction of episodes held out for validation.
    pub val_fraction: f64,
}

impl Default for BcConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            lr: 1e-3,
            batch_size: 64,
            max_epochs: 200,
            patience: 10,
            val_fraction: 0.3,
        }
    }
}

/// Minibatch size ([`BcConfig::batch_size`]).
pub const BATCH_SIZE: Count = Count::new(1, 65_536);
/// Epochs ([`BcConfig::max_epochs`]) and epochs of patience ([`BcConfig::patience`]).
pub const EPOCHS: Count = Count::new(1, 100_000);

impl BcConfig {
    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<()> {
        if !(self.val_fraction > 0.0 && self.val_fraction < 1.0) {
            return Err(Error::Config(format!(
                "bc.val_fraction {}: expected a number in (0, 1)",
                self.val_fraction
            )));
        }
        limits::positive("bc.lr", self.lr)?;
        BATCH_SIZE.check_usize("bc.batch_size", self.batch_size)?;
        EPOCHS.check_usize("bc.max_epochs", self.max_epochs)?;
        Count::new(0, EPOCHS.max).check_usize("bc.patience", self.patience)?;
        check_hidden("bc.hidden", &self.hidden)
    }
}

/// How a BC fit went.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BcReport {
    /// Epochs run.
    pub epochs: usize,
    /// Epoch (1-based) whose weights were kept.
    pub best_epoch: usize,
    /// Validation loss of the kept weights.
    pub best_val_loss: f64,
    /// Episodes used for training / validation.
    pub train_episodes: usize,
    /// Episodes held out.
    pub val_episodes: usize,
}

fn rows_of(demos: &Demonstrations, episodes: &[usize]) -> Vec<u32> {
    let ranges = demos.episode_ranges();
    episodes
        .iter()
        .flat_map(|&e| (ranges[e].0 as u32)..(ranges[e].1 as u32))
        .collect()
}

/// Fits a policy to `demos`; calls `on_epoch` with each epoch's metrics
/// (`epoch`, `train_loss`, `val_loss`, and `val_accuracy` or, for continuous actions,
/// `val_action_mse`), then checks them and the policy's weights against `guard`.
pub fn train_bc(
    demos: &Demonstrations,
    config: &BcConfig,
    guard: &DivergenceGuard,
    seed: u64,
    on_epoch: &mut dyn FnMut(&Row) -> Result<()>,
) -> Result<(Actor, BcReport)> {
    check_bc(demos, config)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let split = Split::draw(demos, config.val_fraction, &mut rng);
    let mut actor = Actor::new(actor_spec(demos, config), &mut rng)?;
    // The policy trains on the engine (the same parameters as `actor`, drawn from `rng`).
    let mut policy = PpoPolicy::from_actor(&actor)?;
    let mut opt = engine::Adam::new(policy.param_shapes(), AdamConfig::with_lr(config.lr));
    let data = Data::new(demos, &split.val_rows);
    let mut work = Work::new(&policy);
    let discrete = demos.meta.action_space.discrete_n().is_some();

    let mut best = (f64::INFINITY, 0usize, policy.clone());
    let mut order = split.train_rows.clone();
    let mut epochs = 0;
    for epoch in 1..=config.max_epochs {
        epochs = epoch;
        shuffle(&mut order, &mut rng);
        let step = (&mut policy, &mut opt, &mut work);
        let train_loss = train_epoch(step, &data, &order, config.batch_size, epoch)?;
        let (val_loss, metric) = validate(&policy, &data, &mut work, discrete)?;
        let row = epoch_row(epoch, train_loss, val_loss, discrete, metric);
        on_epoch(&row)?;
        let vitals = Vitals {
            max_abs_weight: policy.max_abs(),
            max_abs_reward: None,
        };
        let at = At {
            unit: "epoch",
            n: epoch as u64,
        };
        guard.check(&row, &vitals, at)?;
        if val_loss < best.0 {
            best = (val_loss, epoch, policy.clone());
        } else if epoch - best.1 >= config.patience {
            break;
        }
    }
    best.2.write_to(&mut actor)?;
    Ok((
        actor,
        BcReport {
            epochs,
            best_epoch: best.1,
            best_val_loss: best.0,
            train_episodes: split.train_episodes,
            val_episodes: split.val_episodes,
        },
    ))
}

/// Fails unless the demonstrations hold at least 2 episodes and `config` is usable: what
/// [`train_bc`] refuses, for checking before any file is written.
pub fn check_bc(demos: &Demonstrations, config: &BcConfig) -> Result<()> {
    let e = demos.episode_lengths.len();
    if e < 2 {
        return Err(Error::Config(format!(
            "behaviour cloning needs at least 2 episodes to split into training and validation, the demonstrations hold {e}"
        )));
    }
    config.validate()
}

/// The split by episode into training and validation rows.
struct Split {
    train_rows: Vec<u32>,
    val_rows: Vec<u32>,
    train_episodes: usize,
    val_episodes: usize,
}

impl Split {
    /// Shuffles the episodes with `rng` and holds out the first `val_fraction` of them
    /// (rounded, at least one, leaving at least one for training).
    fn draw(demos: &Demonstrations, val_fraction: f64, rng: &mut ChaCha8Rng) -> Self {
        let e = demos.episode_lengths.len();
        let mut episodes: Vec<usize> = (0..e).collect();
        shuffle(&mut episodes, rng);
        let n_val = ((e as f64 * val_fraction).round() as usize).clamp(1, e - 1);
        let (val_eps, train_eps) = episodes.split_at(n_val);
        Self {
            train_rows: rows_of(demos, train_eps),
            val_rows: rows_of(demos, val_eps),
            train_episodes: train_eps.len(),
            val_episodes: val_eps.len(),
        }
    }
}

/// The policy to fit: `config`'s network for the demonstrations' spaces.
fn actor_spec(demos: &Demonstrations, config: &BcConfig) -> ActorSpec {
    ActorSpec {
        obs_dim: demos.obs_dim(),
        action_space: demos.meta.action_space.clone(),
        hidden: config.hidden.clone(),
        activation: config.activation,
        input_transform: false,
        squashed: false,
    }
}

/// The demonstrations as flat rows: every row, and the validation rows.
struct Data {
    obs: Vec<f32>,
    acts: Vec<f32>,
    obs_dim: usize,
    act_width: usize,
    val_obs: Vec<f32>,
    val_acts: Vec<f32>,
}

impl Data {
    fn new(demos: &Demonstrations, val_rows: &[u32]) -> Self {
        let (obs_dim, act_width) = (demos.obs_dim(), demos.meta.action_space.flat_dim());
        let mut data = Self {
            obs: demos.obs.clone(),
            acts: demos.actions.clone(),
            obs_dim,
            act_width,
            val_obs: Vec::new(),
            val_acts: Vec::new(),
        };
        let (mut o, mut a) = (Vec::new(), Vec::new());
        data.gather(val_rows, &mut o, &mut a);
        (data.val_obs, data.val_acts) = (o, a);
        data
    }

    /// The observations and actions of `rows`, in order, into `obs` and `acts`.
    fn gather(&self, rows: &[u32], obs: &mut Vec<f32>, acts: &mut Vec<f32>) {
        let (d, w) = (self.obs_dim, self.act_width);
        obs.clear();
        acts.clear();
        for &r in rows {
            let r = r as usize;
            obs.extend_from_slice(&self.obs[r * d..(r + 1) * d]);
            acts.extend_from_slice(&self.acts[r * w..(r + 1) * w]);
        }
    }
}

/// The buffers of BC's passes, reused across minibatches and epochs.
struct Work {
    obs: Vec<f32>,
    acts: Vec<f32>,
    tape: Tape,
    ev: PolicyEval,
    grads: engine::Grads,
    g_log_std: Vec<f32>,
    g_logp: Vec<f32>,
    g_ent: Vec<f32>,
}

impl Work {
    fn new(policy: &PpoPolicy) -> Self {
        Self {
            obs: Vec::new(),
            acts: Vec::new(),
            tape: Tape::new(),
            ev: PolicyEval::default(),
            grads: policy.net().grads(),
            g_log_std: vec![0.0; policy.log_std_len()],
            g_logp: Vec::new(),
            g_ent: Vec::new(),
        }
    }
}

/// One pass over the training rows in `order`, one Adam step per minibatch on
/// `-mean log pi(a|s)`; the mean minibatch loss.
fn train_epoch(
    (policy, opt, w): (&mut PpoPolicy, &mut engine::Adam, &mut Work),
    data: &Data,
    order: &[u32],
    batch_size: usize,
    epoch: usize,
) -> Result<f64> {
    let mut train_loss = 0.0;
    let mut batches = 0usize;
    for chunk in order.chunks(batch_size) {
        data.gather(chunk, &mut w.obs, &mut w.acts);
        policy.evaluate(&w.obs, &w.acts, &mut w.tape, &mut w.ev)?;
        let n = chunk.len() as f32;
        let l = (-(w.ev.log_prob.iter().sum::<f32>() / n)) as f64;
        if !l.is_finite() {
            return Err(Error::NonFinite(format!("BC loss at epoch {epoch}")));
        }
        w.g_logp.clear();
        w.g_logp.resize(chunk.len(), -1.0 / n);
        w.g_ent.clear();
        w.g_ent.resize(chunk.len(), 0.0);
        let (tape, ev, grads, gls) = (&mut w.tape, &mut w.ev, &mut w.grads, &mut w.g_log_std);
        policy.backward(tape, ev, &w.acts, &w.g_logp, &w.g_ent, grads, gls);
        let mut g = w.grads.slices();
        if !w.g_log_std.is_empty() {
            g.push(&w.g_log_std);
        }
        opt.step(policy.params_mut(), g)?;
        train_loss += l;
        batches += 1;
    }
    Ok(train_loss / batches.max(1) as f64)
}

/// The validation loss, and the accuracy of the greedy action for discrete spaces or the
/// mean squared error of the mean action for boxes.
fn validate(policy: &PpoPolicy, data: &Data, w: &mut Work, discrete: bool) -> Result<(f64, f64)> {
    policy.evaluate(&data.val_obs, &data.val_acts, &mut w.tape, &mut w.ev)?;
    let n = w.ev.log_prob.len() as f32;
    let val_loss = (-(w.ev.log_prob.iter().sum::<f32>() / n)) as f64;
    let out = w.tape.output();
    let metric = if discrete {
        let pred = categorical::draw(out, out.len() / n as usize, None);
        let right = pred
            .iter()
            .zip(&data.val_acts)
            .filter(|(p, t)| p == t)
            .count();
        right as f64 / n as f64
    } else {
        let sq: f32 = out
            .iter()
            .zip(&data.val_acts)
            .map(|(m, a)| (m - a) * (m - a))
            .sum();
        (sq / out.len() as f32) as f64
    };
    Ok((val_loss, metric))
}

/// One epoch's metrics row.
fn epoch_row(epoch: usize, train_loss: f64, val_loss: f64, discrete: bool, metric: f64) -> Row {
    let mut row = Row::default();
    row.push("epoch", epoch as f64);
    row.push("train_loss", train_loss);
    row.push("val_loss", val_loss);
    let name = if discrete {
        "val_accuracy"
    } else {
        "val_action_mse"
    };
    row.push(name, metric);
    row
}
