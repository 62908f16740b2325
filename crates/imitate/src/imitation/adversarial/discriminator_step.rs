//! The discriminator's training (Eq. 2) on balanced minibatches of policy pairs (label 1) and
//! expert pairs (label 0): the on-policy base draws its policy pairs from the replay buffer R,
//! DAC ([`crate::imitation::dac`]) from SAC's replay buffer; both step and average through
//! [`DiscSums`].

use super::{Adversarial, Generator};
use crate::imitation::discriminator::{
    Batch, DiscOptimizer, DiscStep, Discriminator, Interpolated,
};
use crate::nn::engine::GradPenalty;
use crate::trainer::Row;
use crate::{Error, Result};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Means over one iteration's discriminator steps.
pub(crate) struct DiscStats {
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
    pub(crate) fn write_to(self, row: &mut Row, mean_reward: f64) {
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

/// Sums over discriminator steps, for their means ([`DiscStats`]).
#[derive(Debug, Clone, Default)]
pub(crate) struct DiscSums {
    steps: u64,
    loss: f64,
    acc_expert: f64,
    acc_policy: f64,
    grad_norm: f64,
    layers: Vec<(String, f64)>,
    penalty: Option<(f64, f64)>,
}

impl DiscSums {
    /// Adds `step`, taken on `b` policy pairs followed by `b` expert pairs.
    pub(crate) fn add(&mut self, step: &DiscStep, b: usize) {
        let logits = &step.logits;
        self.acc_policy += logits[..b].iter().filter(|&&v| v > 0.0).count() as f64 / b as f64;
        self.acc_expert += logits[b..].iter().filter(|&&v| v < 0.0).count() as f64 / b as f64;
        self.loss += step.loss;
        self.grad_norm += step.stats.grad_norm;
        if let Some(v) = &step.penalty {
            let (p, n) = self.penalty.get_or_insert((0.0, 0.0));
            *p += v.penalty;
            *n += v.grad_norm;
        }
        crate::rl::ppo::accumulate(&mut self.layers, step.stats.layer_norms.iter());
        self.steps += 1;
    }

    /// Steps added.
    pub(crate) fn steps(&self) -> u64 {
        self.steps
    }

    /// Sums that report `layers` and, with `penalty`, the penalty's columns even over an
    /// iteration without a step (as NaN), so every row has the same columns.
    pub(crate) fn with_columns(layers: Vec<String>, penalty: bool) -> Self {
        Self {
            layers: layers.into_iter().map(|n| (n, 0.0)).collect(),
            penalty: penalty.then_some((0.0, 0.0)),
            ..Self::default()
        }
    }

    /// The means (NaN where no step was taken); the sums start again, keeping their columns.
    pub(crate) fn take(&mut self) -> DiscStats {
        let k = self.steps as f64;
        let mean = |v: f64| if k == 0.0 { f64::NAN } else { v / k };
        let stats = DiscStats {
            loss: mean(self.loss),
            acc_expert: mean(self.acc_expert),
            acc_policy: mean(self.acc_policy),
            grad_norm: mean(self.grad_norm),
            layer_grad_norms: self
                .layers
                .iter()
                .map(|(n, v)| (n.clone(), mean(*v)))
                .collect(),
            penalty: self.penalty.map(|(p, n)| (mean(p), mean(n))),
        };
        let layers = self.layers.drain(..).map(|(n, _)| n).collect();
        *self = Self::with_columns(layers, self.penalty.is_some());
        stats
    }
}

/// The gradient penalty of weight `coef` towards `target`, if `coef` is positive.
pub(crate) fn penalty_of(coef: f64, target: f64) -> Option<GradPenalty> {
    (coef > 0.0).then_some(GradPenalty {
        coef: coef as f32,
        target: target as f32,
    })
}

/// Labels of a balanced minibatch: 1 for the `b` policy pairs, then 0 for the `b` expert ones.
pub(crate) fn balanced_labels(b: usize) -> Vec<f32> {
    (0..2 * b).map(|i| if i < b { 1.0 } else { 0.0 }).collect()
}

/// One step of Eq. (2), `-E_pi[log D] - E_E[log(1 - D)]` (each expectation over its own half
/// of `batch`), with the gradient penalty at points between the halves, one interpolation
/// weight per pair of halves drawn from `rng`. `alphas` is reused between calls.
pub(crate) fn disc_step(
    disc: &mut Discriminator,
    opt: &mut DiscOptimizer,
    batch: &Batch,
    labels: &[f32],
    penalty: Option<GradPenalty>,
    alphas: &mut Vec<f32>,
    rng: &mut ChaCha8Rng,
) -> Result<DiscStep> {
    alphas.clear();
    if penalty.is_some() {
        alphas.extend((0..labels.len() / 2).map(|_| rng.random::<f32>()));
    }
    let gp = penalty.map(|penalty| Interpolated {
        penalty,
        alphas: alphas.as_slice(),
    });
    disc.train_step_with(opt, batch, labels, gp)
}

impl<G: Generator> Adversarial<G> {
    /// `disc_updates` steps of Eq. (2), each on `disc_batch_size` policy and as many expert
    /// pairs, drawn with the generator's random stream (then, with a gradient penalty, one
    /// interpolation weight per pair of halves).
    pub(super) fn train_discriminator(&mut self) -> Result<DiscStats> {
        let b = self.config.disc_batch_size;
        let penalty = penalty_of(self.config.grad_penalty, self.config.grad_penalty_target);
        let mut alphas = Vec::new();
        let labels = balanced_labels(b);
        let mut sums = DiscSums::default();
        for _ in 0..self.config.disc_updates {
            let rng = self.generator.rng_mut();
            let mut batch = self.replay.sample(b, rng);
            for _ in 0..b {
                let i = rng.random_range(0..self.expert.len());
                self.expert.push(i, &mut batch);
            }
            if penalty.is_some() {
                // The draws of the weights come before the log-probabilities (which draw none).
                alphas.clear();
                alphas.extend((0..b).map(|_| rng.random::<f32>()));
            }
            self.with_log_pi(&mut batch)?;
            let gp = penalty.map(|penalty| Interpolated {
                penalty,
                alphas: &alphas,
            });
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
            sums.add(&step, b);
        }
        Ok(sums.take())
    }
}
