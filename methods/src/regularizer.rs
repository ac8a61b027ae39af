//! What a regulariser sees of one PPO minibatch, and the one call the trainer makes: each
//! regulariser (CAPS, L2C2) implements [`LossTerms`] in its own file, and
//! [`crate::Regularizer::loss_terms`] is the registry that picks it.

use crate::{MethodParams, Rng};
use candle_core::{Result, Tensor};

/// One minibatch as a regulariser needs it.
pub struct Minibatch<'a> {
    /// The actor mean μ(x) (a training forward: Local SN advances its power iteration).
    pub mean: &'a dyn Fn(&Tensor) -> Result<Tensor>,
    /// The critic V(x) of the policy's observation (a privileged critic, which does not see it,
    /// gives the minibatch's own values back).
    pub value: &'a dyn Fn(&Tensor) -> Result<Tensor>,
    /// Observations (B, n_obs), their successors (B, n_obs), and 1 where the step did not end
    /// an episode (B,).
    pub obs: &'a Tensor,
    pub next_obs: &'a Tensor,
    pub not_done: &'a Tensor,
    /// μ(obs) (B, n_act) and V (B,) from the PPO loss's own forward, shared.
    pub mean_obs: &'a Tensor,
    pub values: &'a Tensor,
    /// The policy's log std (n_act), detached.
    pub log_std: &'a Tensor,
    pub params: &'a MethodParams,
}

/// A regulariser: its weighted loss terms, named as they are logged, for one minibatch.
pub trait LossTerms: Sync {
    fn loss_terms(&self, batch: &Minibatch, rng: &mut Rng) -> Result<Vec<(&'static str, Tensor)>>;
}
