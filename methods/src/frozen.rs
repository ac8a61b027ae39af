//! An actor mean as evaluation runs it, in plain numbers: what `workbench export` writes out.
//!
//! Every normalisation that is a function of the weights alone is folded into them, which is
//! exact because an evaluation forward (`train = false`) never changes it: Local SN's
//! δ·W/σ with the stored power-iteration vectors, Liu-Lipschitz's row scaling
//! min(1, softplus(c)/absrowsum). What stays a function of the input is LipsNet's
//! K(x)·f(x)/(‖J_f(x)‖_F + ε), so its frozen form keeps f, K and ε apart.

use crate::activation::Activation;
use crate::actor::ActorMean;
use crate::mlp::Linear;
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

impl ActorMean {
    /// The network an evaluation forward computes, with its weight normalisations folded in.
    pub fn frozen(&self) -> Result<FrozenActor> {
        Ok(match self {
            Self::Mlp(m) => FrozenActor::Mlp(FrozenMlp::of(&m.hidden, m.activation, &m.output)?),
            Self::LocalSn(m) => {
                let mlp = m.mlp();
                let mut frozen = FrozenMlp::of(&mlp.hidden, mlp.activation, &mlp.output)?;
                frozen.output = Dense::of(&mlp.output, Some(&m.normalized_output_weight()?))?;
                FrozenActor::Mlp(frozen)
            }
            Self::LiuLipschitz(m) => {
                let mlp = m.mlp();
                let weights = m.normalized_weights()?;
                let (out_w, hidden_w) = weights.split_last().expect("the output layer has a weight");
                FrozenActor::Mlp(FrozenMlp {
                    hidden: mlp
                        .hidden
                        .iter()
                        .zip(hidden_w)
                        .map(|(l, w)| Dense::of(l, Some(w)))
                        .collect::<Result<_>>()?,
                    activation: mlp.activation,
                    output: Dense::of(&mlp.output, Some(out_w))?,
                })
            }
            Self::LipsNet(m) => m.frozen()?,
        })
    }
}
