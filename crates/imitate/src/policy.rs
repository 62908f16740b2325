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
    /// The action space (only `Discrete` is supported so far).
    pub action_space: Space,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Hidden non-linearity.
    pub activation: Activation,
    /// Whether observations pass through a saved [`InputTransform`] (state normalization).
    #[serde(default)]
    pub input_transform: bool,
}

impl ActorSpec {
    /// Number of discrete actions, or an error for spaces not supported yet.
    pub fn num_actions(&self) -> Result<usize> {
        self.action_space.discrete_n().ok_or_else(|| {
            Error::Config("continuous (Box) action spaces are not supported yet".into())
        })
    }
}

/// A categorical policy `pi(a|s) = softmax(MLP(s))`.
pub struct Actor {
    /// Its architecture.
    pub spec: ActorSpec,
    /// Its parameters.
    pub params: ParamStore,
    mlp: Mlp,
    n_actions: usize,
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
        let n_actions = spec.num_actions()?;
        let mut params = ParamStore::new();
        let mlp_spec = MlpSpec {
            input: spec.obs_dim,
            hidden: spec.hidden.clone(),
            output: n_actions,
            activation: spec.activation,
        };
        let mlp = Mlp::new(&mut params, "actor", &mlp_spec, 0.01, rng)?;
        Ok(Self {
            spec,
            params,
            mlp,
            n_actions,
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

    /// Unnormalised log-probabilities, `(batch, n_actions)`.
    pub fn logits(&self, obs: &Tensor) -> Result<Tensor> {
        match &self.input {
            Some(t) => self.mlp.forward(&t.apply(obs)?),
            None => self.mlp.forward(obs),
        }
    }

    /// Log-probabilities of `actions` (`u32`, `(batch,)`) and entropies, differentiable.
    pub fn evaluate(&self, obs: &Tensor, actions: &Tensor) -> Result<Evaluated> {
        let logp_all = candle_nn::ops::log_softmax(&self.logits(obs)?, D::Minus1)?;
        let log_prob = logp_all.gather(&actions.unsqueeze(1)?, 1)?.squeeze(1)?;
        let entropy = (logp_all.exp()? * &logp_all)?.sum(1)?.neg()?;
        Ok(Evaluated { log_prob, entropy })
    }

    /// Picks an action for each of the `obs.len() / obs_dim` observations: sampled from
    /// `pi(.|s)` with `rng`, or the most probable one when `rng` is `None`. Returns the actions
    /// and their log-probabilities.
    pub fn act(&self, obs: &[f32], rng: Option<&mut ChaCha8Rng>) -> Result<(Vec<usize>, Vec<f32>)> {
        let n = obs.len() / self.spec.obs_dim;
        let x = Tensor::from_slice(obs, (n, self.spec.obs_dim), &nn::device())?;
        let logits = self.logits(&x)?.to_vec2::<f32>()?;
        let mut actions = Vec::with_capacity(n);
        let mut logps = Vec::with_capacity(n);
        let mut rng = rng;
        for row in &logits {
            let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            if !max.is_finite() {
                return Err(Error::NonFinite("policy logits".into()));
            }
            let lse = max + row.iter().map(|&l| (l - max).exp()).sum::<f32>().ln();
            let a = match rng.as_deref_mut() {
                None => argmax(row),
                Some(r) => {
                    let u: f32 = r.random();
                    let mut acc = 0.0;
                    let mut pick = self.n_actions - 1;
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
            actions.push(a);
            logps.push(row[a] - lse);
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
