//! What the workbench does with the learner (`rl`): run directories and configs, evaluation
//! of return and smoothness (Sm), sweeps and their grid, reports, plots and Pareto fronts,
//! deployment on held-out dynamics, ONNX export and `perf`: everything the `workbench` CLI
//! calls, which is a thin layer over this crate.

pub mod bench;
pub mod config;
pub mod csvio;
pub mod deploy;
pub mod display;
pub mod eval;
pub mod export;
pub mod files;
#[cfg(feature = "rerun")]
pub mod inspect;
pub mod manifest;
pub mod paper;
pub mod pareto;
pub mod perf;
pub mod plots;
pub mod publish;
pub mod report;
pub mod run;
pub mod smoothness;

// The learner, at the paths the rest of the workbench (and its notebooks) name it by.
pub use rl::{digest, obs_norm, policy, ppo, ppo_config, seeds};

pub use config::TrainConfig;
pub use eval::EvalSummary;
pub use policy::Policy;
pub use ppo::{PpoConfig, Trainer};

// The crates a notebook needs, reachable through its one `:dep workbench`.
pub use methods;
pub use tasks;
