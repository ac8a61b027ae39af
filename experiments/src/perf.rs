//! `workbench perf`: how close the training loop comes to the raw physics rate, and how the
//! rollout scales with cores.
//!
//! All figures come from one process and one task configuration (the task family's PPO
//! preset, as `train` resolves it):
//! - the PPO loop (rollout + update) in env steps per second;
//! - the rollout alone on 1, 2, ... cores (policy inference and env stepping);
//! - the raw physics on 1, 2, ... cores: fresh copies of the envs, restored to the rollout's
//!   starting states, replaying the same actions through `Task::simulate` (ctrl, PD and
//!   `mj_step` only); its scaling is the machine's own, the ceiling for the rollout's.

use crate::config::TrainConfig;
use crate::ppo::Trainer;
use anyhow::{Result, bail};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Serialize)]
pub struct PerfReport {
    pub task: String,
    pub n_envs: usize,
    /// Cores the training and raw figures use.
    pub threads: usize,
    pub substeps: usize,
    /// Environment steps per second of the whole PPO loop (rollout and update).
    pub train_env_steps_per_s: f64,
    /// The rollout alone on all `threads` cores, env steps per second.
    pub rollout_env_steps_per_s: f64,
    /// The same rollout on 1, 2, ... cores: (cores, env steps per second).
    pub rollout_scaling: Vec<(usize, f64)>,
    /// Rollout on the most cores over rollout on one.
    pub rollout_speedup: f64,
    /// Bare simulation of the same envs and actions on all `threads` cores, env steps per second.
    pub raw_physics_env_steps_per_s: f64,
    /// The same on 1, 2, ... cores: how far the machine itself scales, the ceiling for
    /// `rollout_speedup` (a VM's cores may share physical ones, and one core alone may clock
    /// higher).
    pub raw_scaling: Vec<(usize, f64)>,
    /// Raw physics on the most cores over raw physics on one.
    pub raw_speedup: f64,
    /// The same replay in lockstep, every env one step before any takes the next, as a rollout
    /// steps them: each env's data must come back into cache every step, and the cores meet
    /// once a step. The ceiling of a synchronous rollout; the env-by-env figure above is not.
    pub raw_lockstep_env_steps_per_s: f64,
    pub raw_lockstep_scaling: Vec<(usize, f64)>,
    /// Rounds behind each scaling figure (medians over rounds).
    pub scaling_rounds: usize,
    /// train / raw.
    pub ratio: f64,
    /// rollout / raw.
    pub rollout_ratio: f64,
    pub iterations: usize,
}

/// What `train` would run for Vanilla on the task: its family's PPO preset and method
/// parameters (the robotics actor is ELU [512, 256, 128]), with `n_envs`.
/// `set` overrides any key afterwards, as `train --set` does.
pub fn preset_for(task: &str, n_envs: Option<usize>, set: &[String]) -> Result<TrainConfig> {
    let mut overrides = vec![format!("task={}", toml::Value::String(task.to_string()))];
    if let Some(n) = n_envs {
        overrides.push(format!("ppo.n_envs={n}"));
    }
    overrides.extend(set.iter().cloned());
    TrainConfig::resolve(None, &overrides)
}

pub fn run(train: &TrainConfig, iterations: usize) -> Result<PerfReport> {
    let (task, cfg) = (&train.task, train.ppo.clone());
    let (method, _) = train.resolved_method()?;
    let mut trainer = Trainer::new(task, cfg.clone(), method, 0)?;
    let spec = trainer.env.spec().clone();
    if spec.substeps == 0 {
        bail!("task '{}' is analytic (no MuJoCo physics to compare with); pick a MuJoCo task", task.name);
    }
    let cores = tasks::vec_env::cores().min(cfg.n_envs).max(1);
    trainer.iterate()?; // warm up allocations and caches
    let start_states = trainer.env.save_state();
    let (mut train_time, mut rollout_time) = (0.0, 0.0);
    let mut actions: Vec<f32> = Vec::new();
    for _ in 0..iterations {
        let t0 = Instant::now();
        let ro = trainer.collect_rollout()?;
        let t1 = Instant::now();
        trainer.update(&ro)?;
        rollout_time += (t1 - t0).as_secs_f64();
        train_time += t0.elapsed().as_secs_f64();
        actions.extend_from_slice(&ro.actions);
    }
    for row in actions.chunks_mut(spec.act_dim()) {
        spec.action.clip(row);
    }
    let steps = actions.len() / spec.act_dim();
    // Scaling on 1..=cores threads, the thread counts taking turns within each round so that a
    // slow spell of a shared machine falls on all of them alike.
    let (mut rollout_rounds, mut raw_rounds, mut lockstep_rounds) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..SCALING_ROUNDS {
        let (mut rollout_round, mut raw_round, mut lockstep_round) = (Vec::new(), Vec::new(), Vec::new());
        for threads in 1..=cores {
            trainer.env.set_threads(threads);
            let t0 = Instant::now();
            for _ in 0..iterations {
                trainer.collect_rollout()?;
            }
            rollout_round.push(steps as f64 / t0.elapsed().as_secs_f64());
            raw_round.push(raw_physics_rate(
                task,
                &start_states.tasks,
                &actions,
                spec.act_dim(),
                threads,
                Replay::EnvByEnv,
            )?);
            lockstep_round.push(raw_physics_rate(
                task,
                &start_states.tasks,
                &actions,
                spec.act_dim(),
                threads,
                Replay::Lockstep,
            )?);
        }
        rollout_rounds.push(rollout_round);
        raw_rounds.push(raw_round);
        lockstep_rounds.push(lockstep_round);
    }
    let (lockstep_scaling, _) = medians(&lockstep_rounds);
    let lockstep = lockstep_scaling.last().map_or(0.0, |l| l.1);
    let (rollout_scaling, rollout_speedup) = medians(&rollout_rounds);
    let (raw_scaling, raw_speedup) = medians(&raw_rounds);
    let raw = raw_scaling.last().map_or(0.0, |l| l.1);
    let (train, rollout) = (steps as f64 / train_time, steps as f64 / rollout_time);
    Ok(PerfReport {
        task: task.name.clone(),
        n_envs: cfg.n_envs,
        threads: cores,
        substeps: spec.substeps,
        train_env_steps_per_s: train,
        rollout_env_steps_per_s: rollout,
        rollout_scaling,
        rollout_speedup,
        raw_physics_env_steps_per_s: raw,
        raw_scaling,
        raw_speedup,
        raw_lockstep_env_steps_per_s: lockstep,
        raw_lockstep_scaling: lockstep_scaling,
        scaling_rounds: SCALING_ROUNDS,
        ratio: train / raw,
        rollout_ratio: rollout / raw,
        iterations,
    })
}

/// Rounds of each scaling measurement.
const SCALING_ROUNDS: usize = 5;

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 { xs[n / 2] } else { (xs[n / 2 - 1] + xs[n / 2]) / 2.0 }
}

/// Per thread count (1, 2, ...) the median rate over `rounds` (each round one rate per count),
/// and the median over rounds of the most threads' rate over one thread's.
fn medians(rounds: &[Vec<f64>]) -> (Vec<(usize, f64)>, f64) {
    let counts = rounds[0].len();
    let rates = (0..counts).map(|t| (t + 1, median(rounds.iter().map(|r| r[t]).collect()))).collect();
    let speedup = median(rounds.iter().map(|r| r[counts - 1] / r[0]).collect());
    (rates, speedup)
}

/// Fresh envs restored to `states`, replaying `actions` (time-major `[step, env, act]`) with
/// `Task::simulate` on `threads` threads; env steps per second.
fn raw_physics_rate(
    task: &tasks::TaskParams,
    states: &[tasks::TaskState],
    actions: &[f32],
    act_dim: usize,
    threads: usize,
    order: Replay,
) -> Result<f64> {
    let n_envs = states.len();
    let mut envs: Vec<Box<dyn tasks::Task>> = (0..n_envs).map(|_| tasks::make_with(task)).collect::<Result<_, _>>()?;
    for (env, s) in envs.iter_mut().zip(states) {
        env.load_state(s)?;
    }
    let steps_per_env = actions.len() / act_dim / n_envs;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build()?;
    let t0 = Instant::now();
    pool.install(|| match order {
        // Each env's whole trajectory at once: its data stays in cache from step to step.
        Replay::EnvByEnv => envs.par_iter_mut().enumerate().for_each(|(e, env)| {
            for t in 0..steps_per_env {
                env.simulate(&actions[(t * n_envs + e) * act_dim..][..act_dim]);
            }
        }),
        // Every env one step, then the next step, as a rollout must (the policy needs them all).
        Replay::Lockstep => {
            for t in 0..steps_per_env {
                envs.par_iter_mut().enumerate().for_each(|(e, env)| {
                    env.simulate(&actions[(t * n_envs + e) * act_dim..][..act_dim]);
                })
            }
        }
    });
    Ok((steps_per_env * n_envs) as f64 / t0.elapsed().as_secs_f64())
}

/// In which order [`raw_physics_rate`] replays the steps.
#[derive(Clone, Copy)]
enum Replay {
    EnvByEnv,
    Lockstep,
}

/// Seconds and matrix FLOPs per PPO update (n_epochs passes over one rollout) of one method.
#[derive(Debug, Serialize)]
pub struct UpdateCost {
    pub method: String,
    pub seconds_per_update: f64,
    /// Relative to the first method measured (vanilla).
    pub relative: f64,
    /// Floating-point operations of the update's matrix products (2·m·n·k each, counted by
    /// `methods::dense` as they run; element-wise work is not counted).
    pub flops_per_update: u64,
    pub achieved_gflops: f64,
    /// `achieved_gflops` over the machine's measured peak on the learner's threads.
    pub fraction_of_peak: f64,
    /// Rollout samples consumed per second of update (what the PyTorch peer reports).
    pub samples_per_s: f64,
}

/// `perf --update-cost`: the machine's matrix peak, then each method's update against it.
#[derive(Debug, Serialize)]
pub struct UpdateCostReport {
    pub task: String,
    /// Threads the learner's matrix products run on (`ppo.learner_threads`).
    pub learner_threads: usize,
    pub samples_per_update: usize,
    pub epochs: usize,
    pub minibatches: usize,
    /// f32 GFLOP/s of the project's matrix kernel (gemm) on a (768×512)·(512×256) product,
    /// best of 100, on 1 core and on the learner's threads.
    pub peak_gflops_1_core: f64,
    pub peak_gflops_learner_threads: f64,
    pub methods: Vec<UpdateCost>,
}

/// The shape of the peak microbenchmark: a minibatch of the velocity preset through the
/// robotics net's widest layer.
pub const PEAK_SHAPE: (usize, usize, usize) = (768, 256, 512);

/// Runs of the peak microbenchmark, of which the best counts (a few ms each; a shared VM's
/// second core comes and goes).
const PEAK_REPS: usize = 100;

/// Time `repeats` updates of each preset on the same task (with the family's method
/// parameters from `train`), after one warm-up update each, and count their matrix FLOPs.
pub fn update_costs(train: &TrainConfig, presets: &[&str], repeats: usize) -> Result<UpdateCostReport> {
    let (task, cfg) = (&train.task, train.ppo.clone());
    let threads = cfg.learner_threads;
    let peak_1 = methods::dense::peak_gflops(PEAK_SHAPE, 1, PEAK_REPS);
    let peak = if threads > 1 { methods::dense::peak_gflops(PEAK_SHAPE, threads, PEAK_REPS) } else { peak_1 };
    let samples = cfg.n_envs * cfg.n_steps;
    let mut out: Vec<UpdateCost> = Vec::new();
    for name in presets {
        let (method, _) = methods::Method::new(name, train.params.clone()).map_err(anyhow::Error::msg)?;
        let mut trainer = Trainer::new(task, cfg.clone(), method, 0)?;
        let ro = trainer.collect_rollout()?;
        trainer.update(&ro)?;
        let (mut flops, t0) = (0, Instant::now());
        for _ in 0..repeats {
            trainer.update(&ro)?;
            flops += trainer.last_update_flops;
        }
        let s = t0.elapsed().as_secs_f64() / repeats as f64;
        let flops = flops / repeats as u64;
        let base = out.first().map_or(s, |b| b.seconds_per_update);
        let gflops = flops as f64 / s / 1e9;
        out.push(UpdateCost {
            method: name.to_string(),
            seconds_per_update: s,
            relative: s / base,
            flops_per_update: flops,
            achieved_gflops: gflops,
            fraction_of_peak: gflops / peak,
            samples_per_s: samples as f64 / s,
        });
    }
    let (_, minibatches) = cfg.minibatches(samples);
    Ok(UpdateCostReport {
        task: task.name.clone(),
        learner_threads: threads,
        samples_per_update: samples,
        epochs: cfg.n_epochs,
        minibatches,
        peak_gflops_1_core: peak_1,
        peak_gflops_learner_threads: peak,
        methods: out,
    })
}
