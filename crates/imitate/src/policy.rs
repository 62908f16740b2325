//! Policies and value functions: the networks PPO, BC and GAIL train and `eval` runs.

use crate::distributions::{Categorical, DiagGaussian, Squash, SquashedGaussian};
use crate::nn::{self, Activation, InputTransform, Mlp, MlpSpec, ParamStore};
use crate::{Error, Result};
use candle_core::{DType, Tensor};
use imitate_envs::Space;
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

    /// The network this policy needs: a squashed policy outputs a mean and a raw log-std per
    /// action dimension. Refuses an empty action space and zero widths.
    pub fn mlp_spec(&self) -> Result<MlpSpec> {
        let out = match &self.action_space {
            Space::Discrete { n } => *n,
            Space::Box { low, .. } => low.len(),
        };
        if out == 0 {
            return Err(Error::Config("the action space is empty".into()));
        }
        if self.obs_dim == 0 || self.hidden.contains(&0) {
            return Err(Error::Config(format!(
                "`obs_dim` ({}) and every `hidden` width ({:?}) must be at least 1",
                self.obs_dim, self.hidden
            )));
        }
        Ok(MlpSpec {
            input: self.obs_dim,
            hidden: self.hidden.clone(),
            output: if self.squashed { 2 * out } else { out },
            activation: self.activation,
        })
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

/// A policy's action distribution, with what it keeps besides the network.
enum Head {
    /// [`Categorical`]: `pi(a|s) = softmax(MLP(s))`.
    Categorical,
    /// [`DiagGaussian`]: `N(MLP(s), diag(exp(log_std))^2)` with a state-independent `log_std`
    /// (parameter `actor.log_std`, initialised to 0), as SB3's and CleanRL's PPO.
    Gaussian { dim: usize, log_std: Tensor },
    /// [`SquashedGaussian`] onto the box (CleanRL's SAC): the network outputs the mean and a raw
    /// log-std of `u` per dimension.
    Squashed(Squash),
}

/// The bounds of a squashed policy's log-std, kept here for callers of `policy`.
pub use crate::distributions::{LOG_STD_MAX, LOG_STD_MIN};

/// A policy: categorical for discrete actions, diagonal Gaussian for continuous ones, or a
/// tanh-squashed Gaussian (SAC); each head's log-probabilities, entropies, samples and modes come
/// from its distribution in [`crate::distributions`].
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

impl Actor {
    /// A freshly initialised policy.
    pub fn new(spec: ActorSpec, rng: &mut ChaCha8Rng) -> Result<Self> {
        let mut params = ParamStore::new();
        let mlp_spec = spec.mlp_spec()?;
        let (out, gaussian) = match &spec.action_space {
            Space::Discrete { n } => (*n, false),
            Space::Box { low, .. } => (low.len(), true),
        };
        let squash = if spec.squashed {
            Some(Squash::new(&spec.action_space)?)
        } else {
            None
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
            None => Head::Categorical,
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
    /// `(batch, dim)` for a Gaussian one, means and raw log-stds `(batch, 2 dim)` for a squashed
    /// one (see [`SquashedGaussian::new`]).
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
            Head::Categorical => {
                let idx: Vec<u32> = rows.iter().map(|&a| a as u32).collect();
                let n = idx.len();
                Tensor::from_vec(idx, n, &dev)?
            }
            Head::Gaussian { dim, .. } => Tensor::from_slice(rows, (rows.len() / dim, dim), &dev)?,
            Head::Squashed(ref sq) => {
                let dim = sq.dim();
                Tensor::from_slice(rows, (rows.len() / dim, dim), &dev)?
            }
        })
    }

    /// A reparameterised sample `a = scale * tanh(mu + sigma * noise) + bias` of a squashed
    /// policy and its `log pi(a|s)`, both differentiable in the parameters (SAC's actor loss);
    /// see [`SquashedGaussian::rsample`]. `noise` is standard normal, `(batch, dim)`.
    pub fn rsample(&self, obs: &Tensor, noise: &Tensor) -> Result<(Tensor, Tensor)> {
        let Head::Squashed(sq) = &self.head else {
            return Err(Error::Config(
                "rsample needs a squashed (SAC) policy".into(),
            ));
        };
        SquashedGaussian::new(&self.logits(obs)?, sq)?.rsample(noise)
    }

    /// Log-probabilities of `actions` (from [`Actor::action_tensor`]) and entropies (for a
    /// squashed policy SAC's single-sample estimate `-log pi(a|s)`), differentiable.
    pub fn evaluate(&self, obs: &Tensor, actions: &Tensor) -> Result<Evaluated> {
        let out = self.logits(obs)?;
        let (log_prob, entropy) = match &self.head {
            Head::Categorical => {
                let d = Categorical::new(&out)?;
                (d.log_prob(actions)?, d.entropy()?)
            }
            Head::Gaussian { log_std, .. } => {
                let d = DiagGaussian::new(&out, log_std);
                (d.log_prob(actions)?, d.entropy()?)
            }
            Head::Squashed(sq) => {
                let log_prob = SquashedGaussian::new(&out, sq)?.log_prob(actions)?;
                let entropy = SquashedGaussian::entropy_estimate(&log_prob)?;
                (log_prob, entropy)
            }
        };
        Ok(Evaluated { log_prob, entropy })
    }

    /// Picks an action for each of the `obs.len() / obs_dim` observations: sampled from
    /// `pi(.|s)` with `rng`, or the mode (most probable index, the mean, or the squashed mean)
    /// when `rng` is `None`. Returns flat action rows (see [`ActorSpec::action_width`]) and their
    /// log-probabilities, computed by the same code as [`Actor::evaluate`]'s (so equal to them
    /// bit for bit).
    ///
    /// # Errors
    /// [`Error::NonFinite`] if the network's outputs are not all finite.
    pub fn act(&self, obs: &[f32], rng: Option<&mut ChaCha8Rng>) -> Result<(Vec<f32>, Vec<f32>)> {
        let n = obs.len() / self.spec.obs_dim;
        let x = Tensor::from_slice(obs, (n, self.spec.obs_dim), &nn::device())?;
        // Acting differentiates nothing: no graph behind the outputs.
        let out = self.logits(&x)?.detach();
        let (actions, log_prob) = match &self.head {
            Head::Categorical => {
                let d = Categorical::new(&out)?;
                let a = pick(rng, |r| d.sample(r), || d.mode())?;
                let lp = d.log_prob(&self.action_tensor(&a)?)?;
                (a, lp)
            }
            Head::Gaussian { log_std, .. } => {
                let d = DiagGaussian::new(&out, &log_std.detach());
                let a = pick(rng, |r| d.sample(r), || d.mode())?;
                let lp = d.log_prob(&self.action_tensor(&a)?)?;
                (a, lp)
            }
            Head::Squashed(sq) => {
                let d = SquashedGaussian::new(&out, sq)?;
                let a = pick(rng, |r| d.sample(r), || d.mode())?;
                let lp = d.log_prob(&self.action_tensor(&a)?)?;
                (a, lp)
            }
        };
        Ok((actions, log_prob.to_vec1::<f32>()?))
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
        check_spec_fits(&meta.spec, &tensors, &meta_path, &weights)?;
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

/// Refuses a saved `spec` that is invalid or describes more parameters than the weights file
/// holds, before any network is allocated for it (a corrupt `hidden` width must not allocate
/// terabytes).
fn check_spec_fits(
    spec: &ActorSpec,
    tensors: &std::collections::HashMap<String, Tensor>,
    meta_path: &Path,
    weights: &Path,
) -> Result<()> {
    let mlp = spec
        .mlp_spec()
        .map_err(|e| Error::bad_file(meta_path, format!("field `spec`: {e}")))?;
    let held: usize = tensors.values().map(|t| t.elem_count()).sum();
    match mlp.param_count() {
        Some(n) if n <= held => Ok(()),
        n => Err(Error::bad_file(
            weights,
            format!(
                "holds {held} parameters, fewer than the {} that `spec` in {} describes",
                n.map_or("more than 2^64".to_string(), |n| n.to_string()),
                meta_path.display()
            ),
        )),
    }
}

/// A sample with `rng`, else the mode.
fn pick(
    rng: Option<&mut ChaCha8Rng>,
    sample: impl FnOnce(&mut ChaCha8Rng) -> Result<Vec<f32>>,
    mode: impl FnOnce() -> Result<Vec<f32>>,
) -> Result<Vec<f32>> {
    match rng {
        Some(r) => sample(r),
        None => mode(),
    }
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
    /// CPU seconds of the thread that trained it, where they were logged (not by runs begun
    /// before they were).
    #[serde(default)]
    pub cpu_seconds: Option<f64>,
    /// Mean return of the expert this policy imitates (for experts: their own evaluation).
    pub expert_return: Option<f64>,
    /// Mean evaluation return measured at the end of training, if measured.
    pub eval_return: Option<f64>,
    /// The crate version that wrote it.
    pub imitate_version: String,
    /// The run directory or demonstrations it came from, for provenance.
    pub source: Option<PathBuf>,
}
