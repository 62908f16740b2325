//! A penalty on the norm of a scalar network's input gradient and its parameter gradients, by
//! hand (double back-propagation): Gulrajani et al. 2017's `coef * mean_i (|grad_x f(x_i)| -
//! target)^2`, which DAC (Kostrikov et al. 2019) and Orsini et al. 2021 put on the
//! discriminator at points between expert and policy pairs.
//!
//! With layer `i` computing `z_i = h_{i-1} W_iᵀ + b_i` and `h_i = act(z_i)` (the last layer
//! linear, one output), the input gradient is the backward pass from `dout = 1`:
//! `G_{L-1} = w_last`, `D_i = G_i ⊙ act'(z_i)`, `G_{i-1} = D_i W_i`, `grad_x = G_{-1}`.
//! The penalty depends on the parameters through every `W_i` of that pass and, via
//! `act'(z_i)`, through the forward pass: reversing the backward pass gives
//! `dW_i += D_iᵀ U_{i-1}`, `U_i = (U_{i-1} W_iᵀ) ⊙ act'(z_i)` and the direct `dP/dz_i =
//! (U_{i-1} W_iᵀ) ⊙ G_i ⊙ act''(z_i)`, which then goes back through the forward pass as an
//! ordinary gradient. `act''` is `-2h(1 - h^2)` for tanh and 0 for ReLU.

use super::mlp::{grow, Mlp, Tape};
use super::product::{product, View};
use super::{settings, Grads};
use crate::nn::Activation;

/// The penalty's weight and target norm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradPenalty {
    /// `coef` (DAC: 10).
    pub coef: f32,
    /// The target norm (1: Gulrajani et al.; 0: zero-centred, Mescheder et al. 2018).
    pub target: f32,
}

/// What one penalty pass measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PenaltyValue {
    /// `coef * mean (|grad_x f| - target)^2`.
    pub penalty: f64,
    /// `mean |grad_x f|` over the points.
    pub grad_norm: f64,
}

/// `act'` as a function of the layer's output `h`.
fn d1(act: Activation, h: f32) -> f32 {
    match act {
        Activation::Tanh => 1.0 - h * h,
        Activation::Relu => {
            if h > 0.0 {
                1.0
            } else {
                0.0
            }
        }
    }
}

/// `act''` as a function of the layer's output `h`.
fn d2(act: Activation, h: f32) -> f32 {
    match act {
        Activation::Tanh => -2.0 * h * (1.0 - h * h),
        Activation::Relu => 0.0,
    }
}

/// `dst[j] = sum over rows of m[.., j]`, rows in order.
fn col_sums(dst: &mut [f32], m: &[f32]) {
    dst.fill(0.0);
    for row in m.chunks_exact(dst.len()) {
        dst.iter_mut().zip(row).for_each(|(d, &v)| *d += v);
    }
}

impl Mlp {
    /// The penalty `p` at the `batch` points `x` (`(batch, input)`), with its parameter
    /// gradients written into `grads` (overwritten). `tape` holds the forward pass afterwards.
    ///
    /// # Panics
    /// If the network has more than one output or `x` is not `(batch, input)`.
    pub fn grad_penalty(
        &self,
        x: &[f32],
        batch: usize,
        p: GradPenalty,
        tape: &mut Tape,
        grads: &mut Grads,
    ) -> PenaltyValue {
        assert_eq!(self.output(), 1, "grad_penalty: a scalar network");
        self.forward(x, batch, tape);
        let (path, threads) = settings();
        let (layers, act, n) = (self.layers(), self.activation(), self.layers().len());
        let h = |i: usize| &tape.outs[i][..batch * layers[i].fan_out];
        let input = |i: usize| if i == 0 { x } else { h(i - 1) };
        // The backward pass from dout = 1: g[i] = G_{i-1} (the gradient at layer i's input),
        // d[i] = D_i (at its pre-activation), for the hidden layers.
        let mut g: Vec<Vec<f32>> = vec![Vec::new(); n];
        let mut d: Vec<Vec<f32>> = vec![Vec::new(); n - 1];
        g[n - 1] = layers[n - 1].w.repeat(batch);
        for i in (0..n - 1).rev() {
            let l = &layers[i];
            d[i] = g[i + 1]
                .iter()
                .zip(h(i))
                .map(|(&g, &h)| g * d1(act, h))
                .collect();
            grow(&mut g[i], batch * l.fan_in);
            let w = View::rows(&l.w, l.fan_out, l.fan_in);
            product(
                path,
                threads,
                &mut g[i],
                View::rows(&d[i], batch, l.fan_out),
                w,
            );
        }
        // The penalty and dP/dG_{-1}.
        let width = layers[0].fan_in;
        let (mut pen, mut norms) = (0.0f64, 0.0f64);
        let mut u: Vec<f32> = Vec::with_capacity(batch * width);
        for row in g[0].chunks_exact(width) {
            let r = row.iter().map(|&v| v * v).sum::<f32>().sqrt();
            pen += ((r - p.target) as f64).powi(2);
            norms += r as f64;
            // d/dG (r - t)^2 = 2 (r - t) G / r; at r = 0 the gradient is taken as 0.
            let k = if r > 0.0 {
                2.0 * p.coef * (r - p.target) / (r * batch as f32)
            } else {
                0.0
            };
            u.extend(row.iter().map(|&v| k * v));
        }
        // Reverse the backward pass, upwards: u = dP/dG_{i-1} on entry to layer i.
        let mut direct: Vec<Vec<f32>> = vec![Vec::new(); n - 1];
        let mut tmp = Vec::new();
        for i in 0..n - 1 {
            let l = &layers[i];
            let (_, dw) = grads.layer_mut(i);
            let dt = View::rows(&d[i], batch, l.fan_out).t();
            product(path, threads, dw, dt, View::rows(&u, batch, l.fan_in));
            grow(&mut tmp, batch * l.fan_out);
            let wt = View::rows(&l.w, l.fan_out, l.fan_in).t();
            product(path, threads, &mut tmp, View::rows(&u, batch, l.fan_in), wt);
            let ubar = &tmp[..batch * l.fan_out];
            direct[i] = (ubar.iter().zip(&g[i + 1]).zip(h(i)))
                .map(|((&ub, &g), &h)| ub * g * d2(act, h))
                .collect();
            u = ubar
                .iter()
                .zip(h(i))
                .map(|(&ub, &h)| ub * d1(act, h))
                .collect();
        }
        // G_{L-2} is w_last itself: its gradient is the column sum of u; b_last has none.
        let (db, dw) = grads.layer_mut(n - 1);
        db.fill(0.0);
        col_sums(dw, &u);
        // The direct terms go back through the forward pass (the output layer takes none).
        let mut dwt = Vec::new();
        let mut e: Vec<f32> = direct.last().cloned().unwrap_or_default();
        for i in (0..n - 1).rev() {
            let l = &layers[i];
            grow(&mut dwt, l.fan_out * l.fan_in);
            let et = View::rows(&e, batch, l.fan_out).t();
            product(
                path,
                threads,
                &mut dwt,
                et,
                View::rows(input(i), batch, l.fan_in),
            );
            let (db, dw) = grads.layer_mut(i);
            dw.iter_mut().zip(&dwt).for_each(|(a, &b)| *a += b);
            col_sums(db, &e);
            if i == 0 {
                break;
            }
            grow(&mut tmp, batch * l.fan_in);
            let w = View::rows(&l.w, l.fan_out, l.fan_in);
            product(path, threads, &mut tmp, View::rows(&e, batch, l.fan_out), w);
            e = (tmp[..batch * l.fan_in]
                .iter()
                .zip(h(i - 1))
                .zip(&direct[i - 1]))
            .map(|((&t, &h), &v)| t * d1(act, h) + v)
            .collect();
        }
        PenaltyValue {
            penalty: p.coef as f64 * pen / batch.max(1) as f64,
            grad_norm: norms / batch.max(1) as f64,
        }
    }
}
