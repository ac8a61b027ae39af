//! Deployment on held-out dynamics, a capability a robot task opts into with its registry
//! entry's `deploy`. `[deploy]` names the perturbations in robot-neutral terms (latency,
//! sensor noise, contact friction, masses, one push, a motor curve); each robot says what its
//! defaults are and how they land in its own `[task]` options, since a Go1's floor and a
//! hand's cube, or 50 Hz motors and 60 Hz position servos, take the same words differently.

use crate::robot::DomainRandomization;
use crate::{TaskError, TaskParams};
use serde::{Deserialize, Serialize};

/// The held-out dynamics (`[deploy]`). Its `Default` is the Go1's set; the hand's is
/// [`crate::shadow_hand::deploy_defaults`].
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
    /// Sensor noise as a multiple of the robot's training levels.
    pub sensor_noise_scale: f64,
    /// Friction of the contact DR draws (the Go1's floor), beyond training's [0.1, 1.5]: a
    /// grippy floor, where feet catch in swing.
    pub friction: [f64; 2],
    /// Per-body mass scale, just beyond training's [0.95, 1.05].
    pub mass_scale: [f64; 2],
    /// One horizontal velocity kick of the robot's free body per episode, m/s (a nudge), at
    /// `push_at_s` seconds.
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

    pub fn validate(&self) -> Result<(), String> {
        let [lo, hi] = self.latency_steps;
        if lo > hi {
            return Err(format!("deploy.latency_steps = [{lo}, {hi}] must have lo <= hi"));
        }
        if self.duration_s.is_nan() || self.duration_s <= 0.0 {
            return Err("deploy.duration_s must be positive".into());
        }
        if !(self.sensor_noise_scale >= 0.0 && self.motor_max_speed >= 0.0) {
            return Err("deploy.sensor_noise_scale and deploy.motor_max_speed must be >= 0".into());
        }
        Ok(())
    }

    /// Latency of episode `k`.
    pub fn latency(&self, k: usize) -> usize {
        let [lo, hi] = self.latency_steps;
        lo + k % (hi - lo + 1)
    }

    /// A robot's training randomisation `train` with this deployment's friction, masses and
    /// push, its sensor noise scaled, and on: the rest (gain scales, action noise) stays at
    /// its training ranges, as the uncertainty of a real robot.
    pub fn randomization(&self, train: DomainRandomization) -> DomainRandomization {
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
}

/// How a robot task deploys.
pub struct Deployment {
    /// `[deploy]`'s defaults for this robot (a run's `[deploy]` keys replace them).
    pub defaults: fn() -> DeployConfig,
    /// The trained task with only its episode length changed to the deployment's: the nominal
    /// baseline a deployment is compared with.
    pub nominal: fn(&TaskParams, &DeployConfig) -> Result<TaskParams, TaskError>,
    /// The trained task on the held-out dynamics at one actuator latency, its other options
    /// (command ranges, goals) kept.
    pub held_out: fn(&TaskParams, &DeployConfig, usize) -> Result<TaskParams, TaskError>,
}

/// `task.actuation` with `latency_steps` (and the motor curve, for robots that have one) set,
/// the rest of the trained table kept.
pub fn set_actuation(task: &mut TaskParams, latency: usize, motor_max_speed: Option<f64>) {
    let mut actuation = match task.options.remove("actuation") {
        Some(toml::Value::Table(t)) => t,
        _ => toml::Table::new(),
    };
    actuation.insert("latency_steps".into(), toml::Value::Integer(latency as i64));
    if let Some(speed) = motor_max_speed {
        actuation.insert("motor_max_speed".into(), toml::Value::Float(speed));
    }
    task.options.insert("actuation".into(), toml::Value::Table(actuation));
}

/// `task.domain_randomization` replaced by `dr`.
pub fn set_randomization(task: &mut TaskParams, dr: &DomainRandomization) {
    let table = toml::Value::try_from(dr).expect("DomainRandomization serialises as a table");
    task.options.insert("domain_randomization".into(), table);
}
