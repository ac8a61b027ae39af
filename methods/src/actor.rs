//! The actor-mean network of a PPO policy: one of the architectures, behind one small enum so
//! the trainer treats them alike.

use crate::Mlp;
use candle_core::{Result, Tensor};

pub enum ActorMean {
    Mlp(Mlp),
}

impl ActorMean {
    /// The action mean, `(B, act_dim)`. `train` marks a forward of the PPO update (some
    /// architectures keep state that only training forwards advance).
    pub fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        let _ = train;
        match self {
            ActorMean::Mlp(m) => m.forward(x),
        }
    }

    /// The architecture's own loss term (already weighted), added once per minibatch.
    pub fn aux_loss(&self, _x: &Tensor) -> Result<Option<Tensor>> {
        match self {
            ActorMean::Mlp(_) => Ok(None),
        }
    }

    /// Scalars worth logging each iteration.
    pub fn stats(&self, _x: &Tensor) -> Result<Vec<(&'static str, f64)>> {
        match self {
            ActorMean::Mlp(_) => Ok(Vec::new()),
        }
    }
}
