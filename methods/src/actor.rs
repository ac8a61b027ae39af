//! The actor-mean network of a PPO policy: one of the architectures, behind one small enum so
//! the trainer treats them alike.

use crate::lipsnet::LipsNet;
use crate::liu_lipschitz::LiuLipschitz;
use crate::local_sn::LocalSn;
use crate::method::{Architecture, MethodParams};
use crate::{Mlp, ParamStore, Rng};
use candle_core::{Result, Tensor};

pub enum ActorMean {
    Mlp(Mlp),
    LocalSn(LocalSn),
    LiuLipschitz(LiuLipschitz),
    LipsNet(LipsNet),
}

impl ActorMean {
    /// Build `arch` with its parameters registered under `name`. The plain MLP's output layer
    /// starts at gain 0.01 (SB3's policy head).
    pub fn new(
        ps: &mut ParamStore,
        name: &str,
        (in_dim, out_dim): (usize, usize),
        arch: Architecture,
        params: &MethodParams,
        rng: &mut Rng,
    ) -> Result<Self> {
        Ok(match arch {
            Architecture::Mlp => {
                let c = &params.mlp;
                Self::Mlp(Mlp::new(ps, name, (in_dim, &c.hidden, out_dim), c.activation, 0.01, rng)?)
            }
            Architecture::LocalSn => Self::LocalSn(LocalSn::new(ps, name, in_dim, out_dim, &params.local_sn, rng)?),
            Architecture::LiuLipschitz => {
                Self::LiuLipschitz(LiuLipschitz::new(ps, name, in_dim, out_dim, &params.liu_lipschitz, rng)?)
            }
            Architecture::Lipsnet => Self::LipsNet(LipsNet::new(ps, name, in_dim, out_dim, &params.lipsnet, rng)?),
        })
    }

    /// The action mean, `(B, act_dim)`. `train` marks a forward of the PPO update (Local SN
    /// advances its power iteration only then, as PyTorch in train mode).
    pub fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        match self {
            Self::Mlp(m) => m.forward(x),
            Self::LocalSn(m) => m.forward(x, train),
            Self::LiuLipschitz(m) => m.forward(x, train),
            Self::LipsNet(m) => m.forward(x, train),
        }
    }

    /// The architecture's own loss term (already weighted), added once per minibatch:
    /// LipsNet's λ·mean K², Liu-Lipschitz's λ·Π softplus(c).
    pub fn aux_loss(&self, x: &Tensor) -> Result<Option<Tensor>> {
        match self {
            Self::Mlp(_) => Ok(None),
            Self::LocalSn(m) => m.aux_loss(x),
            Self::LiuLipschitz(m) => m.aux_loss(x),
            Self::LipsNet(m) => m.aux_loss(x),
        }
    }

    /// Name of the aux loss term in the metrics.
    pub fn aux_loss_name(&self) -> &'static str {
        match self {
            Self::LiuLipschitz(_) => "liu_lipschitz_loss",
            Self::LipsNet(_) => "lipsnet_k_loss",
            _ => "aux_loss",
        }
    }

    /// Scalars worth logging each iteration (mean K, SN σ, the Lipschitz bound and the
    /// fraction of rows it clips per layer).
    pub fn stats(&self, x: &Tensor) -> Result<Vec<(String, f64)>> {
        let owned = |v: Vec<(&'static str, f64)>| v.into_iter().map(|(n, x)| (n.to_string(), x)).collect();
        match self {
            Self::Mlp(_) => Ok(Vec::new()),
            Self::LocalSn(m) => m.stats(x).map(owned),
            Self::LiuLipschitz(m) => m.stats(x),
            Self::LipsNet(m) => m.stats(x).map(owned),
        }
    }

    /// Non-trainable state a checkpoint must carry (Local SN's power-iteration vectors).
    pub fn buffers(&self) -> Vec<(&'static str, Vec<f32>)> {
        match self {
            Self::LocalSn(m) => {
                let (u, v) = m.power_state();
                vec![("sn_u", u), ("sn_v", v)]
            }
            _ => Vec::new(),
        }
    }

    /// Restore [`ActorMean::buffers`]; `get(name)` returns the saved values.
    pub fn set_buffers(&self, get: &dyn Fn(&str) -> Option<Vec<f32>>) -> Result<()> {
        if let Self::LocalSn(m) = self {
            let missing = |n: &str| candle_core::Error::Msg(format!("checkpoint lacks the Local SN buffer '{n}'"));
            m.set_power_state(
                get("sn_u").ok_or_else(|| missing("sn_u"))?,
                get("sn_v").ok_or_else(|| missing("sn_v"))?,
            )?;
        }
        Ok(())
    }
}
