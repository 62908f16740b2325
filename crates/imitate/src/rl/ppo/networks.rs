//! PPO's networks on the MLP engine: the policy (categorical or diagonal Gaussian with a
//! state-independent `actor.log_std`, not squashed) with its log-probabilities, entropies and
//! hand-written backward pass, and the value function. Both compute, in `f32`, the formulas of
//! [`crate::distributions::Categorical`] and [`crate::distributions::DiagGaussian`] as those
//! compute them, and draw actions with the same functions, so a seed gives the candle
//! [`Actor`]'s actions.

use crate::distributions::{categorical, diag_gaussian, HALF_LN_2PI};
use crate::nn::engine::{self, Grads, Tape};
use crate::nn::{InputTransform, MlpSpec, ParamStore};
use crate::policy::{Actor, ActorSpec, Critic};
use crate::{Error, Result};
use candle_core::Tensor;
use imitate_envs::Space;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::path::Path;

/// The name of the Gaussian policy's log-std parameter, as [`Actor`]'s.
const LOG_STD: &str = "actor.log_std";

/// The policy's action distribution.
#[derive(Debug, Clone, PartialEq)]
enum Head {
    /// `softmax(MLP(s))` over `n` actions.
    Categorical { n: usize },
    /// `N(MLP(s), diag(exp(log_std))^2)`.
    Gaussian { log_std: Vec<f32> },
}

/// `x` through `t` into `buf`, or `x` itself without a map.
fn transformed<'a>(t: Option<&InputTransform>, x: &'a [f32], buf: &'a mut Vec<f32>) -> &'a [f32] {
    match t {
        Some(t) => {
            t.apply_slice(x, buf);
            buf
        }
        None => x,
    }
}

/// PPO's policy on the engine: an MLP `s -> logits` or `s -> mu` named `actor.*` and, for a
/// box, the log-std `actor.log_std`.
#[derive(Debug, Clone)]
pub struct PpoPolicy {
    net: engine::Mlp,
    head: Head,
    spec: ActorSpec,
    input: Option<InputTransform>,
}

/// One evaluation of a batch: log-probabilities and entropies, and what backward needs.
#[derive(Debug, Default, Clone)]
pub struct PolicyEval {
    /// `log pi(a|s)`, `(batch,)`.
    pub log_prob: Vec<f32>,
    /// Entropy per state, `(batch,)`.
    pub entropy: Vec<f32>,
    /// The network's (transformed) input.
    x: Vec<f32>,
    /// Categorical: `log pi(.|s)` `(batch, n)`; Gaussian: `z = (a - mu) / sigma` `(batch, dim)`.
    aux: Vec<f32>,
    d_out: Vec<f32>,
}

impl PpoPolicy {
    /// The engine copy of a (PPO, not squashed) candle policy: its parameters and input map.
    pub fn from_actor(actor: &Actor) -> Result<Self> {
        let spec = actor.spec.clone();
        if spec.squashed {
            return Err(Error::Config(
                "PPO's policy is not squashed (that is SAC's)".into(),
            ));
        }
        let (output, head) = match &spec.action_space {
            Space::Discrete { n } => (*n, Head::Categorical { n: *n }),
            Space::Box { low, .. } => (
                low.len(),
                Head::Gaussian {
                    log_std: vec![0.0; low.len()],
                },
            ),
        };
        let mlp = MlpSpec {
            input: spec.obs_dim,
            hidden: spec.hidden.clone(),
            output,
            activation: spec.activation,
        };
        let net = engine::Mlp::from_store(&actor.params, "actor", &mlp)?;
        let mut policy = Self {
            net,
            head,
            spec,
            input: actor.input_transform().cloned(),
        };
        policy.load(&actor.params)?;
        Ok(policy)
    }

    /// Overwrites every parameter from `store` (an [`Actor`]'s), checking names and shapes.
    pub fn load(&mut self, store: &ParamStore) -> Result<()> {
        let map = store.tensors("");
        let file = Path::new("(PPO policy)");
        let mut net = self.net.clone();
        net.load(&map, "", file)?;
        if let Head::Gaussian { log_std } = &mut self.head {
            let t = map
                .get(LOG_STD)
                .ok_or_else(|| Error::bad_file(file, format!("missing tensor `{LOG_STD}`")))?;
            let v = t.flatten_all()?.to_vec1::<f32>()?;
            if v.len() != log_std.len() {
                return Err(Error::bad_file(
                    file,
                    format!("`{LOG_STD}` has the wrong size"),
                ));
            }
            log_std.copy_from_slice(&v);
        }
        self.net = net;
        Ok(())
    }

    /// The parameters keyed as [`Actor`]'s (`actor.l{i}.*`, `actor.log_std`).
    pub fn tensors(&self) -> Result<HashMap<String, Tensor>> {
        let mut map = self.net.tensors("")?;
        if let Head::Gaussian { log_std } = &self.head {
            let t = Tensor::from_slice(log_std, log_std.len(), &crate::nn::device())?;
            map.insert(LOG_STD.into(), t);
        }
        Ok(map)
    }

    /// Writes the parameters and the input map into `actor` (of the same spec).
    pub fn write_to(&self, actor: &mut Actor) -> Result<()> {
        actor
            .params
            .load(&self.tensors()?, "", Path::new("(PPO policy)"))?;
        actor.set_input_transform(self.input.clone());
        Ok(())
    }

    /// The policy as a candle [`Actor`] with these parameters and input map.
    pub fn actor(&self) -> Result<Actor> {
        let mut rng = rand::SeedableRng::seed_from_u64(0);
        let mut actor = Actor::new(self.spec.clone(), &mut rng)?;
        self.write_to(&mut actor)?;
        Ok(actor)
    }

    /// Sets (or removes) the map applied to observations first.
    pub fn set_input_transform(&mut self, t: Option<InputTransform>) {
        self.input = t;
    }

    /// The network.
    pub fn net(&self) -> &engine::Mlp {
        &self.net
    }

    /// Parameter names and shapes in [`Self::params_mut`]'s order (the network's, then the
    /// log-std), for the optimiser: the order of the candle [`Actor`]'s store.
    pub fn param_shapes(&self) -> Vec<(String, Vec<usize>)> {
        let mut out: Vec<_> = self
            .net
            .named()
            .into_iter()
            .map(|(k, _, s)| (k, s))
            .collect();
        if let Head::Gaussian { log_std } = &self.head {
            out.push((LOG_STD.into(), vec![log_std.len()]));
        }
        out
    }

    /// Every parameter, mutably (see [`Self::param_shapes`]).
    pub fn params_mut(&mut self) -> Vec<&mut [f32]> {
        let mut p = self.net.params_mut();
        if let Head::Gaussian { log_std } = &mut self.head {
            p.push(log_std.as_mut_slice());
        }
        p
    }

    /// The largest magnitude among the parameters, the log-std's included.
    pub fn max_abs(&self) -> f64 {
        match &self.head {
            Head::Gaussian { log_std } => self
                .net
                .max_abs()
                .max(crate::divergence::max_abs([&log_std[..]])),
            Head::Categorical { .. } => self.net.max_abs(),
        }
    }

    /// The Gaussian's dimension (the log-std's length); 0 for a categorical policy.
    pub fn log_std_len(&self) -> usize {
        match &self.head {
            Head::Categorical { .. } => 0,
            Head::Gaussian { log_std } => log_std.len(),
        }
    }

    /// Floats per action row: 1 (the index) or the dimension.
    pub fn action_width(&self) -> usize {
        self.spec.action_width()
    }

    /// Actions for the `obs.len() / obs_dim` observations, sampled with `rng` or the mode
    /// without, and their log-probabilities, as [`Actor::act`] computes them.
    ///
    /// # Errors
    /// [`Error::NonFinite`] if the network's outputs are not all finite.
    pub fn act(
        &self,
        obs: &[f32],
        rng: Option<&mut ChaCha8Rng>,
        tape: &mut Tape,
        ev: &mut PolicyEval,
    ) -> Result<(Vec<f32>, Vec<f32>)> {
        let batch = obs.len() / self.spec.obs_dim;
        let x = transformed(self.input.as_ref(), obs, &mut ev.x);
        let out = self.net.forward(x, batch, tape);
        if out.iter().any(|v| !v.is_finite()) {
            return Err(Error::NonFinite("policy outputs".into()));
        }
        let actions = match &self.head {
            Head::Categorical { n } => categorical::draw(out, *n, rng),
            Head::Gaussian { log_std } => diag_gaussian::draw(out, log_std, rng),
        };
        self.distribution(tape.output(), &actions, batch, ev)?;
        Ok((actions, ev.log_prob.clone()))
    }

    /// `log pi(a|s)` and entropies of `actions` (flat rows) at `obs`, kept on `ev` with what
    /// [`Self::backward`] needs.
    ///
    /// # Errors
    /// An action index outside the categorical's range.
    pub fn evaluate(
        &self,
        obs: &[f32],
        actions: &[f32],
        tape: &mut Tape,
        ev: &mut PolicyEval,
    ) -> Result<()> {
        let batch = obs.len() / self.spec.obs_dim;
        let mut x = std::mem::take(&mut ev.x);
        let input = transformed(self.input.as_ref(), obs, &mut x);
        self.net.forward(input, batch, tape);
        if self.input.is_none() {
            x.clear();
            x.extend_from_slice(obs);
        }
        ev.x = x;
        self.distribution(tape.output(), actions, batch, ev)
    }

    /// The distribution's log-probabilities and entropies from the network output `out`.
    fn distribution(
        &self,
        out: &[f32],
        actions: &[f32],
        batch: usize,
        ev: &mut PolicyEval,
    ) -> Result<()> {
        ev.log_prob.resize(batch, 0.0);
        ev.entropy.resize(batch, 0.0);
        ev.aux.resize(out.len(), 0.0);
        match &self.head {
            Head::Categorical { n } => {
                categorical_rows(out, actions, *n, ev)?;
            }
            Head::Gaussian { log_std } => gaussian_rows(out, actions, log_std, ev),
        }
        Ok(())
    }

    /// Parameter gradients of a loss given its gradients by the last [`Self::evaluate`]'s
    /// log-probabilities `g_logp` and entropies `g_ent` (both `(batch,)`): into `grads` (the
    /// network's) and `g_log_std` (the log-std's, empty for a categorical policy).
    ///
    /// Categorical: with `p = softmax(z)` and `g_k = g_logp [k = a] - g_ent p_k (log p_k + 1)`
    /// (the gradient by `log p`), `dL/dz_i = g_i - p_i sum_k g_k`. Gaussian:
    /// `dlogp/dmu = z / sigma`, `dlogp/dlog_std = z^2 - 1`, `dH/dlog_std = 1`.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        tape: &mut Tape,
        ev: &mut PolicyEval,
        actions: &[f32],
        g_logp: &[f32],
        g_ent: &[f32],
        grads: &mut Grads,
        g_log_std: &mut [f32],
    ) {
        let k = self.net.output();
        ev.d_out.resize(g_logp.len() * k, 0.0);
        match &self.head {
            Head::Categorical { .. } => {
                for (b, (&gl, &ge)) in g_logp.iter().zip(g_ent).enumerate() {
                    let lp = &ev.aux[b * k..(b + 1) * k];
                    let d = &mut ev.d_out[b * k..(b + 1) * k];
                    let a = actions[b] as usize;
                    let mut sum = 0f32;
                    for (i, (d, &l)) in d.iter_mut().zip(lp).enumerate() {
                        let p = l.exp();
                        let onehot = if i == a { gl } else { 0.0 };
                        *d = onehot - ge * p * (l + 1.0);
                        sum += *d;
                    }
                    for (d, &l) in d.iter_mut().zip(lp) {
                        *d -= l.exp() * sum;
                    }
                }
            }
            Head::Gaussian { log_std } => {
                g_log_std.fill(0.0);
                let sigma: Vec<f32> = log_std.iter().map(|l| l.exp()).collect();
                for (b, (&gl, &ge)) in g_logp.iter().zip(g_ent).enumerate() {
                    for j in 0..k {
                        let z = ev.aux[b * k + j];
                        ev.d_out[b * k + j] = gl * z / sigma[j];
                        g_log_std[j] += gl * (z * z - 1.0) + ge;
                    }
                }
            }
        }
        self.net.backward(&ev.x, tape, &ev.d_out, Some(grads), None);
    }
}

/// Per row of logits: `log p = (l - max) - ln(sum exp(l - max))` (candle's `log_softmax`),
/// `log pi(a|s) = log p_a`, `H = -sum exp(log p) log p`.
fn categorical_rows(out: &[f32], actions: &[f32], n: usize, ev: &mut PolicyEval) -> Result<()> {
    for (b, row) in out.chunks_exact(n).enumerate() {
        let a = actions[b];
        if !(a >= 0.0 && (a as usize) < n) {
            return Err(Error::Config(format!(
                "action {a} is outside the policy's {n} actions"
            )));
        }
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let mut sum = 0f32;
        for &l in row {
            sum += (l - max).exp();
        }
        let ln = sum.ln();
        let lp = &mut ev.aux[b * n..(b + 1) * n];
        let mut h = 0f32;
        for (o, &l) in lp.iter_mut().zip(row) {
            *o = (l - max) - ln;
            h += o.exp() * *o;
        }
        ev.log_prob[b] = lp[a as usize];
        ev.entropy[b] = -h;
    }
    Ok(())
}

/// Per row of means: `z = (a - mu) / exp(log_std)`,
/// `log pi(a|s) = sum_j (-z_j^2 / 2 - log_std_j) - ln(2 pi) / 2`, and the entropy
/// `sum_j log_std_j + 1/2 + ln(2 pi) / 2`, as [`crate::distributions::DiagGaussian`].
fn gaussian_rows(out: &[f32], actions: &[f32], log_std: &[f32], ev: &mut PolicyEval) {
    let d = log_std.len();
    let sigma: Vec<f32> = log_std.iter().map(|l| l.exp()).collect();
    let half = -(HALF_LN_2PI as f32);
    let mut h = 0f32;
    for &l in log_std {
        h += l + (0.5 + HALF_LN_2PI) as f32;
    }
    for (b, row) in out.chunks_exact(d).enumerate() {
        let mut lp = 0f32;
        for j in 0..d {
            let z = (actions[b * d + j] - row[j]) / sigma[j];
            ev.aux[b * d + j] = z;
            lp += (z * z * -0.5 - log_std[j]) + half;
        }
        ev.log_prob[b] = lp;
        ev.entropy[b] = h;
    }
}

/// PPO's value function on the engine: `V(s) = MLP(s)`, parameters `critic.l{i}.*`.
#[derive(Debug, Clone)]
pub struct ValueNet {
    net: engine::Mlp,
    input: Option<InputTransform>,
    x: Vec<f32>,
}

impl ValueNet {
    /// The engine copy of a candle value function of `obs_dim` inputs.
    pub fn from_critic(critic: &Critic, spec: &MlpSpec) -> Result<Self> {
        Ok(Self {
            net: engine::Mlp::from_store(&critic.params, "critic", spec)?,
            input: None,
            x: Vec::new(),
        })
    }

    /// Overwrites every parameter from `store` (a [`Critic`]'s).
    pub fn load(&mut self, store: &ParamStore) -> Result<()> {
        self.net
            .load(&store.tensors(""), "", Path::new("(PPO value function)"))
    }

    /// Writes the parameters and the input map into `critic` (of the same shapes).
    pub fn write_to(&self, critic: &mut Critic) -> Result<()> {
        critic.params.load(
            &self.net.tensors("")?,
            "",
            Path::new("(PPO value function)"),
        )?;
        critic.set_input_transform(self.input.clone());
        Ok(())
    }

    /// Sets (or removes) the map applied to observations first.
    pub fn set_input_transform(&mut self, t: Option<InputTransform>) {
        self.input = t;
    }

    /// The network.
    pub fn net(&self) -> &engine::Mlp {
        &self.net
    }

    /// Every parameter, mutably, in [`engine::Mlp::named`]'s order.
    pub fn params_mut(&mut self) -> Vec<&mut [f32]> {
        self.net.params_mut()
    }

    /// Values of the `obs.len() / input` observations, `(batch,)`, kept on `tape` for
    /// [`Self::backward`].
    pub fn forward<'t>(&mut self, obs: &[f32], tape: &'t mut Tape) -> &'t [f32] {
        let batch = obs.len() / self.net.input();
        let mut x = std::mem::take(&mut self.x);
        let out = self
            .net
            .forward(transformed(self.input.as_ref(), obs, &mut x), batch, tape);
        self.x = x;
        out
    }

    /// Parameter gradients of a loss with gradient `g_v` by the last [`Self::forward`]'s values
    /// (whose input was `obs`), into `grads`.
    pub fn backward(&self, obs: &[f32], tape: &mut Tape, g_v: &[f32], grads: &mut Grads) {
        let x = if self.input.is_some() { &self.x } else { obs };
        self.net.backward(x, tape, g_v, Some(grads), None);
    }
}
