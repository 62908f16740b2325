//! Policies and value functions: the networks PPO, BC and GAIL train and `eval` runs.

use crate::nn::{self, Activation, InputTransform, Mlp, MlpSpec, ParamStore};
use crate::{Error, Result};
use candle_core::{DType, Tensor, D};
use imitate_envs::Space;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The architecture of a policy network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActorSpec {
    /// Observation width.
    pub obs_dim: usize,
    /// The action space: `Discrete` gives a categorical policy, `Box` a diagonal Gaussian.
    pub action_space: Space,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
    /// Whether observations pass through a saved [`InputTransform`] (state normalization).
    #[serde(default)]
    pub input_transform: bool,
    /// For a `Box` space: a tanh-squashed Gaussian with state-dependent standard deviation
    /// (SAC's policy) instead of PPO's Gaussian with a state-independent one.
    #[serde(default)]
    pub squashed: bool,
}

impl ActorSpec {
    /// Number of discrete actions, or an error for a `Box` space.
    pub fn num_actions(&self) -> Result<usize> {
        self.action_space
            .discrete_n()
            .ok_or_else(|| Error::Config("this needs a discrete action space".into()))
    }

    /// Floats per action in this crate's flat action rows: 1 (the index) for `Discrete`, the
    /// dimension for `Box`.
    pub fn action_width(&self) -> usize {
        self.action_space.flat_dim()
    }
}

/// Environment actions for a batch: indices, or continuous actions clipped to the box.
#[derive(Debug, Clone, PartialEq)]
pub enum EnvActions {
    /// One index per environment.
    Discrete(Vec<usize>),
    /// `n * dim`, clipped to the bounds.
    Continuous(Vec<f32>),
}

impl EnvActions {
    /// Converts flat action rows (see [`ActorSpec::action_width`]) for stepping: indices for a
    /// discrete space; for a box, each coordinate clipped to its bounds (the Gaussian's samples
    /// are unbounded; the unclipped sample is what PPO's ratio is computed on, as in SB3).
    pub fn from_rows(space: &Space, rows: &[f32]) -> Self {
        match space {
            Space::Discrete { .. } => {
                EnvActions::Discrete(rows.iter().map(|&a| a as usize).collect())
            }
            Space::Box { low, high } => {
                let d = low.len();
                EnvActions::Continuous(
                    rows.iter()
                        .enumerate()
                        .map(|(i, &a)| a.clamp(low[i % d], high[i % d]))
                        .collect(),
                )
            }
        }
    }

    /// As the vector environment's borrowed form.
    pub fn as_vec(&self) -> imitate_envs::VecActions<'_> {
        match self {
            EnvActions::Discrete(a) => imitate_envs::VecActions::Discrete(a),
            EnvActions::Continuous(a) => imitate_envs::VecActions::Continuous(a),
        }
    }

    /// Action `i` as the environment's borrowed form (`dim` floats each for a box).
    pub fn get(&self, i: usize, dim: usize) -> imitate_envs::Action<'_> {
        match self {
            EnvActions::Discrete(a) => imitate_envs::Action::Discrete(a[i]),
            EnvActions::Continuous(a) => {
                imitate_envs::Action::Continuous(&a[i * dim..(i + 1) * dim])
            }
        }
    }
}

enum Head {
    /// `pi(a|s) = softmax(MLP(s))`.
    Categorical { n: usize },
    /// `pi(a|s) = N(MLP(s), diag(exp(log_std))^2)` with a state-independent `log_std`
    /// (parameter `actor.log_std`, initialised to 0), as SB3's and CleanRL's PPO.
    Gaussian { dim: usize, log_std: Tensor },
    /// `a = scale * tanh(u) + bias`, `u ~ N(mu(s), diag(sigma(s))^2)`, where the network outputs
    /// `mu` and a raw log-std mapped into `[LOG_STD_MIN, LOG_STD_MAX]` by a tanh (CleanRL's SAC).
    Squashed(Squash),
}

/// The affine map of a squashed Gaussian from `(-1, 1)` onto the action box.
struct Squash {
    dim: usize,
    scale: Vec<f32>,
    bias: Vec<f32>,
    scale_t: Tensor,
    bias_t: Tensor,
    /// `sum_i ln(scale_i)`, the affine part of the change of variables.
    log_scale_sum: f64,
}

impl Squash {
    /// The map onto `space`, which must be a box with finite bounds, `low < high`.
    fn new(space: &Space) -> Result<Self> {
        let Space::Box { low, high } = space else {
            return Err(Error::Config(
                "a squashed (SAC) policy needs a continuous (Box) action space".into(),
            ));
        };
        if low.iter().chain(high).any(|v| !v.is_finite())
            || low.iter().zip(high).any(|(l, h)| l >= h)
        {
            return Err(Error::Config(
                "a squashed (SAC) policy needs finite action bounds with low < high".into(),
            ));
        }
        let scale: Vec<f32> = low.iter().zip(high).map(|(l, h)| (h - l) / 2.0).collect();
        let bias: Vec<f32> = low.iter().zip(high).map(|(l, h)| (h + l) / 2.0).collect();
        let (dim, dev) = (low.len(), nn::device());
        Ok(Self {
            dim,
            scale_t: Tensor::from_slice(&scale, (1, dim), &dev)?,
            bias_t: Tensor::from_slice(&bias, (1, dim), &dev)?,
            log_scale_sum: scale.iter().map(|&s| (s as f64).ln()).sum(),
            scale,
            bias,
        })
    }
}

/// Bounds of a squashed policy's log-std (CleanRL's SAC).
pub const LOG_STD_MIN: f64 = -5.0;
/// See [`LOG_STD_MIN`].
pub const LOG_STD_MAX: f64 = 2.0;

/// A policy: categorical for discrete actions, diagonal Gaussian for continuous ones.
pub struct Actor {
    /// Its architecture.
    pub spec: ActorSpec,
    /// Its parameters.
    pub params: ParamStore,
    mlp: Mlp,
    head: Head,
    input: Option<InputTransform>,
}

/// The outputs of [`Actor::evaluate`] for a batch.
pub struct Evaluated {
    /// `log pi(a|s)` per sample, `(batch,)`.
    pub log_prob: Tensor,
    /// Entropy per sample, `(batch,)`.
    pub entropy: Tensor,
}

const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

impl Actor {
    /// A freshly initialised policy.
    pub fn new(spec: ActorSpec, rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamStore::new();
        let (out, gaussian) = match &spec.action_space {
            Space::Discrete { n } => (*n, false),
            Space::Box { low, .. } => (low.len(), true),
        };
        if out == 0 {
            return Err(Error::Config("the action space is empty".into()));
        }
        let squash = if spec.squashed {
            Some(Squash::new(&spec.action_space)?)
        } else {
            None
        };
        let mlp_spec = MlpSpec {
            input: spec.obs_dim,
            hidden: spec.hidden.clone(),
            // A squashed policy outputs a mean and a raw log-std per dimension.
            output: if squash.is_some() { 2 * out } else { out },
            activation: spec.activation,
        };
        // Squashed (SAC): PyTorch's default initialisation of every layer, as CleanRL's SAC
        // actor; otherwise a small output layer (CleanRL's PPO).
        let gain = if squash.is_some() { 1.0 } else { 0.01 };
        let mlp = Mlp::new(&mut params, "actor", &mlp_spec, gain, rng)?;
        let head = match squash {
            Some(sq) => Head::Squashed(sq),
            None if gaussian => {
                let log_std = params.insert(
                    "actor.log_std",
                    Tensor::zeros(out, DType::F32, &nn::device())?,
                )?;
                Head::Gaussian { dim: out, log_std }
            }
            None => Head::Categorical { n: out },
        };
        Ok(Self {
            spec,
            params,
            mlp,
            head,
            input: None,
        })
    }

    /// Sets (or removes) the map applied to observations first, e.g. refreshed normalization
    /// statistics. `spec.input_transform` follows.
    pub fn set_input_transform(&mut self, t: Option<InputTransform>) {
        self.spec.input_transform = t.is_some();
        self.input = t;
    }

    /// The map applied to observations first, if any.
    pub fn input_transform(&self) -> Option<&InputTransform> {
        self.input.as_ref()
    }

    /// The network's output: logits `(batch, n)` for a categorical policy, means
    /// `(batch, dim)` for a Gaussian one.
    pub fn logits(&self, obs: &Tensor) -> Result<Tensor> {
        match &self.input {
            Some(t) => self.mlp.forward(&t.apply(obs)?),
            None => self.mlp.forward(obs),
        }
    }

    /// Flat action rows as the tensor [`Actor::evaluate`] takes: `u32 (n,)` indices, or
    /// `f32 (n, dim)`.
    pub fn action_tensor(&self, rows: &[f32]) -> Result<Tensor> {
        let dev = nn::device();
        Ok(match self.head {
            Head::Categorical { .. } => {
                let idx: Vec<u32> = rows.iter().map(|&a| a as u32).collect();
                let n = idx.len();
                Tensor::from_vec(idx, n, &dev)?
            }
            Head::Gaussian { dim, .. } | Head::Squashed(Squash { dim, .. }) => {
                Tensor::from_slice(rows, (rows.len() / dim, dim), &dev)?
            }
        })
    }

    /// A squashed policy's mean and log-std of `u`, each `(batch, dim)`, from the network's
    /// output: the raw log-std passes through `tanh` into `[LOG_STD_MIN, LOG_STD_MAX]`.
    fn squashed_parts(out: &Tensor, dim: usize) -> Result<(Tensor, Tensor)> {
        let mu = out.narrow(1, 0, dim)?;
        let raw = out.narrow(1, dim, dim)?.tanh()?;
        let log_std = ((raw + 1.0)? * (0.5 * (LOG_STD_MAX - LOG_STD_MIN)))? + LOG_STD_MIN;
        Ok((mu, log_std?))
    }

    /// `log pi(a|s)` of a squashed Gaussian at `u` with `z = (u - mu) / sigma`:
    /// `log N(u) - sum_i ln(scale_i (1 - tanh(u_i)^2))` (SAC, Haarnoja et al. 2018, Eq. 21,
    /// with the affine rescaling), where `ln(1 - tanh(u)^2) = 2 (ln 2 - u - softplus(-2u))`
    /// is the stable form.
    fn squashed_log_prob(sq: &Squash, u: &Tensor, z: &Tensor, log_std: &Tensor) -> Result<Tensor> {
        let log_n = ((z.sqr()? * -0.5)? - log_std)? - HALF_LN_2PI;
        let log_jac = ((nn::softplus(&(u * -2.0)?)? + u)?.neg()? + std::f64::consts::LN_2)? * 2.0;
        Ok(((log_n? - log_jac?)?.sum(1)? - sq.log_scale_sum)?)
    }

    /// A reparameterised sample `a = scale * tanh(mu + sigma * noise) + bias` of a squashed
    /// policy and its `log pi(a|s)`, both differentiable in the parameters (SAC's actor loss).
    /// `noise` is standard normal, `(batch, dim)`.
    pub fn rsample(&self, obs: &Tensor, noise: &Tensor) -> Result<(Tensor, Tensor)> {
        let Head::Squashed(sq) = &self.head else {
            return Err(Error::Config(
                "rsample needs a squashed (SAC) policy".into(),
            ));
        };
        let (mu, log_std) = Self::squashed_parts(&self.logits(obs)?, sq.dim)?;
        let u = (&mu + (log_std.exp()? * noise)?)?;
        let a = u
            .tanh()?
            .broadcast_mul(&sq.scale_t)?
            .broadcast_add(&sq.bias_t)?;
        let log_prob = Self::squashed_log_prob(sq, &u, noise, &log_std)?;
        Ok((a, log_prob))
    }

    /// Log-probabilities of `actions` (from [`Actor::action_tensor`]) and entropies,
    /// differentiable.
    pub fn evaluate(&self, obs: &Tensor, actions: &Tensor) -> Result<Evaluated> {
        let out = self.logits(obs)?;
        match &self.head {
            Head::Categorical { .. } => {
                let logp_all = candle_nn::ops::log_softmax(&out, D::Minus1)?;
                let log_prob = logp_all.gather(&actions.unsqueeze(1)?, 1)?.squeeze(1)?;
                let entropy = (logp_all.exp()? * &logp_all)?.sum(1)?.neg()?;
                Ok(Evaluated { log_prob, entropy })
            }
            Head::Gaussian { log_std, .. } => {
                // log N(a; mu, sigma) = sum_i -((a_i - mu_i) / sigma_i)^2 / 2 - log sigma_i - log(2 pi) / 2
                let ls = log_std.unsqueeze(0)?;
                let z = (actions - &out)?.broadcast_div(&ls.exp()?)?;
                let per_dim = ((z.sqr()? * -0.5)?.broadcast_sub(&ls)? - HALF_LN_2PI)?;
                let log_prob = per_dim.sum(1)?;
                // H = sum_i 1/2 + log(2 pi)/2 + log sigma_i, the same for every state.
                let h = (log_std + (0.5 + HALF_LN_2PI))?.sum_all()?;
                let entropy = h.broadcast_as(log_prob.dims())?.contiguous()?;
                Ok(Evaluated { log_prob, entropy })
            }
            Head::Squashed(sq) => {
                // u = atanh((a - bias) / scale), kept strictly inside (-1, 1).
                let (mu, log_std) = Self::squashed_parts(&out, sq.dim)?;
                let y = actions
                    .broadcast_sub(&sq.bias_t)?
                    .broadcast_div(&sq.scale_t)?
                    .clamp(-1.0 + 1e-6, 1.0 - 1e-6)?;
                let u = ((((&y + 1.0)? / (1.0 - &y)?)?.log()?) * 0.5)?;
                let z = ((&u - &mu)? / log_std.exp()?)?;
                let log_prob = Self::squashed_log_prob(sq, &u, &z, &log_std)?;
                // No closed form: the single-sample estimate -log pi(a|s).
                let entropy = log_prob.neg()?;
                Ok(Evaluated { log_prob, entropy })
            }
        }
    }

    /// Picks an action for each of the `obs.len() / obs_dim` observations: sampled from
    /// `pi(.|s)` with `rng`, or the mode (most probable index, or the mean) when `rng` is
    /// `None`. Returns flat action rows (see [`ActorSpec::action_width`]) and log-probabilities.
    pub fn act(&self, obs: &[f32], rng: Option<&mut ChaCha8Rng>) -> Result<(Vec<f32>, Vec<f32>)> {
        let n = obs.len() / self.spec.obs_dim;
        let x = Tensor::from_slice(obs, (n, self.spec.obs_dim), &nn::device())?;
        let out = self.logits(&x)?.to_vec2::<f32>()?;
        if out.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("policy outputs".into()));
        }
        let mut rng = rng;
        let mut actions = Vec::with_capacity(n);
        let mut logps = Vec::with_capacity(n);
        match &self.head {
            Head::Categorical { n: k } => {
                for row in &out {
                    let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                    let lse = max + row.iter().map(|&l| (l - max).exp()).sum::<f32>().ln();
                    let a = match rng.as_deref_mut() {
                        None => argmax(row),
                        Some(r) => {
                            let u: f32 = r.random();
                            let mut acc = 0.0;
                            let mut pick = k - 1;
                            for (i, &l) in row.iter().enumerate() {
                                acc += (l - lse).exp();
                                if u < acc {
                                    pick = i;
                                    break;
                                }
                            }
                            pick
                        }
                    };
                    actions.push(a as f32);
                    logps.push(row[a] - lse);
                }
            }
            Head::Gaussian { log_std, .. } => {
                let ls = log_std.to_vec1::<f32>()?;
                for row in &out {
                    let mut lp = 0.0f64;
                    for (i, &mu) in row.iter().enumerate() {
                        let z: f64 = match rng.as_deref_mut() {
                            None => 0.0,
                            Some(r) => r.sample(rand_distr::StandardNormal),
                        };
                        let a = mu as f64 + (ls[i] as f64).exp() * z;
                        actions.push(a as f32);
                        lp += -0.5 * z * z - ls[i] as f64 - HALF_LN_2PI;
                    }
                    logps.push(lp as f32);
                }
            }
            Head::Squashed(sq) => {
                let d = sq.dim;
                let half = 0.5 * (LOG_STD_MAX - LOG_STD_MIN);
                for row in &out {
                    let mut lp = -sq.log_scale_sum;
                    for i in 0..d {
                        let mu = row[i] as f64;
                        let log_std = LOG_STD_MIN + half * ((row[d + i] as f64).tanh() + 1.0);
                        let z: f64 = match rng.as_deref_mut() {
                            None => 0.0,
                            Some(r) => r.sample(rand_distr::StandardNormal),
                        };
                        let u = mu + log_std.exp() * z;
                        let a = sq.scale[i] as f64 * u.tanh() + sq.bias[i] as f64;
                        actions.push(a as f32);
                        let log_jac = 2.0 * (std::f64::consts::LN_2 - u - softplus64(-2.0 * u));
                        lp += -0.5 * z * z - log_std - HALF_LN_2PI - log_jac;
                    }
                    logps.push(lp as f32);
                }
            }
        }
        Ok((actions, logps))
    }

    /// Writes `dir/policy.safetensors` and `dir/policy.json` (the metadata), each atomically;
    /// the JSON is written last, so its presence means the policy is complete.
    pub fn save(&self, dir: &Path, meta: &PolicyMeta) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let weights = dir.join(POLICY_WEIGHTS);
        let mut tensors = self.params.tensors("");
        if let Some(t) = &self.input {
            tensors.extend(t.tensors(INPUT_PREFIX));
        }
        crate::io::save_tensors(&weights, &tensors, None)?;
        let mut meta = meta.clone();
        meta.spec = self.spec.clone();
        crate::io::write_json_atomic(&dir.join(POLICY_META), &meta)
    }

    /// Loads a policy saved by [`Actor::save`] from `dir` (a policy, expert or run directory).
    pub fn load(dir: &Path) -> Result<(Self, PolicyMeta)> {
        let meta_path = dir.join(POLICY_META);
        let meta: PolicyMeta = crate::io::read_json(&meta_path)?;
        let weights = dir.join(POLICY_WEIGHTS);
        let (tensors, _) = crate::io::load_tensors(&weights)?;
        let mut rng = rand::SeedableRng::seed_from_u64(0);
        let mut actor = Actor::new(meta.spec.clone(), &mut rng)
            .map_err(|e| Error::bad_file(&meta_path, format!("field `spec`: {e}")))?;
        actor.params.load(&tensors, "", &weights)?;
        if meta.spec.input_transform {
            let t = InputTransform::load(&tensors, INPUT_PREFIX, meta.spec.obs_dim, &weights)?;
            actor.set_input_transform(Some(t));
        }
        if let Ok(env) = imitate_envs::make(&meta.env_id) {
            if env.observation_space().flat_dim() != meta.spec.obs_dim {
                return Err(Error::bad_file(
                    &meta_path,
                    format!(
                        "field `spec.obs_dim` is {}, but `{}` observations have {} features",
                        meta.spec.obs_dim,
                        meta.env_id,
                        env.observation_space().flat_dim()
                    ),
                ));
            }
        }
        Ok((actor, meta))
    }
}

fn softplus64(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

fn argmax(row: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in row.iter().enumerate() {
        if v > row[best] {
            best = i;
        }
    }
    best
}

/// Tensor-name prefix of a saved policy's input transform.
pub const INPUT_PREFIX: &str = "input.";

/// A state-value function `V(s) = MLP(s)`.
pub struct Critic {
    /// Its parameters.
    pub params: ParamStore,
    mlp: Mlp,
    input: Option<InputTransform>,
}

impl Critic {
    /// A freshly initialised value function.
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        activation: Activation,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self> {
        let mut params = ParamStore::new();
        let spec = MlpSpec {
            input: obs_dim,
            hidden: hidden.to_vec(),
            output: 1,
            activation,
        };
        let mlp = Mlp::new(&mut params, "critic", &spec, 1.0, rng)?;
        Ok(Self {
            params,
            mlp,
            input: None,
        })
    }

    /// Sets (or removes) the map applied to observations first.
    pub fn set_input_transform(&mut self, t: Option<InputTransform>) {
        self.input = t;
    }

    /// Values, `(batch,)`.
    pub fn forward(&self, obs: &Tensor) -> Result<Tensor> {
        let h = match &self.input {
            Some(t) => self.mlp.forward(&t.apply(obs)?)?,
            None => self.mlp.forward(obs)?,
        };
        Ok(h.squeeze(1)?)
    }

    /// Values of `obs.len() / obs_dim` observations, as plain numbers.
    pub fn values(&self, obs: &[f32], obs_dim: usize) -> Result<Vec<f32>> {
        let n = obs.len() / obs_dim;
        let x = Tensor::from_slice(obs, (n, obs_dim), &nn::device())?;
        Ok(self.forward(&x)?.to_dtype(DType::F32)?.to_vec1::<f32>()?)
    }
}

/// File name of a policy's weights.
pub const POLICY_WEIGHTS: &str = "policy.safetensors";
/// File name of a policy's metadata.
pub const POLICY_META: &str = "policy.json";

/// What is known about a saved policy.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PolicyMeta {
    /// Gymnasium id of the environment it acts in.
    pub env_id: String,
    /// Architecture (filled in by [`Actor::save`]).
    pub spec: ActorSpec,
    /// How it was trained: `ppo`, `bc`, `gail`, `gail-1`, `gail-2`, `gail-norm`.
    pub algo: String,
    /// The PPO preset of its learner (`default`, `paper`), where there was one.
    #[serde(default)]
    pub preset: Option<String>,
    /// Seed of the training run.
    pub seed: u64,
    /// Environment steps used in training (0 for BC).
    pub env_steps: u64,
    /// Wall-clock seconds of training.
    pub wall_seconds: f64,
    /// Mean return of the expert this policy imitates (for experts: their own evaluation).
    pub expert_return: Option<f64>,
    /// Mean evaluation return measured at the end of training, if measured.
    pub eval_return: Option<f64>,
    /// The crate version that wrote it.
    pub imitate_version: String,
    /// The run directory or demonstrations it came from, for provenance.
    pub source: Option<PathBuf>,
}
