//! Spectral normalization (Miyato et al. 2018) of an engine [`Mlp`]'s weights: every layer's
//! weight is used as `W / sigma(W)`, `sigma` its largest singular value, so that each layer is
//! 1-Lipschitz (Orsini et al. 2021 found such regularisers of the discriminator to matter most
//! for adversarial imitation).
//!
//! As in PyTorch's `spectral_norm`: the raw weights `W` are what the optimiser trains; `sigma`
//! is estimated by power iteration on a left vector `u` kept between steps (15 iterations when
//! made, one per training step after), `v = normalize(Wᵀu)`, `u = normalize(W v)`, `sigma =
//! uᵀ W v`; and the gradient treats `u` and `v` as constants, so with `G = dL/dW_sn` and
//! `W_sn = W / sigma`:
//!
//! `dL/dW = (G - <G, W_sn> u vᵀ) / sigma`
//!
//! The network holds `W_sn` (its forward and backward passes are the plain ones); this holds `W`,
//! `u`, `v` and `sigma`. The vector arithmetic runs in `f64` in a fixed order, so it gives the
//! same bits on every CPU.

use super::{Grads, Mlp};
use crate::checkpoint::{Checkpoint, Checkpointed, Restore};
use crate::Result;
use candle_core::Tensor;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Power-iteration steps when the normalization is made (PyTorch's 15).
pub const INITIAL_ITERATIONS: usize = 15;

/// The raw weights and singular-vector estimates of a spectrally normalized [`Mlp`].
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralNorm {
    /// Per layer: the raw weights `W`, row-major `(fan_out, fan_in)`.
    raw: Vec<Vec<f32>>,
    /// Per layer: the left singular vector estimate `u` (`fan_out`).
    u: Vec<Vec<f64>>,
    /// Per layer: the right one `v` (`fan_in`) of the last iteration.
    v: Vec<Vec<f64>>,
    /// Per layer: `sigma = uᵀ W v` of the last iteration.
    sigma: Vec<f64>,
}

impl SpectralNorm {
    /// Normalizes `net`: its weights become the raw ones, `u` is drawn from `rng` (standard
    /// normal, normalized), and `net` gets `W / sigma` after [`INITIAL_ITERATIONS`].
    pub fn new(net: &mut Mlp, rng: &mut ChaCha8Rng) -> Self {
        let layers = net.layers();
        let mut sn = Self {
            raw: layers.iter().map(|l| l.w.clone()).collect(),
            u: layers
                .iter()
                .map(|l| {
                    let mut u: Vec<f64> = (0..l.fan_out)
                        .map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal))
                        .collect();
                    normalize(&mut u);
                    u
                })
                .collect(),
            v: layers.iter().map(|l| vec![0.0; l.fan_in]).collect(),
            sigma: vec![1.0; layers.len()],
        };
        for _ in 0..INITIAL_ITERATIONS {
            sn.iterate(net);
        }
        sn
    }

    /// One power-iteration step on every layer's raw weights, then `net`'s weights set to
    /// `W / sigma`: after every optimiser step.
    pub fn iterate(&mut self, net: &mut Mlp) {
        for (i, layer) in net.layers_mut().iter_mut().enumerate() {
            let n = layer.fan_in;
            let w = &self.raw[i];
            let (u, v) = (&mut self.u[i], &mut self.v[i]);
            // v = normalize(Wᵀ u), u = normalize(W v).
            v.iter_mut().for_each(|x| *x = 0.0);
            for (r, &ur) in u.iter().enumerate() {
                for (vc, &wrc) in v.iter_mut().zip(&w[r * n..(r + 1) * n]) {
                    *vc += wrc as f64 * ur;
                }
            }
            normalize(v);
            for (r, ur) in u.iter_mut().enumerate() {
                *ur = dot(&w[r * n..(r + 1) * n], v);
            }
            let norm = normalize(u);
            // sigma = uᵀ W v = |W v| once u is W v normalized.
            self.sigma[i] = norm.max(f64::MIN_POSITIVE);
            let s = self.sigma[i] as f32;
            for (e, &r) in layer.w.iter_mut().zip(w) {
                *e = r / s;
            }
        }
    }

    /// Turns `grads`' weight gradients, by `net`'s normalized weights, into gradients by the
    /// raw ones (the module's formula); bias gradients are unchanged.
    pub fn backward(&self, net: &Mlp, grads: &mut Grads) {
        for (i, layer) in net.layers().iter().enumerate() {
            let n = layer.fan_in;
            let (_, g) = grads.layer_mut(i);
            let inner: f64 = g
                .iter()
                .zip(&layer.w)
                .map(|(&g, &w)| g as f64 * w as f64)
                .sum();
            let (u, v, s) = (&self.u[i], &self.v[i], self.sigma[i]);
            for (r, &ur) in u.iter().enumerate() {
                for (c, gc) in g[r * n..(r + 1) * n].iter_mut().enumerate() {
                    *gc = ((*gc as f64 - inner * ur * v[c]) / s) as f32;
                }
            }
        }
    }

    /// The buffers the optimiser trains, in [`Mlp::named`]'s order: `net`'s biases and the
    /// raw weights.
    pub fn params_mut<'a>(&'a mut self, net: &'a mut Mlp) -> Vec<&'a mut [f32]> {
        net.layers_mut()
            .iter_mut()
            .zip(self.raw.iter_mut())
            .flat_map(|(l, w)| [l.b.as_mut_slice(), w.as_mut_slice()])
            .collect()
    }

    /// Each layer's `sigma` of the last iteration.
    pub fn sigmas(&self) -> &[f64] {
        &self.sigma
    }

    /// The largest magnitude among the raw weights.
    pub fn max_abs(&self) -> f64 {
        self.raw
            .iter()
            .flatten()
            .fold(0.0f64, |m, &x| m.max((x as f64).abs()))
    }
}

/// Scales `x` to unit length (left alone if zero); returns its length before.
fn normalize(x: &mut [f64]) -> f64 {
    let norm = x.iter().map(|a| a * a).sum::<f64>().sqrt();
    if norm > 0.0 {
        x.iter_mut().for_each(|a| *a /= norm);
    }
    norm
}

fn dot(w: &[f32], v: &[f64]) -> f64 {
    w.iter().zip(v).map(|(&a, &b)| a as f64 * b).sum()
}

/// Tensors `{name}/l{i}.weight_orig` (`f32`), `.u`, `.v` and `.sigma` (`f64`).
impl Checkpointed for SpectralNorm {
    fn save(&self, name: &str, ck: &mut Checkpoint) -> Result<()> {
        let dev = crate::nn::device();
        for i in 0..self.raw.len() {
            let key = |k: &str| format!("{name}/l{i}.{k}");
            let t = |x: &[f64]| Tensor::from_slice(x, x.len(), &dev);
            let w = Tensor::from_slice(&self.raw[i], self.raw[i].len(), &dev)?;
            ck.tensors.insert(key("weight_orig"), w);
            ck.tensors.insert(key("u"), t(&self.u[i])?);
            ck.tensors.insert(key("v"), t(&self.v[i])?);
            ck.tensors.insert(key("sigma"), t(&[self.sigma[i]])?);
        }
        Ok(())
    }

    /// All or nothing: a missing or mis-sized tensor changes nothing.
    fn restore(&mut self, name: &str, ck: &Restore<'_>) -> Result<()> {
        let mut back = self.clone();
        for i in 0..self.raw.len() {
            let key = |k: &str| format!("{name}/l{i}.{k}");
            back.raw[i] = read(ck, &key("weight_orig"), self.raw[i].len())?;
            back.u[i] = read(ck, &key("u"), self.u[i].len())?;
            back.v[i] = read(ck, &key("v"), self.v[i].len())?;
            back.sigma[i] = read::<f64>(ck, &key("sigma"), 1)?[0];
        }
        *self = back;
        Ok(())
    }
}

/// Tensor `key` of `ck` as `len` values.
fn read<T: candle_core::WithDType>(ck: &Restore<'_>, key: &str, len: usize) -> Result<Vec<T>> {
    let v = ck.tensor(key)?.flatten_all()?.to_vec1::<T>()?;
    if v.len() != len {
        return Err(ck.bad(format!("tensor `{key}` has {} values, not {len}", v.len())));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{Activation, MlpSpec};
    use rand::SeedableRng;

    /// A one-layer network (no hidden layer) with weights `w`, `(m, n)`.
    fn layer(w: &[f32], m: usize, n: usize) -> Mlp {
        let spec = MlpSpec {
            input: n,
            hidden: vec![],
            output: m,
            activation: Activation::Tanh,
        };
        let mut net = Mlp::new("t", &spec, 1.0, &mut ChaCha8Rng::seed_from_u64(0));
        net.layers_mut()[0].w = w.to_vec();
        net
    }

    /// Hand-computed singular values: 3 for `diag(3, 1)`, and 5 for the rank-one `[[1, 2], [2,
    /// 4]] = [1, 2]ᵀ[1, 2]`, which power iteration finds in one step.
    #[test]
    fn sigma_is_the_largest_singular_value_and_the_network_gets_w_over_sigma() {
        let rng = &mut ChaCha8Rng::seed_from_u64(1);
        let mut net = layer(&[3.0, 0.0, 0.0, 1.0], 2, 2);
        let sn = SpectralNorm::new(&mut net, rng);
        assert!((sn.sigmas()[0] - 3.0).abs() < 1e-9, "{:?}", sn.sigmas());
        let w = &net.layers()[0].w;
        assert!(
            (w[0] - 1.0).abs() < 1e-6 && (w[3] - 1.0 / 3.0).abs() < 1e-6,
            "{w:?}"
        );
        let mut net = layer(&[1.0, 2.0, 2.0, 4.0], 2, 2);
        let mut sn = SpectralNorm::new(&mut net, rng);
        sn.iterate(&mut net);
        assert!((sn.sigmas()[0] - 5.0).abs() < 1e-12, "{:?}", sn.sigmas());
        assert_eq!(net.layers()[0].w, vec![0.2, 0.4, 0.4, 0.8]);
    }

    /// `backward` against central differences of `L(W) = sum(C * W / (uᵀ W v))` with `u` and
    /// `v` held, on a random 3x4 layer.
    #[test]
    fn the_raw_weights_gradient_matches_finite_differences() {
        let rng = &mut ChaCha8Rng::seed_from_u64(2);
        let (m, n) = (3, 4);
        let w: Vec<f32> = (0..m * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let c: Vec<f32> = (0..m * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut net = layer(&w, m, n);
        let sn = SpectralNorm::new(&mut net, rng);
        let (u, v) = (sn.u[0].clone(), sn.v[0].clone());
        let loss = |w: &[f64]| {
            let sigma: f64 = (0..m)
                .map(|r| (0..n).map(|k| u[r] * w[r * n + k] * v[k]).sum::<f64>())
                .sum();
            w.iter()
                .zip(&c)
                .map(|(&x, &ci)| ci as f64 * x / sigma)
                .sum::<f64>()
        };
        let mut grads = net.grads();
        grads.layer_mut(0).1.copy_from_slice(&c);
        sn.backward(&net, &mut grads);
        let raw: Vec<f64> = sn.raw[0].iter().map(|&x| x as f64).collect();
        for (k, &g) in grads.layer(0).1.iter().enumerate() {
            let (mut up, mut down) = (raw.clone(), raw.clone());
            up[k] += 1e-6;
            down[k] -= 1e-6;
            let fd = (loss(&up) - loss(&down)) / 2e-6;
            assert!((g as f64 - fd).abs() < 1e-5, "weight {k}: {g} vs {fd}");
        }
        // Biases pass through.
        assert!(grads.layer(0).0.iter().all(|&b| b == 0.0));
    }

    /// Saved and restored into a normalization of another network, it is the same; a missing
    /// tensor is an error that changes nothing.
    #[test]
    fn a_checkpoint_restores_it_exactly_or_not_at_all() {
        let rng = &mut ChaCha8Rng::seed_from_u64(3);
        let w: Vec<f32> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut net = layer(&w, 2, 3);
        let sn = SpectralNorm::new(&mut net, rng);
        let mut ck = Checkpoint::new();
        ck.put("sn", &sn).expect("save");
        let mut other = SpectralNorm::new(&mut layer(&[1.0; 6], 2, 3), rng);
        let (tensors, state) = ck.into_parts();
        let file = std::path::Path::new("ck");
        Restore::new(&tensors, &state, file)
            .take("sn", &mut other)
            .expect("restore");
        assert_eq!(other, sn);
        let mut fewer = tensors.clone();
        fewer.remove("sn/l0.v");
        let mut third = SpectralNorm::new(&mut layer(&[1.0; 6], 2, 3), rng);
        let before = third.clone();
        let err = Restore::new(&fewer, &state, file)
            .take("sn", &mut third)
            .expect_err("missing");
        assert!(err.to_string().contains("sn/l0.v"), "{err}");
        assert_eq!(third, before);
    }
}
