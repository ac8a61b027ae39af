//! Quadruped motion imitation of the `dog_pace` clip (Peng et al. 2020, "Learning Agile Robotic
//! Locomotion Skills by Imitating Animals"; their `imitation_task.py`) on our Go1-class model,
//! retargeted from the clip's Laikago as docs/tasks.md §2.5 prescribes.
//!
//! * **Clip.** The real `dog_pace.txt` of the motion-imitation 0.0.6 sdist, fetched by
//!   `./wb setup` into vendor/motions/ (or `$WB_MOTION_CLIP`, or `task.clip_path`), its sha256
//!   pinned ([`CLIP_SHA256`]). 39 frames at 60 Hz: root position, root quaternion (xyzw),
//!   12 Laikago URDF joint angles (FR, FL, RR, RL × abduction, hip, knee).
//! * **Retargeting** ([`retarget`]): Laikago forward kinematics from `laikago_toes_limits.urdf`
//!   (the joint origins below), `R_go1 = R_laikago·C`, foot targets scaled by S = 0.845 with each
//!   leg's mean lateral offset re-centred on Go1's thigh offset, the root scaled the same way,
//!   joints from the analytic Go1 leg IK. Reference velocities are finite differences of the
//!   looped clip; reference foot positions come from MuJoCo FK of the reference pose on a second
//!   `mjData`.
//! * **Timing.** 50 Hz policy on the shared robot layer (ctrl_dt 0.02, sim_dt 0.005, PD per
//!   substep), not Peng's 30 Hz: the reference is time-indexed and linearly interpolated
//!   between clip frames (quaternions by slerp), so any control rate tracks the same motion.
//!   The clip loops with its cycle position offset (`EnableCycleOffsetPosition`), and the
//!   reference root is re-synchronised to the robot's horizontally at every cycle start
//!   (Peng's `enable_cycle_sync`).
//! * **Reward** `0.5·r_pose + 0.05·r_vel + 0.2·r_ee + 0.15·r_root_pose + 0.1·r_root_vel`, per
//!   step in [0, 1], not multiplied by dt (Peng's form); each term is logged weighted.
//! * **Reset**: reference-state initialisation with probability 0.9 at a uniformly random clip
//!   time, else the default (home) pose at clip time 0. Peng's 0.25 s warm-up and initial-state
//!   perturbations are not implemented.
//! * **Termination**: a floor contact of any robot body but the four calves (their knees may
//!   touch, `allow_knee_contact`), root drift from the reference over 1 m, root orientation error
//!   over 0.5π. Episodes of 20 s, Peng's 600 steps at 30 Hz, so 1000 steps at our 50 Hz (the seed
//!   paper's imitation returns, ~700, exceed what 600 steps of a reward ≤ 1 can give), without
//!   Peng's 20 → 600-step curriculum.
//! * **Action** ([`ActionMode`]), through the shared actuation layer at scale 0.5:
//!   `q* = q_ref(t + dt) + 0.5·a` by default, a residual on the reference (docs/tasks.md §2.5's
//!   easier variant `q_ref(t) + s·a`, taken at the step's end), or Peng's pose offset
//!   `q* = q_default + 0.5·a` (`action = "pose_offset"`; scale 0.5 as Playground's Go1, since the
//!   clip's hips are up to 0.8 rad from the default).
//!   Residual is the default by measurement: Vanilla, seed 0, 128 envs, one core, the family's
//!   PPO preset: with the residual it reached 0.73 per step over full 1000-step episodes after
//!   1.4 M steps (17 min); with the pose offset it only learnt to stand still, 0.07 per step
//!   after 0.23 M (`results/imitation/NOTES.md`). Sm then measures the policy's corrections to
//!   the clip, not the clip's own joint motion. Domain randomisation is on by default, as for
//!   `velocity`.
//! * **No action filter.** Peng's reference code low-passes every action with a 2nd-order 4 Hz
//!   Butterworth filter by default (`enable_action_filter`); it is itself a smoothing method,
//!   so this benchmark leaves it **off** and the policy's raw actions reach the PD.
//!
//! Observation ([`OBS_DIM`] = 121): the Go1 proprioceptive layout of legged_gym (45: base linear
//! velocity ·2, angular velocity ·0.25, projected gravity, joint angles − default, joint
//! velocities ·0.05, last action; DR noise as `velocity`), then the reference at +1, +2, +10, +30
//! control steps, 19 each: root position relative to the current reference root and root
//! quaternion (wxyz, w ≥ 0), both in the robot's heading frame, and the 12 joint angles.

use crate::mujoco_env::{Physics, object_id, shared_model};
use crate::quadruped::{FOOT_RADIUS, Quadruped, episode_steps, write_obs};
use crate::reward_table::reward_table;
use crate::robot::{ActuationConfig, DomainRandomization, Robot, bool_or_table};
use crate::rotation::*;
use crate::{StepResult, Task, TaskError, TaskParams, TaskSpec, TaskState, reseed};
use mujoco_rs::prelude::*;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const NAME: &str = "imitation";
pub const ACT_DIM: usize = 12;
/// Proprioception (45) and four reference frames of 19.
pub const PROPRIO_DIM: usize = 45;
pub const FRAME_OBS_DIM: usize = 19;
pub const OBS_DIM: usize = PROPRIO_DIM + 4 * FRAME_OBS_DIM;
pub const LEGS: [&str; 4] = ["FR", "FL", "RR", "RL"];

/// sha256 of `dog_pace.txt` as shipped in motion-imitation 0.0.6 (scripts/setup-motions.sh pins
/// the same value and the sdist's).
pub const CLIP_SHA256: &str = "2ebff49cc4991eae4ddd9f8b37514956ffcb7dc194a16dba15c5240857e6ed66";
/// Environment variable that points at another copy of the clip.
pub const CLIP_ENV: &str = "WB_MOTION_CLIP";
const FIX: &str = "run ./wb setup (it fetches the clip into vendor/motions/)";

/// Laikago kinematics, numbers copied from pybullet 3.2.7's
/// `pybullet_data/laikago/laikago_toes_limits.urdf` (Laikago frame: x left, y up, z forward).
mod laikago {
    /// The base link's inertial origin: pybullet reports (and the clip stores) the base pose at
    /// the centre of mass, not at the link frame.
    pub const BASE_COM: [f64; 3] = [0.0, 0.03, 0.043794];
    /// Per leg (FR, FL, RR, RL): abduction joint origin in the chassis, its axis, the hip joint
    /// origin in the hip-motor link, the knee joint origin in the upper leg. Hip and knee turn
    /// about +x.
    pub const ABD_ORIGIN: [[f64; 3]; 4] = [
        [-0.0817145, 0.0, 0.242889],
        [0.0817145, 0.0, 0.242889],
        [-0.0817145, 0.0, -0.194401],
        [0.0817145, 0.0, -0.194401],
    ];
    pub const ABD_AXIS: [[f64; 3]; 4] = [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]];
    pub const HIP_ORIGIN: [[f64; 3]; 4] =
        [[-0.053565, 0.0, 0.0], [0.055855, 0.0, 0.0], [-0.053565, 0.0, 0.0], [0.055855, 0.0, 0.0]];
    pub const KNEE_ORIGIN: [[f64; 3]; 4] = [
        [0.02069, -0.20833, -0.1422],
        [-0.02069, -0.20833, -0.1422],
        [0.02069, -0.20833, -0.1422],
        [-0.02069, -0.20833, -0.1422],
    ];
    /// The fixed toe joint in the lower leg (all legs).
    pub const TOE: [f64; 3] = [0.0, -0.25, -0.022];
}

/// Go1 axes in Laikago coordinates (columns): Go1 x, y, z = Laikago z, x, y.
const C: [[f64; 3]; 3] = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];

/// What one step's kernels read: the robot's state and the reference's.
pub struct StepContext<'a> {
    pub reference: &'a Reference,
    pub error_scales: &'a ErrorScales,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Root position and orientation, linear and angular velocity.
    pub pos: V3,
    pub quat: Quat,
    pub v: V3,
    pub w: V3,
    pub feet: Feet,
    pub ref_feet: Feet,
}

// The reward weights (`[task.reward_weights]`, Peng's `imitation_task.py` defaults), each term a
// kernel in [0, 1].
reward_table! { RewardWeights, s: StepContext;
    pose = 0.5 => pose_reward(&s.reference.frame.joints, &s.q, s.error_scales.pose),
    velocity = 0.05 => velocity_reward(&s.reference.vel.joints, &s.qd, s.error_scales.velocity),
    end_effector = 0.2 => end_effector_reward(&s.ref_feet, &s.feet, s.error_scales.end_effector, s.error_scales.end_effector_height),
    root_pose = 0.15 => root_pose_reward(s.reference.frame.pos, s.reference.frame.quat, s.pos, s.quat, s.error_scales.root_pose),
    root_velocity = 0.1 => root_velocity_reward(s.reference.vel.lin, s.reference.vel.ang, s.v, s.w, s.error_scales.root_velocity),
}

/// The kernels' error scales (`[task.error_scales]`, Peng's defaults).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ErrorScales {
    pub pose: f64,
    pub velocity: f64,
    pub end_effector: f64,
    /// Weight of the world-height error inside the end-effector error.
    pub end_effector_height: f64,
    pub root_pose: f64,
    pub root_velocity: f64,
}

impl Default for ErrorScales {
    fn default() -> Self {
        Self {
            pose: 5.0,
            velocity: 0.1,
            end_effector: 40.0,
            end_effector_height: 3.0,
            root_pose: 20.0,
            root_velocity: 2.0,
        }
    }
}

/// The `[task]` options of `imitation`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ImitationConfig {
    /// The clip file; empty means `$WB_MOTION_CLIP`, else vendor/motions/dog_pace.txt.
    pub clip_path: String,
    /// Episode length in seconds (Peng's 600 steps at 30 Hz; 1000 at 50 Hz).
    pub episode_s: f64,
    pub actuation: ActuationConfig,
    #[serde(deserialize_with = "bool_or_table")]
    pub domain_randomization: DomainRandomization,
    pub reward_weights: RewardWeights,
    pub error_scales: ErrorScales,
    /// Probability of starting an episode on the reference at a random clip time (Peng 0.9).
    pub ref_state_init_prob: f64,
    /// Control steps ahead of the reference frames in the observation (Peng [1, 2, 10, 30]).
    pub target_frame_steps: [usize; 4],
    /// Re-synchronise the reference root to the robot's (horizontally) at each cycle start.
    pub cycle_sync: bool,
    /// Termination: root distance from the reference (m) and root rotation error (rad).
    pub max_root_drift: f64,
    pub max_root_angle: f64,
    /// Retargeting length scale, Go1 / Laikago leg length (0.426 / 0.504).
    pub retarget_scale: f64,
    /// What the action is an offset from.
    pub action: ActionMode,
}

/// The pose `q* = centre + s·a` is centred on.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// The default (home) pose: Peng et al.'s `LaikagoPoseOffsetGenerator`.
    PoseOffset,
    /// The reference pose at the end of the step: a zero action tracks the clip, and the policy
    /// learns the corrections that keep the robot on it (docs/tasks.md §2.5's easier variant, which
    /// writes `q_ref(t)`; here the reference at t + dt, the pose the step should reach). Sm
    /// then measures the corrections, not the clip's own joint motion.
    Residual,
}

impl Default for ImitationConfig {
    fn default() -> Self {
        Self {
            clip_path: String::new(),
            episode_s: 20.0,
            actuation: ActuationConfig { action_scale: 0.5, ..Default::default() },
            domain_randomization: DomainRandomization::default(),
            reward_weights: RewardWeights::default(),
            error_scales: ErrorScales::default(),
            ref_state_init_prob: 0.9,
            target_frame_steps: [1, 2, 10, 30],
            cycle_sync: true,
            max_root_drift: 1.0,
            max_root_angle: 0.5 * PI,
            retarget_scale: 0.845,
            action: ActionMode::Residual,
        }
    }
}

/// Heading (yaw) of a rotation: the angle of its x axis in the horizontal plane (Peng's
/// `calc_heading`).
pub fn heading(q: Quat) -> f64 {
    let x = rotate(q, [1.0, 0.0, 0.0]);
    x[1].atan2(x[0])
}

// ---- the clip ----

/// The clip file as read (Laikago space).
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "PascalCase")]
pub struct RawClip {
    pub loop_mode: String,
    pub frame_duration: f64,
    #[serde(default)]
    pub enable_cycle_offset_position: bool,
    #[serde(default)]
    pub enable_cycle_offset_rotation: bool,
    pub frames: Vec<Vec<f64>>,
}

/// Where the clip is read from: the configured path, `$WB_MOTION_CLIP`, or the set-up's copy.
pub fn clip_path(configured: &str) -> PathBuf {
    if !configured.is_empty() {
        return PathBuf::from(configured);
    }
    match std::env::var_os(CLIP_ENV) {
        Some(p) if !p.is_empty() => PathBuf::from(p),
        _ => Path::new(env!("CARGO_MANIFEST_DIR")).join("../vendor/motions/dog_pace.txt"),
    }
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// Read and check the clip: its sha256 must be [`CLIP_SHA256`], its frames 19 wide.
pub fn load_clip(path: &Path) -> Result<RawClip, TaskError> {
    let bad = |what: String| TaskError::Config {
        task: NAME,
        reason: format!("motion clip {}: {what}; {FIX}", path.display()),
    };
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot be read ({e})")))?;
    let sum = sha256_hex(&bytes);
    if sum != CLIP_SHA256 {
        return Err(bad(format!(
            "has sha256 {sum}, expected {CLIP_SHA256} (not the dog_pace clip of motion-imitation 0.0.6)"
        )));
    }
    let clip: RawClip = serde_json::from_slice(&bytes).map_err(|e| bad(format!("is not a motion clip ({e})")))?;
    if let Some(f) = clip.frames.iter().find(|f| f.len() != 19) {
        return Err(bad(format!("a frame has {} values, not 19", f.len())));
    }
    if clip.frames.len() < 2 || clip.frame_duration <= 0.0 || clip.loop_mode != "Wrap" {
        return Err(bad("needs at least two frames, a positive FrameDuration and LoopMode Wrap".into()));
    }
    Ok(clip)
}

/// One reference pose in Go1 space: trunk position, quaternion (wxyz) and joint angles in
/// actuator order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub pos: V3,
    pub quat: Quat,
    pub joints: [f64; 12],
}

/// Its velocities: world linear and angular velocity of the trunk, joint velocities.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameVel {
    pub lin: V3,
    pub ang: V3,
    pub joints: [f64; 12],
}

/// The retargeted clip.
#[derive(Debug, Clone)]
pub struct Motion {
    pub frame_dt: f64,
    pub frames: Vec<Frame>,
    pub vels: Vec<FrameVel>,
    /// Horizontal root displacement over one cycle (last frame − first).
    pub cycle_delta: V3,
    pub cycle_offset_position: bool,
}

/// Go1 leg geometry read from the model: abduction joint positions in the trunk, the signed
/// thigh offset along y, thigh and calf lengths.
#[derive(Debug, Clone, Copy)]
pub struct Go1Legs {
    pub hips: [V3; 4],
    pub offset: [f64; 4],
    pub thigh: f64,
    pub calf: f64,
}

impl Go1Legs {
    pub fn from_model(m: &MjModel) -> Result<Self, TaskError> {
        let body = |n: String| object_id(m, NAME, MjtObjBase::mjOBJ_BODY, &n);
        let mut legs = Go1Legs { hips: [[0.0; 3]; 4], offset: [0.0; 4], thigh: 0.0, calf: 0.0 };
        for (l, name) in LEGS.iter().enumerate() {
            legs.hips[l] = m.body_pos()[body(format!("{name}_hip"))?];
            legs.offset[l] = m.body_pos()[body(format!("{name}_thigh"))?][1];
            legs.thigh = -m.body_pos()[body(format!("{name}_calf"))?][2];
            let site = object_id(m, NAME, MjtObjBase::mjOBJ_SITE, &format!("{name}_foot_site"))?;
            legs.calf = -m.site_pos()[site][2];
        }
        Ok(legs)
    }

    /// The analytic Go1 leg IK (docs/tasks.md §2.5): joint angles (abduction, hip, knee) that put leg
    /// `l`'s foot at `p`, given from the abduction joint in the trunk frame.
    pub fn ik(&self, l: usize, p: V3) -> [f64; 3] {
        let ([x, y, z], d, (l1, l2)) = (p, self.offset[l], (self.thigh, self.calf));
        let r = (y * y + z * z - d * d).max(0.0).sqrt();
        let mut abd = z.atan2(y) - (-r).atan2(d);
        abd = (abd + PI).rem_euclid(2.0 * PI) - PI;
        let knee = -((x * x + r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)).clamp(-1.0, 1.0).acos();
        let hip = (-x).atan2(r) - (l2 * knee.sin()).atan2(l1 + l2 * knee.cos());
        [abd, hip, knee]
    }
}

/// Laikago FK of one clip frame: world abduction-joint and toe positions per leg.
fn laikago_fk(f: &[f64]) -> ([V3; 4], [V3; 4]) {
    let q = quat_normalize([f[6], f[3], f[4], f[5]]);
    let r = quat_to_mat(q);
    let link = sub([f[0], f[1], f[2]], mat_vec(&r, laikago::BASE_COM));
    let (mut hips, mut toes) = ([[0.0; 3]; 4], [[0.0; 3]; 4]);
    for l in 0..4 {
        let j = &f[7 + 3 * l..10 + 3 * l];
        let ph = add(link, mat_vec(&r, laikago::ABD_ORIGIN[l]));
        let rh = mat_mul(&r, &axis_angle_mat(laikago::ABD_AXIS[l], j[0]));
        let pu = add(ph, mat_vec(&rh, laikago::HIP_ORIGIN[l]));
        let ru = mat_mul(&rh, &axis_angle_mat([1.0, 0.0, 0.0], j[1]));
        let pk = add(pu, mat_vec(&ru, laikago::KNEE_ORIGIN[l]));
        let rk = mat_mul(&ru, &axis_angle_mat([1.0, 0.0, 0.0], j[2]));
        hips[l] = ph;
        toes[l] = add(pk, mat_vec(&rk, laikago::TOE));
    }
    (hips, toes)
}

/// Retarget the Laikago clip to the Go1 (docs/tasks.md §2.5). The Go1 trunk origin lies midway
/// between its four abduction joints, so the Laikago point it follows is the midpoint of the
/// Laikago's four (its root, the base COM, sits 3 cm above and 2 cm ahead of that); its height
/// is `S·(z − z_toe,min) + foot radius`, the lowest toe of the clip taken as the ground.
pub fn retarget(raw: &RawClip, legs: &Go1Legs, s: f64, foot_radius: f64) -> Motion {
    let n = raw.frames.len();
    let fk: Vec<_> = raw.frames.iter().map(|f| laikago_fk(f)).collect();
    let rots: Vec<M3> =
        raw.frames.iter().map(|f| mat_mul(&quat_to_mat(quat_normalize([f[6], f[3], f[4], f[5]])), &C)).collect();
    let z_min = fk.iter().flat_map(|(_, toes)| toes.iter().map(|t| t[2])).fold(f64::INFINITY, f64::min);
    // Toe relative to its abduction joint, in the Go1 trunk frame.
    let rel: Vec<[V3; 4]> =
        (0..n).map(|i| std::array::from_fn(|l| mat_t_vec(&rots[i], sub(fk[i].1[l], fk[i].0[l])))).collect();
    // Each leg's mean lateral offset over the cycle (the last frame repeats the first).
    let y_bar: [f64; 4] = std::array::from_fn(|l| rel[..n - 1].iter().map(|r| r[l][1]).sum::<f64>() / (n - 1) as f64);
    let mid = |i: usize| scale(fk[i].0.iter().fold([0.0; 3], |a, h| add(a, *h)), 0.25);
    let m0 = mid(0);
    let frames: Vec<Frame> = (0..n)
        .map(|i| {
            let m = mid(i);
            let pos = [s * (m[0] - m0[0]), s * (m[1] - m0[1]), s * (m[2] - z_min) + foot_radius];
            let mut joints = [0.0; 12];
            for l in 0..4 {
                let p = add(scale(sub(rel[i][l], [0.0, y_bar[l], 0.0]), s), [0.0, legs.offset[l], 0.0]);
                joints[3 * l..3 * l + 3].copy_from_slice(&legs.ik(l, p));
            }
            Frame { pos, quat: mat_to_quat(&rots[i]), joints }
        })
        .collect();
    let dt = raw.frame_duration;
    let mut vels: Vec<FrameVel> = frames
        .windows(2)
        .map(|w| FrameVel {
            lin: scale(sub(w[1].pos, w[0].pos), 1.0 / dt),
            ang: ang_vel(w[0].quat, w[1].quat, dt),
            joints: std::array::from_fn(|j| (w[1].joints[j] - w[0].joints[j]) / dt),
        })
        .collect();
    // The last frame is the first of the next cycle: its velocity is frame 0's.
    vels.push(vels[0]);
    let mut cycle_delta = sub(frames[n - 1].pos, frames[0].pos);
    cycle_delta[2] = 0.0;
    Motion { frame_dt: dt, frames, vels, cycle_delta, cycle_offset_position: raw.enable_cycle_offset_position }
}

impl Motion {
    pub fn duration(&self) -> f64 {
        self.frame_dt * (self.frames.len() - 1) as f64
    }

    /// Phase in [0, 1) of clip time `t` (the clip loops).
    pub fn phase(&self, t: f64) -> f64 {
        let p = t / self.duration();
        p - p.floor()
    }

    /// The reference at clip time `t`: frames blended linearly (slerp for the root rotation),
    /// plus the cycle position offset of the cycles completed.
    pub fn at(&self, t: f64) -> (Frame, FrameVel) {
        let n = self.frames.len();
        let cycles = (t / self.duration()).floor();
        let ft = self.phase(t) * (n - 1) as f64;
        let f0 = (ft.floor() as usize).min(n - 2);
        let u = ft - f0 as f64;
        let (a, b) = (&self.frames[f0], &self.frames[f0 + 1]);
        let lerp = |x: f64, y: f64| (1.0 - u) * x + u * y;
        let mut pos: V3 = std::array::from_fn(|k| lerp(a.pos[k], b.pos[k]));
        if self.cycle_offset_position {
            pos = add(pos, scale(self.cycle_delta, cycles));
        }
        let frame = Frame {
            pos,
            quat: slerp(a.quat, b.quat, u),
            joints: std::array::from_fn(|j| lerp(a.joints[j], b.joints[j])),
        };
        let (va, vb) = (&self.vels[f0], &self.vels[f0 + 1]);
        let vel = FrameVel {
            lin: std::array::from_fn(|k| lerp(va.lin[k], vb.lin[k])),
            ang: std::array::from_fn(|k| lerp(va.ang[k], vb.ang[k])),
            joints: std::array::from_fn(|j| lerp(va.joints[j], vb.joints[j])),
        };
        (frame, vel)
    }
}

// ---- reward kernels ----

/// `exp(−k · Σ_j (q̂_j − q_j)²)`, the pose term (k 5) and, on joint velocities, the velocity
/// term (k 0.1).
pub fn joint_reward(reference: &[f64], actual: &[f64], k: f64) -> f64 {
    (-k * reference.iter().zip(actual).map(|(a, b)| (a - b).powi(2)).sum::<f64>()).exp()
}

/// `exp(−k · Σ_j (q̂_j − q_j)²)` on joint angles.
pub fn pose_reward(q_ref: &[f64], q: &[f64], k: f64) -> f64 {
    joint_reward(q_ref, q, k)
}

/// The same kernel on joint velocities.
pub fn velocity_reward(qd_ref: &[f64], qd: &[f64], k: f64) -> f64 {
    joint_reward(qd_ref, qd, k)
}

/// A character's root and feet in the world, what the end-effector term compares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feet {
    pub root: V3,
    pub heading: f64,
    pub feet: [V3; 4],
}

/// `exp(−k · Σ_feet [Δx² + Δy² + h·Δz²])`: Δx, Δy of each foot relative to the root in each
/// character's own heading frame, Δz of the world heights.
pub fn end_effector_reward(reference: &Feet, actual: &Feet, k: f64, h: f64) -> f64 {
    let local = |c: &Feet, f: V3| rotate(yaw_quat(-c.heading), sub(f, c.root));
    let err: f64 = (0..4)
        .map(|i| {
            let (a, b) = (local(reference, reference.feet[i]), local(actual, actual.feet[i]));
            (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + h * (reference.feet[i][2] - actual.feet[i][2]).powi(2)
        })
        .sum();
    (-k * err).exp()
}

/// `exp(−k · (‖p̂ − p‖² + 0.5·θ²))`, θ the angle of `q̂·q⁻¹`.
pub fn root_pose_reward(p_ref: V3, q_ref: Quat, p: V3, q: Quat, k: f64) -> f64 {
    let th = quat_angle(quat_mul(q_ref, quat_conj(q)));
    (-k * (norm2(sub(p_ref, p)) + 0.5 * th * th)).exp()
}

/// `exp(−k · (‖v̂ − v‖² + 0.1·‖ω̂ − ω‖²))`, world-frame velocities.
pub fn root_velocity_reward(v_ref: V3, w_ref: V3, v: V3, w: V3, k: f64) -> f64 {
    (-k * (norm2(sub(v_ref, v)) + 0.1 * norm2(sub(w_ref, w)))).exp()
}

// ---- the task ----

/// The current reference: pose and velocity after the origin offset, and its feet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    pub time: f64,
    pub frame: Frame,
    pub vel: FrameVel,
    pub feet: [V3; 4],
}

/// Per-episode task state beyond the robot's: part of the saved state.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
struct Episode {
    /// Clip time at step 0.
    t0: f64,
    /// Origin offset: yaw and horizontal translation applied to the clip.
    yaw: f64,
    offset: [f64; 2],
    prev_phase: f64,
    last_action: [f64; 12],
    reward_sum: f64,
    steps: usize,
}

pub struct Imitation {
    cfg: ImitationConfig,
    go1: Quadruped,
    spec: TaskSpec,
    motion: Arc<Motion>,
    /// Kinematics-only copy for the reference pose's foot positions.
    ref_data: MjData<Arc<MjModel>>,
    foot_sites: [usize; 4],
    /// Bodies allowed to touch the floor (the calves, which carry the feet) and the floor.
    calves: [usize; 4],
    floor: usize,
    ep: Episode,
    reference: Reference,
    terms: [f64; N_TERMS],
}

impl Imitation {
    /// One control step of the robot, the action centred per [`ActionMode`].
    fn actuate(&mut self, action: &[f32]) {
        if self.cfg.action == ActionMode::Residual {
            let (next, _) = self.motion.at(self.time() + self.cfg.actuation.ctrl_dt);
            self.go1.robot.action_centre.copy_from_slice(&next.joints);
        }
        self.go1.robot.apply(action);
    }

    pub fn new(cfg: ImitationConfig) -> Result<Self, TaskError> {
        let steps = episode_steps(NAME, cfg.episode_s, cfg.actuation.ctrl_dt)?;
        if !(0.0..=1.0).contains(&cfg.ref_state_init_prob) {
            return Err(TaskError::Config {
                task: NAME,
                reason: "task.ref_state_init_prob is a probability in [0, 1]".into(),
            });
        }
        if !(cfg.retarget_scale > 0.0 && cfg.retarget_scale.is_finite()) {
            return Err(TaskError::Config { task: NAME, reason: "task.retarget_scale must be positive".into() });
        }
        let raw = load_clip(&clip_path(&cfg.clip_path))?;
        let model = shared_model(NAME, "go1")?;
        // Soft joint limits play no part here (1 = the joint ranges).
        let go1 = Quadruped::new(NAME, cfg.actuation.clone(), cfg.domain_randomization.clone(), steps, 1.0)?;
        let m = go1.robot.sim.model();
        let motion = Arc::new(retarget(&raw, &Go1Legs::from_model(m)?, cfg.retarget_scale, FOOT_RADIUS));
        let calf = |l: &str| object_id(m, NAME, MjtObjBase::mjOBJ_BODY, &format!("{l}_calf"));
        let foot_sites = go1.ids.foot_sites;
        let calves = [calf("FR")?, calf("FL")?, calf("RR")?, calf("RL")?];
        let floor = object_id(m, NAME, MjtObjBase::mjOBJ_GEOM, "floor")?;
        let spec = go1.task_spec(NAME, OBS_DIM, TERMS, steps, 0);
        let (frame, vel) = motion.at(0.0);
        let reference = Reference { time: 0.0, frame, vel, feet: [[0.0; 3]; 4] };
        Ok(Self {
            cfg,
            go1,
            spec,
            motion,
            ref_data: MjData::new(model),
            foot_sites,
            calves,
            floor,
            ep: Episode::default(),
            reference,
            terms: [0.0; N_TERMS],
        })
    }

    pub fn from_params(p: &TaskParams) -> Result<Self, TaskError> {
        Self::new(p.parse(NAME)?)
    }

    pub fn config(&self) -> &ImitationConfig {
        &self.cfg
    }

    pub fn robot(&self) -> &Robot {
        &self.go1.robot
    }

    /// The retargeted clip.
    pub fn motion(&self) -> &Motion {
        &self.motion
    }

    /// The reference at the current step.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Set the simulator state (qpos, qvel) and run `mj_forward`, for hand-built states.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) {
        self.go1.robot.sim.set_state(qpos, qvel);
    }

    /// qpos and qvel of the robot in a reference pose (qvel's angular part in the body frame,
    /// as MuJoCo's free joint has it).
    pub fn qpos_qvel(&self, frame: &Frame, vel: &FrameVel) -> (Vec<f64>, Vec<f64>) {
        let m = self.go1.robot.sim.model();
        let (nq, nv) = (m.ffi().nq as usize, m.ffi().nv as usize);
        let (mut qpos, mut qvel) = (vec![0.0; nq], vec![0.0; nv]);
        qpos[..3].copy_from_slice(&frame.pos);
        qpos[3..7].copy_from_slice(&frame.quat);
        qvel[..3].copy_from_slice(&vel.lin);
        qvel[3..6].copy_from_slice(&rotate(quat_conj(frame.quat), vel.ang));
        for j in 0..ACT_DIM {
            qpos[self.go1.robot.qpos_adr[j]] = frame.joints[j];
            qvel[self.go1.robot.dof_adr[j]] = vel.joints[j];
        }
        (qpos, qvel)
    }

    /// World foot-site positions of the model in a pose, by MuJoCo FK on the reference data.
    pub fn feet_of(&mut self, frame: &Frame) -> [V3; 4] {
        let (qpos, _) = self.qpos_qvel(frame, &FrameVel::default());
        self.ref_data.qpos_mut().copy_from_slice(&qpos);
        self.ref_data.kinematics();
        self.foot_sites.map(|s| self.ref_data.site_xpos()[s])
    }

    /// The clip pose at time `t` with the episode's origin offset applied.
    fn offset_pose(&self, t: f64) -> (Frame, FrameVel) {
        let (mut f, mut v) = self.motion.at(t);
        let q = yaw_quat(self.ep.yaw);
        f.pos = rotate(q, f.pos);
        f.pos[0] += self.ep.offset[0];
        f.pos[1] += self.ep.offset[1];
        f.quat = quat_normalize(quat_mul(q, f.quat));
        v.lin = rotate(q, v.lin);
        v.ang = rotate(q, v.ang);
        (f, v)
    }

    fn time(&self) -> f64 {
        self.ep.t0 + self.go1.robot.sim.limit.elapsed as f64 * self.cfg.actuation.ctrl_dt
    }

    /// Recompute the current reference (pose, velocity, feet) from the episode's clock.
    fn update_reference(&mut self) {
        let time = self.time();
        let (frame, vel) = self.offset_pose(time);
        let feet = self.feet_of(&frame);
        self.reference = Reference { time, frame, vel, feet };
    }

    /// Put the reference root horizontally on the robot's at clip time `t` (Peng's
    /// `_sync_ref_origin` for position).
    fn sync_origin(&mut self, t: f64) {
        let (f, _) = self.motion.at(t);
        let p = rotate(yaw_quat(self.ep.yaw), f.pos);
        let root = self.go1.robot.sim.data.qpos();
        self.ep.offset = [root[0] - p[0], root[1] - p[1]];
    }

    fn root(&self) -> (V3, Quat) {
        let q = self.go1.robot.sim.data.qpos();
        ([q[0], q[1], q[2]], [q[3], q[4], q[5], q[6]])
    }

    /// The five kernels for the current state against the current reference, unweighted, in
    /// [`TERMS`] order (public for tests and inspection).
    pub fn kernels(&self) -> [f64; N_TERMS] {
        let r = &self.reference;
        let (pos, quat) = self.root();
        let d = &self.go1.robot.sim.data;
        let qv = d.qvel();
        raw_terms_of(&StepContext {
            reference: r,
            error_scales: &self.cfg.error_scales,
            q: (0..ACT_DIM).map(|j| self.go1.robot.joint_pos(j)).collect(),
            qd: (0..ACT_DIM).map(|j| self.go1.robot.joint_vel(j)).collect(),
            pos,
            quat,
            v: [qv[0], qv[1], qv[2]],
            w: rotate(quat, [qv[3], qv[4], qv[5]]),
            feet: Feet { root: pos, heading: heading(quat), feet: self.foot_sites.map(|s| d.site_xpos()[s]) },
            ref_feet: Feet { root: r.frame.pos, heading: heading(r.frame.quat), feet: r.feet },
        })
    }

    /// A floor contact of a robot body other than the calves.
    pub fn bad_contact(&self) -> bool {
        let d = &self.go1.robot.sim.data;
        let body = self.go1.robot.sim.model().geom_bodyid();
        d.contact().iter().any(|c| {
            let [g1, g2] = [c.geom[0] as usize, c.geom[1] as usize];
            let other = if g1 == self.floor {
                g2
            } else if g2 == self.floor {
                g1
            } else {
                return false;
            };
            !self.calves.contains(&(body[other] as usize))
        })
    }

    /// Peng's terminal conditions but the clip's end (it loops).
    fn failed(&self) -> bool {
        let (pos, quat) = self.root();
        let r = &self.reference.frame;
        let drift = norm2(sub(r.pos, pos)) > self.cfg.max_root_drift.powi(2);
        let turned = quat_angle(quat_mul(r.quat, quat_conj(quat))) > self.cfg.max_root_angle;
        drift || turned || self.bad_contact()
    }

    fn observe(&mut self, obs: &mut [f32]) {
        let mut o = self.go1.noisy_proprioception(&[], &self.ep.last_action);
        let inv = yaw_quat(-heading(self.root().1));
        let now = self.reference.frame.pos;
        for k in self.cfg.target_frame_steps {
            let (f, _) = self.offset_pose(self.reference.time + k as f64 * self.cfg.actuation.ctrl_dt);
            o.extend(rotate(inv, sub(f.pos, now)));
            o.extend(quat_normalize(quat_mul(inv, f.quat)));
            o.extend(f.joints);
        }
        write_obs(o, obs);
    }
}

impl Task for Imitation {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.go1.robot.sim.rng, seed);
        self.go1.robot.randomize();
        let rsi = self.go1.robot.sim.rng.random::<f64>() < self.cfg.ref_state_init_prob;
        let t0 = if rsi { self.go1.robot.sim.rng.random_range(0.0..self.motion.duration()) } else { 0.0 };
        self.go1.robot.sim.limit.restart();
        self.ep = Episode::default();
        self.ep.t0 = t0;
        // Start the reference at the origin facing +x, where the robot starts (Peng moves the
        // reference onto the robot at reset).
        let (f, _) = self.motion.at(t0);
        self.ep.yaw = -heading(f.quat);
        let p = rotate(yaw_quat(self.ep.yaw), f.pos);
        self.ep.offset = [-p[0], -p[1]];
        self.ep.prev_phase = self.motion.phase(t0);
        let (mut qpos, qvel) = if rsi {
            let (f, v) = self.offset_pose(t0);
            self.qpos_qvel(&f, &v)
        } else {
            let model = self.go1.robot.sim.model();
            let home = model.name_to_id(MjtObjBase::mjOBJ_KEY, "home").expect("checked in Robot::new");
            let nq = model.ffi().nq as usize;
            (model.key_qpos()[home * nq..(home + 1) * nq].to_vec(), vec![0.0; model.ffi().nv as usize])
        };
        // The retargeted feet dip up to ~5 mm below the floor in places: lift the trunk so the
        // episode does not start in penetration.
        self.go1.robot.sim.set_state(&qpos, &qvel);
        let lowest =
            self.foot_sites.iter().map(|&s| self.go1.robot.sim.data.site_xpos()[s][2]).fold(f64::INFINITY, f64::min);
        if lowest < FOOT_RADIUS {
            qpos[2] += FOOT_RADIUS - lowest;
            self.go1.robot.sim.set_state(&qpos, &qvel);
        }
        self.go1.robot.restart();
        self.update_reference();
        self.terms = [0.0; N_TERMS];
        self.observe(obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        self.actuate(action);
        let truncated = self.go1.robot.sim.limit.tick();
        let t = self.time();
        let phase = self.motion.phase(t);
        if self.cfg.cycle_sync && phase < self.ep.prev_phase {
            self.sync_origin(t);
        }
        self.ep.prev_phase = phase;
        self.update_reference();
        let k = self.kernels();
        let w = self.cfg.reward_weights.table();
        self.terms = std::array::from_fn(|i| w[i] * k[i]);
        let reward: f64 = self.terms.iter().sum();
        let terminated = self.failed();
        self.ep.reward_sum += reward;
        self.ep.steps += 1;
        for (l, a) in self.ep.last_action.iter_mut().zip(action) {
            *l = *a as f64;
        }
        self.observe(obs);
        StepResult { reward, terminated, truncated }
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    fn episode_metrics(&self) -> Vec<(&'static str, f64)> {
        let mean = if self.ep.steps == 0 { f64::NAN } else { self.ep.reward_sum / self.ep.steps as f64 };
        vec![("imitation_reward", mean), ("survival_steps", self.ep.steps as f64)]
    }

    fn randomization(&self) -> Vec<(String, f64)> {
        self.go1.randomization()
    }

    fn save_state(&self) -> TaskState {
        self.go1.save_state(NAME, &(&self.ep, self.terms))
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        (self.ep, self.terms) = self.go1.load_state(s, NAME)?;
        // The reference is a function of the clock and the origin offset.
        self.update_reference();
        Ok(())
    }

    fn simulate(&mut self, action: &[f32]) {
        self.actuate(action);
    }

    fn physics(&self) -> Option<&Physics> {
        Some(&self.go1.robot.sim.data)
    }

    fn instability_warnings(&self) -> u64 {
        self.go1.robot.sim.instability_warnings()
    }
}
