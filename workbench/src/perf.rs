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

pub fn run(task: &str, cfg: PpoConfig, iterations: usize) -> Result<PerfReport> {
    let mut trainer = Trainer::new(task, cfg.clone(), 0)?;
    let substeps = trainer.env.spec().substeps;
    if substeps == 0 {
        bail!("task '{task}' is analytic (no MuJoCo physics to compare with); pick a MuJoCo task");
    }
    trainer.iterate()?; // warm up allocations and caches
    let (mut train_time, mut rollout_time, mut steps) = (0.0, 0.0, 0usize);
    for _ in 0..iterations {
        let t0 = Instant::now();
        let ro = trainer.collect_rollout()?;
        let t1 = Instant::now();
        trainer.update(&ro)?;
        rollout_time += (t1 - t0).as_secs_f64();
        train_time += t0.elapsed().as_secs_f64();
        steps += ro.rewards.len();
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(cfg.n_envs);
    let raw = raw_physics_rate(&trainer, steps, threads)?;
    let train = steps as f64 / train_time;
    Ok(PerfReport {
        task: task.to_string(),
        n_envs: cfg.n_envs,
        threads,
        substeps,
        train_env_steps_per_s: train,
        rollout_env_steps_per_s: steps as f64 / rollout_time,
        raw_physics_env_steps_per_s: raw,
        ratio: train / raw,
        iterations,
    })
}

/// Step copies of the trainer's envs' MuJoCo data with uniform random controls (so contacts
/// look like a policy's, not a resting body's), `substeps` `mj_step` calls per env step,
/// restarting every episode length, for `steps` env steps in total.
fn raw_physics_rate(trainer: &Trainer, steps: usize, threads: usize) -> Result<f64> {
    use rand::{Rng, SeedableRng};
    let spec = trainer.env.spec();
    let (substeps, episode) = (spec.substeps, spec.max_episode_steps);
    let mut datas: Vec<_> = trainer.env.tasks().iter().map(|t| t.physics().expect("MuJoCo task").clone()).collect();
    let per_env = steps.div_ceil(datas.len());
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build()?;
    let t0 = Instant::now();
    pool.install(|| {
        datas.par_iter_mut().enumerate().for_each(|(i, d)| {
            let mut rng = methods::Rng::seed_from_u64(i as u64);
            for t in 0..per_env {
                if t % episode == 0 {
                    d.reset();
                }
                for c in d.ctrl_mut() {
                    *c = rng.random_range(-1.0..1.0);
                }
                for _ in 0..substeps {
                    d.step();
                }
            }
        })
    });
    Ok((per_env * datas.len()) as f64 / t0.elapsed().as_secs_f64())
}
