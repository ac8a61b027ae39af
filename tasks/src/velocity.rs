//! Quadruped velocity tracking on our Go1-class model (models/go1.xml): legged_gym's flat-terrain
//! task (Rudin et al. 2021, `legged_robot.py`, `a1_config.py`) **without the action-rate term**,
//! as the seed paper trains it, with the paper's domain randomisation (docs/tasks.md §2.3, §6).
//!
//! 50 Hz policy, PD per substep at 200 Hz, 20 s episodes. The observation (48) is legged_gym's:
//! base linear velocity ·2, angular velocity ·0.25, projected gravity, the command ·(2, 2, 0.25),
//! joint angles − default, joint velocities ·0.05, last action; noise is added in raw units
//! before the scaling (legged_gym scales its noise by the same factors, so this is the same).

pub use crate::commands::CommandConfig;
use crate::commands::TrackingErrors;
use crate::mujoco_env::Physics;
pub use crate::quadruped::{BaseState, LEGS, dof_pos_limits, weigh};
use crate::quadruped::{Quadruped, episode_steps, write_obs};
use crate::reward_table::reward_table;
use crate::robot::{ActuationConfig, DomainRandomization, Robot, bool_or_table};
use crate::{StepResult, Task, TaskError, TaskParams, TaskSpec, TaskState, reseed};
use rand::Rng;
use serde::{Deserialize, Serialize};

pub const NAME: &str = "velocity";
pub const OBS_DIM: usize = 48;
pub const ACT_DIM: usize = 12;
/// Clean observation, foot contacts (4), trunk height, floor friction, trunk mass scale.
pub const CRITIC_OBS_DIM: usize = OBS_DIM + 7;

/// What one step's reward terms read, gathered once per step.
pub struct StepContext<'a> {
    pub command: [f64; 3],
    pub base: BaseState,
    pub sigma: f64,
    pub dt: f64,
    pub torques: &'a [f64],
    pub last_dof_vel: &'a [f64],
    pub dof_vel: [f64; ACT_DIM],
    pub dof_pos: [f64; ACT_DIM],
    pub soft_limits: &'a [[f64; 2]],
    /// [`feet_air_time`]'s pay for this step.
    pub air: f64,
    /// Thigh and calf contacts with the floor.
    pub collisions: f64,
    pub last_action: &'a [f64],
    pub action: &'a [f32],
    pub terminated: bool,
    pub truncated: bool,
}

// legged_gym's reward scales (base config with the A1 overrides), each multiplied by the policy
// dt as legged_gym does.
reward_table! { RewardScales, s: StepContext;
    tracking_lin_vel = 1.0 => tracking_lin_vel(s.command, s.base.lin_vel, s.sigma),
    tracking_ang_vel = 0.5 => tracking_ang_vel(s.command, s.base.ang_vel, s.sigma),
    lin_vel_z = -2.0 => s.base.lin_vel[2].powi(2),
    ang_vel_xy = -0.05 => s.base.ang_vel[0].powi(2) + s.base.ang_vel[1].powi(2),
    orientation = 0.0 => s.base.gravity[0].powi(2) + s.base.gravity[1].powi(2),
    /// A1 override −2e-4 (base −1e-5).
    torques = -2e-4 => s.torques.iter().map(|t| t * t).sum(),
    dof_acc = -2.5e-7 => dof_acc(s.last_dof_vel, &s.dof_vel, s.dt),
    feet_air_time = 1.0 => s.air,
    collision = -1.0 => s.collisions,
    /// legged_gym −0.01; **0 for this task**, the seed paper's setting (its smoothness methods
    /// must do the smoothing).
    action_rate = 0.0 => action_rate(s.last_action, s.action),
    /// A1 override −10.
    dof_pos_limits = -10.0 => dof_pos_limits(&s.dof_pos, s.soft_limits),
    termination = 0.0 => (s.terminated && !s.truncated) as u8 as f64,
}

/// The `[task]` options of `velocity`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct VelocityConfig {
    /// Episode length in seconds (legged_gym `episode_length_s 20`).
    pub episode_s: f64,
    pub actuation: ActuationConfig,
    /// `false` turns the paper's DR off; a table sets its ranges.
    #[serde(deserialize_with = "bool_or_table")]
    pub domain_randomization: DomainRandomization,
    pub commands: CommandConfig,
    pub reward_scales: RewardScales,
    /// Width of the tracking kernels (legged_gym `tracking_sigma 0.25`).
    pub tracking_sigma: f64,
    /// Air time a foot is paid for beyond (legged_gym 0.5 s).
    pub feet_air_time_target: f64,
    /// Soft joint limits as a fraction of the range, centred (legged_gym A1 0.9).
    pub soft_dof_pos_limit: f64,
    /// Clip the per-step sum at zero before the termination term (legged_gym `only_positive_rewards`).
    pub only_positive_rewards: bool,
    /// Give the critic the clean state plus contacts, height and the dynamics draw (off by
    /// default, as legged_gym's flat task: its critic sees the policy's noisy observation).
    pub privileged_critic: bool,
    /// Reset joints at `default × U(lo, hi)` (legged_gym [0.5, 1.5]).
    pub reset_joint_scale: [f64; 2],
    /// Reset base linear and angular velocity `U(±v)` per component (legged_gym 0.5).
    pub reset_base_vel: f64,
    /// Seconds after each command change that the tracking metrics skip.
    pub metric_settle_s: f64,
}

impl Default for VelocityConfig {
    fn default() -> Self {
        Self {
            episode_s: 20.0,
            actuation: ActuationConfig::default(),
            domain_randomization: DomainRandomization::default(),
            commands: CommandConfig::default(),
            reward_scales: RewardScales::default(),
            tracking_sigma: 0.25,
            feet_air_time_target: 0.5,
            soft_dof_pos_limit: 0.9,
            only_positive_rewards: true,
            privileged_critic: false,
            reset_joint_scale: [0.5, 1.5],
            reset_base_vel: 0.5,
            metric_settle_s: 1.0,
        }
    }
}

/// Per-episode task state beyond the robot's: part of the saved state.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
struct Episode {
    command: [f64; 3],
    last_action: [f64; ACT_DIM],
    last_dof_vel: [f64; ACT_DIM],
    feet_air_time: [f64; 4],
    last_contacts: [bool; 4],
    /// Steps since the command last changed.
    since_command: usize,
    /// The tracking errors once each command has settled, and the fall flag.
    errors: TrackingErrors,
    fell: bool,
}

pub struct Velocity {
    cfg: VelocityConfig,
    go1: Quadruped,
    spec: TaskSpec,
    ep: Episode,
    terms: [f64; N_TERMS],
}

impl Velocity {
    pub fn new(cfg: VelocityConfig) -> Result<Self, TaskError> {
        let steps = episode_steps(NAME, cfg.episode_s, cfg.actuation.ctrl_dt)?;
        cfg.commands.validate(NAME)?;
        let go1 = Quadruped::new(
            NAME,
            cfg.actuation.clone(),
            cfg.domain_randomization.clone(),
            steps,
            cfg.soft_dof_pos_limit,
        )?;
        let spec = go1.task_spec(NAME, OBS_DIM, TERMS, steps, if cfg.privileged_critic { CRITIC_OBS_DIM } else { 0 });
        Ok(Self { cfg, go1, spec, ep: Episode::default(), terms: [0.0; N_TERMS] })
    }

    pub fn from_params(p: &TaskParams) -> Result<Self, TaskError> {
        Self::new(p.parse(NAME)?)
    }

    pub fn config(&self) -> &VelocityConfig {
        &self.cfg
    }

    pub fn command(&self) -> [f64; 3] {
        self.ep.command
    }

    /// Set the command (tests and scripted evaluation).
    pub fn set_command(&mut self, command: [f64; 3]) {
        self.ep.command = command;
        self.ep.since_command = 0;
    }

    pub fn robot(&self) -> &Robot {
        &self.go1.robot
    }

    /// Set the simulator state (qpos, qvel) and run `mj_forward`, for hand-built states.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.go1.robot.sim.set_state(qpos, qvel);
    }

    /// Base velocities and gravity from the IMU, clean.
    pub fn base_state(&self) -> BaseState {
        self.go1.base_state()
    }

    /// Draw a command from the configured ranges.
    fn sample_command(&mut self) {
        let command = self.cfg.commands.sample(&mut self.go1.robot.sim.rng);
        self.set_command(command);
    }

    fn observe(&mut self, obs: &mut [f32]) {
        let o = self.go1.noisy_proprioception(&command_obs(self.ep.command), &self.ep.last_action);
        write_obs(o, obs);
    }

    /// The step's raw reward terms (before scales and dt), in [`TERMS`] order, for the current
    /// state; advances the feet-air-time bookkeeping (public for tests and inspection).
    pub fn raw_terms(&mut self, action: &[f32], terminated: bool, truncated: bool) -> [f64; N_TERMS] {
        let dt = self.cfg.actuation.ctrl_dt;
        let command = self.ep.command;
        let air = feet_air_time(
            &mut self.ep.feet_air_time,
            &mut self.ep.last_contacts,
            self.go1.foot_contacts(),
            dt,
            self.cfg.feet_air_time_target,
            command[0].hypot(command[1]) > 0.1,
        );
        raw_terms_of(&StepContext {
            command,
            base: self.base_state(),
            sigma: self.cfg.tracking_sigma,
            dt,
            torques: &self.go1.robot.torques,
            last_dof_vel: &self.ep.last_dof_vel,
            dof_vel: self.go1.joint_vel(),
            dof_pos: self.go1.joint_pos(),
            soft_limits: &self.go1.soft_limits,
            air,
            collisions: self.go1.ids.limb_contacts.iter().filter(|a| self.go1.contact(**a)).count() as f64,
            last_action: &self.ep.last_action,
            action,
            terminated,
            truncated,
        })
    }

    /// Tracking errors of this step, counted once the command has settled.
    fn track(&mut self) {
        let settle = (self.cfg.metric_settle_s / self.cfg.actuation.ctrl_dt).round() as usize;
        if self.ep.since_command >= settle {
            self.ep.errors.add(&self.base_state(), self.ep.command);
        }
    }
}

/// The command as the policy sees it: legged_gym's scales (2, 2, 0.25).
fn command_obs(c: [f64; 3]) -> [f64; 3] {
    [2.0 * c[0], 2.0 * c[1], 0.25 * c[2]]
}

/// `exp(−‖cmd_xy − v_xy‖² / σ)`.
pub fn tracking_lin_vel(cmd: [f64; 3], lin_vel: [f64; 3], sigma: f64) -> f64 {
    (-((cmd[0] - lin_vel[0]).powi(2) + (cmd[1] - lin_vel[1]).powi(2)) / sigma).exp()
}

/// `exp(−(cmd_ωz − ω_z)² / σ)`.
pub fn tracking_ang_vel(cmd: [f64; 3], ang_vel: [f64; 3], sigma: f64) -> f64 {
    (-(cmd[2] - ang_vel[2]).powi(2) / sigma).exp()
}

/// `Σ ((q̇₋₁ − q̇) / dt)²`.
pub fn dof_acc(last: &[f64], now: &[f64], dt: f64) -> f64 {
    last.iter().zip(now).map(|(a, b)| ((a - b) / dt).powi(2)).sum()
}

/// `Σ (a₋₁ − a)²`.
pub fn action_rate(last: &[f64], action: &[f32]) -> f64 {
    last.iter().zip(action).map(|(a, b)| (a - *b as f64).powi(2)).sum()
}

/// legged_gym's `_reward_feet_air_time`: on a foot's first contact (contact filtered with the
/// last step's, as its contact detection flickers), pay `t_air − target`; only while a planar
/// command is given. Updates the air times and the last contacts.
pub fn feet_air_time(
    air_time: &mut [f64; 4],
    last_contacts: &mut [bool; 4],
    contacts: [bool; 4],
    dt: f64,
    target: f64,
    moving: bool,
) -> f64 {
    let mut reward = 0.0;
    for f in 0..4 {
        let filtered = contacts[f] || last_contacts[f];
        let first = air_time[f] > 0.0 && filtered;
        air_time[f] += dt;
        if first {
            reward += air_time[f] - target;
        }
        if filtered {
            air_time[f] = 0.0;
        }
    }
    *last_contacts = contacts;
    if moving { reward } else { 0.0 }
}

impl Task for Velocity {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.go1.robot.sim.rng, seed);
        self.go1.robot.randomize();
        let (mut qpos, ranges) = self.go1.home();
        let nv = self.go1.robot.sim.data.qvel().len();
        let robot = &mut self.go1.robot;
        let rng = &mut robot.sim.rng;
        let [lo, hi] = self.cfg.reset_joint_scale;
        for j in 0..ACT_DIM {
            let s = if lo == hi { lo } else { rng.random_range(lo..hi) };
            let [rlo, rhi] = ranges[j];
            qpos[robot.qpos_adr[j]] = (robot.default_pose[j] * s).clamp(rlo, rhi);
        }
        let yaw: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        qpos[3..7].copy_from_slice(&[(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]);
        let v = self.cfg.reset_base_vel;
        let mut qvel = vec![0.0; nv];
        for x in &mut qvel[..6] {
            *x = if v > 0.0 { rng.random_range(-v..v) } else { 0.0 };
        }
        self.go1.place(qpos, &qvel, 0.01);
        self.ep = Episode::default();
        self.ep.last_dof_vel = self.go1.joint_vel();
        self.sample_command();
        self.terms = [0.0; N_TERMS];
        self.observe(obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        self.go1.robot.apply(action);
        let truncated = self.go1.robot.sim.limit.tick();
        let up_z = -self.base_state().gravity[2];
        let terminated = self.go1.contact(self.go1.ids.trunk_contact) || up_z < 0.0;
        let raw = self.raw_terms(action, terminated, truncated);
        let (weighted, reward) =
            weigh(&raw, &self.cfg.reward_scales.table(), self.cfg.actuation.ctrl_dt, self.cfg.only_positive_rewards);
        self.terms = weighted;
        self.ep.since_command += 1;
        self.track();
        self.ep.fell |= terminated;
        for (l, a) in self.ep.last_action.iter_mut().zip(action) {
            *l = *a as f64;
        }
        self.ep.last_dof_vel = self.go1.joint_vel();
        let resample = (self.cfg.commands.resample_s / self.cfg.actuation.ctrl_dt).round() as usize;
        if self.go1.robot.sim.limit.elapsed.is_multiple_of(resample.max(1)) && !truncated {
            self.sample_command();
        }
        self.observe(obs);
        StepResult { reward, terminated, truncated }
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    fn critic_observation(&self, out: &mut [f32]) {
        if out.len() < CRITIC_OBS_DIM {
            return;
        }
        let mut o = self.go1.proprioception(&command_obs(self.ep.command), &self.ep.last_action);
        o.extend(self.go1.privileged_state());
        write_obs(o, out);
    }

    fn episode_metrics(&self) -> Vec<(&'static str, f64)> {
        let mut metrics = self.ep.errors.metrics().to_vec();
        metrics.push(("fall", self.ep.fell as u8 as f64));
        metrics
    }

    fn randomization(&self) -> Vec<(String, f64)> {
        self.go1.randomization()
    }

    fn save_state(&self) -> TaskState {
        self.go1.save_state(NAME, &(&self.ep, self.terms))
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        (self.ep, self.terms) = self.go1.load_state(s, NAME)?;
        Ok(())
    }

    fn simulate(&mut self, action: &[f32]) {
        self.go1.robot.apply(action);
    }

    fn physics(&self) -> Option<&Physics> {
        Some(&self.go1.robot.sim.data)
    }

    fn instability_warnings(&self) -> u64 {
        self.go1.robot.sim.instability_warnings()
    }
}
