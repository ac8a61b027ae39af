//! What a regulariser sees of one PPO minibatch, and the one call the trainer makes. A
//! regulariser implements [`LossTerms`] in its own file: a shipped one on its hyperparameters'
//! type (`CapsConfig`), which `MethodParams` holds and `method::BUILT_IN` lists in one line; one
//! from outside the crate (a plug-in, a test's own) is `Regularizer::register`ed at run time,
//! with its settings in its own value. Either is then a method by name (`mlp+NAME`).
//!
//! This module names no regulariser, so that each regulariser's file depends on it alone.

use crate::Rng;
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
}

/// A regulariser with its settings: its weighted loss terms, named as they are logged, for one
/// minibatch.
pub trait LossTerms: Sync {
    /// Its name in method names (`mlp+NAME`); a shipped one's hyperparameters are `[params.NAME]`.
    fn name(&self) -> &'static str;

    fn loss_terms(&self, batch: &Minibatch, rng: &mut Rng) -> Result<Vec<(&'static str, Tensor)>>;

    /// Errors in its settings, and warnings for settings that make it a no-op.
    fn check(&self) -> std::result::Result<Vec<String>, String> {
        Ok(Vec::new())
    }
}
