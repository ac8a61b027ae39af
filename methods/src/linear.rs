//! One affine layer, the building block of every network here (and what a frozen copy reads).

use crate::{Activation, ParamStore, Rng, init};
use candle_core::{Result, Tensor, Var};

/// One affine layer `y = x Wᵀ + b`, `W: (out, in)` as in PyTorch.
#[derive(Clone)]
pub struct Linear {
    pub weight: Var,
    pub bias: Var,
}

impl Linear {
    /// Orthogonal weight with `gain`, zero bias (SB3's `ortho_init`).
    pub fn orthogonal(
        ps: &mut ParamStore,
        name: &str,
        inp: usize,
        out: usize,
        gain: f64,
        rng: &mut Rng,
    ) -> Result<Self> {
        let weight = ps.add(format!("{name}.weight"), init::orthogonal(out, inp, gain, rng), &[out, inp])?;
        let bias = ps.add(format!("{name}.bias"), vec![0.0; out], &[out])?;
        Ok(Self { weight, bias })
    }

    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        self.forward_with(x, self.weight.as_tensor())
    }

    /// The layer with a substituted weight (normalised variants reuse the bias and shapes).
    pub fn forward_with(&self, x: &Tensor, weight: &Tensor) -> Result<Tensor> {
        crate::dense::dense(x, weight, self.bias.as_tensor(), None)
    }

    /// `activation(self.forward(x))` as one fused op.
    pub fn forward_act(&self, x: &Tensor, activation: Activation) -> Result<Tensor> {
        crate::dense::dense(x, self.weight.as_tensor(), self.bias.as_tensor(), Some(activation))
    }

    pub fn in_dim(&self) -> usize {
        self.weight.dims()[1]
    }

    pub fn out_dim(&self) -> usize {
        self.weight.dims()[0]
    }
}
