//! A reward AIRL learned, saved with its run (`reward.json`, `reward.safetensors`) and frozen
//! for a fresh learner to optimise in place of the environment's ([`RewardedPpo`];
//! `imitate expert --reward RUN`): the test of reward recovery, which is AIRL's point.

use super::airl::{self, AirlNet, AirlSpec, AirlWork};
use crate::checkpoint::{Checkpoint, Restore};
use crate::nn::Activation;
use crate::rl::Ppo;
use crate::trainer::{Row, Trainer, Vitals};
use crate::{Error, Result};
use imitate_envs::Space;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The description file of a learned reward, in its run's directory.
pub const REWARD_META: &str = "reward.json";
/// Its parameters, beside [`REWARD_META`].
pub const REWARD_WEIGHTS: &str = "reward.safetensors";
const FORMAT_VERSION: u32 = 1;

/// Which of AIRL's functions a learner is rewarded with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RewardTerms {
    /// `g`, the recovered reward (`imitation`'s `reward_test`).
    #[default]
    Base,
    /// `f = g + gamma h(s') - h(s)`, with the potential's shaping (a terminated transition
    /// has no `h(s')`): the reward AIRL's own learner optimised, less its `-log pi`.
    Shaped,
}

/// What [`REWARD_META`] holds: enough to rebuild the networks and check their inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardMeta {
    /// Version of this layout.
    pub format_version: u32,
    /// The Gymnasium id it was learned on.
    pub env_id: String,
    /// Observation width (the environment's).
    pub obs_dim: usize,
    /// Whether terminal transitions lead to an absorbing state whose reward the networks
    /// learned (`gail.absorbing`; older files: no).
    #[serde(default)]
    pub absorbing: bool,
    /// Action space.
    pub action_space: Space,
    /// AIRL's choices (state-only or not; the shaping's discount).
    pub airl: AirlSpec,
    /// Hidden widths of `g` and of `h`.
    pub hidden: Vec<usize>,
    /// Their non-linearity.
    pub activation: Activation,
    /// Version of `imitate` that wrote it.
    pub imitate_version: String,
}

/// AIRL's `g` and `h`, frozen.
pub struct LearnedReward {
    /// Its description.
    pub meta: RewardMeta,
    net: AirlNet,
    work: AirlWork,
}

impl LearnedReward {
    /// The reward of `net`, learned on `env_id` (actions of `action_space`) with `hidden`
    /// layers of `activation`, with absorbing states or not (its states then carry their flag).
    pub fn new(
        net: &AirlNet,
        env_id: &str,
        action_space: &Space,
        (hidden, activation): (&[usize], Activation),
        absorbing: bool,
    ) -> Self {
        let meta = RewardMeta {
            format_version: FORMAT_VERSION,
            env_id: env_id.into(),
            obs_dim: net.obs_dim() - absorbing as usize,
            absorbing,
            action_space: action_space.clone(),
            airl: net.spec(),
            hidden: hidden.to_vec(),
            activation,
            imitate_version: crate::VERSION.into(),
        };
        Self {
            meta,
            net: net.clone(),
            work: AirlWork::default(),
        }
    }

    /// Writes [`REWARD_META`] and [`REWARD_WEIGHTS`] into `dir`, each atomically.
    pub fn save(&self, dir: &Path) -> Result<()> {
        crate::io::save_tensors(&dir.join(REWARD_WEIGHTS), &self.net.tensors("")?, None)?;
        crate::io::write_json_atomic(&dir.join(REWARD_META), &self.meta)
    }

    /// Reads what [`LearnedReward::save`] wrote in `dir`, checking its version, shapes and
    /// values.
    pub fn load(dir: &Path) -> Result<Self> {
        let meta_path = dir.join(REWARD_META);
        if !meta_path.is_file() {
            return Err(Error::bad_file(
                &meta_path,
                "no learned reward here: `imitate train --algo airl` writes one with its run",
            ));
        }
        let meta: RewardMeta = crate::io::read_json(&meta_path)?;
        if meta.format_version != FORMAT_VERSION {
            return Err(Error::bad_file(
                &meta_path,
                format!(
                    "format_version {} is not {FORMAT_VERSION}, the one this build reads",
                    meta.format_version
                ),
            ));
        }
        crate::nn::check_hidden("hidden", &meta.hidden)?;
        let actions = match &meta.action_space {
            Space::Discrete { n } => (*n, true),
            Space::Box { low, .. } => (low.len(), false),
        };
        // The draw is overwritten by the file's parameters.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let layers = (meta.hidden.as_slice(), meta.activation);
        let width = meta.obs_dim + meta.absorbing as usize;
        let mut net = AirlNet::new("disc", width, actions, layers, meta.airl, &mut rng);
        let weights = dir.join(REWARD_WEIGHTS);
        let (tensors, _) = crate::io::load_tensors(&weights)?;
        net.load(&tensors, "", &weights)?;
        Ok(Self {
            meta,
            net,
            work: AirlWork::default(),
        })
    }

    /// The reward `terms` of each transition `(obs, actions, next_obs, terminated)`; with
    /// absorbing states, a terminal step also gets the absorbing state's value
    /// `gamma r_a / (1 - gamma)` for a learner of discount `gamma`.
    pub fn rewards(
        &mut self,
        (obs, actions, next_obs): (&[f32], &[f32], &[f32]),
        terminated: &[bool],
        terms: RewardTerms,
        gamma: f64,
    ) -> Result<Vec<f32>> {
        let (d, absorbing) = (self.meta.obs_dim, self.meta.absorbing);
        let rows = airl::rows(obs, next_obs, terminated, d, absorbing);
        let mut r = self.evaluate(&rows, actions, terms)?;
        if absorbing {
            let w = self.meta.action_space.flat_dim();
            let r_a = self.evaluate(&airl::absorbing_row(d), &vec![0.0; w], terms)?[0];
            crate::imitation::adversarial::absorbing::add_terminal_value(
                &mut r, terminated, r_a, gamma,
            );
        }
        match r.iter().all(|v| v.is_finite()) {
            true => Ok(r),
            false => Err(Error::NonFinite("learned reward".into())),
        }
    }

    /// `terms` of AIRL state `rows` with their `actions`.
    fn evaluate(&mut self, rows: &[f32], actions: &[f32], terms: RewardTerms) -> Result<Vec<f32>> {
        match terms {
            RewardTerms::Base => self.net.reward(rows, actions, &mut self.work),
            RewardTerms::Shaped => self.net.shaped(rows, actions, &mut self.work),
        }
    }

    /// Fails unless it was learned where a learner of `env_id`, observations of `obs_dim` and
    /// `space` would use it.
    pub fn check_fits(&self, env_id: &str, obs_dim: usize, space: &Space) -> Result<()> {
        let m = &self.meta;
        if m.env_id != env_id || m.obs_dim != obs_dim || &m.action_space != space {
            return Err(Error::Config(format!(
                "the learned reward is for {} ({} observation features, actions {:?}), not {env_id} \
                 ({obs_dim}, {space:?})",
                m.env_id, m.obs_dim, m.action_space
            )));
        }
        Ok(())
    }
}

/// PPO learning from a frozen [`LearnedReward`] instead of the environment's reward (which its
/// episodes still report, so evaluation and the logged returns are the true ones).
pub struct RewardedPpo {
    /// The learner.
    pub ppo: Ppo,
    reward: LearnedReward,
    terms: RewardTerms,
}

impl RewardedPpo {
    /// `ppo` rewarded with `reward`'s `terms`; fails unless the reward fits its environment.
    pub fn new(ppo: Ppo, reward: LearnedReward, terms: RewardTerms, env_id: &str) -> Result<Self> {
        reward.check_fits(env_id, ppo.obs_dim(), ppo.action_space())?;
        Ok(Self { ppo, reward, terms })
    }
}

impl Trainer for RewardedPpo {
    fn iterate(&mut self) -> Result<Row> {
        self.ppo.collect()?;
        let ro = self.ppo.rollout();
        let rewards = self.reward.rewards(
            (&ro.obs, &ro.actions, &ro.next_obs),
            &ro.terminated,
            self.terms,
            self.ppo.config().gamma,
        )?;
        let stats = self.ppo.update(&rewards)?;
        let mut row = self.ppo.metrics_row(&stats);
        let n = rewards.len().max(1) as f64;
        row.push(
            "learned_reward_mean",
            rewards.iter().map(|&r| r as f64).sum::<f64>() / n,
        );
        Ok(row)
    }
    fn env_steps(&self) -> u64 {
        self.ppo.env_steps()
    }
    fn checkpoint(&self) -> Result<Checkpoint> {
        self.ppo.checkpoint()
    }
    fn restore(&mut self, ck: &Restore<'_>) -> Result<()> {
        self.ppo.restore(ck)
    }
    /// The reward is frozen: only the weights are watched.
    fn vitals(&self) -> Result<Vitals> {
        Ok(Vitals {
            max_abs_weight: self.ppo.max_abs_weight(),
            max_abs_reward: None,
        })
    }
}
