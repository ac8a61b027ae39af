//! The robot layer every legged or dexterous task shares: timing, the PD actuation, latency,
//! torque limits, domain randomisation and sensor noise, on one env's own model copy.
//!
//! **Two actuator kinds, found from the model.** A model with `motor` actuators gets the PD in
//! Rust, per substep (legged_gym style): the model has `ctrlrange = ±τ_max`; every substep computes
//! `τ = clamp(kp·(q* − q) − kd·q̇, ±τ_max)` and writes it to `ctrl`. This is what the paper's
//! Isaac-Gym codes do, the clamp covers the whole PD torque (a position actuator's `forcerange`
//! covers the kp term only), the motor torque–speed limit is one line, and DR scales kp and kd
//! without touching the model. The price is an explicit damping term, stable at
//! `kd·dt/I ≪ 2` (0.5 · 0.005 / ~0.01 kg·m² for the Go1's lightest link, with armature).
//!
//! A model with `position` actuators (the Shadow hand: IsaacGym's "drive mode from MJCF") keeps
//! them: the target goes into `ctrl` (clamped to `ctrlrange`, the joint range), MuJoCo applies
//! `kp·(q* − q)` within `forcerange`, and the joint's own damping is the D term. DR then scales
//! the actuator's kp (`gainprm`, `biasprm`) and the joint damping in the model copy (docs/tasks.md §6).

use crate::mujoco_env::{Sim, own_copy};
use crate::{TaskError, TaskRng, TaskState};
use mujoco_rs::prelude::*;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Timing and the joint-level controller (`[task.actuation]`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ActuationConfig {
    /// Seconds per policy step (legged_gym `decimation 4 × dt 0.005` = 0.02 s, 50 Hz).
    pub ctrl_dt: f64,
    /// MuJoCo timestep (legged_gym `sim.dt 0.005`); `ctrl_dt` must be a whole multiple of it.
    pub sim_dt: f64,
    /// Proportional gain, N·m/rad. Playground's Go1 `Kp 35`: at walk-these-ways' 20 our model
    /// sags at the home pose until the rear thighs touch the floor (trunk 0.192 m), at 35 it
    /// stands on its feet only (0.237 m), measured in tasks/tests/go1_model.rs.
    pub kp: f64,
    /// Derivative gain, N·m·s/rad (walk-these-ways Go1 `damping 0.5`).
    pub kd: f64,
    /// Joint target `q* = q_default + action_scale · a` (legged_gym `action_scale 0.25`).
    pub action_scale: f64,
    /// Policy steps between an action and its effect (0 = none).
    pub latency_steps: usize,
    /// No-load joint speed of a linear torque–speed curve, rad/s: while the torque drives the
    /// joint's motion, `|τ| ≤ τ_max·(1 − |q̇|/ω₀)`. 0 turns the limit off (the default, as
    /// legged_gym).
    pub motor_max_speed: f64,
}

impl Default for ActuationConfig {
    fn default() -> Self {
        Self {
            ctrl_dt: 0.02,
            sim_dt: 0.005,
            kp: 35.0,
            kd: 0.5,
            action_scale: 0.25,
            latency_steps: 0,
            motor_max_speed: 0.0,
        }
    }
}

impl ActuationConfig {
    /// Substeps per policy step, or an error naming the field.
    pub fn substeps(&self, task: &'static str) -> Result<usize, TaskError> {
        let bad = |reason: String| Err(TaskError::Config { task, reason });
        if !(self.sim_dt > 0.0 && self.ctrl_dt > 0.0) {
            return bad("task.actuation.sim_dt and ctrl_dt must be positive".into());
        }
        let k = (self.ctrl_dt / self.sim_dt).round();
        if k < 1.0 || (k * self.sim_dt - self.ctrl_dt).abs() > 1e-9 {
            return bad(format!(
                "task.actuation.ctrl_dt ({}) must be a whole multiple of sim_dt ({})",
                self.ctrl_dt, self.sim_dt
            ));
        }
        for (name, v) in [("kp", self.kp), ("kd", self.kd), ("action_scale", self.action_scale)] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(format!("task.actuation.{name} must be a non-negative number"));
            }
        }
        if self.motor_max_speed < 0.0 {
            return bad("task.actuation.motor_max_speed must be >= 0 (0 = off)".into());
        }
        Ok(k as usize)
    }
}

/// The paper's domain randomisation (`[task.domain_randomization]`), mapped to MuJoCo as in
/// docs/tasks.md §6. Ranges are `[lo, hi]`, drawn uniformly per env at every reset.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct DomainRandomization {
    pub enabled: bool,
    /// Gaussian noise added to every action before the PD map, sd in action units (paper 0.02;
    /// the paper does not name the distribution, we take a Gaussian).
    pub action_noise: f64,
    /// Per-body mass (and inertia, keeping the density) scale (paper [0.95, 1.05]).
    pub mass_scale: [f64; 2],
    /// Per-joint kp scale (paper ±10 %).
    pub kp_scale: [f64; 2],
    /// Per-joint kd scale (paper ±15 %).
    pub kd_scale: [f64; 2],
    /// Ground sliding friction (paper [0.1, 1.5]); the floor has `priority` so its value is used.
    pub friction: [f64; 2],
    /// Half-width of a uniform offset of the root body's centre of mass, per axis, metres. The
    /// paper randomises no COM, so 0 (off); Playground's Go1 uses 0.05.
    pub com_offset: f64,
    /// Uniform observation noise half-widths `(2U − 1)·level`, as legged_gym and Playground
    /// draw it: projected gravity (paper orientation 0.06), base linear velocity (0.25), base
    /// angular velocity (0.3), joint angles (0.02), joint velocities (legged_gym 1.5 rad/s; the
    /// paper lists none).
    pub gravity_noise: f64,
    pub lin_vel_noise: f64,
    pub ang_vel_noise: f64,
    pub joint_pos_noise: f64,
    pub joint_vel_noise: f64,
    /// Probability of flipping each observed foot-contact flag per step (paper 0.2; only tasks
    /// that observe contacts use it).
    pub contact_flip: f64,
    /// One push per episode: a horizontal kick of the base velocity by `U(lo, hi)` m/s in a
    /// uniform direction (Playground's velocity-kick perturbation). [0, 0] = none, the
    /// default: the paper trains without pushes; `deploy` uses them.
    pub push_velocity: [f64; 2],
    /// When the push comes, `U(lo, hi)` seconds into the episode.
    pub push_at_s: [f64; 2],
}

impl Default for DomainRandomization {
    fn default() -> Self {
        Self {
            enabled: true,
            action_noise: 0.02,
            mass_scale: [0.95, 1.05],
            kp_scale: [0.9, 1.1],
            kd_scale: [0.85, 1.15],
            friction: [0.1, 1.5],
            com_offset: 0.0,
            gravity_noise: 0.06,
            lin_vel_noise: 0.25,
            ang_vel_noise: 0.3,
            joint_pos_noise: 0.02,
            joint_vel_noise: 1.5,
            contact_flip: 0.2,
            push_velocity: [0.0, 0.0],
            push_at_s: [2.0, 4.0],
        }
    }
}

/// `domain_randomization = false` (or `true`) switches DR with the default ranges; a table
/// sets the ranges, its keys checked.
pub fn bool_or_table<'de, D: serde::Deserializer<'de>>(d: D) -> Result<DomainRandomization, D::Error> {
    use serde::de::Error;
    onto_defaults(toml::Value::deserialize(d)?, DomainRandomization::default()).map_err(D::Error::custom)
}

/// `domain_randomization = true | false | { … }` over a task's own default ranges: a bool
/// switches them, a table's keys replace theirs (and a misspelt key is named).
pub fn onto_defaults(value: toml::Value, defaults: DomainRandomization) -> Result<DomainRandomization, String> {
    match value {
        toml::Value::Boolean(enabled) => Ok(DomainRandomization { enabled, ..defaults }),
        toml::Value::Table(user) => {
            let toml::Value::Table(mut merged) = toml::Value::try_from(defaults).map_err(|e| e.to_string())? else {
                unreachable!("DomainRandomization serialises as a table")
            };
            merged.extend(user);
            toml::Value::Table(merged).try_into().map_err(|e: toml::de::Error| e.message().to_string())
        }
        other => Err(format!("domain_randomization must be true, false or a table, not {other}")),
    }
}

impl DomainRandomization {
    pub fn validate(&self, task: &'static str) -> Result<(), TaskError> {
        let bad = |reason: String| Err(TaskError::Config { task, reason });
        for (name, [lo, hi]) in [
            ("mass_scale", self.mass_scale),
            ("kp_scale", self.kp_scale),
            ("kd_scale", self.kd_scale),
            ("friction", self.friction),
            ("push_velocity", self.push_velocity),
            ("push_at_s", self.push_at_s),
        ] {
            if !(lo <= hi && lo >= 0.0 && hi.is_finite()) {
                return bad(format!("task.domain_randomization.{name} = [{lo}, {hi}] must satisfy 0 <= lo <= hi"));
            }
        }
        for (name, v) in [
            ("com_offset", self.com_offset),
            ("action_noise", self.action_noise),
            ("gravity_noise", self.gravity_noise),
            ("lin_vel_noise", self.lin_vel_noise),
            ("ang_vel_noise", self.ang_vel_noise),
            ("joint_pos_noise", self.joint_pos_noise),
            ("joint_vel_noise", self.joint_vel_noise),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(format!("task.domain_randomization.{name} must be >= 0"));
            }
        }
        if !(0.0..=1.0).contains(&self.contact_flip) {
            return bad("task.domain_randomization.contact_flip is a probability in [0, 1]".into());
        }
        Ok(())
    }

    /// An observation-noise level, 0 when DR is off.
    pub fn level(&self, level: f64) -> f64 {
        if self.enabled { level } else { 0.0 }
    }
}

/// One env's dynamics draw (the nominal model when DR is off): part of the saved state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsDraw {
    pub friction: f64,
    /// Offset of the root body's centre of mass from the model's, in its frame.
    pub com_offset: [f64; 3],
    /// One scale per body, world excluded.
    pub mass_scale: Vec<f64>,
    pub kp_scale: Vec<f64>,
    pub kd_scale: Vec<f64>,
    /// The push: the policy step it comes at and its world (x, y) velocity change (zero = none).
    pub push_step: usize,
    pub push: [f64; 2],
}

impl DynamicsDraw {
    /// Values besides the per-body and per-joint scales.
    const SCALARS: usize = 7;

    fn nominal(n_bodies: usize, n_joints: usize, friction: f64) -> Self {
        Self {
            friction,
            com_offset: [0.0; 3],
            mass_scale: vec![1.0; n_bodies],
            kp_scale: vec![1.0; n_joints],
            kd_scale: vec![1.0; n_joints],
            push_step: 0,
            push: [0.0; 2],
        }
    }

    /// Reads the flat layout that states saved before [`RobotState`] keep.
    fn from_flat(v: &[f64], n_bodies: usize, n_joints: usize) -> Option<Self> {
        let s = Self::SCALARS;
        if v.len() != s + n_bodies + 2 * n_joints {
            return None;
        }
        let (b, j) = (s + n_bodies, s + n_bodies + n_joints);
        Some(Self {
            friction: v[0],
            com_offset: [v[1], v[2], v[3]],
            push_step: v[4] as usize,
            push: [v[5], v[6]],
            mass_scale: v[s..b].to_vec(),
            kp_scale: v[b..j].to_vec(),
            kd_scale: v[j..].to_vec(),
        })
    }
}

/// `(2U − 1)·level`, the uniform sensor noise of legged_gym and Playground.
pub fn uniform_noise(rng: &mut TaskRng, level: f64) -> f64 {
    if level == 0.0 { 0.0 } else { (2.0 * rng.random::<f64>() - 1.0) * level }
}

fn draw(rng: &mut TaskRng, [lo, hi]: [f64; 2]) -> f64 {
    if lo == hi { lo } else { rng.random_range(lo..hi) }
}

/// How the model's actuators turn a joint target into torque.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActuatorKind {
    /// `motor` actuators: the PD runs in Rust and writes torques.
    Torque,
    /// `position` servos: the target is the control.
    Position,
}

/// The robot layer's part of a saved state: the draw, the actions waiting out the latency, the
/// last target and torques.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotState {
    draw: DynamicsDraw,
    pending: Vec<Vec<f32>>,
    target: Vec<f64>,
    torques: Vec<f64>,
}

/// What a robot task saves beyond the simulator.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedRobotTask<E> {
    robot: RobotState,
    episode: E,
}

/// A simulated robot: one env's MuJoCo state on its own model copy, the actuated joints and
/// their controller.
pub struct Robot {
    pub sim: Sim,
    /// The pristine model: DR rescales from it, never from a previous draw.
    base: Arc<MjModel>,
    pub actuation: ActuationConfig,
    pub dr: DomainRandomization,
    /// Actuated joints' addresses in qpos and qvel, in actuator order.
    pub qpos_adr: Vec<usize>,
    pub dof_adr: Vec<usize>,
    pub default_pose: Vec<f64>,
    pub kind: ActuatorKind,
    /// Per-joint `s` of `q* = centre + s·a`: `actuation.action_scale` for every joint unless a
    /// task sets its own (the hand's half ranges).
    pub action_scale: Vec<f64>,
    /// The pose the action is an offset from, `q* = centre + s·a`: the default pose unless a
    /// task moves it (handstand's hind-leg stance; imitation's reference in `residual` mode).
    pub action_centre: Vec<f64>,
    pub torque_limit: Vec<f64>,
    /// The geom whose sliding friction DR draws (the quadrupeds' floor, the hand's cube); it
    /// has `priority` in the model, so its value is the contact's.
    friction_geom: usize,
    /// The first velocity of the model's free joint, which a push kicks (the Go1's trunk at
    /// 0, the hand's cube after the hand's joints); `None` if the model has none.
    free_dof: Option<usize>,
    /// Position servos' targets stay within their `ctrlrange`.
    target_range: Option<Vec<[f64; 2]>>,
    pub draw: DynamicsDraw,
    /// Actions waiting out the latency, oldest first (`latency_steps` of them).
    pending: Vec<Vec<f32>>,
    /// The step's action after noise, reused every step.
    action: Vec<f32>,
    /// The PD target of the last policy step and the torques of its last substep.
    pub target: Vec<f64>,
    pub torques: Vec<f64>,
}

impl Robot {
    /// The robot of `model` (a keyframe named `home` gives the default pose, else `qpos0`), with
    /// `friction_geom` the geom DR draws the friction of. Each actuator must drive one hinge
    /// joint; all are motors or all position servos.
    pub fn new(
        task: &'static str,
        base: Arc<MjModel>,
        friction_geom: &str,
        actuation: ActuationConfig,
        dr: DomainRandomization,
        max_episode_steps: usize,
    ) -> Result<Self, TaskError> {
        let substeps = actuation.substeps(task)?;
        dr.validate(task)?;
        let mut sim = Sim::new(base.clone(), substeps, max_episode_steps);
        sim.data.model_opt_mut().timestep = actuation.sim_dt;
        let model = sim.model();
        let missing = |what: &str| TaskError::Model { task, reason: format!("the model has no {what}") };
        let friction_geom = model
            .name_to_id(MjtObjBase::mjOBJ_GEOM, friction_geom)
            .ok_or_else(|| missing(&format!("geom '{friction_geom}'")))?;
        let free_dof = (0..model.ffi().njnt as usize)
            .find(|&j| model.jnt_type()[j] == MjtJoint::mjJNT_FREE)
            .map(|j| model.jnt_dofadr()[j] as usize);
        if free_dof.is_none() && dr.enabled && dr.push_velocity[1] > 0.0 {
            return Err(TaskError::Config {
                task,
                reason: "task.domain_randomization.push_velocity: the model has no free body to push; set it to [0, 0]"
                    .into(),
            });
        }
        let nu = model.ffi().nu as usize;
        let kind = actuator_kind(model).map_err(|reason| TaskError::Model { task, reason })?;
        let trn = model.actuator_trnid();
        let joints: Vec<usize> = (0..nu).map(|i| trn[i][0] as usize).collect();
        let qpos_adr: Vec<usize> = joints.iter().map(|&j| model.jnt_qposadr()[j] as usize).collect();
        let dof_adr: Vec<usize> = joints.iter().map(|&j| model.jnt_dofadr()[j] as usize).collect();
        let nq = model.ffi().nq as usize;
        let key = match model.name_to_id(MjtObjBase::mjOBJ_KEY, "home") {
            Some(home) => &model.key_qpos()[home * nq..(home + 1) * nq],
            None => model.qpos0(),
        };
        let default_pose: Vec<f64> = qpos_adr.iter().map(|&a| key[a]).collect();
        let (torque_limit, target_range) = match kind {
            ActuatorKind::Torque => (model.actuator_ctrlrange().iter().map(|r| r[1]).collect(), None),
            ActuatorKind::Position => {
                (model.actuator_forcerange().iter().map(|r| r[1]).collect(), Some(model.actuator_ctrlrange().to_vec()))
            }
        };
        let n_bodies = model.ffi().nbody as usize - 1;
        let draw = DynamicsDraw::nominal(n_bodies, nu, model.geom_friction()[friction_geom][0]);
        let pending = vec![vec![0.0; nu]; actuation.latency_steps];
        Ok(Self {
            sim,
            base,
            dr,
            qpos_adr,
            dof_adr,
            target: default_pose.clone(),
            action_centre: default_pose.clone(),
            default_pose,
            kind,
            action_scale: vec![actuation.action_scale; nu],
            actuation,
            torque_limit,
            friction_geom,
            free_dof,
            target_range,
            draw,
            pending,
            action: vec![0.0; nu],
            torques: vec![0.0; nu],
        })
    }

    pub fn n_joints(&self) -> usize {
        self.qpos_adr.len()
    }

    /// Draw this episode's dynamics (with DR on) and write them into the model copy. Call at
    /// reset, before the state is set.
    pub fn randomize(&mut self) {
        let (n_bodies, nu) = (self.draw.mass_scale.len(), self.n_joints());
        let nominal = self.base.geom_friction()[self.friction_geom][0];
        self.draw = if self.dr.enabled {
            let rng = &mut self.sim.rng;
            let c = self.dr.com_offset;
            let mut drawn = DynamicsDraw {
                friction: draw(rng, self.dr.friction),
                com_offset: [(); 3].map(|_| draw(rng, [-c, c])),
                mass_scale: (0..n_bodies).map(|_| draw(rng, self.dr.mass_scale)).collect(),
                kp_scale: (0..nu).map(|_| draw(rng, self.dr.kp_scale)).collect(),
                kd_scale: (0..nu).map(|_| draw(rng, self.dr.kd_scale)).collect(),
                push_step: 0,
                push: [0.0; 2],
            };
            // Drawn last and only when on, so runs without pushes keep their streams.
            if self.dr.push_velocity[1] > 0.0 {
                let speed = draw(rng, self.dr.push_velocity);
                let angle = rng.random_range(0.0..std::f64::consts::TAU);
                let at = draw(rng, self.dr.push_at_s);
                drawn.push_step = (at / self.actuation.ctrl_dt).round() as usize;
                drawn.push = [speed * angle.cos(), speed * angle.sin()];
            }
            drawn
        } else {
            DynamicsDraw::nominal(n_bodies, nu, nominal)
        };
        self.write_draw();
    }

    /// Write `self.draw` into the model copy: masses and inertias scaled from the base model,
    /// the friction geom's friction, the root body's COM offset, position servos' kp and joint
    /// damping, then `mj_setConst` so the derived masses and constraint weights follow.
    fn write_draw(&mut self) {
        let base = self.base.clone();
        // SAFETY: only values change (masses, inertias, one friction); every size and address
        // table of the model stays as compiled, so the data's buffers stay valid.
        let model = unsafe { self.sim.data.model_mut() };
        for (b, s) in self.draw.mass_scale.iter().enumerate() {
            model.body_mass_mut()[b + 1] = base.body_mass()[b + 1] * s;
            for k in 0..3 {
                model.body_inertia_mut()[b + 1][k] = base.body_inertia()[b + 1][k] * s;
            }
        }
        model.geom_friction_mut()[self.friction_geom][0] = self.draw.friction;
        for k in 0..3 {
            model.body_ipos_mut()[1][k] = base.body_ipos()[1][k] + self.draw.com_offset[k];
        }
        if self.kind == ActuatorKind::Position {
            for (j, (p, d)) in self.draw.kp_scale.iter().zip(&self.draw.kd_scale).enumerate() {
                // SAFETY: a value of the gain, not its type: the model stays as compiled.
                unsafe { model.actuator_gainprm_mut()[j][0] = base.actuator_gainprm()[j][0] * p };
                model.actuator_biasprm_mut()[j][1] = base.actuator_biasprm()[j][1] * p;
                let dof = self.dof_adr[j];
                model.dof_damping_mut()[dof] = base.dof_damping()[dof] * d;
            }
        }
        self.sim.data.set_const();
    }

    /// Start an episode's controller: no pending actions, the target at the default pose.
    pub fn restart(&mut self) {
        for p in &mut self.pending {
            p.fill(0.0);
        }
        self.target.copy_from_slice(&self.action_centre);
        self.torques.fill(0.0);
    }

    /// One policy step: action noise, latency, the target `centre + s·a`, then per substep the
    /// clamped PD torque and `mj_step`.
    pub fn apply(&mut self, action: &[f32]) {
        self.action.clear();
        self.action.extend_from_slice(action);
        if self.dr.enabled && self.dr.action_noise > 0.0 {
            let noise = Normal::new(0.0, self.dr.action_noise).expect("validated sd");
            for x in &mut self.action {
                *x += noise.sample(&mut self.sim.rng) as f32;
            }
        }
        // Latency: the oldest pending action is applied and this one joins the queue, by
        // rotating the buffers instead of allocating.
        if let Some(newest) = self.pending.len().checked_sub(1) {
            self.pending.rotate_left(1);
            std::mem::swap(&mut self.pending[newest], &mut self.action);
        }
        let a = &self.action;
        for (j, t) in self.target.iter_mut().enumerate() {
            *t = self.action_centre[j] + self.action_scale[j] * a[j] as f64;
            if let Some(range) = &self.target_range {
                *t = t.clamp(range[j][0], range[j][1]);
            }
        }
        if let Some(dof) = self.free_dof
            && self.draw.push != [0.0; 2]
            && self.sim.limit.elapsed == self.draw.push_step
        {
            // A free joint's first two velocities are its body's world-frame x and y.
            let qvel = self.sim.data.qvel_mut();
            qvel[dof] += self.draw.push[0];
            qvel[dof + 1] += self.draw.push[1];
        }
        if self.kind == ActuatorKind::Position {
            self.sim.data.ctrl_mut().copy_from_slice(&self.target);
        }
        for _ in 0..self.sim.frame_skip {
            if self.kind == ActuatorKind::Torque {
                self.compute_torques();
                self.sim.data.ctrl_mut().copy_from_slice(&self.torques);
            }
            self.sim.data.step();
        }
        if self.kind == ActuatorKind::Position {
            let n = self.torques.len();
            self.torques.copy_from_slice(&self.sim.data.actuator_force()[..n]);
        }
    }

    /// `τ = clamp(kp·(q* − q) − kd·q̇)` for the current state, into `self.torques`.
    fn compute_torques(&mut self) {
        let (qpos, qvel) = (self.sim.data.qpos(), self.sim.data.qvel());
        let (kp, kd) = (self.actuation.kp, self.actuation.kd);
        for j in 0..self.torques.len() {
            let (q, qd) = (qpos[self.qpos_adr[j]], qvel[self.dof_adr[j]]);
            let tau = kp * self.draw.kp_scale[j] * (self.target[j] - q) - kd * self.draw.kd_scale[j] * qd;
            self.torques[j] = clamp_torque(tau, qd, self.torque_limit[j], self.actuation.motor_max_speed);
        }
    }

    pub fn joint_pos(&self, j: usize) -> f64 {
        self.sim.data.qpos()[self.qpos_adr[j]]
    }

    pub fn joint_vel(&self, j: usize) -> f64 {
        self.sim.data.qvel()[self.dof_adr[j]]
    }

    /// The simulator's state, with the robot layer's and the task's own (its episode
    /// bookkeeping) as serde data.
    pub fn save_state(&self, task: &'static str, episode: &impl Serialize) -> TaskState {
        let mut s = self.sim.save_state();
        let saved = SavedRobotTask {
            robot: RobotState {
                draw: self.draw.clone(),
                pending: self.pending.clone(),
                target: self.target.clone(),
                torques: self.torques.clone(),
            },
            episode,
        };
        // Plain numbers, flags and arrays: it always serialises.
        s.task = Some(serde_json::to_value(saved).unwrap_or_else(|e| panic!("{task}: saved state: {e}")));
        s
    }

    /// Restore [`Robot::save_state`] (re-writing the draw into the model) and return the task's
    /// episode state. A state in the flat layout of earlier versions is read too: the robot's
    /// values first, then the episode as serde data, or flat where `legacy_episode` reads it.
    pub fn load_state<E: serde::de::DeserializeOwned>(
        &mut self,
        s: &TaskState,
        task: &'static str,
        legacy_episode: impl FnOnce(&[f64]) -> Option<E>,
    ) -> Result<E, TaskError> {
        let state = |reason: String| TaskError::State { task, reason };
        let episode = if s.extra.is_empty() {
            let saved = s.task.as_ref().ok_or_else(|| state("the saved state has no robot or episode state".into()))?;
            let saved = SavedRobotTask::<E>::deserialize(saved)
                .map_err(|e| state(format!("the robot and episode state do not parse: {e}")))?;
            self.restore(saved.robot).map_err(state)?;
            saved.episode
        } else {
            let rest = self.load_flat(&s.extra).map_err(state)?;
            match &s.task {
                Some(_) if !rest.is_empty() => {
                    return Err(state(format!("{} extra values beyond the robot's", rest.len())));
                }
                Some(episode) => {
                    E::deserialize(episode).map_err(|e| state(format!("the episode state does not parse: {e}")))?
                }
                None if rest.is_empty() => return Err(state("the saved state has no episode state".into())),
                None => legacy_episode(rest).ok_or_else(|| {
                    state(format!(
                        "the saved state keeps its episode as {} flat values, a format this version does not \
                         read: resume it with the workbench that wrote it, or train again",
                        rest.len()
                    ))
                })?,
            }
        };
        // The draw is written before the simulator state is loaded.
        self.write_draw();
        self.sim.load_state(s, task)?;
        Ok(episode)
    }

    /// Take a saved robot state whose sizes fit this robot.
    fn restore(&mut self, r: RobotState) -> Result<(), String> {
        let (n_bodies, nu) = (self.draw.mass_scale.len(), self.n_joints());
        let sizes = [
            ("draw.mass_scale", r.draw.mass_scale.len(), n_bodies),
            ("draw.kp_scale", r.draw.kp_scale.len(), nu),
            ("draw.kd_scale", r.draw.kd_scale.len(), nu),
            ("pending", r.pending.len(), self.pending.len()),
            ("target", r.target.len(), nu),
            ("torques", r.torques.len(), nu),
        ];
        for (name, got, want) in sizes {
            if got != want {
                return Err(format!("the robot state's {name} has {got} values, this robot keeps {want}"));
            }
        }
        if let Some(p) = r.pending.iter().find(|p| p.len() != nu) {
            return Err(format!("a pending action has {} values, this robot has {nu} actuators", p.len()));
        }
        (self.draw, self.pending, self.target, self.torques) = (r.draw, r.pending, r.target, r.torques);
        Ok(())
    }

    /// Read the robot's values of a state in the earlier flat layout (the draw, pending actions,
    /// target, last torques); returns the values after them.
    fn load_flat<'a>(&mut self, v: &'a [f64]) -> Result<&'a [f64], String> {
        let (n_bodies, nu) = (self.draw.mass_scale.len(), self.n_joints());
        let n_draw = DynamicsDraw::SCALARS + n_bodies + 2 * nu;
        let n = n_draw + (self.pending.len() + 2) * nu;
        if v.len() < n {
            return Err(format!("{} extra values, the robot keeps {n}", v.len()));
        }
        self.draw = DynamicsDraw::from_flat(&v[..n_draw], n_bodies, nu).expect("length checked");
        let mut rest = &v[n_draw..n];
        for p in &mut self.pending {
            for (x, y) in p.iter_mut().zip(&rest[..nu]) {
                *x = *y as f32;
            }
            rest = &rest[nu..];
        }
        self.target.copy_from_slice(&rest[..nu]);
        self.torques.copy_from_slice(&rest[nu..2 * nu]);
        Ok(&v[n..])
    }

    /// This episode's draw by name, for the run's record.
    pub fn draw_named(&self) -> Vec<(String, f64)> {
        let model = self.sim.model();
        let name = |kind, id| model.id_to_name(kind, id).unwrap_or("?").to_string();
        let mut out = vec![("friction".to_string(), self.draw.friction)];
        if self.dr.com_offset > 0.0 {
            for (axis, c) in ["x", "y", "z"].iter().zip(self.draw.com_offset) {
                out.push((format!("com_offset/{axis}"), c));
            }
        }
        if self.dr.push_velocity[1] > 0.0 {
            out.push(("push/step".to_string(), self.draw.push_step as f64));
            out.push(("push/vx".to_string(), self.draw.push[0]));
            out.push(("push/vy".to_string(), self.draw.push[1]));
        }
        for (b, s) in self.draw.mass_scale.iter().enumerate() {
            out.push((format!("mass_scale/{}", name(MjtObjBase::mjOBJ_BODY, b + 1)), *s));
        }
        for (j, (p, d)) in self.draw.kp_scale.iter().zip(&self.draw.kd_scale).enumerate() {
            out.push((format!("kp_scale/{}", name(MjtObjBase::mjOBJ_ACTUATOR, j)), *p));
            out.push((format!("kd_scale/{}", name(MjtObjBase::mjOBJ_ACTUATOR, j)), *d));
        }
        out
    }

    /// A fresh copy of the base model (what DR starts from), e.g. for viewers.
    pub fn base_model(&self) -> Box<MjModel> {
        own_copy(&self.base)
    }
}

/// The kind of every actuator of `model`: motors (gain 1, no bias) or position servos (affine
/// bias `−kp·q`), not a mix.
fn actuator_kind(model: &MjModel) -> Result<ActuatorKind, String> {
    let nu = model.ffi().nu as usize;
    let kinds: Vec<Option<ActuatorKind>> = (0..nu)
        .map(|i| {
            let (gain, bias) = (model.actuator_gainprm()[i], model.actuator_biasprm()[i]);
            match model.actuator_biastype()[i] {
                MjtBias::mjBIAS_NONE if gain[0] == 1.0 => Some(ActuatorKind::Torque),
                MjtBias::mjBIAS_AFFINE if bias[1] == -gain[0] && bias[0] == 0.0 => Some(ActuatorKind::Position),
                _ => None,
            }
        })
        .collect();
    match kinds.first() {
        None => Err("the model has no actuators".into()),
        Some(Some(k)) if kinds.iter().all(|x| *x == Some(*k)) => Ok(*k),
        _ => Err("the robot layer needs every actuator to be a motor, or every one a position servo".into()),
    }
}

/// Clamp a PD torque to `±limit`, and, with a no-load speed `w0 > 0`, to the linear torque–speed
/// curve while the torque drives the motion (`τ·q̇ > 0`); braking torque keeps the full limit.
pub fn clamp_torque(tau: f64, qd: f64, limit: f64, w0: f64) -> f64 {
    let mut lim = limit;
    if w0 > 0.0 && tau * qd > 0.0 {
        lim *= (1.0 - qd.abs() / w0).clamp(0.0, 1.0);
    }
    tau.clamp(-lim, lim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_clamp_and_speed_curve() {
        assert_eq!(clamp_torque(50.0, 0.0, 23.7, 0.0), 23.7);
        assert_eq!(clamp_torque(-50.0, 3.0, 23.7, 0.0), -23.7);
        // Driving at half the no-load speed: half the torque is left.
        assert!((clamp_torque(50.0, 10.0, 20.0, 20.0) - 10.0).abs() < 1e-12);
        // Braking (torque against the motion) keeps the full limit.
        assert_eq!(clamp_torque(-50.0, 10.0, 20.0, 20.0), -20.0);
        // Beyond the no-load speed nothing drives it further.
        assert_eq!(clamp_torque(5.0, 30.0, 20.0, 20.0), 0.0);
    }

    #[test]
    fn substeps_come_from_the_two_timesteps_and_bad_ones_are_named() {
        assert_eq!(ActuationConfig::default().substeps("t").unwrap(), 4);
        let bad = ActuationConfig { ctrl_dt: 0.021, ..Default::default() };
        assert!(bad.substeps("t").unwrap_err().to_string().contains("task.actuation.ctrl_dt"));
        let bad = DomainRandomization { friction: [1.5, 0.1], ..Default::default() };
        assert!(bad.validate("t").unwrap_err().to_string().contains("friction"));
    }

    #[test]
    fn uniform_noise_stays_inside_its_level() {
        use rand::SeedableRng;
        let mut rng = TaskRng::seed_from_u64(3);
        let xs: Vec<f64> = (0..2000).map(|_| uniform_noise(&mut rng, 0.3)).collect();
        assert!(xs.iter().all(|x| x.abs() <= 0.3));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64;
        // U(−a, a) has variance a²/3.
        assert!(mean.abs() < 0.02 && (var - 0.03).abs() < 0.004, "mean {mean}, var {var}");
    }
}
