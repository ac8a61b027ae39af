//! Handstand on the **hind** legs on our Go1-class model (models/go1.xml, every limb's capsules
//! colliding, with contact sensors): the seed paper's "stand on hind legs, track a target
//! orientation vector, with joint-change and lin/ang velocity regularisation". No code of the
//! paper's is public; the terms follow MuJoCo Playground's `Go1Footstand` (`handstand.py`, the
//! hind-leg variant), with its caveat fixed: the contact cost is on the *lifted* (front) feet.
//! docs/tasks.md §2.4.
//!
//! Weights (`[task.reward_scales]`), each × ctrl_dt, the per-step sum clipped at zero:
//! - stand 2.0: the *product* of Playground's orientation `(0.5·x_body·v_target + 0.5)²` and
//!   height `exp(−(z* − min(z_imu, z*))/σ)` kernels, σ = 0.1 m (their sum, kept as terms at
//!   weight 0, has local optima on three legs and sitting on the haunches);
//! - dof_pos_limits −0.5 and the front legs' pose −0.1 `Σ(q − q_home)²`: Playground's;
//! - lifted_feet_contact −0.1 per front foot on the floor: Playground's scale, on the right feet;
//! - limb_contact −1.0 per thigh or calf on the floor (legged_gym's collision scale; Playground
//!   ends the episode instead), so that sitting pays nothing after the clip;
//! - the paper's regularisers, whose weights it does not publish: joint_change −0.2
//!   `Σ(q_t − q_{t−1})²`, lin_vel −0.02 `‖v_xy‖²`, ang_vel −0.01 `‖ω‖²`, a fifth of
//!   docs/tasks.md's starting point, so that the initial policy's tumbling does not clip every
//!   step's reward to zero;
//! - termination −100 (× dt: −2 per fall), added after the clip, and episodes that start on the
//!   hind legs end when the body tilts past 45° (`stance_lost_deg`), so that tipping over costs
//!   more than the lost future.
//!
//! The runs behind each choice are in `results/handstand/NOTES.md`.
//!
//! Control as the other Go1 tasks: absolute targets `q_centre + s·a` through the shared robot layer
//! (not Playground's relative `ctrl + 0.3·a`, whose action is a target *velocity* and so would
//! give Sm another meaning), with s = 0.5. The centre is the hind-leg stance ([`ActionCentre`],
//! [`STANCE_OFFSETS`]), so that a zero action stands for a while; centred on home, holding the
//! stance needs `a ≈ 3` on both rear hips.
//!
//! Episodes start on the hind legs by default (`upright_start = 1.0`); with a smaller
//! probability the rest start on all fours and the task includes the rise. Evaluate with
//! `--set task.upright_start=0` to measure the rise.

use crate::mujoco_env::Physics;
use crate::quadruped::{BaseState, JOINTS, Quadruped, dof_pos_limits, episode_steps, weigh, write_obs};
use crate::reward_table::reward_table;
use crate::robot::{ActuationConfig, DomainRandomization, bool_or_table};
use crate::{StepResult, Task, TaskError, TaskParams, TaskSpec, TaskState, reseed};
use rand::Rng;
use serde::{Deserialize, Serialize};

pub const NAME: &str = "handstand";
/// Proprioception (33 + last action 12) with the target vector (3) after the gravity.
pub const OBS_DIM: usize = 48;
pub const ACT_DIM: usize = JOINTS;

/// What one step's reward terms read, gathered once per step.
pub struct StepContext<'a> {
    pub base: BaseState,
    pub q: [f64; JOINTS],
    pub home: &'a [f64],
    pub last_q: &'a [f64],
    pub feet: [bool; 4],
    pub soft_limits: &'a [[f64; 2]],
    /// [`orientation`] and [`height`] of this step.
    pub orientation: f64,
    pub height: f64,
    /// Thigh and calf contacts with the floor.
    pub limb_contacts: f64,
    pub terminated: bool,
    pub truncated: bool,
}

// Each scale is multiplied by the policy dt, as legged_gym does.
reward_table! { RewardScales, s: StepContext;
    stand = 2.0 => s.orientation * s.height,
    orientation = 0.0 => s.orientation,
    height = 0.0 => s.height,
    lifted_feet_contact = -0.1 => (s.feet[0] as u8 + s.feet[1] as u8) as f64,
    dof_pos_limits = -0.5 => dof_pos_limits(&s.q, s.soft_limits),
    pose = -0.1 => squared_distance(&s.q[..6], &s.home[..6]),
    joint_change = -0.2 => squared_distance(&s.q, s.last_q),
    lin_vel = -0.02 => s.base.lin_vel[0].powi(2) + s.base.lin_vel[1].powi(2),
    ang_vel = -0.01 => s.base.ang_vel.iter().map(|w| w * w).sum(),
    limb_contact = -1.0 => s.limb_contacts,
    termination = -100.0 => (s.terminated && !s.truncated) as u8 as f64,
}

/// What counts as standing, for the task metrics.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SuccessConfig {
    /// Torso (IMU) height at or above, m.
    pub height: f64,
    /// Body axis within this many degrees of vertical.
    pub max_tilt_deg: f64,
    /// Held this long without a break, s.
    pub hold_s: f64,
}

impl Default for SuccessConfig {
    fn default() -> Self {
        Self { height: 0.45, max_tilt_deg: 30.0, hold_s: 2.0 }
    }
}

/// The `[task]` options of `handstand`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HandstandConfig {
    /// Episode length in seconds (Playground 500 steps at 50 Hz).
    pub episode_s: f64,
    pub actuation: ActuationConfig,
    #[serde(deserialize_with = "bool_or_table")]
    pub domain_randomization: DomainRandomization,
    pub reward_scales: RewardScales,
    /// IMU height the height term pays up to (Playground Footstand 0.53).
    pub target_height: f64,
    /// Width of the height kernel `exp(−(z* − min(z, z*))/σ)`, m (Playground's is 1).
    pub height_sigma: f64,
    /// The pose the action is an offset from.
    pub action_centre: ActionCentre,
    /// The target body-axis direction is drawn per episode within this cone about vertical
    /// (0 = always vertical).
    pub target_cone_deg: f64,
    pub soft_dof_pos_limit: f64,
    /// Probability an episode starts already on the hind legs.
    pub upright_start: f64,
    /// An episode that started on the hind legs ends when the body axis tilts more than this
    /// from vertical, degrees (0 = never): dropping onto the front feet is then a fall, not a
    /// zero-reward rest.
    pub stance_lost_deg: f64,
    /// Uniform joint-angle noise at reset, rad.
    pub reset_joint_noise: f64,
    pub success: SuccessConfig,
}

impl Default for HandstandConfig {
    fn default() -> Self {
        Self {
            episode_s: 10.0,
            actuation: ActuationConfig { action_scale: 0.5, ..ActuationConfig::default() },
            domain_randomization: DomainRandomization::default(),
            reward_scales: RewardScales::default(),
            target_height: 0.53,
            height_sigma: 0.1,
            action_centre: ActionCentre::Stance,
            target_cone_deg: 0.0,
            soft_dof_pos_limit: 0.9,
            upright_start: 1.0,
            stance_lost_deg: 45.0,
            reset_joint_noise: 0.1,
            success: SuccessConfig::default(),
        }
    }
}

/// What `q* = centre + s·a` is centred on.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ActionCentre {
    /// The home pose on all fours (the other Go1 tasks').
    Home,
    /// The hind-leg stance ([`STANCE_OFFSETS`] from home). A zero action then stands for a
    /// while; centred on home, the rear hips need `a ≈ π/2 / s ≈ 3` (3 σ of the initial
    /// policy), which 3 M steps never learnt to hold.
    Stance,
}

/// The stance centre's offsets from home, (joint, rad), in action order (FR, FL, RR, RL ×
/// hip, thigh, calf): the rear thighs turned by [`UPRIGHT_HIP_TURN`] − 0.4, the rear calves
/// extended by 0.5, the front thighs raised by 0.5. The constant action that stands longest,
/// by a grid search over constant actions from the upright start (8 seeds each): a mean
/// 1.8 s nominal, 1.2 s with the paper's DR. Turning the rear thighs by the full π/2 stands
/// 0.9 s, as the knees sag ~0.3 rad under the body's weight at kp 35.
pub const STANCE_OFFSETS: [(usize, f64); 6] =
    [(1, 0.5), (4, 0.5), (7, UPRIGHT_HIP_TURN - 0.4), (8, 0.5), (10, UPRIGHT_HIP_TURN - 0.4), (11, 0.5)];

/// The rear hips' turn from home that points the hind legs along the body's −x: with the trunk
/// pitched nose-up by 90°, straight down.
pub const UPRIGHT_HIP_TURN: f64 = std::f64::consts::FRAC_PI_2;

/// Per-episode task state: part of the saved state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Episode {
    target: [f64; 3],
    last_action: [f64; JOINTS],
    last_q: [f64; JOINTS],
    /// Consecutive standing steps now, the longest run, the best height, and whether it fell.
    hold: usize,
    best_hold: usize,
    max_height: f64,
    fell: bool,
    /// Whether the episode started on the hind legs.
    upright: bool,
}

impl Episode {
    fn new() -> Self {
        Self {
            target: [0.0, 0.0, 1.0],
            last_action: [0.0; JOINTS],
            last_q: [0.0; JOINTS],
            hold: 0,
            best_hold: 0,
            max_height: 0.0,
            fell: false,
            upright: false,
        }
    }
}

pub struct Handstand {
    cfg: HandstandConfig,
    go1: Quadruped,
    spec: TaskSpec,
    ep: Episode,
    terms: [f64; N_TERMS],
}

/// `(0.5·axis·target + 0.5)²`: 1 when the body axis is on target, 0 when opposite.
pub fn orientation(axis: [f64; 3], target: [f64; 3]) -> f64 {
    let dot: f64 = axis.iter().zip(target).map(|(a, t)| a * t).sum();
    (0.5 * dot + 0.5).powi(2)
}

/// `exp(−(z* − min(z, z*))/σ)`: 1 at or above the target height.
pub fn height(z: f64, target: f64, sigma: f64) -> f64 {
    (-(target - z.min(target)) / sigma).exp()
}

/// `Σ(q − q_ref)²`.
pub fn squared_distance(q: &[f64], reference: &[f64]) -> f64 {
    q.iter().zip(reference).map(|(a, b)| (a - b).powi(2)).sum()
}

impl Handstand {
    pub fn new(cfg: HandstandConfig) -> Result<Self, TaskError> {
        let config = |reason: String| TaskError::Config { task: NAME, reason };
        let steps = episode_steps(NAME, cfg.episode_s, cfg.actuation.ctrl_dt)?;
        if !(0.0..=1.0).contains(&cfg.upright_start) {
            return Err(config(format!("task.upright_start = {} must be a probability in [0, 1]", cfg.upright_start)));
        }
        if !(cfg.height_sigma > 0.0 && cfg.height_sigma.is_finite()) {
            return Err(config(format!("task.height_sigma = {} must be a positive length in m", cfg.height_sigma)));
        }
        if !(0.0..180.0).contains(&cfg.stance_lost_deg) {
            return Err(config(format!(
                "task.stance_lost_deg = {} must be in [0, 180) degrees (0 = never)",
                cfg.stance_lost_deg
            )));
        }
        if !(0.0..90.0).contains(&cfg.target_cone_deg) {
            return Err(config(format!("task.target_cone_deg = {} must be in [0, 90)", cfg.target_cone_deg)));
        }
        let mut go1 = Quadruped::new(
            NAME,
            cfg.actuation.clone(),
            cfg.domain_randomization.clone(),
            steps,
            cfg.soft_dof_pos_limit,
        )?;
        if cfg.action_centre == ActionCentre::Stance {
            for (j, offset) in STANCE_OFFSETS {
                go1.robot.action_centre[j] += offset;
            }
        }
        let spec = go1.task_spec(NAME, OBS_DIM, TERMS, steps, 0);
        Ok(Self { cfg, go1, spec, ep: Episode::new(), terms: [0.0; N_TERMS] })
    }

    pub fn from_params(p: &TaskParams) -> Result<Self, TaskError> {
        Self::new(p.parse(NAME)?)
    }

    pub fn quadruped(&self) -> &Quadruped {
        &self.go1
    }

    /// The qpos of the hind-leg stance: trunk pitched nose-up by 90° (yaw `yaw`), the rear hips
    /// turned by [`UPRIGHT_HIP_TURN`], the front legs at home; height still to be placed.
    pub fn upright_qpos(&self, yaw: f64) -> Vec<f64> {
        let (mut qpos, _) = self.go1.home();
        let r = &self.go1.robot;
        for leg in [2, 3] {
            qpos[r.qpos_adr[3 * leg + 1]] += UPRIGHT_HIP_TURN;
        }
        // q_yaw · q_pitch(−90°): body x to world +z.
        let (cy, sy) = ((yaw / 2.0).cos(), (yaw / 2.0).sin());
        let (cp, sp) = ((-std::f64::consts::FRAC_PI_4).cos(), (-std::f64::consts::FRAC_PI_4).sin());
        qpos[3..7].copy_from_slice(&[cy * cp, -sy * sp, cy * sp, sy * cp]);
        qpos
    }

    /// Set qpos, qvel and run `mj_forward` (tests and inspection).
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.go1.robot.sim.set_state(qpos, qvel);
    }

    /// Put the robot at `qpos` with its lowest foot 1 cm above the floor, at rest.
    pub fn place(&mut self, qpos: Vec<f64>) {
        let nv = self.go1.robot.sim.data.qvel().len();
        self.go1.place(qpos, &vec![0.0; nv], 0.01);
    }

    /// Whether the robot stands: IMU height and body-axis tilt within [`SuccessConfig`].
    pub fn standing(&self) -> bool {
        let s = &self.cfg.success;
        self.go1.imu_height() >= s.height && self.go1.trunk_axis(0)[2] >= s.max_tilt_deg.to_radians().cos()
    }

    fn sample_target(&mut self) {
        let cone = self.cfg.target_cone_deg.to_radians();
        self.ep.target = if cone == 0.0 {
            [0.0, 0.0, 1.0]
        } else {
            let rng = &mut self.go1.robot.sim.rng;
            // Uniform on the spherical cap.
            let z: f64 = rng.random_range(cone.cos()..1.0);
            let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let r = (1.0 - z * z).sqrt();
            [r * phi.cos(), r * phi.sin(), z]
        };
    }

    fn observe(&mut self, obs: &mut [f32]) {
        let o = self.go1.noisy_proprioception(&self.ep.target, &self.ep.last_action);
        write_obs(o, obs);
    }

    /// The step's raw terms (before scales and dt), in [`TERMS`] order, for the current state.
    pub fn raw_terms(&self, terminated: bool, truncated: bool) -> [f64; N_TERMS] {
        raw_terms_of(&StepContext {
            base: self.go1.base_state(),
            q: self.go1.joint_pos(),
            home: &self.go1.robot.default_pose,
            last_q: &self.ep.last_q,
            feet: self.go1.foot_contacts(),
            soft_limits: &self.go1.soft_limits,
            orientation: orientation(self.go1.trunk_axis(0), self.ep.target),
            height: height(self.go1.imu_height(), self.cfg.target_height, self.cfg.height_sigma),
            limb_contacts: self.go1.ids.limb_contacts.iter().filter(|&&a| self.go1.contact(a)).count() as f64,
            terminated,
            truncated,
        })
    }

    /// A fall: the trunk on the floor, or the robot on its back (body z below −0.25,
    /// Playground's rule). Thigh and calf contacts are not falls but cost `limb_contact`: on all
    /// fours with exploring actions the calves graze the floor every few steps, and ending those
    /// episodes left 9-step episodes to learn from.
    fn fallen(&self) -> bool {
        let lost = self.cfg.stance_lost_deg;
        let tipped = self.ep.upright && lost > 0.0 && self.go1.trunk_axis(0)[2] < lost.to_radians().cos();
        self.go1.contact(self.go1.ids.trunk_contact) || self.go1.trunk_axis(2)[2] < -0.25 || tipped
    }
}

impl Task for Handstand {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.go1.robot.sim.rng, seed);
        self.go1.robot.randomize();
        let rng = &mut self.go1.robot.sim.rng;
        let upright = rng.random_bool(self.cfg.upright_start);
        let yaw: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let mut qpos = if upright {
            self.upright_qpos(yaw)
        } else {
            let (mut q, _) = self.go1.home();
            q[3..7].copy_from_slice(&[(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()]);
            q
        };
        let (_, ranges) = self.go1.home();
        let noise = self.cfg.reset_joint_noise;
        let robot = &mut self.go1.robot;
        for (j, [lo, hi]) in ranges.iter().enumerate() {
            let a = robot.qpos_adr[j];
            let dq = if noise > 0.0 { robot.sim.rng.random_range(-noise..noise) } else { 0.0 };
            qpos[a] = (qpos[a] + dq).clamp(*lo, *hi);
        }
        self.place(qpos);
        self.ep = Episode::new();
        self.ep.upright = upright;
        self.ep.last_q = self.go1.joint_pos();
        self.sample_target();
        self.terms = [0.0; N_TERMS];
        self.observe(obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        self.go1.robot.apply(action);
        let truncated = self.go1.robot.sim.limit.tick();
        let terminated = self.fallen();
        let raw = self.raw_terms(terminated, truncated);
        let (weighted, reward) = weigh(&raw, &self.cfg.reward_scales.table(), self.cfg.actuation.ctrl_dt, true);
        self.terms = weighted;
        self.ep.hold = if self.standing() { self.ep.hold + 1 } else { 0 };
        self.ep.best_hold = self.ep.best_hold.max(self.ep.hold);
        self.ep.max_height = self.ep.max_height.max(self.go1.imu_height());
        self.ep.fell |= terminated;
        for (l, a) in self.ep.last_action.iter_mut().zip(action) {
            *l = *a as f64;
        }
        self.ep.last_q = self.go1.joint_pos();
        self.observe(obs);
        StepResult { reward, terminated, truncated }
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    fn episode_metrics(&self) -> Vec<(&'static str, f64)> {
        let hold_s = self.ep.best_hold as f64 * self.cfg.actuation.ctrl_dt;
        // A float tolerance so that exactly `hold_s` of steps counts.
        let success = hold_s + 1e-9 >= self.cfg.success.hold_s;
        vec![
            ("success", success as u8 as f64),
            ("longest_stand_s", hold_s),
            ("max_height", self.ep.max_height),
            ("fall", self.ep.fell as u8 as f64),
        ]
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
