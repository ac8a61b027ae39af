//! What a regulariser sees of one PPO minibatch, and the one call the trainer makes: each
//! regulariser (CAPS, L2C2) implements [`LossTerms`] in its own file and has one line in
//! [`BUILT_IN`]; one from outside the crate (a plug-in, a test's own) is [`register`]ed at run
//! time. Either is then a method by name (`mlp+NAME`, `lipsnet+NAME`).

use crate::{MethodParams, Rng};
use candle_core::{Result, Tensor};
use std::sync::RwLock;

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
    /// Its name in method names (`mlp+NAME`); its hyperparameters, if any, are `[params.NAME]`.
    fn name(&self) -> &'static str;

    fn loss_terms(&self, batch: &Minibatch, rng: &mut Rng) -> Result<Vec<(&'static str, Tensor)>>;

    /// Errors in its hyperparameters, and warnings for settings that make it a no-op.
    fn check(&self, _params: &MethodParams) -> std::result::Result<Vec<String>, String> {
        Ok(Vec::new())
    }
}

/// The regularisers that ship, in the order `workbench methods` lists them: a new one is its
/// file and a line here.
pub const BUILT_IN: &[&dyn LossTerms] = &[&crate::caps::Caps, &crate::l2c2::L2c2];

static REGISTERED: RwLock<Vec<&'static dyn LossTerms>> = RwLock::new(Vec::new());

/// Add a regulariser at run time; from then on it is a method by its name, as a built-in one.
/// A name that is taken (`none` included) is refused. Its settings live in its own value:
/// `[params]` has a table only for each built-in one.
pub fn register(terms: &'static dyn LossTerms) -> std::result::Result<(), String> {
    let name = terms.name();
    if name == "none" || find(name).is_some() {
        return Err(format!("a regulariser named '{name}' exists already"));
    }
    REGISTERED.write().unwrap_or_else(|e| e.into_inner()).push(terms);
    Ok(())
}

/// The regularisers registered at run time, in their order of registration.
pub fn registered() -> Vec<&'static dyn LossTerms> {
    REGISTERED.read().unwrap_or_else(|e| e.into_inner()).clone()
}

/// The built-in or registered regulariser of this name.
pub fn find(name: &str) -> Option<&'static dyn LossTerms> {
    BUILT_IN.iter().copied().chain(registered()).find(|t| t.name() == name)
}
