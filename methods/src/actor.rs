//! The actor-mean network of a PPO policy. Each architecture (plain MLP, Local SN,
//! Liu-Lipschitz, LipsNet) implements [`ActorNet`] in its own file, and
//! [`crate::Architecture::build`] is the registry that makes one; the trainer sees only
//! [`ActorMean`].

use crate::frozen::FrozenActor;
use candle_core::{Result, Tensor};
use std::any::Any;

/// What the trainer, checkpoints and export need of an architecture.
pub trait ActorNet: Send + Sync + Any {
    /// The action mean, `(B, act_dim)`. `train` marks a forward of the PPO update (Local SN
    /// advances its power iteration only then, as PyTorch in train mode).
    fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor>;

    /// The architecture's own loss term (already weighted), added once per minibatch.
    fn aux_loss(&self, _x: &Tensor) -> Result<Option<Tensor>> {
        Ok(None)
    }

    /// Name of the aux loss term in the metrics.
    fn aux_loss_name(&self) -> &'static str {
        "aux_loss"
    }

    /// Scalars worth logging each iteration.
    fn stats(&self, _x: &Tensor) -> Result<Vec<(String, f64)>> {
        Ok(Vec::new())
    }

    /// Non-trainable state a checkpoint must carry.
    fn buffers(&self) -> Vec<(&'static str, Vec<f32>)> {
        Vec::new()
    }

    /// Restore [`ActorNet::buffers`]; `get(name)` returns the saved values.
    fn set_buffers(&self, _get: &dyn Fn(&str) -> Option<Vec<f32>>) -> Result<()> {
        Ok(())
    }

    /// The network an evaluation forward computes, with its weight normalisations folded in
    /// (`workbench export`).
    fn frozen(&self) -> Result<FrozenActor>;
}

/// An actor mean (or a critic) of any architecture.
pub struct ActorMean(Box<dyn ActorNet>);

impl ActorMean {
    pub fn of(net: impl ActorNet) -> Self {
        Self(Box::new(net))
    }

    /// The network as its own type, if it is one (`critic.downcast_ref::<LocalSn>()`).
    pub fn downcast_ref<T: ActorNet>(&self) -> Option<&T> {
        (self.0.as_ref() as &dyn Any).downcast_ref()
    }

    pub fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        self.0.forward(x, train)
    }

    pub fn aux_loss(&self, x: &Tensor) -> Result<Option<Tensor>> {
        self.0.aux_loss(x)
    }

    pub fn aux_loss_name(&self) -> &'static str {
        self.0.aux_loss_name()
    }

    pub fn stats(&self, x: &Tensor) -> Result<Vec<(String, f64)>> {
        self.0.stats(x)
    }

    pub fn buffers(&self) -> Vec<(&'static str, Vec<f32>)> {
        self.0.buffers()
    }

    pub fn set_buffers(&self, get: &dyn Fn(&str) -> Option<Vec<f32>>) -> Result<()> {
        self.0.set_buffers(get)
    }

    pub fn frozen(&self) -> Result<FrozenActor> {
        self.0.frozen()
    }
}
