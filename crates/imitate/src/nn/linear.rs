//! A fully connected layer `y = x wᵀ + b` on the kernel path in force.

use super::kernels::{kernel_path, KernelPath};
use candle_core::{Module, Tensor};

/// A linear layer: weight `(fan_out, fan_in)` and bias `(fan_out,)`, as PyTorch's `nn.Linear`.
/// On [`KernelPath::Native`] it is exactly candle-nn's `Linear`; on
/// [`KernelPath::Reproducible`] the product goes through [`super::matmul()`].
#[derive(Clone, Debug)]
pub struct Linear {
    inner: candle_nn::Linear,
}

impl Linear {
    /// A layer with these parameters.
    pub fn new(weight: Tensor, bias: Option<Tensor>) -> Self {
        Self {
            inner: candle_nn::Linear::new(weight, bias),
        }
    }

    /// The weight, `(fan_out, fan_in)`.
    pub fn weight(&self) -> &Tensor {
        self.inner.weight()
    }

    /// The bias, `(fan_out,)`.
    pub fn bias(&self) -> Option<&Tensor> {
        self.inner.bias()
    }

    /// The same layer with its parameters held constant (gradients flow to the input only).
    pub fn detached(&self) -> Self {
        Self::new(self.weight().detach(), self.bias().map(|b| b.detach()))
    }
}

impl Module for Linear {
    /// `x wᵀ + b` for `x` of shape `(.., fan_in)`.
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let path = kernel_path().map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        if path == KernelPath::Native {
            return self.inner.forward(x);
        }
        let dims = x.dims().to_vec();
        let Some((&fan_in, lead)) = dims.split_last() else {
            return self.inner.forward(x);
        };
        let x2 = x.reshape((lead.iter().product::<usize>(), fan_in))?;
        let y = super::matmul(&x2, &self.weight().t()?)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let mut out = lead.to_vec();
        out.push(y.dim(1)?);
        let y = y.reshape(out)?;
        match self.bias() {
            Some(b) => y.broadcast_add(b),
            None => Ok(y),
        }
    }
}
