//! Quadruped velocity tracking on our Go1-class model (models/go1.xml): legged_gym's flat-terrain
//! task (Rudin et al. 2021, `legged_robot.py`, `a1_config.py`) **without the action-rate term**,
//! as the seed paper trains it, with the paper's domain randomisation (tasks.md §2.3, §6).
//!
//! 50 Hz policy, PD per substep at 200 Hz, 20 s episodes. The observation (48) is legged_gym's:
//! base linear velocity ·2, angular velocity ·0.25, projected gravity, the command ·(2, 2, 0.25),
//! joint angles − default, joint velocities ·0.05, last action; noise is added in raw units
//! before the scaling (legged_gym scales its noise by the same factors, so this is the same).

use crate::mujoco_env::{Physics, object_id, sensor_adr, shared_model};
pub use crate::robot::BaseState;
use crate::robot::{ActuationConfig, DomainRandomization, Imu, Robot, bool_or_table, proprioception};
use crate::{BoxSpace, StepResult, Task, TaskError, TaskParams, TaskSpec, TaskState, reseed};
use mujoco_rs::prelude::*;
use rand::Rng;
use serde::{Deserialize, Serialize};

pub const NAME: &str = "velocity";
pub const OBS_DIM: usize = 48;
pub const ACT_DIM: usize = 12;
/// Clean observation, foot contacts (4), trunk height, floor friction, trunk mass scale.
pub const CRITIC_OBS_DIM: usize = OBS_DIM + 7;
pub const LEGS: [&str; 4] = ["FR", "FL", "RR", "RL"];

/// The reward terms, in the order of [`RewardScales::table`] and of `reward/<term>` in logs.
pub const TERMS: &[&str] = &[
    "tracking_lin_vel",
    "tracking_ang_vel",
    "lin_vel_z",
    "ang_vel_xy",
    "orientation",
    "torques",
    "dof_acc",
    "feet_air_time",
    "collision",
    "action_rate",
    "dof_pos_limits",
    "termination",
];

/// legged_gym's reward scales (base config with the A1 overrides), each multiplied by the
/// policy dt as legged_gym does (`[task.reward_scales]`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RewardScales {
    pub tracking_lin_vel: f64,
    pub tracking_ang_vel: f64,
    pub lin_vel_z: f64,
    pub ang_vel_xy: f64,
    pub orientation: f64,
    /// A1 override −2e-4 (base −1e-5).
    pub torques: f64,
    pub dof_acc: f64,
    pub feet_air_time: f64,
    pub collision: f64,
    /// legged_gym −0.01; **0 for this task**, the seed paper's setting (its smoothness methods
    /// must do the smoothing).
    pub action_rate: f64,
    /// A1 override −10.
    pub dof_pos_limits: f64,
    pub termination: f64,
}

impl Default for RewardScales {
    fn default() -> Self {
        Self {
            tracking_lin_vel: 1.0,
            tracking_ang_vel: 0.5,
            lin_vel_z: -2.0,
            ang_vel_xy: -0.05,
            orientation: 0.0,
            torques: -2e-4,
            dof_acc: -2.5e-7,
            feet_air_time: 1.0,
            collision: -1.0,
            action_rate: 0.0,
            dof_pos_limits: -10.0,
            termination: 0.0,
        }
    }
}

impl RewardScales {
    /// The scales in [`TERMS`] order.
    pub fn table(&self) -> [f64; 12] {
        [
            self.tracking_lin_vel,
            self.tracking_ang_vel,
            self.lin_vel_z,
            self.ang_vel_xy,
            self.orientation,
            self.torques,
            self.dof_acc,
            self.feet_air_time,
            self.collision,
            self.action_rate,
            self.dof_pos_limits,
            self.termination,
        ]
    }
}

/// Command sampling (`[task.commands]`), legged_gym's `commands` without the heading mode: the
/// yaw rate is commanded directly.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CommandConfig {
    /// Uniform ranges, m/s and rad/s (legged_gym: [−1, 1] each).
    pub lin_vel_x: [f64; 2],
    pub lin_vel_y: [f64; 2],
    pub ang_vel_yaw: [f64; 2],
    /// Seconds between resamplings (legged_gym 10).
    pub resample_s: f64,
    /// Planar commands with ‖(vx, vy)‖ at or below this are zeroed (legged_gym 0.2).
    pub zero_below: f64,
}

impl Default for CommandConfig {
    fn default() -> Self {
        Self {
            lin_vel_x: [-1.0, 1.0],
            lin_vel_y: [-1.0, 1.0],
            ang_vel_yaw: [-1.0, 1.0],
            resample_s: 10.0,
            zero_below: 0.2,
        }
    }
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

/// Named places in the model, looked up once.
struct Ids {
    imu: Imu,
    feet: [usize; 4],
    foot_sites: [usize; 4],
    trunk_contact: usize,
    /// Thigh and calf contact sensors of every leg.
    limb_contacts: [usize; 8],
    trunk: usize,
}

impl Ids {
    fn find(m: &MjModel) -> Result<Self, TaskError> {
        let s = |n: &str| sensor_adr(m, NAME, n);
        let leg = |suffix: &str| -> Result<[usize; 4], TaskError> {
            let v: Vec<usize> = LEGS.iter().map(|l| s(&format!("{l}_{suffix}"))).collect::<Result<_, _>>()?;
            Ok(v.try_into().expect("four legs"))
        };
        let sites: Vec<usize> = LEGS
            .iter()
            .map(|l| object_id(m, NAME, MjtObjBase::mjOBJ_SITE, &format!("{l}_foot_site")))
            .collect::<Result<_, _>>()?;
        let (thigh, calf) = (leg("thigh_contact")?, leg("calf_contact")?);
        let mut limb = [0; 8];
        limb[..4].copy_from_slice(&thigh);
        limb[4..].copy_from_slice(&calf);
        Ok(Self {
            imu: Imu::find(m, NAME)?,
            feet: leg("foot_contact")?,
            foot_sites: sites.try_into().expect("four legs"),
            trunk_contact: s("trunk_contact")?,
            limb_contacts: limb,
            trunk: object_id(m, NAME, MjtObjBase::mjOBJ_BODY, "trunk")?,
        })
    }
}

/// Per-episode task state beyond the robot's: part of the saved state.
#[derive(Debug, Clone, PartialEq)]
struct Episode {
    command: [f64; 3],
    last_action: [f64; 12],
    last_dof_vel: [f64; 12],
    feet_air_time: [f64; 4],
    last_contacts: [bool; 4],
    /// Steps since the command last changed.
    since_command: usize,
    /// Sums of |v − cmd| (x, y, yaw) over the tracked steps, their count, and the fall flag.
    err_sum: [f64; 3],
    tracked: usize,
    fell: bool,
}

impl Episode {
    const LEN: usize = 3 + 12 + 12 + 4 + 4 + 1 + 3 + 1 + 1;

    fn new() -> Self {
        Self {
            command: [0.0; 3],
            last_action: [0.0; 12],
            last_dof_vel: [0.0; 12],
            feet_air_time: [0.0; 4],
            last_contacts: [false; 4],
            since_command: 0,
            err_sum: [0.0; 3],
            tracked: 0,
            fell: false,
        }
    }

    fn flat(&self) -> Vec<f64> {
        let mut v = self.command.to_vec();
        v.extend(self.last_action);
        v.extend(self.last_dof_vel);
        v.extend(self.feet_air_time);
        v.extend(self.last_contacts.map(|c| c as u8 as f64));
        v.push(self.since_command as f64);
        v.extend(self.err_sum);
        v.push(self.tracked as f64);
        v.push(self.fell as u8 as f64);
        v
    }

    fn from_flat(v: &[f64]) -> Option<Self> {
        if v.len() != Self::LEN {
            return None;
        }
        let arr = |i: usize, n: usize| v[i..i + n].to_vec();
        Some(Self {
            command: arr(0, 3).try_into().ok()?,
            last_action: arr(3, 12).try_into().ok()?,
            last_dof_vel: arr(15, 12).try_into().ok()?,
            feet_air_time: arr(27, 4).try_into().ok()?,
            last_contacts: [v[31] != 0.0, v[32] != 0.0, v[33] != 0.0, v[34] != 0.0],
            since_command: v[35] as usize,
            err_sum: arr(36, 3).try_into().ok()?,
            tracked: v[39] as usize,
            fell: v[40] != 0.0,
        })
    }
}

pub struct Velocity {
    cfg: VelocityConfig,
    robot: Robot,
    spec: TaskSpec,
    ids: Ids,
    ep: Episode,
    /// Joint soft limits (lower, upper), in actuator order.
    soft_limits: Vec<[f64; 2]>,
    terms: [f64; 12],
}

impl Velocity {
    pub fn new(cfg: VelocityConfig) -> Result<Self, TaskError> {
        let steps = (cfg.episode_s / cfg.actuation.ctrl_dt).round() as usize;
        if steps == 0 {
            return Err(TaskError::Config { task: NAME, reason: "task.episode_s must be at least one ctrl_dt".into() });
        }
        for (name, [lo, hi]) in [
            ("lin_vel_x", cfg.commands.lin_vel_x),
            ("lin_vel_y", cfg.commands.lin_vel_y),
            ("ang_vel_yaw", cfg.commands.ang_vel_yaw),
        ] {
            if lo > hi {
                let reason = format!("task.commands.{name} = [{lo}, {hi}] must have lo <= hi");
                return Err(TaskError::Config { task: NAME, reason });
            }
        }
        if cfg.commands.resample_s <= 0.0 {
            return Err(TaskError::Config { task: NAME, reason: "task.commands.resample_s must be positive".into() });
        }
        let robot = Robot::new(
            NAME,
            shared_model(NAME, "go1")?,
            cfg.actuation.clone(),
            cfg.domain_randomization.clone(),
            steps,
        )?;
        let ids = Ids::find(robot.sim.model())?;
        let model = robot.sim.model();
        let trn = model.actuator_trnid();
        let soft_limits = (0..ACT_DIM)
            .map(|j| {
                let [lo, hi] = model.jnt_range()[trn[j][0] as usize];
                let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0 * cfg.soft_dof_pos_limit);
                [mid - half, mid + half]
            })
            .collect();
        let spec = TaskSpec {
            name: NAME,
            observation: BoxSpace::symmetric(OBS_DIM, f32::INFINITY),
            // legged_gym clips actions at ±100; the policy's own scale is ~1.
            action: BoxSpace::symmetric(ACT_DIM, 100.0),
            control_dt: cfg.actuation.ctrl_dt,
            max_episode_steps: steps,
            substeps: robot.sim.frame_skip,
            reward_terms: TERMS,
            critic_obs_dim: if cfg.privileged_critic { CRITIC_OBS_DIM } else { 0 },
        };
        Ok(Self { cfg, robot, spec, ids, ep: Episode::new(), soft_limits, terms: [0.0; 12] })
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
        &self.robot
    }

    /// Set the simulator state (qpos, qvel) and run `mj_forward`, for hand-built states.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.robot.sim.set_state(qpos, qvel);
    }

    /// Base velocities and gravity from the IMU, clean.
    pub fn base_state(&self) -> BaseState {
        self.ids.imu.read(&self.robot.sim.data)
    }

    fn contact(&self, adr: usize) -> bool {
        self.robot.sim.data.sensordata()[adr] > 0.0
    }

    fn foot_contacts(&self) -> [bool; 4] {
        self.ids.feet.map(|a| self.contact(a))
    }

    /// Draw a command from the configured ranges (zeroing small planar ones).
    fn sample_command(&mut self) {
        let c = &self.cfg.commands;
        let rng = &mut self.robot.sim.rng;
        let mut u = |[lo, hi]: [f64; 2]| if lo == hi { lo } else { rng.random_range(lo..hi) };
        let mut cmd = [u(c.lin_vel_x), u(c.lin_vel_y), u(c.ang_vel_yaw)];
        if cmd[0].hypot(cmd[1]) <= c.zero_below {
            cmd[0] = 0.0;
            cmd[1] = 0.0;
        }
        self.set_command(cmd);
    }

    fn observe(&mut self, obs: &mut [f32]) {
        let b = self.base_state();
        let (base, joints) = proprioception(&mut self.robot, &b);
        let mut o = Vec::with_capacity(OBS_DIM);
        o.extend(base);
        let c = self.ep.command;
        o.extend([2.0 * c[0], 2.0 * c[1], 0.25 * c[2]]);
        o.extend(joints);
        o.extend(self.ep.last_action);
        for (dst, v) in obs.iter_mut().zip(o) {
            // legged_gym `clip_observations 100`.
            *dst = v.clamp(-100.0, 100.0) as f32;
        }
    }

    /// The step's raw reward terms (before scales and dt), in [`TERMS`] order, for the current
    /// state; advances the feet-air-time bookkeeping (public for tests and inspection).
    pub fn raw_terms(&mut self, action: &[f32], terminated: bool, truncated: bool) -> [f64; 12] {
        let b = self.base_state();
        let dt = self.cfg.actuation.ctrl_dt;
        let sigma = self.cfg.tracking_sigma;
        let cmd = self.ep.command;
        let contacts = self.foot_contacts();
        let dof_vel: Vec<f64> = (0..ACT_DIM).map(|j| self.robot.joint_vel(j)).collect();
        let dof_pos: Vec<f64> = (0..ACT_DIM).map(|j| self.robot.joint_pos(j)).collect();
        let air = feet_air_time(
            &mut self.ep.feet_air_time,
            &mut self.ep.last_contacts,
            contacts,
            dt,
            self.cfg.feet_air_time_target,
            cmd[0].hypot(cmd[1]) > 0.1,
        );
        let collisions = self.ids.limb_contacts.iter().filter(|a| self.contact(**a)).count() as f64;
        [
            tracking_lin_vel(cmd, b.lin_vel, sigma),
            tracking_ang_vel(cmd, b.ang_vel, sigma),
            b.lin_vel[2].powi(2),
            b.ang_vel[0].powi(2) + b.ang_vel[1].powi(2),
            b.gravity[0].powi(2) + b.gravity[1].powi(2),
            self.robot.torques.iter().map(|t| t * t).sum(),
            dof_acc(&self.ep.last_dof_vel, &dof_vel, dt),
            air,
            collisions,
            action_rate(&self.ep.last_action, action),
            dof_pos_limits(&dof_pos, &self.soft_limits),
            (terminated && !truncated) as u8 as f64,
        ]
    }

    /// Tracking errors of this step, counted once the command has settled.
    fn track(&mut self) {
        let settle = (self.cfg.metric_settle_s / self.cfg.actuation.ctrl_dt).round() as usize;
        if self.ep.since_command >= settle {
            let b = self.base_state();
            let c = self.ep.command;
            self.ep.err_sum[0] += (b.lin_vel[0] - c[0]).abs();
            self.ep.err_sum[1] += (b.lin_vel[1] - c[1]).abs();
            self.ep.err_sum[2] += (b.ang_vel[2] - c[2]).abs();
            self.ep.tracked += 1;
        }
    }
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

/// How far joints are beyond their soft limits, summed.
pub fn dof_pos_limits(q: &[f64], soft: &[[f64; 2]]) -> f64 {
    q.iter().zip(soft).map(|(q, [lo, hi])| (lo - q).max(0.0) + (q - hi).max(0.0)).sum()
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

/// The weighted terms (`scale · raw · dt`) and their total, with legged_gym's positive clip
/// applied before the termination term.
pub fn weigh(raw: &[f64; 12], scales: &[f64; 12], dt: f64, only_positive: bool) -> ([f64; 12], f64) {
    let mut w = [0.0; 12];
    for i in 0..12 {
        w[i] = raw[i] * scales[i] * dt;
    }
    let termination = TERMS.len() - 1;
    let sum: f64 = w[..termination].iter().sum();
    let total = if only_positive { sum.max(0.0) } else { sum };
    (w, total + w[termination])
}

impl Task for Velocity {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.robot.sim.rng, seed);
        self.robot.randomize();
        let model = self.robot.sim.model();
        let home = model.name_to_id(MjtObjBase::mjOBJ_KEY, "home").expect("checked in Robot::new");
        let nq = model.ffi().nq as usize;
        let mut qpos = model.key_qpos()[home * nq..(home + 1) * nq].to_vec();
        let trn = model.actuator_trnid();
        let ranges: Vec<[f64; 2]> = (0..ACT_DIM).map(|j| model.jnt_range()[trn[j][0] as usize]).collect();
        let nv = self.robot.sim.data.qvel().len();
        let rng = &mut self.robot.sim.rng;
        let [lo, hi] = self.cfg.reset_joint_scale;
        for j in 0..ACT_DIM {
            let s = if lo == hi { lo } else { rng.random_range(lo..hi) };
            let [rlo, rhi] = ranges[j];
            qpos[self.robot.qpos_adr[j]] = (self.robot.default_pose[j] * s).clamp(rlo, rhi);
        }
        let yaw: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        qpos[3..7].copy_from_slice(&[(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]);
        let v = self.cfg.reset_base_vel;
        let mut qvel = vec![0.0; nv];
        for x in &mut qvel[..6] {
            *x = if v > 0.0 { rng.random_range(-v..v) } else { 0.0 };
        }
        // Lift the trunk so the lowest foot starts 1 cm above the floor, whatever the joint draw.
        self.robot.sim.set_state(&qpos, &qvel);
        let foot_r = 0.023;
        let lowest =
            self.ids.foot_sites.iter().map(|&s| self.robot.sim.data.site_xpos()[s][2]).fold(f64::INFINITY, f64::min);
        qpos[2] += 0.01 + foot_r - lowest;
        self.robot.sim.set_state(&qpos, &qvel);
        self.robot.restart();
        self.robot.sim.limit.restart();
        self.ep = Episode::new();
        self.ep.last_dof_vel = std::array::from_fn(|j| self.robot.joint_vel(j));
        self.sample_command();
        self.terms = [0.0; 12];
        self.observe(obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        self.robot.apply(action);
        let truncated = self.robot.sim.limit.tick();
        let up_z = -self.base_state().gravity[2];
        let terminated = self.contact(self.ids.trunk_contact) || up_z < 0.0;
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
        self.ep.last_dof_vel = std::array::from_fn(|j| self.robot.joint_vel(j));
        let resample = (self.cfg.commands.resample_s / self.cfg.actuation.ctrl_dt).round() as usize;
        if self.robot.sim.limit.elapsed.is_multiple_of(resample.max(1)) && !truncated {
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
        let b = self.base_state();
        let c = self.ep.command;
        let mut o: Vec<f64> = Vec::with_capacity(CRITIC_OBS_DIM);
        o.extend(b.lin_vel.map(|v| 2.0 * v));
        o.extend(b.ang_vel.map(|v| 0.25 * v));
        o.extend(b.gravity);
        o.extend([2.0 * c[0], 2.0 * c[1], 0.25 * c[2]]);
        o.extend((0..ACT_DIM).map(|j| self.robot.joint_pos(j) - self.robot.default_pose[j]));
        o.extend((0..ACT_DIM).map(|j| 0.05 * self.robot.joint_vel(j)));
        o.extend(self.ep.last_action);
        o.extend(self.foot_contacts().map(|c| c as u8 as f64));
        o.push(self.robot.sim.data.xpos()[self.ids.trunk][2]);
        o.push(self.robot.draw.friction);
        o.push(self.robot.draw.mass_scale[self.ids.trunk - 1]);
        for (dst, v) in out.iter_mut().zip(o) {
            *dst = v.clamp(-100.0, 100.0) as f32;
        }
    }

    fn episode_metrics(&self) -> Vec<(&'static str, f64)> {
        let n = self.ep.tracked.max(1) as f64;
        let tracked = |i: usize| if self.ep.tracked == 0 { f64::NAN } else { self.ep.err_sum[i] / n };
        vec![
            ("vx_error", tracked(0)),
            ("vy_error", tracked(1)),
            ("yaw_rate_error", tracked(2)),
            ("fall", self.ep.fell as u8 as f64),
        ]
    }

    fn randomization(&self) -> Vec<(String, f64)> {
        if self.cfg.domain_randomization.enabled { self.robot.draw_named() } else { Vec::new() }
    }

    fn save_state(&self) -> TaskState {
        let mut s = self.robot.sim.save_state();
        s.extra = self.robot.save_extra();
        s.extra.extend(self.ep.flat());
        s.extra.extend(self.terms);
        s
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        let rest = self.robot.load_extra(&s.extra, NAME)?;
        let bad = || TaskError::State { task: NAME, reason: format!("{} extra values do not fit", s.extra.len()) };
        if rest.len() != Episode::LEN + 12 {
            return Err(bad());
        }
        self.ep = Episode::from_flat(&rest[..Episode::LEN]).ok_or_else(bad)?;
        self.terms.copy_from_slice(&rest[Episode::LEN..]);
        self.robot.sim.load_state(s, NAME)
    }

    fn simulate(&mut self, action: &[f32]) {
        self.robot.apply(action);
    }

    fn physics(&self) -> Option<&Physics> {
        Some(&self.robot.sim.data)
    }

    fn instability_warnings(&self) -> u64 {
        self.robot.sim.instability_warnings()
    }
}
