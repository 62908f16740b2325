//! Gradient buffers of an engine [`super::Mlp`].

use super::mlp::Dense;

/// `dL/db` and `dL/dw` of every layer, shaped as the network's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Grads {
    layers: Vec<(Vec<f32>, Vec<f32>)>,
}

impl Grads {
    pub(super) fn for_layers(layers: &[Dense]) -> Self {
        Self {
            layers: layers
                .iter()
                .map(|l| (vec![0.0; l.fan_out], vec![0.0; l.fan_out * l.fan_in]))
                .collect(),
        }
    }

    /// `(dL/db, dL/dw)` of layer `i`.
    pub fn layer(&self, i: usize) -> (&[f32], &[f32]) {
        let (b, w) = &self.layers[i];
        (b, w)
    }

    pub(super) fn layer_mut(&mut self, i: usize) -> (&mut [f32], &mut [f32]) {
        let (b, w) = &mut self.layers[i];
        (b, w)
    }

    /// The buffers in [`super::Mlp::named`]'s order (bias, then weight, layer by layer).
    pub fn slices(&self) -> Vec<&[f32]> {
        self.layers
            .iter()
            .flat_map(|(b, w)| [b.as_slice(), w.as_slice()])
            .collect()
    }

    /// Adds `other` (same shapes) element by element.
    pub fn add(&mut self, other: &Grads) {
        for ((b, w), (ob, ow)) in self.layers.iter_mut().zip(&other.layers) {
            b.iter_mut().zip(ob).for_each(|(d, &s)| *d += s);
            w.iter_mut().zip(ow).for_each(|(d, &s)| *d += s);
        }
    }
}
