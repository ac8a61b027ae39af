//! `workbench perf`: how close the training loop comes to the raw physics rate.
//!
//! Both figures come from one process: the PPO loop (rollout + update, SB3 defaults) in env
//! steps per second, and bare `mj_step` calls of the same model with the same substeps, the
//! same number of envs and the same thread pool, also in env steps per second.

use crate::ppo::{PpoConfig, Trainer};
use anyhow::{Result, bail};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub struct PerfReport {
    pub task: String,
    pub n_envs: usize,
    pub threads: usize,
    pub substeps: usize,
    /// Environment steps per second of the whole PPO loop (rollout and update).
    pub train_env_steps_per_s: f64,
    /// Rollout alone (policy inference and env stepping), env steps per second.
    pub rollout_env_steps_per_s: f64,
    /// Bare `mj_step` of the same model, in env steps per second (substeps per env step).
    pub raw_physics_env_steps_per_s: f64,
    /// train / raw.
    pub ratio: f64,
    pub iterations: usize,
}

pub fn run(task: &tasks::TaskParams, cfg: PpoConfig, iterations: usize) -> Result<PerfReport> {
    let mut trainer = Trainer::new(task, cfg.clone(), methods::Method::vanilla(), 0)?;
    let spec = trainer.env.spec().clone();
    if spec.substeps == 0 {
        bail!("task '{}' is analytic (no MuJoCo physics to compare with); pick a MuJoCo task", task.name);
    }
    trainer.iterate()?; // warm up allocations and caches
    // The raw measurement replays exactly the controls the policy applied, from the same
    // starting states, so both figures simulate comparable contact situations.
    let start_states: Vec<_> = trainer.env.tasks().iter().map(|t| t.physics().expect("MuJoCo task").clone()).collect();
    let (mut train_time, mut rollout_time) = (0.0, 0.0);
    let mut controls: Vec<f32> = Vec::new();
    for _ in 0..iterations {
        let t0 = Instant::now();
        let ro = trainer.collect_rollout()?;
        let t1 = Instant::now();
        trainer.update(&ro)?;
        rollout_time += (t1 - t0).as_secs_f64();
        train_time += t0.elapsed().as_secs_f64();
        controls.extend_from_slice(&ro.actions);
    }
    for row in controls.chunks_mut(spec.act_dim()) {
        spec.action.clip(row);
    }
    let steps = controls.len() / spec.act_dim();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(cfg.n_envs);
    let raw = raw_physics_rate(start_states, &controls, spec.act_dim(), spec.substeps, threads)?;
    let train = steps as f64 / train_time;
    Ok(PerfReport {
        task: task.name.clone(),
        n_envs: cfg.n_envs,
        threads,
        substeps: spec.substeps,
        train_env_steps_per_s: train,
        rollout_env_steps_per_s: steps as f64 / rollout_time,
        raw_physics_env_steps_per_s: raw,
        ratio: train / raw,
        iterations,
    })
}

/// `substeps` bare `mj_step` calls per env step on each env's data, driven by the recorded
/// controls (time-major `[step, env, act]`), on `threads` threads; env steps per second.
fn raw_physics_rate(
    mut datas: Vec<tasks::mujoco_env::Physics>,
    controls: &[f32],
    act_dim: usize,
    substeps: usize,
    threads: usize,
) -> Result<f64> {
    let n_envs = datas.len();
    let steps_per_env = controls.len() / act_dim / n_envs;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build()?;
    let t0 = Instant::now();
    pool.install(|| {
        datas.par_iter_mut().enumerate().for_each(|(e, d)| {
            for t in 0..steps_per_env {
                let row = &controls[(t * n_envs + e) * act_dim..][..act_dim];
                for (c, u) in d.ctrl_mut().iter_mut().zip(row) {
                    *c = *u as f64;
                }
                for _ in 0..substeps {
                    d.step();
                }
            }
        })
    });
    Ok((steps_per_env * n_envs) as f64 / t0.elapsed().as_secs_f64())
}

/// Seconds per PPO update (n_epochs passes over one rollout) of one method.
#[derive(Debug, Serialize)]
pub struct UpdateCost {
    pub method: String,
    pub seconds_per_update: f64,
    /// Relative to the first method measured (vanilla).
    pub relative: f64,
}

/// Time `repeats` updates of each preset on the same task, after one warm-up update each.
pub fn update_costs(
    task: &tasks::TaskParams,
    cfg: PpoConfig,
    presets: &[&str],
    repeats: usize,
) -> Result<Vec<UpdateCost>> {
    let mut out: Vec<UpdateCost> = Vec::new();
    for name in presets {
        let (method, _) = methods::Method::new(name, methods::MethodParams::default()).map_err(anyhow::Error::msg)?;
        let mut trainer = Trainer::new(task, cfg.clone(), method, 0)?;
        let ro = trainer.collect_rollout()?;
        trainer.update(&ro)?;
        let t0 = Instant::now();
        for _ in 0..repeats {
            trainer.update(&ro)?;
        }
        let s = t0.elapsed().as_secs_f64() / repeats as f64;
        let base = out.first().map_or(s, |b| b.seconds_per_update);
        out.push(UpdateCost { method: name.to_string(), seconds_per_update: s, relative: s / base });
    }
    Ok(out)
}
