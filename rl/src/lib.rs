//! PPO for the workbench, in rsl_rl's split: the hyperparameters ([`ppo_config`]), the policy
//! and its normalisers ([`policy`], [`obs_norm`]), and the runner with its rollout, losses,
//! minibatches and checkpoints ([`ppo`]). It knows tasks and methods, and nothing of run
//! directories, sweeps or reports, which build on it in `experiments`.

pub mod digest;
pub mod obs_norm;
pub mod policy;
pub mod ppo;
pub mod ppo_config;
pub mod seeds;

pub use policy::Policy;
pub use ppo::Trainer;
pub use ppo_config::PpoConfig;
