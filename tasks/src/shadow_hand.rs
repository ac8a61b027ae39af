//! In-hand cube reorientation with a Shadow-class hand: IsaacGymEnvs' `ShadowHand` task
//! (`tasks/shadow_hand.py`, `cfg/task/ShadowHand.yaml`, after OpenAI et al. 2020) on our
//! models/hand.xml (docs/tasks.md §3).
//!
//! The hand holds a 5 cm cube palm-up and must turn it to a goal orientation, shown by a
//! non-colliding marker. Each success (within 0.1 rad of the goal) pays the bonus and draws a
//! new goal without ending the episode; the episode ends when the cube falls (0.24 m from the
//! goal position) or after 10 s.
//!
//! As IsaacGymEnvs, with these deltas:
//! - 60 Hz control on a 1/480 s MuJoCo step × 8 (PhysX: 1/60 s × 2 substeps); the model's
//!   position servos (kp 1, wrist 5) are IsaacGym's "drive mode from MJCF".
//! - A new goal is drawn in the step that reaches the old one, so its observation already shows
//!   the new goal (IsaacGym swaps it at the next step's start).
//! - The episode is 600 steps (IsaacGym's counter resets at 599).
//! - The fingertip states and force–torque sensors are MuJoCo's after `mj_step`, i.e. those of
//!   the last substep's start (1/480 s old); the joint, cube and goal values are current.
//! - Quaternions are MuJoCo's (w, x, y, z) where IsaacGym's are (x, y, z, w).
//! - `dof_force` is MuJoCo's actuator force on each joint (`qfrc_actuator`); the fingertip
//!   force–torque is a `force` + `torque` sensor at each fingertip site.
//! - Domain randomisation (off by default, as IsaacGym's `randomize: False`) uses the robot
//!   layer's table with IsaacGym's ranges drawn uniformly (IsaacGym: log-uniform for the gains):
//!   action noise 0.05, masses ×[0.5, 1.5], kp ×[0.75, 1.5], joint damping ×[0.3, 3], cube
//!   friction [0.7, 1.3] (the cube has contact priority, so its friction is the contact's), and
//!   joint-angle and velocity noise 0.002 (IsaacGym: N(0, 0.002) on the whole observation).

use crate::deploy::{self, DeployConfig, Deployment};
use crate::mujoco_env::{Physics, object_id, shared_model};
use crate::robot::{ActuationConfig, DomainRandomization, Robot, onto_defaults};
use crate::rotation::{Quat, V3, mat_vec, norm2, quat_conj, quat_mul, quat_to_mat, sub};
use crate::{BoxSpace, StepResult, Task, TaskError, TaskParams, TaskSpec, TaskState, reseed};
use mujoco_rs::prelude::*;
use rand::Rng;
use serde::{Deserialize, Deserializer, Serialize};

pub const NAME: &str = "shadow_hand";
/// Hand joints (qpos[0..24]); the cube's free joint follows.
pub const HAND_JOINTS: usize = 24;
pub const ACT_DIM: usize = 20;
pub const FINGERTIPS: [&str; 5] =
    ["robot0:ffdistal", "robot0:mfdistal", "robot0:rfdistal", "robot0:lfdistal", "robot0:thdistal"];
/// Where the cube spawns (GR's `manipulate_block.xml`), 9 cm above the upturned palm.
pub const CUBE_SPAWN: V3 = [1.0, 0.87, 0.2];
/// The goal position is the spawn lowered by 4 cm (IsaacGym's `goal_init_state[2] -= 0.04`).
pub const GOAL_DROP: f64 = 0.04;
/// Where the goal marker is drawn, from the goal position: beside the hand, as IsaacGym draws
/// its goal cube displaced from the hand.
pub const MARKER_OFFSET: V3 = [-0.12, 0.0, 0.06];

/// The reward terms, in the order of [`RewardScales::table`] and of `reward/<term>` in logs.
pub const TERMS: &[&str] = &["distance", "rotation", "action", "reach_goal", "fall"];

/// `[task.reward_scales]`: IsaacGymEnvs' `ShadowHand.yaml` values.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RewardScales {
    /// × ‖p_cube − p_goal‖ (`distRewardScale`).
    pub distance: f64,
    /// × 1/(|rot_dist| + rot_eps) (`rotRewardScale`).
    pub rotation: f64,
    /// × Σa² (`actionPenaltyScale`).
    pub action: f64,
    /// Once per goal reached (`reachGoalBonus`).
    pub reach_goal: f64,
    /// When the cube falls (`fallPenalty`).
    pub fall: f64,
}

impl Default for RewardScales {
    fn default() -> Self {
        Self { distance: -10.0, rotation: 1.0, action: -0.0002, reach_goal: 250.0, fall: 0.0 }
    }
}

impl RewardScales {
    pub fn table(&self) -> [f64; 5] {
        [self.distance, self.rotation, self.action, self.reach_goal, self.fall]
    }
}

/// IsaacGymEnvs' observation sets (`obs_type`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ObsType {
    /// Fingertip positions, cube position, cube-to-goal rotation, last action: 42.
    Openai,
    /// Joint angles, cube and goal poses, their rotation, fingertip positions, last action: 77.
    FullNoVel,
    /// `full_no_vel` with joint and cube velocities and whole fingertip states: 157.
    Full,
    /// `full` with joint forces and fingertip force–torque sensors: 211 (the default).
    FullState,
}

/// One block of an observation, in IsaacGymEnvs' order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Block {
    JointAngles,
    JointVelocities,
    JointForces,
    CubePose,
    CubeVelocity,
    CubePosition,
    GoalPose,
    RelativeRotation,
    FingertipPositions,
    FingertipStates,
    FingertipWrenches,
    LastAction,
}

impl Block {
    fn len(self) -> usize {
        match self {
            Block::JointAngles | Block::JointVelocities | Block::JointForces => HAND_JOINTS,
            Block::CubePose | Block::GoalPose => 7,
            Block::CubeVelocity => 6,
            Block::CubePosition => 3,
            Block::RelativeRotation => 4,
            Block::FingertipPositions => 15,
            Block::FingertipStates => 65,
            Block::FingertipWrenches => 30,
            Block::LastAction => ACT_DIM,
        }
    }
}

impl ObsType {
    fn blocks(self) -> &'static [Block] {
        use Block::*;
        match self {
            ObsType::Openai => &[FingertipPositions, CubePosition, RelativeRotation, LastAction],
            ObsType::FullNoVel => &[JointAngles, CubePose, GoalPose, RelativeRotation, FingertipPositions, LastAction],
            ObsType::Full => &[
                JointAngles,
                JointVelocities,
                CubePose,
                CubeVelocity,
                GoalPose,
                RelativeRotation,
                FingertipStates,
                LastAction,
            ],
            ObsType::FullState => &[
                JointAngles,
                JointVelocities,
                JointForces,
                CubePose,
                CubeVelocity,
                GoalPose,
                RelativeRotation,
                FingertipStates,
                FingertipWrenches,
                LastAction,
            ],
        }
    }

    pub fn dim(self) -> usize {
        self.blocks().iter().map(|b| b.len()).sum()
    }
}

/// `[task.actuation]`: timing and latency (the gains are the model's servos').
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HandActuation {
    /// Seconds per policy step (IsaacGym `dt 1/60`, `controlFrequencyInv 1`).
    pub ctrl_dt: f64,
    /// MuJoCo timestep (docs/tasks.md §3.2: 1/480 s, 8 per control step).
    pub sim_dt: f64,
    pub latency_steps: usize,
}

impl Default for HandActuation {
    fn default() -> Self {
        Self { ctrl_dt: 1.0 / 60.0, sim_dt: 1.0 / 480.0, latency_steps: 0 }
    }
}

/// Which orientations the cube spawns in and the goals are drawn from (Gymnasium-Robotics'
/// `target_rotation` of `HandManipulateBlock`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum GoalRotation {
    /// IsaacGymEnvs: cube and goals `quat(x, π·u0) · quat(y, π·u1)` ([`random_rotation`]).
    #[default]
    Xyz,
    /// `HandManipulateBlockRotateZ`: the cube spawns flat on the palm at a random yaw and each
    /// goal is a random yaw, so the cube is only spun about the vertical: the easier task for
    /// budgets far below the paper's (docs/tasks.md §9, "reduced command ranges").
    Z,
}

impl GoalRotation {
    /// The cube's orientation at reset.
    pub fn spawn(self, rng: &mut impl Rng) -> Quat {
        match self {
            Self::Xyz => random_rotation(rng),
            Self::Z => yaw(std::f64::consts::PI * rng.random_range(-1.0..1.0)),
        }
    }

    /// The goal after `from` (the spawn orientation, then each reached goal). `range` ∈ (0, 1]
    /// bounds a Z goal's turn from `from` to `range·π`; at 1 every yaw is as likely.
    pub fn next_goal(self, from: Quat, range: f64, rng: &mut impl Rng) -> Quat {
        match self {
            Self::Xyz => random_rotation(rng),
            Self::Z => quat_mul(from, yaw(range * std::f64::consts::PI * rng.random_range(-1.0..1.0))),
        }
    }
}

/// A turn of `angle` about the world's vertical.
fn yaw(angle: f64) -> Quat {
    [(angle / 2.0).cos(), 0.0, 0.0, (angle / 2.0).sin()]
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ShadowHandConfig {
    pub obs_type: ObsType,
    pub goal_rotation: GoalRotation,
    /// With `goal_rotation = "z"`: each goal turns at most `goal_range·π` from the last (from the
    /// spawn yaw for the first), a shorter reach for short budgets. 1 (the default) draws every
    /// yaw alike; below 1 it needs `goal_rotation = "z"`.
    pub goal_range: f64,
    /// IsaacGym `useRelativeControl`: targets move by `relative_speed · ctrl_dt · a` from the
    /// last ones, instead of `a` mapping onto the joint range.
    pub relative_control: bool,
    /// IsaacGym `dofSpeedScale` 20 rad/s.
    pub relative_speed: f64,
    /// IsaacGym `actionsMovingAverage`: the target is `α·new + (1 − α)·last` (1 = none).
    pub actions_moving_average: f64,
    pub episode_steps: usize,
    /// A goal is reached within this rotation distance, rad (`successTolerance`).
    pub success_tolerance: f64,
    /// `rot_eps` of the rotation term.
    pub rot_eps: f64,
    /// The cube has fallen this far from the goal position, m (`fallDistance`).
    pub fall_distance: f64,
    /// Cube position noise at reset, per axis, m (`resetPositionNoise`).
    pub reset_position_noise: f64,
    /// Hand joints at reset: `q0 + noise·U(lo − q0, hi − q0)` (`resetDofPosRandomInterval`).
    pub reset_dof_pos_noise: f64,
    /// Hand joint velocities at reset: `noise·U(−1, 1)` (`resetDofVelRandomInterval`).
    pub reset_dof_vel_noise: f64,
    /// Observations are clipped to ±this (`clipObservations`).
    pub clip_observations: f64,
    pub reward_scales: RewardScales,
    pub actuation: HandActuation,
    #[serde(deserialize_with = "hand_dr")]
    pub domain_randomization: DomainRandomization,
}

impl Default for ShadowHandConfig {
    fn default() -> Self {
        Self {
            obs_type: ObsType::FullState,
            goal_rotation: GoalRotation::Xyz,
            goal_range: 1.0,
            relative_control: false,
            relative_speed: 20.0,
            actions_moving_average: 1.0,
            episode_steps: 600,
            success_tolerance: 0.1,
            rot_eps: 0.1,
            fall_distance: 0.24,
            reset_position_noise: 0.01,
            reset_dof_pos_noise: 0.2,
            reset_dof_vel_noise: 0.0,
            clip_observations: 5.0,
            reward_scales: RewardScales::default(),
            actuation: HandActuation::default(),
            domain_randomization: hand_dr_defaults(),
        }
    }
}

/// IsaacGymEnvs' `ShadowHand.yaml` randomisation ranges, off by default as there.
pub fn hand_dr_defaults() -> DomainRandomization {
    // The quadrupeds' base-state noise and contact flips have nothing to act on here.
    let none = 0.0;
    DomainRandomization {
        enabled: false,
        action_noise: 0.05,
        mass_scale: [0.5, 1.5],
        kp_scale: [0.75, 1.5],
        kd_scale: [0.3, 3.0],
        friction: [0.7, 1.3],
        joint_pos_noise: 0.002,
        joint_vel_noise: 0.002,
        gravity_noise: none,
        lin_vel_noise: none,
        ang_vel_noise: none,
        contact_flip: none,
        ..DomainRandomization::default()
    }
}

fn hand_dr<'de, D: Deserializer<'de>>(d: D) -> Result<DomainRandomization, D::Error> {
    use serde::de::Error;
    onto_defaults(toml::Value::deserialize(d)?, hand_dr_defaults()).map_err(D::Error::custom)
}

/// The hand's held-out dynamics. IsaacGym trains it with randomisation off, so "beyond
/// training" is beyond the ranges of [`hand_dr_defaults`]: a slipperier cube than its
/// [0.7, 1.3], hand and cube heavier than its [0.5, 1.5], sensor noise twice its levels, a
/// nudge of the cube, and the latency of a real hand's bus. Its position servos have no
/// torque–speed curve in our robot layer, so `motor_max_speed` stays 0. One whole episode
/// (600 steps, 10 s) is one trajectory.
pub fn deploy_defaults() -> DeployConfig {
    DeployConfig {
        duration_s: 10.0,
        latency_steps: [1, 2],
        motor_max_speed: 0.0,
        sensor_noise_scale: 2.0,
        friction: [0.4, 0.6],
        mass_scale: [1.5, 1.8],
        push_velocity: [0.05, 0.1],
        push_at_s: [2.0, 4.0],
    }
}

/// The hand's deployment: the episode length as `episode_steps`, latency in `actuation`, and
/// IsaacGym's randomisation table widened by [`deploy_defaults`]' kind of `[deploy]`.
pub const DEPLOYMENT: Deployment = Deployment { defaults: deploy_defaults, nominal: nominal_run, held_out };

fn nominal_run(trained: &TaskParams, cfg: &DeployConfig) -> Result<TaskParams, TaskError> {
    let hand: ShadowHandConfig = trained.parse(NAME)?;
    let steps = (cfg.duration_s / hand.actuation.ctrl_dt).round() as usize;
    if steps == 0 {
        return Err(TaskError::Config {
            task: NAME,
            reason: format!("deploy.duration_s = {} is shorter than one policy step", cfg.duration_s),
        });
    }
    let mut task = trained.clone();
    task.options.insert("episode_steps".into(), toml::Value::Integer(steps as i64));
    Ok(task)
}

fn held_out(trained: &TaskParams, cfg: &DeployConfig, latency: usize) -> Result<TaskParams, TaskError> {
    if cfg.motor_max_speed != 0.0 {
        return Err(TaskError::Config {
            task: NAME,
            reason: format!(
                "deploy.motor_max_speed = {}: the hand's position servos have no torque–speed curve; set it to 0 \
             (a run trained before the hand had its own deployment keeps the Go1's [deploy]: `deploy --task-defaults`)",
                cfg.motor_max_speed
            ),
        });
    }
    let mut task = nominal_run(trained, cfg)?;
    deploy::set_actuation(&mut task, latency, None);
    deploy::set_randomization(&mut task, &cfg.randomization(hand_dr_defaults()));
    Ok(task)
}

/// IsaacGym's `randomize_rotation`: `quat(x, π·u0) · quat(y, π·u1)`, u ~ U(−1, 1) (not uniform
/// on SO(3)).
pub fn random_rotation(rng: &mut impl Rng) -> Quat {
    let (u0, u1): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
    let about = |axis: usize, angle: f64| {
        let mut q = [(angle / 2.0).cos(), 0.0, 0.0, 0.0];
        q[1 + axis] = (angle / 2.0).sin();
        q
    };
    quat_mul(about(0, std::f64::consts::PI * u0), about(1, std::f64::consts::PI * u1))
}

/// IsaacGym's rotation distance `2·asin(min(‖(q_cube · q_goal*)_xyz‖, 1))`, rad in [0, π].
pub fn rotation_distance(cube: Quat, goal: Quat) -> f64 {
    let d = quat_mul(cube, quat_conj(goal));
    2.0 * (d[1] * d[1] + d[2] * d[2] + d[3] * d[3]).sqrt().min(1.0).asin()
}

/// `scale · ‖p_cube − p_goal‖`.
pub fn distance_term(scale: f64, distance: f64) -> f64 {
    scale * distance
}

/// `scale / (|rot_dist| + ε)`.
pub fn rotation_term(scale: f64, rot_dist: f64, eps: f64) -> f64 {
    scale / (rot_dist.abs() + eps)
}

/// `scale · Σa²` on the clipped action.
pub fn action_term(scale: f64, action: &[f32]) -> f64 {
    scale * crate::mujoco_env::sum_squares(action)
}

/// Per-episode task state: part of the saved state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Episode {
    goal: Quat,
    last_action: [f64; ACT_DIM],
    successes: usize,
    fell: bool,
    rot_error_sum: f64,
    steps: usize,
}

impl Episode {
    const LEN: usize = 4 + ACT_DIM + 4;

    fn new() -> Self {
        Self {
            goal: [1.0, 0.0, 0.0, 0.0],
            last_action: [0.0; ACT_DIM],
            successes: 0,
            fell: false,
            rot_error_sum: 0.0,
            steps: 0,
        }
    }

    /// Reads the flat layout of states saved before the episode moved to serde.
    fn from_flat(v: &[f64]) -> Option<Self> {
        if v.len() != Self::LEN {
            return None;
        }
        let tail = &v[4 + ACT_DIM..];
        Some(Self {
            goal: v[..4].try_into().ok()?,
            last_action: v[4..4 + ACT_DIM].try_into().ok()?,
            successes: tail[0] as usize,
            fell: tail[1] != 0.0,
            rot_error_sum: tail[2],
            steps: tail[3] as usize,
        })
    }
}

/// Model addresses the task reads.
struct Ids {
    cube_qpos: usize,
    cube_dof: usize,
    marker_mocap: usize,
    fingertips: [usize; 5],
    /// The 24 hand joints' ranges, for `unscale`.
    joint_range: Vec<[f64; 2]>,
}

impl Ids {
    fn find(model: &MjModel) -> Result<Self, TaskError> {
        let joint = object_id(model, NAME, MjtObjBase::mjOBJ_JOINT, "object:joint")?;
        let target = object_id(model, NAME, MjtObjBase::mjOBJ_BODY, "target")?;
        let mocap = model.body_mocapid()[target];
        if mocap < 0 {
            return Err(TaskError::Model { task: NAME, reason: "body 'target' must be a mocap body".into() });
        }
        let mut fingertips = [0; 5];
        for (f, name) in fingertips.iter_mut().zip(FINGERTIPS) {
            *f = object_id(model, NAME, MjtObjBase::mjOBJ_BODY, name)?;
        }
        if model.ffi().nsensordata < 30 {
            return Err(TaskError::Model {
                task: NAME,
                reason: "the fingertip force/torque sensors come first: 30 values".into(),
            });
        }
        Ok(Self {
            cube_qpos: model.jnt_qposadr()[joint] as usize,
            cube_dof: model.jnt_dofadr()[joint] as usize,
            marker_mocap: mocap as usize,
            fingertips,
            joint_range: model.jnt_range()[..HAND_JOINTS].to_vec(),
        })
    }
}

pub struct ShadowHand {
    cfg: ShadowHandConfig,
    robot: Robot,
    ids: Ids,
    spec: TaskSpec,
    /// Mid-range and half-range of each actuated joint: IsaacGym's `scale(a, lower, upper)`.
    mid: Vec<f64>,
    half: Vec<f64>,
    goal_pos: V3,
    ep: Episode,
    terms: [f64; 5],
    /// The observation before its clip, kept to reuse its buffer.
    obs_values: Vec<f64>,
}

impl ShadowHand {
    pub fn new(cfg: ShadowHandConfig) -> Result<Self, TaskError> {
        let config = |reason: String| TaskError::Config { task: NAME, reason };
        if cfg.episode_steps == 0 {
            return Err(config("task.episode_steps must be at least 1".into()));
        }
        if !(cfg.actions_moving_average > 0.0 && cfg.actions_moving_average <= 1.0) {
            return Err(config(format!(
                "task.actions_moving_average = {} must be in (0, 1] (1 = no smoothing)",
                cfg.actions_moving_average
            )));
        }
        if !(cfg.goal_range > 0.0 && cfg.goal_range <= 1.0) {
            return Err(config(format!("task.goal_range = {} must be in (0, 1]", cfg.goal_range)));
        }
        if cfg.goal_range < 1.0 && cfg.goal_rotation != GoalRotation::Z {
            return Err(config(format!(
                "task.goal_range = {} needs task.goal_rotation = \"z\" (IsaacGym's xyz goals are drawn afresh)",
                cfg.goal_range
            )));
        }
        for (name, v) in [
            ("success_tolerance", cfg.success_tolerance),
            ("rot_eps", cfg.rot_eps),
            ("fall_distance", cfg.fall_distance),
            ("clip_observations", cfg.clip_observations),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(config(format!("task.{name} = {v} must be a positive number")));
            }
        }
        for (name, v) in [
            ("relative_speed", cfg.relative_speed),
            ("reset_position_noise", cfg.reset_position_noise),
            ("reset_dof_pos_noise", cfg.reset_dof_pos_noise),
            ("reset_dof_vel_noise", cfg.reset_dof_vel_noise),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(config(format!("task.{name} = {v} must be >= 0")));
            }
        }
        let a = &cfg.actuation;
        let actuation = ActuationConfig {
            ctrl_dt: a.ctrl_dt,
            sim_dt: a.sim_dt,
            latency_steps: a.latency_steps,
            ..Default::default()
        };
        let dr = cfg.domain_randomization.clone();
        let robot = Robot::new(NAME, shared_model(NAME, "hand")?, "object", actuation, dr, cfg.episode_steps)?;
        let ids = Ids::find(robot.sim.model())?;
        let ranges = robot.sim.model().actuator_ctrlrange().to_vec();
        let mid = ranges.iter().map(|[lo, hi]| (lo + hi) / 2.0).collect();
        let half = ranges.iter().map(|[lo, hi]| (hi - lo) / 2.0).collect();
        let mut spec = robot.sim.spec(NAME, cfg.obs_type.dim(), ACT_DIM, 1.0, TERMS);
        let c = cfg.clip_observations as f32;
        spec.observation = BoxSpace::symmetric(cfg.obs_type.dim(), c);
        let goal_pos = [CUBE_SPAWN[0], CUBE_SPAWN[1], CUBE_SPAWN[2] - GOAL_DROP];
        Ok(Self {
            cfg,
            robot,
            ids,
            spec,
            mid,
            half,
            goal_pos,
            ep: Episode::new(),
            terms: [0.0; 5],
            obs_values: Vec::new(),
        })
    }

    pub fn from_params(p: &TaskParams) -> Result<Self, TaskError> {
        Self::new(p.parse(NAME)?)
    }

    pub fn config(&self) -> &ShadowHandConfig {
        &self.cfg
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    pub fn cube_position(&self) -> V3 {
        let q = self.robot.sim.data.qpos();
        std::array::from_fn(|k| q[self.ids.cube_qpos + k])
    }

    pub fn cube_orientation(&self) -> Quat {
        let q = self.robot.sim.data.qpos();
        std::array::from_fn(|k| q[self.ids.cube_qpos + 3 + k])
    }

    pub fn goal_orientation(&self) -> Quat {
        self.ep.goal
    }

    pub fn goal_position(&self) -> V3 {
        self.goal_pos
    }

    /// Goals reached this episode.
    pub fn successes(&self) -> usize {
        self.ep.successes
    }

    /// Put the cube at a pose, at rest (tests and inspection); runs `mj_forward`.
    pub fn set_cube_pose(&mut self, pos: V3, quat: Quat) {
        let (qa, da) = (self.ids.cube_qpos, self.ids.cube_dof);
        let mut qpos = self.robot.sim.data.qpos().to_vec();
        let mut qvel = self.robot.sim.data.qvel().to_vec();
        qpos[qa..qa + 3].copy_from_slice(&pos);
        qpos[qa + 3..qa + 7].copy_from_slice(&quat);
        qvel[da..da + 6].fill(0.0);
        self.robot.sim.set_state(&qpos, &qvel);
        self.place_marker();
    }

    /// Set the goal orientation (tests and inspection).
    pub fn set_goal(&mut self, goal: Quat) {
        self.ep.goal = goal;
        self.place_marker();
    }

    fn place_marker(&mut self) {
        let m = self.ids.marker_mocap;
        let pos: V3 = std::array::from_fn(|k| self.goal_pos[k] + MARKER_OFFSET[k]);
        self.robot.sim.data.mocap_pos_mut()[m] = pos;
        self.robot.sim.data.mocap_quat_mut()[m] = self.ep.goal;
    }

    fn cube_velocity(&self) -> (V3, V3) {
        let v = self.robot.sim.data.qvel();
        let d = self.ids.cube_dof;
        // A free joint's angular velocity is in the body frame; IsaacGym's is the world's.
        let w_local = [v[d + 3], v[d + 4], v[d + 5]];
        ([v[d], v[d + 1], v[d + 2]], mat_vec(&quat_to_mat(self.cube_orientation()), w_local))
    }

    fn goal_distance(&self) -> f64 {
        norm2(sub(self.cube_position(), self.goal_pos)).sqrt()
    }

    fn write_block(&mut self, block: Block, out: &mut Vec<f64>) {
        let d = &self.robot.sim.data;
        let dr = &self.robot.dr;
        match block {
            Block::JointAngles => {
                let noise = dr.level(dr.joint_pos_noise);
                for j in 0..HAND_JOINTS {
                    let [lo, hi] = self.ids.joint_range[j];
                    let q = d.qpos()[j] + crate::robot::uniform_noise(&mut self.robot.sim.rng, noise);
                    out.push((2.0 * q - (hi + lo)) / (hi - lo));
                }
            }
            Block::JointVelocities => {
                let noise = dr.level(dr.joint_vel_noise);
                for j in 0..HAND_JOINTS {
                    let qd = d.qvel()[j] + crate::robot::uniform_noise(&mut self.robot.sim.rng, noise);
                    out.push(0.2 * qd);
                }
            }
            Block::JointForces => out.extend(d.qfrc_actuator()[..HAND_JOINTS].iter().map(|f| 10.0 * f)),
            Block::CubePose => {
                out.extend(self.cube_position());
                out.extend(self.cube_orientation());
            }
            Block::CubeVelocity => {
                let (v, w) = self.cube_velocity();
                out.extend(v);
                out.extend(w.map(|x| 0.2 * x));
            }
            Block::CubePosition => out.extend(self.cube_position()),
            Block::GoalPose => {
                out.extend(self.goal_pos);
                out.extend(self.ep.goal);
            }
            Block::RelativeRotation => out.extend(quat_mul(self.cube_orientation(), quat_conj(self.ep.goal))),
            Block::FingertipPositions => {
                for &b in &self.ids.fingertips {
                    out.extend(d.xpos()[b]);
                }
            }
            Block::FingertipStates => {
                for &b in &self.ids.fingertips {
                    out.extend(d.xpos()[b]);
                    out.extend(d.xquat()[b]);
                    let [wx, wy, wz, vx, vy, vz] = d.object_velocity(MjtObjBase::mjOBJ_XBODY, b, false);
                    out.extend([vx, vy, vz, wx, wy, wz]);
                }
            }
            Block::FingertipWrenches => out.extend(d.sensordata()[..30].iter().map(|f| 10.0 * f)),
            Block::LastAction => out.extend(self.ep.last_action),
        }
    }

    fn observe(&mut self, obs: &mut [f32]) {
        // Reused every step, so observing allocates nothing.
        let mut values = std::mem::take(&mut self.obs_values);
        values.clear();
        for &block in self.cfg.obs_type.blocks() {
            self.write_block(block, &mut values);
        }
        let c = self.cfg.clip_observations;
        for (o, x) in obs.iter_mut().zip(&values) {
            *o = x.clamp(-c, c) as f32;
        }
        self.obs_values = values;
    }

    /// Point the robot layer's `centre + s·a` at this step's target rule.
    fn set_target_rule(&mut self) {
        let r = &mut self.robot;
        let alpha = self.cfg.actions_moving_average;
        for j in 0..ACT_DIM {
            let last = r.target[j];
            if self.cfg.relative_control {
                r.action_centre[j] = last;
                r.action_scale[j] = self.cfg.relative_speed * self.cfg.actuation.ctrl_dt;
            } else {
                r.action_centre[j] = alpha * self.mid[j] + (1.0 - alpha) * last;
                r.action_scale[j] = alpha * self.half[j];
            }
        }
    }
}

impl Task for ShadowHand {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.robot.sim.rng, seed);
        self.robot.randomize();
        let model = self.robot.sim.model();
        let mut qpos = model.qpos0().to_vec();
        let mut qvel = vec![0.0; model.ffi().nv as usize];
        let rng = &mut self.robot.sim.rng;
        for j in 0..HAND_JOINTS {
            let [lo, hi] = self.ids.joint_range[j];
            let u: f64 = rng.random_range(0.0..1.0);
            qpos[j] += self.cfg.reset_dof_pos_noise * (lo + (hi - lo) * u - qpos[j]);
            qvel[j] = self.cfg.reset_dof_vel_noise * rng.random_range(-1.0..1.0);
        }
        let qa = self.ids.cube_qpos;
        for k in 0..3 {
            qpos[qa + k] = CUBE_SPAWN[k] + self.cfg.reset_position_noise * rng.random_range(-1.0..1.0);
        }
        let spawn = self.cfg.goal_rotation.spawn(rng);
        qpos[qa + 3..qa + 7].copy_from_slice(&spawn);
        self.ep = Episode::new();
        self.ep.goal = self.cfg.goal_rotation.next_goal(spawn, self.cfg.goal_range, rng);
        self.robot.sim.set_state(&qpos, &qvel);
        self.robot.restart();
        // IsaacGym starts the targets at the reset pose.
        for j in 0..ACT_DIM {
            self.robot.target[j] = self.robot.joint_pos(j);
        }
        self.robot.sim.limit.restart();
        self.place_marker();
        self.terms = [0.0; 5];
        self.observe(obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        let action: [f32; ACT_DIM] = std::array::from_fn(|i| action[i].clamp(-1.0, 1.0));
        self.set_target_rule();
        self.robot.apply(&action);
        for (l, a) in self.ep.last_action.iter_mut().zip(&action) {
            *l = *a as f64;
        }
        let s = &self.cfg.reward_scales;
        let dist = self.goal_distance();
        let rot = rotation_distance(self.cube_orientation(), self.ep.goal);
        let reached = rot <= self.cfg.success_tolerance;
        let fell = dist >= self.cfg.fall_distance;
        self.terms = [
            distance_term(s.distance, dist),
            rotation_term(s.rotation, rot, self.cfg.rot_eps),
            action_term(s.action, &action),
            if reached { s.reach_goal } else { 0.0 },
            if fell { s.fall } else { 0.0 },
        ];
        self.ep.steps += 1;
        self.ep.rot_error_sum += rot;
        if reached {
            self.ep.successes += 1;
            let last = self.ep.goal;
            self.ep.goal = self.cfg.goal_rotation.next_goal(last, self.cfg.goal_range, &mut self.robot.sim.rng);
            self.place_marker();
        }
        self.ep.fell |= fell;
        self.observe(obs);
        let truncated = self.robot.sim.limit.tick();
        StepResult { reward: self.terms.iter().sum(), terminated: fell, truncated }
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    /// Goals reached, whether the cube fell, and the mean rotation error to the goal (rad).
    fn episode_metrics(&self) -> Vec<(&'static str, f64)> {
        let mean_error = if self.ep.steps == 0 { f64::NAN } else { self.ep.rot_error_sum / self.ep.steps as f64 };
        vec![("successes", self.ep.successes as f64), ("fall", self.ep.fell as u8 as f64), ("rot_error", mean_error)]
    }

    fn randomization(&self) -> Vec<(String, f64)> {
        if self.robot.dr.enabled { self.robot.draw_named() } else { Vec::new() }
    }

    fn simulate(&mut self, action: &[f32]) {
        self.set_target_rule();
        self.robot.apply(action);
    }

    fn physics(&self) -> Option<&Physics> {
        Some(&self.robot.sim.data)
    }

    fn instability_warnings(&self) -> u64 {
        self.robot.sim.instability_warnings()
    }

    fn save_state(&self) -> TaskState {
        self.robot.save_state(NAME, &self.ep)
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        // States saved before the episode moved to serde keep it flat after the robot's values.
        self.ep = self.robot.load_state(s, NAME, Episode::from_flat)?;
        // The marker is mocap state, which `mjSTATE_INTEGRATION` holds; placing it again is a no-op.
        self.place_marker();
        Ok(())
    }
}
