//! What every task on our Go1-class model (models/go1.xml) shares beyond the robot layer: the
//! named sensors, the base state from the IMU, floor contacts, soft joint limits, the noisy
//! proprioceptive observation, and placing the robot just above the floor at reset.

use crate::deploy::{self, DeployConfig, Deployment};
use crate::mujoco_env::{object_id, sensor_adr, shared_model};
use crate::robot::{ActuationConfig, DomainRandomization, Robot, uniform_noise};
use crate::{BoxSpace, TaskError, TaskParams, TaskSpec, TaskState};
use mujoco_rs::prelude::*;
use serde::{Serialize, de::DeserializeOwned};

pub const LEGS: [&str; 4] = ["FR", "FL", "RR", "RL"];
pub const JOINTS: usize = 12;
/// Foot sphere radius (models/go1.xml).
pub const FOOT_RADIUS: f64 = 0.023;

/// Named places in the model, looked up once.
pub struct Ids {
    pub imu: usize,
    pub gyro: usize,
    pub linvel: usize,
    /// Foot–floor contact sensors, in [`LEGS`] order.
    pub feet: [usize; 4],
    pub foot_sites: [usize; 4],
    pub trunk_contact: usize,
    /// Thigh contact sensors of every leg, then calf ones, each in [`LEGS`] order.
    pub limb_contacts: [usize; 8],
    pub trunk: usize,
}

impl Ids {
    fn find(m: &MjModel, task: &'static str) -> Result<Self, TaskError> {
        let s = |n: &str| sensor_adr(m, task, n);
        let leg = |suffix: &str| -> Result<[usize; 4], TaskError> {
            let v: Vec<usize> = LEGS.iter().map(|l| s(&format!("{l}_{suffix}"))).collect::<Result<_, _>>()?;
            Ok(v.try_into().expect("four legs"))
        };
        let sites: Vec<usize> = LEGS
            .iter()
            .map(|l| object_id(m, task, MjtObjBase::mjOBJ_SITE, &format!("{l}_foot_site")))
            .collect::<Result<_, _>>()?;
        let (thigh, calf) = (leg("thigh_contact")?, leg("calf_contact")?);
        let mut limb = [0; 8];
        limb[..4].copy_from_slice(&thigh);
        limb[4..].copy_from_slice(&calf);
        Ok(Self {
            imu: object_id(m, task, MjtObjBase::mjOBJ_SITE, "imu")?,
            gyro: s("gyro")?,
            linvel: s("local_linvel")?,
            feet: leg("foot_contact")?,
            foot_sites: sites.try_into().expect("four legs"),
            trunk_contact: s("trunk_contact")?,
            limb_contacts: limb,
            trunk: object_id(m, task, MjtObjBase::mjOBJ_BODY, "trunk")?,
        })
    }
}

/// What the robot's sensors say after a step, clean.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BaseState {
    /// Base-frame linear and angular velocity.
    pub lin_vel: [f64; 3],
    pub ang_vel: [f64; 3],
    /// Gravity direction in the base frame (legged_gym `projected_gravity`).
    pub gravity: [f64; 3],
}

/// The Go1 robot of one env with its named sensors and soft joint limits.
pub struct Quadruped {
    pub robot: Robot,
    pub ids: Ids,
    /// Joint soft limits (lower, upper), in actuator order.
    pub soft_limits: Vec<[f64; 2]>,
}

impl Quadruped {
    /// Soft limits are the joint range scaled by `soft_limit` about its centre (legged_gym).
    pub fn new(
        task: &'static str,
        actuation: ActuationConfig,
        dr: DomainRandomization,
        max_episode_steps: usize,
        soft_limit: f64,
    ) -> Result<Self, TaskError> {
        let robot = Robot::new(task, shared_model(task, "go1")?, "floor", actuation, dr, max_episode_steps)?;
        let ids = Ids::find(robot.sim.model(), task)?;
        let model = robot.sim.model();
        let trn = model.actuator_trnid();
        let soft_limits = (0..JOINTS)
            .map(|j| {
                let [lo, hi] = model.jnt_range()[trn[j][0] as usize];
                let (mid, half) = ((lo + hi) / 2.0, (hi - lo) / 2.0 * soft_limit);
                [mid - half, mid + half]
            })
            .collect();
        Ok(Self { robot, ids, soft_limits })
    }

    /// Base velocities and gravity from the IMU, clean.
    pub fn base_state(&self) -> BaseState {
        let d = &self.robot.sim.data;
        let s = d.sensordata();
        let r = d.site_xmat()[self.ids.imu];
        BaseState {
            lin_vel: [s[self.ids.linvel], s[self.ids.linvel + 1], s[self.ids.linvel + 2]],
            ang_vel: [s[self.ids.gyro], s[self.ids.gyro + 1], s[self.ids.gyro + 2]],
            // R^T·(0, 0, −1): minus the bottom row of the site's rotation.
            gravity: [-r[6], -r[7], -r[8]],
        }
    }

    /// The IMU's height above the floor.
    pub fn imu_height(&self) -> f64 {
        self.robot.sim.data.site_xpos()[self.ids.imu][2]
    }

    /// The trunk's axes in the world: column `k` of its rotation (0 = forward x, 2 = up z).
    pub fn trunk_axis(&self, k: usize) -> [f64; 3] {
        let r = self.robot.sim.data.xmat()[self.ids.trunk];
        [r[k], r[3 + k], r[6 + k]]
    }

    pub fn contact(&self, adr: usize) -> bool {
        self.robot.sim.data.sensordata()[adr] > 0.0
    }

    pub fn foot_contacts(&self) -> [bool; 4] {
        self.ids.feet.map(|a| self.contact(a))
    }

    pub fn joint_pos(&self) -> [f64; JOINTS] {
        std::array::from_fn(|j| self.robot.joint_pos(j))
    }

    pub fn joint_vel(&self) -> [f64; JOINTS] {
        std::array::from_fn(|j| self.robot.joint_vel(j))
    }

    /// The `home` keyframe's qpos and the joints' ranges, in actuator order.
    pub fn home(&self) -> (Vec<f64>, Vec<[f64; 2]>) {
        let model = self.robot.sim.model();
        let home = model.name_to_id(MjtObjBase::mjOBJ_KEY, "home").expect("checked in Robot::new");
        let nq = model.ffi().nq as usize;
        let trn = model.actuator_trnid();
        let ranges = (0..JOINTS).map(|j| model.jnt_range()[trn[j][0] as usize]).collect();
        (model.key_qpos()[home * nq..(home + 1) * nq].to_vec(), ranges)
    }

    /// Set the state with the trunk raised or lowered so the lowest foot starts `clearance`
    /// above the floor, whatever the joint draw, and restart the controller and episode clock.
    pub fn place(&mut self, mut qpos: Vec<f64>, qvel: &[f64], clearance: f64) {
        self.robot.sim.set_state(&qpos, qvel);
        let sites = self.robot.sim.data.site_xpos();
        let lowest = self.ids.foot_sites.iter().map(|&s| sites[s][2]).fold(f64::INFINITY, f64::min);
        qpos[2] += clearance + FOOT_RADIUS - lowest;
        self.robot.sim.set_state(&qpos, qvel);
        self.robot.restart();
        self.robot.sim.limit.restart();
    }

    /// This episode's dynamics draw, for the run's record (none with DR off).
    pub fn randomization(&self) -> Vec<(String, f64)> {
        if self.robot.dr.enabled { self.robot.draw_named() } else { Vec::new() }
    }

    /// The robot layer's and the simulator's state, with the task's own (its episode
    /// bookkeeping) as serde data.
    pub fn save_state(&self, task: &'static str, episode: &impl Serialize) -> TaskState {
        self.robot.save_state(task, episode)
    }

    /// Restore [`Quadruped::save_state`]; returns the task's episode state. A Go1 episode state
    /// saved as a flat list (before it moved to serde) is refused with a message.
    pub fn load_state<E: DeserializeOwned>(&mut self, s: &TaskState, task: &'static str) -> Result<E, TaskError> {
        self.robot.load_state(s, task, |_| None)
    }

    /// A Go1 task's spec: the observation unbounded, the actions clipped at ±100 as legged_gym
    /// clips them (the policy's own scale is ~1), one policy step of the actuation's `ctrl_dt`.
    pub fn task_spec(
        &self,
        name: &'static str,
        obs_dim: usize,
        reward_terms: &'static [&'static str],
        max_episode_steps: usize,
        critic_obs_dim: usize,
    ) -> TaskSpec {
        TaskSpec {
            name,
            observation: BoxSpace::symmetric(obs_dim, f32::INFINITY),
            action: BoxSpace::symmetric(JOINTS, 100.0),
            control_dt: self.robot.actuation.ctrl_dt,
            max_episode_steps,
            substeps: self.robot.sim.frame_skip,
            reward_terms,
            critic_obs_dim,
        }
    }

    /// [`Quadruped::noisy_proprioception`] without the noise, for a privileged critic.
    pub fn proprioception(&self, between: &[f64], last_action: &[f64]) -> Vec<f64> {
        let b = self.base_state();
        let mut o = Vec::with_capacity(9 + between.len() + 3 * JOINTS + 7);
        o.extend(b.lin_vel.map(|v| 2.0 * v));
        o.extend(b.ang_vel.map(|v| 0.25 * v));
        o.extend(b.gravity);
        o.extend_from_slice(between);
        o.extend(self.joint_pos().iter().zip(&self.robot.default_pose).map(|(q, d)| q - d));
        o.extend(self.joint_vel().map(|v| 0.05 * v));
        o.extend_from_slice(last_action);
        o
    }

    /// What only a privileged critic sees: the foot contacts (4), the trunk height, and the
    /// episode's draw of floor friction and trunk mass scale.
    pub fn privileged_state(&self) -> [f64; 7] {
        let c = self.foot_contacts().map(|c| c as u8 as f64);
        let trunk = self.ids.trunk;
        let draw = &self.robot.draw;
        [c[0], c[1], c[2], c[3], self.robot.sim.data.xpos()[trunk][2], draw.friction, draw.mass_scale[trunk - 1]]
    }

    /// legged_gym's proprioception with the DR's uniform sensor noise, in raw units before the
    /// scaling: base linear velocity ·2, angular velocity ·0.25, projected gravity, then (after
    /// `between`, e.g. a command) joint angles − default, joint velocities ·0.05, last action.
    pub fn noisy_proprioception(&mut self, between: &[f64], last_action: &[f64]) -> Vec<f64> {
        let b = self.base_state();
        let q = self.joint_pos();
        let qd = self.joint_vel();
        let default = self.robot.default_pose.clone();
        let dr = &self.robot.dr;
        let levels = [dr.lin_vel_noise, dr.ang_vel_noise, dr.gravity_noise, dr.joint_pos_noise, dr.joint_vel_noise]
            .map(|l| dr.level(l));
        let rng = &mut self.robot.sim.rng;
        let mut noisy = |x: f64, level: f64| x + uniform_noise(rng, level);
        let mut o = Vec::with_capacity(9 + between.len() + 3 * JOINTS);
        o.extend(b.lin_vel.map(|v| 2.0 * noisy(v, levels[0])));
        o.extend(b.ang_vel.map(|v| 0.25 * noisy(v, levels[1])));
        o.extend(b.gravity.map(|g| noisy(g, levels[2])));
        o.extend_from_slice(between);
        o.extend(q.iter().zip(&default).map(|(x, d)| noisy(x - d, levels[3])));
        o.extend(qd.iter().map(|x| 0.05 * noisy(*x, levels[4])));
        o.extend_from_slice(last_action);
        o
    }
}

/// Write observation values clipped at ±100 (legged_gym `clip_observations`).
pub fn write_obs(values: impl IntoIterator<Item = f64>, obs: &mut [f32]) {
    for (dst, v) in obs.iter_mut().zip(values) {
        *dst = v.clamp(-100.0, 100.0) as f32;
    }
}

/// How far joints are beyond their soft limits, summed.
pub fn dof_pos_limits(q: &[f64], soft: &[[f64; 2]]) -> f64 {
    q.iter().zip(soft).map(|(q, [lo, hi])| (lo - q).max(0.0) + (q - hi).max(0.0)).sum()
}

/// The policy steps in an episode of `episode_s` seconds (an error if that is none).
pub fn episode_steps(task: &'static str, episode_s: f64, ctrl_dt: f64) -> Result<usize, TaskError> {
    let steps = (episode_s / ctrl_dt).round() as usize;
    if steps == 0 {
        return Err(TaskError::Config { task, reason: "task.episode_s must be at least one ctrl_dt".into() });
    }
    Ok(steps)
}

/// The weighted terms (`scale · raw · dt`) and their total, the last term being the
/// termination's: with `only_positive` the sum of the others is clipped at zero before it is
/// added (legged_gym `only_positive_rewards`; Playground clips its whole sum, the same while
/// the termination scale is 0).
pub fn weigh<const N: usize>(raw: &[f64; N], scales: &[f64; N], dt: f64, only_positive: bool) -> ([f64; N], f64) {
    let w: [f64; N] = std::array::from_fn(|i| raw[i] * scales[i] * dt);
    let sum: f64 = w[..N - 1].iter().sum();
    let total = if only_positive { sum.max(0.0) } else { sum };
    (w, total + w[N - 1])
}

/// The Go1 tasks' deployment: `[deploy]`'s defaults (the paper's hardware stand-in), the
/// episode length as `episode_s`, the motor curve and latency in `actuation`, and the paper's
/// training randomisation widened.
pub const DEPLOYMENT: Deployment = Deployment { defaults: DeployConfig::default, nominal: nominal_run, held_out };

fn nominal_run(trained: &TaskParams, cfg: &DeployConfig) -> Result<TaskParams, TaskError> {
    let mut task = trained.clone();
    task.options.insert("episode_s".into(), toml::Value::Float(cfg.duration_s));
    Ok(task)
}

fn held_out(trained: &TaskParams, cfg: &DeployConfig, latency: usize) -> Result<TaskParams, TaskError> {
    let mut task = nominal_run(trained, cfg)?;
    deploy::set_actuation(&mut task, latency, Some(cfg.motor_max_speed));
    deploy::set_randomization(&mut task, &cfg.randomization(DomainRandomization::default()));
    Ok(task)
}
