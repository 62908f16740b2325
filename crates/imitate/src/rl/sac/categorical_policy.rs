//! Discrete SAC's policy (Christodoulou 2019, "Soft Actor-Critic for Discrete Action
//! Settings"): an engine MLP `s -> logits`, a softmax over the actions, and the exact
//! expectations over them that replace the continuous policy's reparameterised sample.

use crate::distributions::categorical;
use crate::nn::engine::{self, Grads, Tape};
use crate::nn::MlpSpec;
use crate::policy::{Actor, ActorSpec};
use crate::{Error, Result};
use rand_chacha::ChaCha8Rng;

/// A categorical policy on the engine; the same network as the candle [`Actor`] of its spec.
pub struct CategoricalPolicy {
    net: engine::Mlp,
    spec: ActorSpec,
    n: usize,
}

/// The action probabilities of a batch, `(batch, n)` row-major, with their logarithms.
#[derive(Default)]
pub struct ActionProbs {
    /// `pi(a|s)`.
    pub probs: Vec<f32>,
    /// `log pi(a|s)` (a log-softmax, finite however small the probability).
    pub log_probs: Vec<f32>,
}

impl CategoricalPolicy {
    /// A fresh policy of `spec` (a discrete space), drawn from `rng` with PyTorch's
    /// initialisation of every layer.
    pub fn new(spec: ActorSpec, rng: &mut ChaCha8Rng) -> Result<Self> {
        let n = spec.num_actions()?;
        let mlp = MlpSpec {
            input: spec.obs_dim,
            hidden: spec.hidden.clone(),
            output: n,
            activation: spec.activation,
        };
        let net = engine::Mlp::new("actor", &mlp, 1.0, rng);
        Ok(Self { net, spec, n })
    }

    /// Number of actions.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The network.
    pub fn net(&self) -> &engine::Mlp {
        &self.net
    }

    /// The network, mutably (for the optimiser).
    pub fn net_mut(&mut self) -> &mut engine::Mlp {
        &mut self.net
    }

    /// One action index per observation (as `f32`): drawn with `rng`, the most probable
    /// without, as [`Actor::act`] draws them.
    ///
    /// # Errors
    /// [`Error::NonFinite`] if the logits are not all finite.
    pub fn act(
        &self,
        obs: &[f32],
        rng: Option<&mut ChaCha8Rng>,
        tape: &mut Tape,
    ) -> Result<Vec<f32>> {
        let logits = self.net.forward(obs, obs.len() / self.spec.obs_dim, tape);
        if logits.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("policy logits".into()));
        }
        Ok(categorical::draw(logits, self.n, rng))
    }

    /// `pi(.|s)` and `log pi(.|s)` of `batch` observations into `out`; the pass stays on
    /// `tape` for [`Self::backward`].
    pub fn probs(&self, obs: &[f32], batch: usize, tape: &mut Tape, out: &mut ActionProbs) {
        let logits = self.net.forward(obs, batch, tape);
        out.probs.resize(batch * self.n, 0.0);
        out.log_probs.resize(batch * self.n, 0.0);
        for (b, row) in logits.chunks_exact(self.n).enumerate() {
            let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let lse = max + row.iter().map(|&l| (l - max).exp()).sum::<f32>().ln();
            for (j, &l) in row.iter().enumerate() {
                let lp = l - lse;
                out.log_probs[b * self.n + j] = lp;
                out.probs[b * self.n + j] = lp.exp();
            }
        }
    }

    /// Parameter gradients into `grads` from `d_logits = dL/d(logits)`, `(batch, n)`, through
    /// the pass on `tape` (made from `obs`).
    pub fn backward(&self, obs: &[f32], tape: &mut Tape, d_logits: &[f32], grads: &mut Grads) {
        self.net.backward(obs, tape, d_logits, Some(grads), None);
    }

    /// The policy as a candle [`Actor`] with these parameters (to save and evaluate; greedy
    /// evaluation takes the most probable action).
    pub fn actor(&self) -> Result<Actor> {
        super::networks::actor_of(&self.spec, &self.net)
    }
}
