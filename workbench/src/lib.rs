//! The workbench library as tests and notebooks see it: `experiments` (run directories,
//! evaluation and Sm, sweeps, reports, deploy, export, perf) with the learner (`rl`) at
//! `workbench::ppo`, `workbench::policy`, ... and `methods` and `tasks`, all through one
//! `:dep workbench`. The `workbench` binary (main.rs) is the CLI over it.

pub use experiments::*;
