//! `workbench deploy`: a trained robot policy on **held-out dynamics**, our stand-in for the
//! seed paper's hardware runs. The question is the paper's: does the smoothness survive
//! conditions the policy never trained on?
//!
//! Each episode is one trajectory (the Go1's: 6 s, the paper's real-robot runs; the hand's: one
//! 10 s episode), Sm taken over the whole trajectory as the paper does, under every
//! perturbation of `[deploy]` at once:
//! - actuator latency of 1–2 policy steps (episodes take the values in turn);
//! - a linear motor torque–speed curve (the Go1's motors);
//! - sensor noise at twice the training levels;
//! - contact friction (the Go1's floor, the hand's cube) and body masses beyond the training
//!   ranges;
//! - one horizontal push per episode (of the Go1's trunk, of the hand's cube).
//!
//! Each robot task opts in with its registry entry's `deploy` ([`tasks::deploy::Deployment`]),
//! which gives its `[deploy]` defaults and maps them onto its options. The rest of the training
//! randomisation (gain scales, action noise) stays at its training ranges, as the uncertainty
//! of a real robot. Episode seeds are disjoint from training and evaluation
//! ([`seeds::deploy_episode_seed`]), so `deploy` never replays `eval`'s episodes.

use crate::eval::{self, Episode, EvalSummary};
use crate::policy::Policy;
use crate::seeds;
use anyhow::Result;
use serde::{Deserialize, Serialize};
use tasks::TaskParams;
use tasks::deploy::Deployment;

pub use tasks::deploy::DeployConfig;

/// The deployment of the task `trained` names, or an error saying that it has none.
pub fn deployment(trained: &TaskParams) -> Result<&'static Deployment> {
    let info = tasks::registry::info(&trained.name)?;
    info.deploy.as_ref().ok_or_else(|| {
        anyhow::anyhow!(
            "deploy needs a robot task (its actuation and randomisation are what change); '{}' has no deployment: use `eval`",
            trained.name
        )
    })
}

/// The trained task with `cfg`'s held-out dynamics at actuator latency `latency` (episode
/// length, actuation and randomisation replaced; the task's other options, e.g. command
/// ranges, kept), checked by building it.
pub fn held_out_task(trained: &TaskParams, cfg: &DeployConfig, latency: usize) -> Result<TaskParams> {
    let task = (deployment(trained)?.held_out)(trained, cfg, latency).map_err(|e| anyhow::anyhow!("deploy: {e}"))?;
    tasks::make_with(&task).map_err(|e| anyhow::anyhow!("deploy: {e}"))?;
    Ok(task)
}

/// `episodes` deployment episodes of `policy` trained on `trained` with run seed `seed`, in
/// episode order (each latency group runs batched).
pub fn run(
    policy: &Policy,
    trained: &TaskParams,
    cfg: &DeployConfig,
    seed: u64,
    episodes: usize,
    record_frames: bool,
) -> Result<(TaskParams, Vec<Episode>)> {
    cfg.validate().map_err(anyhow::Error::msg)?;
    let mut slots: Vec<Option<Episode>> = vec![None; episodes];
    let mut first_task = None;
    let [lo, hi] = cfg.latency_steps;
    for latency in lo..=hi {
        let ks: Vec<usize> = (0..episodes).filter(|k| cfg.latency(*k) == latency).collect();
        if ks.is_empty() {
            continue;
        }
        let task = held_out_task(trained, cfg, latency)?;
        let episode_seeds: Vec<u64> = ks.iter().map(|k| seeds::deploy_episode_seed(seed, *k)).collect();
        for (k, ep) in ks.iter().zip(eval::run_seeded(policy, &task, &episode_seeds, record_frames)?) {
            slots[*k] = Some(ep);
        }
        first_task.get_or_insert(task);
    }
    let task = first_task.ok_or_else(|| anyhow::anyhow!("--episodes must be at least 1"))?;
    Ok((task, slots.into_iter().map(|e| e.expect("every episode has a latency")).collect()))
}

/// A deployment and its simulation baseline. Sm on the paper's scale grows with the
/// trajectory's length (about as √N: 2.75 over 6 s against 4.66 over 20 s for one velocity
/// policy), so the gap is measured against the training dynamics over the same 6 s.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DeploySummary {
    /// On the held-out dynamics; its keys are `eval --json`'s.
    #[serde(flatten)]
    pub held_out: EvalSummary,
    /// The same seeds and length on the dynamics the policy trained on.
    pub nominal: EvalSummary,
}

/// The trained task with only the episode length changed to the deployment's.
pub fn nominal_task(trained: &TaskParams, cfg: &DeployConfig) -> Result<TaskParams> {
    (deployment(trained)?.nominal)(trained, cfg).map_err(|e| anyhow::anyhow!("deploy: {e}"))
}

/// [`run`] and its nominal baseline, summarised as `eval` summarises.
pub fn evaluate(
    policy: &Policy,
    trained: &TaskParams,
    cfg: &DeployConfig,
    seed: u64,
    episodes: usize,
) -> Result<DeploySummary> {
    let (task, eps) = run(policy, trained, cfg, seed, episodes, false)?;
    let action = tasks::make_with(&task)?.spec().action.clone();
    let nominal = nominal_task(trained, cfg)?;
    let episode_seeds: Vec<u64> = (0..episodes).map(|k| seeds::deploy_episode_seed(seed, k)).collect();
    let baseline = eval::run_seeded(policy, &nominal, &episode_seeds, false)?;
    Ok(DeploySummary {
        held_out: eval::summarize(&trained.name, &eps, &action),
        nominal: eval::summarize(&trained.name, &baseline, &action),
    })
}
