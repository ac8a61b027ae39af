//! `workbench deploy`: a trained robot policy on **held-out dynamics**, our stand-in for the
//! seed paper's hardware runs. The question is the paper's: does the smoothness survive
//! conditions the policy never trained on?
//!
//! Each episode is a 6-second trajectory (the paper's real-robot runs), Sm taken over the whole
//! trajectory as the paper does, under every perturbation of `[deploy]` at once:
//! - actuator latency of 1–2 policy steps (episodes take the values in turn);
//! - a linear motor torque–speed curve;
//! - sensor noise at twice the paper's training levels;
//! - floor friction and body masses beyond the training ranges;
//! - one horizontal push per episode.
//!
//! The rest of the paper's randomisation (gain scales, action noise) stays at its training
//! ranges, as the uncertainty of a real robot. Episode seeds are disjoint from training and
//! evaluation ([`seeds::deploy_episode_seed`]), so `deploy` never replays `eval`'s episodes.

use crate::eval::{self, Episode, EvalSummary};
use crate::policy::Policy;
use crate::seeds;
use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};
use tasks::TaskParams;
use tasks::robot::DomainRandomization;

/// The held-out dynamics (`[deploy]`; `deploy --set deploy.KEY=VALUE`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DeployConfig {
    /// Trajectory length, s (the paper's hardware trajectories: 6 s).
    pub duration_s: f64,
    /// Actuator latency in policy steps, inclusive range; episode k takes `lo + k mod (hi − lo + 1)`.
    pub latency_steps: [usize; 2],
    /// No-load speed of the motors' linear torque–speed curve, rad/s (0 = none). Go1's joints
    /// reach about 30 rad/s unloaded; 20 makes the curve bite in fast swings.
    pub motor_max_speed: f64,
    /// Sensor noise as a multiple of the paper's training levels.
    pub sensor_noise_scale: f64,
    /// Floor friction, beyond training's [0.1, 1.5] (a grippy floor: feet catch in swing).
    pub friction: [f64; 2],
    /// Per-body mass scale, just beyond training's [0.95, 1.05].
    pub mass_scale: [f64; 2],
    /// One horizontal base-velocity kick per episode, m/s (a nudge), at `push_at_s` seconds.
    pub push_velocity: [f64; 2],
    pub push_at_s: [f64; 2],
}

impl Default for DeployConfig {
    fn default() -> Self {
        Self {
            duration_s: 6.0,
            latency_steps: [1, 2],
            motor_max_speed: 20.0,
            sensor_noise_scale: 2.0,
            friction: [1.5, 2.0],
            mass_scale: [1.05, 1.15],
            push_velocity: [0.3, 0.6],
            push_at_s: [2.0, 4.0],
        }
    }
}

impl DeployConfig {
    /// No perturbation at all: the nominal robot, clean sensors, no latency or push (tests
    /// switch the perturbations on one at a time from here).
    pub fn none() -> Self {
        Self {
            duration_s: 6.0,
            latency_steps: [0, 0],
            motor_max_speed: 0.0,
            sensor_noise_scale: 0.0,
            friction: [1.0, 1.0],
            mass_scale: [1.0, 1.0],
            push_velocity: [0.0, 0.0],
            push_at_s: [2.0, 4.0],
        }
    }

    pub fn validate(&self) -> Result<()> {
        let [lo, hi] = self.latency_steps;
        if lo > hi {
            bail!("deploy.latency_steps = [{lo}, {hi}] must have lo <= hi");
        }
        if self.duration_s.is_nan() || self.duration_s <= 0.0 {
            bail!("deploy.duration_s must be positive");
        }
        if !(self.sensor_noise_scale >= 0.0 && self.motor_max_speed >= 0.0) {
            bail!("deploy.sensor_noise_scale and deploy.motor_max_speed must be >= 0");
        }
        Ok(())
    }

    /// Latency of episode `k`.
    pub fn latency(&self, k: usize) -> usize {
        let [lo, hi] = self.latency_steps;
        lo + k % (hi - lo + 1)
    }

    /// The domain randomisation of a deployment: the paper's training table with the held-out
    /// friction, masses, noise levels and push.
    fn randomization(&self) -> DomainRandomization {
        let train = DomainRandomization::default();
        let k = self.sensor_noise_scale;
        DomainRandomization {
            enabled: true,
            friction: self.friction,
            mass_scale: self.mass_scale,
            gravity_noise: train.gravity_noise * k,
            lin_vel_noise: train.lin_vel_noise * k,
            ang_vel_noise: train.ang_vel_noise * k,
            joint_pos_noise: train.joint_pos_noise * k,
            joint_vel_noise: train.joint_vel_noise * k,
            push_velocity: self.push_velocity,
            push_at_s: self.push_at_s,
            ..train
        }
    }

    /// The trained task with this deployment's dynamics and `latency` (episode length,
    /// actuation and randomisation replaced; the task's other options, e.g. command ranges,
    /// kept).
    pub fn task(&self, trained: &TaskParams, latency: usize) -> Result<TaskParams> {
        let info = tasks::registry::info(&trained.name)?;
        if info.family == "gymnasium" {
            bail!(
                "deploy needs a robot task (its actuation and randomisation are what change); '{}' is a Gymnasium task: use `eval`",
                trained.name
            );
        }
        let mut task = trained.clone();
        let options = &mut task.options;
        options.insert("episode_s".into(), toml::Value::Float(self.duration_s));
        let mut actuation = match options.remove("actuation") {
            Some(toml::Value::Table(t)) => t,
            _ => toml::Table::new(),
        };
        actuation.insert("latency_steps".into(), toml::Value::Integer(latency as i64));
        actuation.insert("motor_max_speed".into(), toml::Value::Float(self.motor_max_speed));
        options.insert("actuation".into(), toml::Value::Table(actuation));
        options.insert("domain_randomization".into(), toml::Value::try_from(self.randomization())?);
        tasks::make_with(&task).map_err(|e| anyhow::anyhow!("deploy: {e}"))?;
        Ok(task)
    }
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
    cfg.validate()?;
    let mut slots: Vec<Option<Episode>> = vec![None; episodes];
    let mut first_task = None;
    let [lo, hi] = cfg.latency_steps;
    for latency in lo..=hi {
        let ks: Vec<usize> = (0..episodes).filter(|k| cfg.latency(*k) == latency).collect();
        if ks.is_empty() {
            continue;
        }
        let task = cfg.task(trained, latency)?;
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
pub fn nominal_task(trained: &TaskParams, cfg: &DeployConfig) -> TaskParams {
    let mut task = trained.clone();
    task.options.insert("episode_s".into(), toml::Value::Float(cfg.duration_s));
    task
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
    let nominal = nominal_task(trained, cfg);
    let episode_seeds: Vec<u64> = (0..episodes).map(|k| seeds::deploy_episode_seed(seed, k)).collect();
    let baseline = eval::run_seeded(policy, &nominal, &episode_seeds, false)?;
    Ok(DeploySummary {
        held_out: eval::summarize(&trained.name, &eps, &action),
        nominal: eval::summarize(&trained.name, &baseline, &action),
    })
}
