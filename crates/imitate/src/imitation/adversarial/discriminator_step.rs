//! The discriminator's training (Eq. 2) on balanced minibatches of policy pairs from the replay
//! buffer (label 1) and expert pairs (label 0).

use super::{Adversarial, Generator};
use crate::imitation::discriminator::Interpolated;
use crate::nn::engine::GradPenalty;
use crate::trainer::Row;
use crate::{Error, Result};
use rand::Rng;

/// Means over one iteration's discriminator steps.
pub(super) struct DiscStats {
    loss: f64,
    /// Fraction of expert samples classified as expert (logit < 0), before each step.
    acc_expert: f64,
    /// Fraction of policy samples classified as policy (logit > 0), before each step.
    acc_policy: f64,
    grad_norm: f64,
    layer_grad_norms: Vec<(String, f64)>,
    /// The gradient penalty and the input-gradient norm at its points, when it is on.
    penalty: Option<(f64, f64)>,
}

impl DiscStats {
    /// Appends the discriminator's columns, with the mean reward it gave the last transitions.
    pub(super) fn write_to(self, row: &mut Row, mean_reward: f64) {
        row.push("disc_loss", self.loss);
        row.push("disc_acc_expert", self.acc_expert);
        row.push("disc_acc_policy", self.acc_policy);
        row.push("gail_reward_mean", mean_reward);
        row.push("grad_norm_disc", self.grad_norm);
        for (layer, v) in self.layer_grad_norms {
            row.push(format!("grad_norm/{layer}"), v);
        }
        if let Some((penalty, input_norm)) = self.penalty {
            row.push("disc_grad_penalty", penalty);
            row.push("disc_input_grad_norm", input_norm);
        }
    }
}

impl<G: Generator> Adversarial<G> {
    /// `disc_updates` steps of Eq. (2), each on `disc_batch_size` policy and as many expert
    /// pairs, drawn with the generator's random stream (then, with a gradient penalty, one
    /// interpolation weight per pair of halves).
    pub(super) fn train_discriminator(&mut self) -> Result<DiscStats> {
        let b = self.config.disc_batch_size;
        let penalty = (self.config.grad_penalty > 0.0).then_some(GradPenalty {
            coef: self.config.grad_penalty as f32,
            target: self.config.grad_penalty_target as f32,
        });
        let (mut pen, mut input_norm) = (0.0, 0.0);
        let mut alphas = Vec::new();
        let labels: Vec<f32> = (0..2 * b).map(|i| if i < b { 1.0 } else { 0.0 }).collect();
        let (mut loss_sum, mut acc_e, mut acc_p, mut gn) = (0.0, 0.0, 0.0, 0.0);
        let mut layers: Vec<(String, f64)> = Vec::new();
        for _ in 0..self.config.disc_updates {
            let rng = self.generator.rng_mut();
            let mut batch = self.replay.sample(b, rng);
            for _ in 0..b {
                let i = rng.random_range(0..self.expert.len());
                self.expert.push(i, &mut batch);
            }
            alphas.clear();
            if penalty.is_some() {
                alphas.extend((0..b).map(|_| rng.random::<f32>()));
            }
            self.with_log_pi(&mut batch)?;
            let gp = penalty.map(|penalty| Interpolated {
                penalty,
                alphas: &alphas,
            });
            // Eq. (2): -E_pi[log D] - E_E[log(1 - D)], each expectation over its own half.
            let step = match self
                .disc
                .train_step_with(&mut self.disc_opt, &batch, &labels, gp)
            {
                Err(Error::NonFinite(what)) => {
                    let at = self.generator.iteration();
                    return Err(Error::NonFinite(format!("{what} at iteration {at}")));
                }
                r => r?,
            };
            let logits = &step.logits;
            acc_p += logits[..b].iter().filter(|&&v| v > 0.0).count() as f64 / b as f64;
            acc_e += logits[b..].iter().filter(|&&v| v < 0.0).count() as f64 / b as f64;
            loss_sum += step.loss;
            gn += step.stats.grad_norm;
            if let Some(v) = step.penalty {
                pen += v.penalty;
                input_norm += v.grad_norm;
            }
            crate::rl::ppo::accumulate(&mut layers, step.stats.layer_norms.iter());
        }
        let k = self.config.disc_updates as f64;
        layers.iter_mut().for_each(|(_, v)| *v /= k);
        Ok(DiscStats {
            loss: loss_sum / k,
            acc_expert: acc_e / k,
            acc_policy: acc_p / k,
            grad_norm: gn / k,
            layer_grad_norms: layers,
            penalty: penalty.map(|_| (pen / k, input_norm / k)),
        })
    }
}
