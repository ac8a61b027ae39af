//! An actor mean as evaluation runs it, in plain numbers: what `workbench export` writes out.
//!
//! Every normalisation that is a function of the weights alone is folded into them, which is
//! exact because an evaluation forward (`train = false`) never changes it: Local SN's
//! δ·W/σ with the stored power-iteration vectors, Liu-Lipschitz's row scaling
//! min(1, softplus(c)/absrowsum). What stays a function of the input is LipsNet's
//! K(x)·f(x)/(‖J_f(x)‖_F + ε), so its frozen form keeps f, K and ε apart.

use crate::activation::Activation;
use crate::linear::Linear;
use candle_core::{DType, Result, Tensor};

/// One affine layer y = x·Wᵀ + b, W row-major (out, in).
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    pub out_dim: usize,
    pub in_dim: usize,
}

impl Dense {
    /// `layer`, or its bias with `weight` in place of its own (a normalised weight).
    pub(crate) fn of(layer: &Linear, weight: Option<&Tensor>) -> Result<Self> {
        let w = weight.unwrap_or(layer.weight.as_tensor());
        let (out_dim, in_dim) = w.dims2()?;
        let host = |t: &Tensor| t.to_dtype(DType::F32)?.flatten_all()?.to_vec1::<f32>();
        Ok(Self { weight: host(w)?, bias: host(layer.bias.as_tensor())?, out_dim, in_dim })
    }
}

/// Hidden layers, each followed by `activation`, then a linear output layer.
#[derive(Debug, Clone, PartialEq)]
pub struct FrozenMlp {
    pub hidden: Vec<Dense>,
    pub activation: Activation,
    pub output: Dense,
}

impl FrozenMlp {
    pub(crate) fn of(hidden: &[Linear], activation: Activation, output: &Linear) -> Result<Self> {
        Ok(Self {
            hidden: hidden.iter().map(|l| Dense::of(l, None)).collect::<Result<_>>()?,
            activation,
            output: Dense::of(output, None)?,
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum FrozenActor {
    /// The plain MLP, Local SN and Liu-Lipschitz (their normalised weights).
    Mlp(FrozenMlp),
    /// LipsNet-L: a(x) = K(h)·f(h)/(sqrt(‖J_f(h)‖²_F + `norm_tiny`) + `eps`), K = softplus of
    /// its MLP, h = the extractor's latent (`extractor` empty: h = x).
    LipsNet {
        extractor: Vec<Dense>,
        extractor_activation: Activation,
        f: FrozenMlp,
        k: FrozenMlp,
        eps: f64,
        norm_tiny: f64,
    },
}
