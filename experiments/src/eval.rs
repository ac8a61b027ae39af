//! Deterministic evaluation: K episodes with the policy mean (clipped to the action bounds),
//! on seeds disjoint from training, measuring cumulative return and Sm in both conventions
//! (the paper's scale as `sm_mean`, the CAPS code's as `sm_caps_mean`; see [`smoothness`]).

use crate::policy::Policy;
use crate::seeds;
use crate::smoothness::{Convention, Trajectory};
use anyhow::Result;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tasks::{Task, TaskParams};

/// One evaluation episode.
#[derive(Debug, Clone)]
pub struct Episode {
    pub seed: u64,
    pub ret: f64,
    /// Applied actions in the environment's units (the policy mean clipped to the action
    /// bounds), one row per step: the paper convention's signal.
    pub actions: Trajectory,
    pub rewards: Vec<f64>,
    /// Geom poses after each step (only when recorded, and only for MuJoCo tasks).
    pub frames: Vec<tasks::mujoco_env::GeomPoses>,
    /// The task's own figures of the episode (`Task::episode_metrics`), read at its end.
    pub metrics: Vec<(&'static str, f64)>,
}

/// The figures of an evaluation; the JSON keys are part of the CLI contract.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EvalSummary {
    pub task: String,
    pub episodes: usize,
    #[serde(deserialize_with = "f64_or_nan")]
    pub return_mean: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub return_std: f64,
    /// Sm on the seed paper's scale ([`Convention::Paper`]): mean and sd over episodes.
    #[serde(deserialize_with = "f64_or_nan")]
    pub sm_mean: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub sm_std: f64,
    /// Episodes that enter `sm_mean` (every episode of at least 2 steps, at its own length).
    pub sm_episodes: usize,
    /// Sm on the CAPS code's scale ([`Convention::Caps`]).
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub sm_caps_mean: f64,
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub sm_caps_std: f64,
    /// Episodes at least the median length, which enter `sm_caps_mean` (truncated to it).
    #[serde(default)]
    pub sm_caps_episodes: usize,
    pub median_length: usize,
    pub returns: Vec<f64>,
    pub lengths: Vec<usize>,
    /// Share of the applied action entries that sit on a bound, i.e. where the clip cut the
    /// policy mean: near 1 is bang-bang control (NaN in summaries written before it existed).
    #[serde(default = "nan", deserialize_with = "f64_or_nan")]
    pub saturation: f64,
    /// Means over episodes of the task's own figures (velocity: `vx_error`, `fall`, ...);
    /// NaN episode values (nothing to measure) are left out of a mean, and a figure no episode
    /// measured is left out.
    #[serde(default)]
    pub task_metrics: std::collections::BTreeMap<String, f64>,
}

fn nan() -> f64 {
    f64::NAN
}

/// JSON has no NaN: serde_json writes it as `null`, read back here as NaN.
fn f64_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl EvalSummary {
    /// Sm mean and sd in `convention`.
    pub fn sm(&self, convention: Convention) -> (f64, f64) {
        match convention {
            Convention::Paper => (self.sm_mean, self.sm_std),
            Convention::Caps => (self.sm_caps_mean, self.sm_caps_std),
        }
    }
}

/// Mean and population standard deviation (numpy's default).
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / x.len() as f64;
    (m, (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt())
}

/// Run `episodes` deterministic episodes of `task_name` for the run seeded `seed`. The envs of
/// one batch step in lockstep so the policy runs batched and the physics in parallel.
pub fn run_episodes(policy: &Policy, task: &TaskParams, seed: u64, episodes: usize) -> Result<Vec<Episode>> {
    run_episodes_recorded(policy, task, seed, episodes, false)
}

/// [`run_episodes`], keeping the geom poses of every step when `record_frames` (for viewers).
pub fn run_episodes_recorded(
    policy: &Policy,
    task: &TaskParams,
    seed: u64,
    episodes: usize,
    record_frames: bool,
) -> Result<Vec<Episode>> {
    let episode_seeds: Vec<u64> = (0..episodes).map(|k| seeds::eval_episode_seed(seed, k)).collect();
    run_seeded(policy, task, &episode_seeds, record_frames)
}

/// One deterministic episode per seed, in order.
pub fn run_seeded(
    policy: &Policy,
    task: &TaskParams,
    episode_seeds: &[u64],
    record_frames: bool,
) -> Result<Vec<Episode>> {
    let threads = tasks::vec_env::cores();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let episodes = episode_seeds.len();
    let batch = 16.min(episodes.max(1));
    let mut out = Vec::with_capacity(episodes);
    for start in (0..episodes).step_by(batch) {
        let ids: Vec<usize> = (start..(start + batch).min(episodes)).collect();
        let mut tasks: Vec<Box<dyn Task>> = ids.iter().map(|_| tasks::make_with(task)).collect::<Result<_, _>>()?;
        let spec = tasks[0].spec().clone();
        let (d, a) = (spec.obs_dim(), spec.act_dim());
        let mut obs = vec![0f32; ids.len() * d];
        let mut eps: Vec<Episode> = ids
            .iter()
            .zip(tasks.iter_mut().zip(obs.chunks_mut(d)))
            .map(|(&k, (t, o))| {
                let s = episode_seeds[k];
                t.reset(Some(s), o);
                Episode {
                    seed: s,
                    ret: 0.0,
                    actions: Vec::new(),
                    rewards: Vec::new(),
                    frames: Vec::new(),
                    metrics: Vec::new(),
                }
            })
            .collect();
        let mut alive = vec![true; ids.len()];
        while alive.iter().any(|x| *x) {
            let mean = policy.act_mean(&obs)?;
            let mut actions = mean;
            for row in actions.chunks_mut(a) {
                spec.action.clip(row);
            }
            pool.install(|| {
                tasks
                    .par_iter_mut()
                    .zip(obs.par_chunks_mut(d))
                    .zip(actions.par_chunks(a))
                    .zip(eps.par_iter_mut())
                    .zip(alive.par_iter_mut())
                    .filter(|(_, live)| **live)
                    .for_each(|((((t, o), act), ep), live)| {
                        let r = t.step(act, o);
                        ep.ret += r.reward;
                        ep.rewards.push(r.reward);
                        // What the actuators got: after the task's action filter, if it has one.
                        let applied = t.applied_action().unwrap_or(act);
                        ep.actions.push(applied.iter().map(|v| *v as f64).collect());
                        if let Some(data) = t.physics().filter(|_| record_frames) {
                            ep.frames.push(tasks::mujoco_env::geom_poses(data));
                        }
                        if r.done() {
                            ep.metrics = t.episode_metrics();
                        }
                        *live = !r.done();
                    })
            });
        }
        out.extend(eps);
    }
    Ok(out)
}

/// Summarise episodes: return over all of them, Sm in both conventions (`action` gives the
/// bounds the caps convention rescales by).
pub fn summarize(task: &str, episodes: &[Episode], action: &tasks::BoxSpace) -> EvalSummary {
    let returns: Vec<f64> = episodes.iter().map(|e| e.ret).collect();
    let lengths: Vec<usize> = episodes.iter().map(|e| e.actions.len()).collect();
    let paper: Vec<Trajectory> = episodes.iter().map(|e| e.actions.clone()).collect();
    let unit: Vec<Trajectory> =
        episodes.iter().map(|e| convention_actions(&e.actions, action, Convention::Caps)).collect();
    let (sm, median_length) = Convention::Paper.episode_smoothness(&paper);
    let (sm_caps, _) = Convention::Caps.episode_smoothness(&unit);
    let (return_mean, return_std) = mean_std(&returns);
    let (sm_mean, sm_std) = mean_std(&sm);
    let (sm_caps_mean, sm_caps_std) = mean_std(&sm_caps);
    let (mut at_bound, mut entries) = (0usize, 0usize);
    for row in episodes.iter().flat_map(|e| &e.actions) {
        entries += row.len();
        at_bound += row
            .iter()
            .zip(action.low.iter().zip(&action.high))
            .filter(|(a, (lo, hi))| **a == **lo as f64 || **a == **hi as f64)
            .count();
    }
    let mut task_metrics = std::collections::BTreeMap::new();
    for (name, _) in episodes.first().map(|e| e.metrics.clone()).unwrap_or_default() {
        let values: Vec<f64> = episodes
            .iter()
            .filter_map(|e| e.metrics.iter().find(|(n, _)| *n == name).map(|(_, v)| *v))
            .filter(|v| !v.is_nan())
            .collect();
        if !values.is_empty() {
            task_metrics.insert(name.to_string(), mean_std(&values).0);
        }
    }
    EvalSummary {
        task: task.to_string(),
        episodes: episodes.len(),
        return_mean,
        return_std,
        sm_mean,
        sm_std,
        sm_episodes: sm.len(),
        sm_caps_mean,
        sm_caps_std,
        sm_caps_episodes: sm_caps.len(),
        median_length,
        returns,
        lengths,
        saturation: at_bound as f64 / entries as f64,
        task_metrics,
    }
}

/// An episode's env-unit actions in `convention`'s units.
pub fn convention_actions(actions: &Trajectory, action: &tasks::BoxSpace, convention: Convention) -> Trajectory {
    actions.iter().map(|row| convention.signal(row, &action.low, &action.high)).collect()
}

pub fn evaluate(policy: &Policy, task: &TaskParams, seed: u64, episodes: usize) -> Result<EvalSummary> {
    let action = tasks::make_with(task)?.spec().action.clone();
    Ok(summarize(&task.name, &run_episodes(policy, task, seed, episodes)?, &action))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_counts_the_action_entries_on_a_bound() {
        let action = tasks::BoxSpace::new(vec![-1.0, 0.0], vec![1.0, 2.0]);
        let episode = |actions: Trajectory| Episode {
            seed: 0,
            ret: 0.0,
            rewards: vec![0.0; actions.len()],
            actions,
            frames: Vec::new(),
            metrics: Vec::new(),
        };
        // 8 entries, 3 on a bound (1.0 and −1.0 of the first dimension, 2.0 of the second);
        // 0.0 is the first dimension's centre, not a bound.
        let episodes =
            [episode(vec![vec![1.0, 0.5], vec![0.0, 2.0]]), episode(vec![vec![-1.0, 1.0], vec![0.3, 1.999]])];
        let s = summarize("t", &episodes, &action);
        assert_eq!(s.saturation, 3.0 / 8.0);
    }
}
