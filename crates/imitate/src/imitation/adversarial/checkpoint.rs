//! The checkpoint of the adversarial base: everything an exact resume needs.

use super::{Adversarial, Generator};
use crate::imitation::discriminator::Batch;
use crate::imitation::replay::ReplayBuffer;
use crate::imitation::residual_state_norm::NormStats;
use crate::nn;
use crate::{Error, Result};
use candle_core::Tensor;
use std::collections::HashMap;
use std::path::Path;

impl<G: Generator> Adversarial<G> {
    /// The base's state (discriminator, its optimiser, the replay buffer with its windows, the
    /// running episodes' histories, the normalization statistics) and the generator's, under
    /// `ppo` (the generator's key since the first GAIL checkpoints).
    pub(super) fn save_state(&self) -> Result<(HashMap<String, Tensor>, serde_json::Value)> {
        let (mut t, ppo) = self.generator.checkpoint()?;
        t.extend(self.disc.params.tensors("disc/"));
        t.extend(self.disc_opt.state_tensors("disc_opt/")?);
        let (data, head) = self.replay.raw();
        let dev = nn::device();
        let (n, d, k) = (data.len(), self.generator.obs_dim(), self.disc.history());
        let u32s = |v: &[usize]| v.iter().map(|&a| a as u32).collect::<Vec<u32>>();
        t.insert(
            "replay/obs".into(),
            Tensor::from_slice(&data.obs, (n, d), &dev)?,
        );
        let w = self.disc.spec.act_width();
        t.insert(
            "replay/actions".into(),
            Tensor::from_slice(&data.actions, n * w, &dev)?,
        );
        t.insert(
            "replay/hist_obs".into(),
            Tensor::from_slice(&data.hist_obs, n * k * d, &dev)?,
        );
        t.insert(
            "replay/hist_actions".into(),
            Tensor::from_slice(&data.hist_actions, n * k * w, &dev)?,
        );
        t.insert(
            "replay/hist_len".into(),
            Tensor::from_vec(u32s(&data.hist_len), n, &dev)?,
        );
        let state = serde_json::json!({
            "ppo": ppo,
            "disc_opt_t": self.disc_opt.steps(),
            "replay_head": head,
            "history": self.history,
            "norm": self.norm,
        });
        Ok((t, state))
    }

    /// Restores what [`Adversarial::save_state`] wrote; `file` names the source in errors.
    pub(super) fn load_state(
        &mut self,
        t: &HashMap<String, Tensor>,
        state: &serde_json::Value,
        file: &Path,
    ) -> Result<()> {
        let bad = |m: String| Error::bad_file(file, m);
        let ppo = state
            .get("ppo")
            .ok_or_else(|| bad("checkpoint lacks `ppo`".into()))?;
        self.generator.restore(t, ppo, file)?;
        self.disc.params.load(t, "disc/", file)?;
        let steps = state
            .get("disc_opt_t")
            .and_then(|v| v.as_u64())
            .unwrap_or(0);
        self.disc_opt.load_state(t, "disc_opt/", steps, file)?;
        let get = |k: &str| t.get(k).ok_or_else(|| bad(format!("missing tensor `{k}`")));
        let usizes = |k: &str| -> Result<Vec<usize>> {
            Ok(get(k)?
                .flatten_all()?
                .to_vec1::<u32>()?
                .into_iter()
                .map(|a| a as usize)
                .collect())
        };
        let data = Batch {
            obs: get("replay/obs")?.flatten_all()?.to_vec1::<f32>()?,
            actions: get("replay/actions")?.flatten_all()?.to_vec1::<f32>()?,
            hist_obs: get("replay/hist_obs")?.flatten_all()?.to_vec1::<f32>()?,
            hist_actions: get("replay/hist_actions")?
                .flatten_all()?
                .to_vec1::<f32>()?,
            hist_len: usizes("replay/hist_len")?,
        };
        let head = state
            .get("replay_head")
            .and_then(|v| v.as_u64())
            .unwrap_or(0) as usize;
        self.replay = ReplayBuffer::from_raw(
            self.config.replay_capacity,
            self.generator.obs_dim(),
            self.disc.history(),
            self.disc.spec.act_width(),
            data,
            head,
        )
        .ok_or_else(|| bad("the saved replay buffer does not fit this configuration".into()))?;
        let field = |k: &str| state.get(k).cloned().unwrap_or(serde_json::Value::Null);
        self.history = serde_json::from_value(field("history"))
            .map_err(|e| bad(format!("checkpoint field `history`: {e}")))?;
        if self.history.k() != self.disc.history() {
            return Err(bad(
                "checkpoint field `history`: window length differs from the configuration".into(),
            ));
        }
        let norm: Option<NormStats> = serde_json::from_value(field("norm"))
            .map_err(|e| bad(format!("checkpoint field `norm`: {e}")))?;
        match norm {
            Some(s) if self.config.state_norm.enabled() => {
                if s.center.len() != self.generator.obs_dim() {
                    return Err(bad(format!(
                        "checkpoint field `norm`: statistics for {} features, the environment's observations have {}",
                        s.center.len(),
                        self.generator.obs_dim()
                    )));
                }
                self.apply_normalization(s)?;
            }
            None if !self.config.state_norm.enabled() => {}
            _ => {
                return Err(bad(
                    "checkpoint field `norm` does not match the configuration's state_norm".into(),
                ))
            }
        }
        Ok(())
    }
}
