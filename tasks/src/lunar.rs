//! Gymnasium `LunarLanderContinuous-v3` (gymnasium/envs/box2d/lunar_lander.py) on our planar
//! MuJoCo re-creation, models/lunar.xml (docs/tasks.md §1.4).
//!
//! The observation, the shaping reward, the engine mapping (including the dispersion and
//! Gymnasium's side-engine point), the ±100 endings and the time limit are Box2D's formulas,
//! line for line. The physics differs where MuJoCo is not Box2D; these are the deltas:
//! 1. Contacts are soft (MuJoCo's `solref` 0.02 s) where Box2D's are rigid: a contact flag that
//!    can flicker at touchdown, slower settling. Box2D's shapes carry a 1 cm skin each, and a
//!    resting leg stays 1.76 cm above the terrain; the terrain's contact margin holds ours there.
//! 2. The leg motor is a velocity servo (kv 1000, ±40 N·m) and the joint limits are soft
//!    constraints, where Box2D has a velocity constraint and hard limits.
//! 3. The legs are generalised coordinates: the joints never separate and Box2D's initial leg
//!    snap onto the limit is absent; the legs start at their limits. Box2D's limits count from
//!    the joints' reference angles (the legs are made turned i·0.05 rad), so the model's ranges
//!    are the legs' own angles, [0.35, 0.85] and [−0.85, −0.35]: the lander stands at Box2D's
//!    height (tests/lunar.rs). Box2D lets a limit give by up to its 2° angular slop, so its
//!    resting legs sit up to 0.014 rad off their limits, by history, and its lander can rest
//!    tilted by ~0.006 rad where ours rests level.
//! 4. Each engine's impulse (Box2D's `ApplyLinearImpulse` on the hull) is delivered as a force
//!    and torque on the hull over the control step that follows, so MuJoCo's contacts resist it
//!    substep by substep, as Box2D's solver does within its step. Written straight into the
//!    hull's velocity instead, it left a grounded lander spinning after every side-engine step
//!    (soft contacts answer a velocity jump only over their 0.02 s time constant): trained
//!    landers then tipped onto the hull or never slept, and 9 seeds scored 29 against 94
//!    (results/lunar/NOTES.md). In free flight the two differ by half a step of Δv.
//! 5. Box2D puts a still island to sleep; MuJoCo has no islands, so sleep is emulated
//!    ([`SLEEP_STEPS`] still control steps of all three bodies, by Box2D's thresholds). As on
//!    Box2D, an engine firing does not restart it, only motion does. Box2D's rigid contacts
//!    leave a resting lander above the 1 cm/s tolerance after any side-engine pulse; ours keep
//!    it at 0.8 cm/s after a pulse at the 0.55 throttle, so such a weak pulse goes unseen here.
//! 6. Friction: MuJoCo takes the larger coefficient of a pair, Box2D the geometric mean, so the
//!    legs carry √(0.1·0.2) (models/lunar.xml).
//! 7. The random streams differ (terrain, push, dispersion): statistics match, trajectories do
//!    not. Gymnasium's heuristic lander scores 284.2 ± 17.5 here over 50 episodes
//!    (results/lunar/NOTES.md), against 284.5 ± 17.0 on Box2D and 278.5 ± 16.9 on the Python
//!    prototype of docs/tasks.md §1.4.2; `tests/lunar.rs` checks a band around the last two.

use crate::mujoco_env::{Physics, Sim, sensor_adr, shared_model};
use crate::{BoxSpace, StepResult, Task, TaskError, TaskSpec, TaskState, reseed};
use mujoco_rs::prelude::*;
use rand::Rng;

/// Box2D world units: the 600 × 400 px viewport over `SCALE` 30 px per metre.
const SCALE: f64 = 30.0;
const W: f64 = 600.0 / SCALE;
const H: f64 = 400.0 / SCALE;
const FPS: f64 = 50.0;
const CHUNKS: usize = 11;
const MAIN_ENGINE_POWER: f64 = 13.0;
const SIDE_ENGINE_POWER: f64 = 0.6;
const INITIAL_RANDOM: f64 = 1000.0;
const LEG_DOWN: f64 = 18.0;
const SIDE_ENGINE_HEIGHT: f64 = 14.0;
const SIDE_ENGINE_AWAY: f64 = 12.0;
const MAIN_ENGINE_Y_LOCATION: f64 = 4.0;
/// Box2D 2.3 `b2_linearSleepTolerance` (m/s) and `b2_angularSleepTolerance` (2°/s).
const LINEAR_SLEEP_TOLERANCE: f64 = 0.01;
const ANGULAR_SLEEP_TOLERANCE: f64 = 2.0 / 180.0 * std::f64::consts::PI;
/// Box2D's `b2_timeToSleep` 0.5 s in control steps of 1/50 s.
pub const SLEEP_STEPS: usize = 25;
/// The height field's elevation scale (`size[2]` in models/lunar.xml): data = height / this.
const HFIELD_ELEVATION: f64 = H / 2.0;
/// Box2D `motorSpeed = 0.3·i` for the right leg (i = −1) and the left (i = +1).
const LEG_MOTOR_CTRL: [f64; 2] = [-0.3, 0.3];

pub const OBS_DIM: usize = 8;
pub const ACT_DIM: usize = 2;
/// Gymnasium: `TimeLimit(max_episode_steps=1000)`.
pub const MAX_EPISODE_STEPS: usize = 1000;
/// 10 substeps of 0.002 s per 1/50 s control step (docs/tasks.md §1.4.2: 0.005 × 4 misses the sleep
/// thresholds now and then).
pub const SUBSTEPS: usize = 10;

/// The reward terms. On an ending the ±100 replaces the step's reward (Box2D's rule), so the
/// shaping and engine terms are zero then and `crash` or `landed` carries it all.
pub const REWARD_TERMS: &[&str] = &["shaping", "main_engine", "side_engine", "crash", "landed"];

/// The engine throttles of one action: Box2D's `m_power` and `s_power` with the side direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Throttle {
    /// 0 (off) or in [0.5, 1].
    pub main: f64,
    /// 0 (off) or in [0.5, 1].
    pub side: f64,
    /// ±1: the sign of `a1` (which side engine fires).
    pub side_direction: f64,
}

/// Gymnasium's continuous action mapping: main on iff a0 > 0, at (clip(a0, 0, 1) + 1) / 2;
/// side on iff |a1| > 0.5, at clip(|a1|, 0.5, 1), towards sign(a1). `a` is clipped to [−1, 1].
pub fn throttle(action: &[f32]) -> Throttle {
    let a0 = (action[0] as f64).clamp(-1.0, 1.0);
    let a1 = (action[1] as f64).clamp(-1.0, 1.0);
    let main = if a0 > 0.0 { (a0.clamp(0.0, 1.0) + 1.0) * 0.5 } else { 0.0 };
    let (side, side_direction) = if a1.abs() > 0.5 { (a1.abs().clamp(0.5, 1.0), a1.signum()) } else { (0.0, 0.0) };
    Throttle { main, side, side_direction }
}

/// Box2D's shaping potential of an observation.
pub fn shaping(s: &[f32]) -> f64 {
    let s: [f64; OBS_DIM] = std::array::from_fn(|i| s[i] as f64);
    -100.0 * (s[0] * s[0] + s[1] * s[1]).sqrt() - 100.0 * (s[2] * s[2] + s[3] * s[3]).sqrt() - 100.0 * s[4].abs()
        + 10.0 * s[6]
        + 10.0 * s[7]
}

/// −0.30 per unit of main throttle.
pub fn main_engine_cost(t: &Throttle) -> f64 {
    -0.30 * t.main
}

/// −0.03 per unit of side throttle.
pub fn side_engine_cost(t: &Throttle) -> f64 {
    -0.03 * t.side
}

/// The eleven terrain heights: Gymnasium's 12 uniform draws, the helipad chunks set to H/4,
/// then `smooth_y[i] = 0.33·(h[i−1] + h[i] + h[i+1])`, where `h[−1]` is numpy's wrap to h[11].
pub fn terrain(rng: &mut impl Rng) -> [f64; CHUNKS] {
    let mut height = [0.0; CHUNKS + 1];
    for h in &mut height {
        *h = rng.random_range(0.0..H / 2.0);
    }
    let helipad_y = H / 4.0;
    height[CHUNKS / 2 - 2..=CHUNKS / 2 + 2].fill(helipad_y);
    std::array::from_fn(|i| {
        let before = if i == 0 { height[CHUNKS] } else { height[i - 1] };
        0.33 * (before + height[i] + height[i + 1])
    })
}

/// A planar vector (Box2D's x, y = our x, z).
type V2 = [f64; 2];

fn rotate(theta: f64, v: V2) -> V2 {
    let (s, c) = theta.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// The velocity of a point at `r` from a frame moving at `v` and spinning at `w` (2-D ω × r).
fn point_velocity(v: V2, w: f64, r: V2) -> V2 {
    [v[0] - w * r[1], v[1] + w * r[0]]
}

fn cross(r: V2, p: V2) -> f64 {
    r[0] * p[1] - r[1] * p[0]
}

pub struct Lunar {
    sim: Sim,
    spec: TaskSpec,
    hull_body: usize,
    /// The hull's centroid in its own frame.
    hull_com: V2,
    /// Each leg's centroid in its own frame (right, left).
    leg_com: [V2; 2],
    /// The leg angles at the limit the motors hold them on (right, left), from the model.
    leg_rest: [f64; 2],
    hfield_adr: usize,
    /// Sensor addresses: hull, right leg and left leg contact with the terrain.
    contact: [usize; 3],
    terrain: [f64; CHUNKS],
    prev_shaping: Option<f64>,
    /// Box2D's `game_over`: the hull has touched the ground (sticky, like the contact listener).
    game_over: bool,
    /// Consecutive control steps with every body below the sleep tolerances.
    still_steps: usize,
    terms: [f64; 5],
}

impl Lunar {
    pub fn new() -> Result<Self, TaskError> {
        let sim = Sim::new(shared_model("lunar", "lunar")?, SUBSTEPS, MAX_EPISODE_STEPS);
        let mut spec = sim.spec("lunar", OBS_DIM, ACT_DIM, 1.0, REWARD_TERMS);
        // Gymnasium v3's observation bounds (the values are v2's).
        let tau = std::f32::consts::TAU;
        spec.observation = BoxSpace::new(
            vec![-2.5, -2.5, -10.0, -10.0, -tau, -10.0, 0.0, 0.0],
            vec![2.5, 2.5, 10.0, 10.0, tau, 10.0, 1.0, 1.0],
        );
        let m = sim.model();
        let hull = sim.body_id("hull");
        let legs = [sim.body_id("leg_right"), sim.body_id("leg_left")];
        let planar = |b: usize| [m.body_ipos()[b][0], m.body_ipos()[b][2]];
        let range = |joint: &str| m.name_to_id(MjtObjBase::mjOBJ_JOINT, joint).map(|j| m.jnt_range()[j]);
        let (Some(right), Some(left)) = (range("leg_right"), range("leg_left")) else {
            return Err(TaskError::Model {
                task: "lunar",
                reason: "the model has no joints 'leg_right', 'leg_left'".into(),
            });
        };
        let contact = [
            sensor_adr(m, "lunar", "hull_contact")?,
            sensor_adr(m, "lunar", "leg_right_contact")?,
            sensor_adr(m, "lunar", "leg_left_contact")?,
        ];
        let terrain_id = m.name_to_id(MjtObjBase::mjOBJ_HFIELD, "terrain").ok_or_else(|| TaskError::Model {
            task: "lunar",
            reason: "the model has no height field 'terrain'".into(),
        })?;
        let this = Self {
            hull_com: planar(hull),
            hull_body: hull,
            leg_com: legs.map(planar),
            leg_rest: [right[0], left[1]],
            hfield_adr: m.hfield_adr()[terrain_id] as usize,
            contact,
            terrain: [0.0; CHUNKS],
            prev_shaping: None,
            game_over: false,
            still_steps: 0,
            terms: [0.0; 5],
            spec,
            sim,
        };
        Ok(this)
    }

    /// The heights Box2D's edge chain passes through, at x = 0, 2, …, 20.
    pub fn terrain_heights(&self) -> &[f64; CHUNKS] {
        &self.terrain
    }

    /// Whether the hull has touched the ground this episode (Box2D's `game_over`).
    pub fn crashed(&self) -> bool {
        self.game_over
    }

    /// Consecutive control steps with the lander still.
    pub fn still_steps(&self) -> usize {
        self.still_steps
    }

    /// Box2D's `not lander.awake`: still for [`SLEEP_STEPS`] control steps.
    pub fn is_asleep(&self) -> bool {
        self.still_steps >= SLEEP_STEPS
    }

    /// Replace the terrain by these eleven heights (tests and inspection: a fixed slope).
    pub fn set_terrain(&mut self, heights: [f64; CHUNKS]) {
        self.terrain = heights;
        self.write_terrain();
        self.sim.data.forward();
    }

    /// Put the lander at rest with its origin at `(x, z)`, turned `angle` rad (Box2D's sign,
    /// counter-clockwise), its legs on their limits, and start the episode's bookkeeping afresh
    /// (tests and inspection).
    pub fn place(&mut self, x: f64, z: f64, angle: f64) {
        let qvel = vec![0.0; self.sim.init_qvel.len()];
        self.sim.set_state(&[x, z, angle, self.leg_rest[0], self.leg_rest[1]], &qvel);
        self.prev_shaping = None;
        self.game_over = false;
        self.still_steps = 0;
        self.sim.limit.restart();
    }

    fn write_terrain(&mut self) {
        let (adr, ncol) = (self.hfield_adr, CHUNKS);
        // SAFETY: only height values change; sizes and addresses stay as compiled.
        let model = unsafe { self.sim.data.model_mut() };
        let data = &mut model.hfield_data_mut()[adr..adr + 2 * ncol];
        for row in data.chunks_mut(ncol) {
            for (d, h) in row.iter_mut().zip(&self.terrain) {
                *d = (h / HFIELD_ELEVATION) as f32;
            }
        }
    }

    /// Hull origin, angle, origin velocity and spin, from the slide-slide-hinge joints.
    fn hull_state(&self) -> (V2, f64, V2, f64) {
        let (q, v) = (self.sim.data.qpos(), self.sim.data.qvel());
        ([q[0], q[1]], q[2], [v[0], v[1]], v[2])
    }

    /// The hull's centroid position and velocity (Box2D's `linearVelocity` is the centroid's).
    fn hull_centroid(&self) -> (V2, V2) {
        let (origin, theta, v, w) = self.hull_state();
        let r = rotate(theta, self.hull_com);
        ([origin[0] + r[0], origin[1] + r[1]], point_velocity(v, w, r))
    }

    /// Fire the engines as Gymnasium does (impulses at dispersed points, the side engine's
    /// point with Gymnasium's documented sign slip). The dispersion is drawn every step.
    fn fire_engines(&mut self, t: &Throttle) {
        let (origin, theta, _, _) = self.hull_state();
        let tip = [theta.sin(), theta.cos()];
        let side = [-tip[1], tip[0]];
        let d: [f64; 2] = [self.sim.rng.random_range(-1.0..1.0) / SCALE, self.sim.rng.random_range(-1.0..1.0) / SCALE];
        if t.main > 0.0 {
            let along = MAIN_ENGINE_Y_LOCATION / SCALE + 2.0 * d[0];
            let ox = tip[0] * along + side[0] * d[1];
            let oy = -tip[1] * along - side[1] * d[1];
            let p = [-ox * MAIN_ENGINE_POWER * t.main, -oy * MAIN_ENGINE_POWER * t.main];
            self.push_hull(p, [origin[0] + ox, origin[1] + oy]);
        }
        if t.side > 0.0 {
            let across = 3.0 * d[1] + t.side_direction * SIDE_ENGINE_AWAY / SCALE;
            let ox = tip[0] * d[0] + side[0] * across;
            let oy = -tip[1] * d[0] - side[1] * across;
            let point = [origin[0] + ox - tip[0] * 17.0 / SCALE, origin[1] + oy + tip[1] * SIDE_ENGINE_HEIGHT / SCALE];
            let p = [-ox * SIDE_ENGINE_POWER * t.side, -oy * SIDE_ENGINE_POWER * t.side];
            self.push_hull(p, point);
        }
    }

    /// Deliver impulse `p` at `point` over the coming control step, as a force and torque on the
    /// hull's centroid (`xfrc_applied`), so that the contacts resist it substep by substep as
    /// Box2D's solver does within its step.
    fn push_hull(&mut self, p: V2, point: V2) {
        let (centroid, _) = self.hull_centroid();
        let r = [point[0] - centroid[0], point[1] - centroid[1]];
        let dt = SUBSTEPS as f64 * self.sim.model().opt().timestep;
        let hull = self.hull_body;
        let f = &mut self.sim.data.xfrc_applied_mut()[hull];
        f[0] += p[0] / dt;
        f[2] += p[1] / dt;
        // A counter-clockwise torque in the x–z view points along −y.
        f[4] -= cross(r, p) / dt;
    }

    /// Run the substeps; a hull contact in any of them ends the game, as Box2D's listener does.
    fn advance(&mut self) {
        self.sim.data.ctrl_mut().copy_from_slice(&LEG_MOTOR_CTRL);
        for _ in 0..SUBSTEPS {
            self.sim.data.step();
            self.game_over |= self.sim.data.sensordata()[self.contact[0]] > 0.0;
        }
        self.sim.data.xfrc_applied_mut()[self.hull_body] = [0.0; 6];
    }

    /// Box2D's sleep test on the hull and both legs: every centroid slower than 1 cm/s and every
    /// spin below 2°/s.
    fn is_still(&self) -> bool {
        let (_, theta, v, w) = self.hull_state();
        let (_, v_hull) = self.hull_centroid();
        let slow = |v: V2, w: f64| v[0].hypot(v[1]) < LINEAR_SLEEP_TOLERANCE && w.abs() < ANGULAR_SLEEP_TOLERANCE;
        let (q, qvel) = (self.sim.data.qpos(), self.sim.data.qvel());
        slow(v_hull, w)
            && (0..2).all(|k| {
                let w_leg = w + qvel[3 + k];
                let r = rotate(theta + q[3 + k], self.leg_com[k]);
                slow(point_velocity(v, w_leg, r), w_leg)
            })
    }

    /// Gymnasium's state vector: origin position, centroid velocity, angle, spin, leg contacts.
    fn observe(&self, obs: &mut [f32]) {
        let (origin, theta, _, w) = self.hull_state();
        let (_, v) = self.hull_centroid();
        let sd = self.sim.data.sensordata();
        let helipad_y = H / 4.0;
        let values = [
            (origin[0] - W / 2.0) / (W / 2.0),
            (origin[1] - (helipad_y + LEG_DOWN / SCALE)) / (H / 2.0),
            v[0] * (W / 2.0) / FPS,
            v[1] * (H / 2.0) / FPS,
            theta,
            20.0 * w / FPS,
            if sd[self.contact[1]] > 0.0 { 1.0 } else { 0.0 },
            if sd[self.contact[2]] > 0.0 { 1.0 } else { 0.0 },
        ];
        for (o, x) in obs.iter_mut().zip(values) {
            *o = x as f32;
        }
    }

    /// One Box2D `step`: engines, physics, sleep, observation, reward.
    fn transition(&mut self, action: &[f32], obs: &mut [f32]) -> (f64, bool) {
        let t = throttle(action);
        self.fire_engines(&t);
        self.advance();
        // Box2D's rule: the 0.5 s restarts when a body's solved velocity passes the tolerances.
        // An engine's impulse wakes only a sleeping body (`ApplyLinearImpulse`), so a lander
        // held still by its contacts sleeps with an engine firing: pinned on an 11.5° slope by a
        // full side engine it sleeps after 60 steps on Box2D (scripts/slope_policy.py … side).
        self.still_steps = if self.is_still() { self.still_steps + 1 } else { 0 };
        self.observe(obs);
        let now = shaping(obs);
        let delta = self.prev_shaping.map_or(0.0, |prev| now - prev);
        self.prev_shaping = Some(now);
        self.terms = [delta, main_engine_cost(&t), side_engine_cost(&t), 0.0, 0.0];
        if self.game_over || obs[0].abs() >= 1.0 {
            self.terms = [0.0, 0.0, 0.0, -100.0, 0.0];
        }
        if self.is_asleep() {
            self.terms = [0.0, 0.0, 0.0, 0.0, 100.0];
        }
        let terminated = self.terms[3] != 0.0 || self.terms[4] != 0.0;
        (self.terms.iter().sum(), terminated)
    }
}

impl Task for Lunar {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    /// Gymnasium's reset: new terrain, the lander at (W/2, H) level with its legs at their
    /// limits, one random push (a force of U(±1000) N on each axis for one 1/50 s step), and
    /// the `step(0)` that `reset` ends with (its reward is dropped; it sets the shaping base).
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.sim.rng, seed);
        self.terrain = terrain(&mut self.sim.rng);
        self.write_terrain();
        let qvel = vec![0.0; self.sim.init_qvel.len()];
        let qpos = [W / 2.0, H, 0.0, self.leg_rest[0], self.leg_rest[1]];
        self.sim.set_state(&qpos, &qvel);
        let push = [
            self.sim.rng.random_range(-INITIAL_RANDOM..INITIAL_RANDOM) / FPS,
            self.sim.rng.random_range(-INITIAL_RANDOM..INITIAL_RANDOM) / FPS,
        ];
        let (centroid, _) = self.hull_centroid();
        self.push_hull(push, centroid);
        self.prev_shaping = None;
        self.game_over = false;
        self.still_steps = 0;
        self.sim.limit.restart();
        self.transition(&[0.0, 0.0], obs);
        self.terms = [0.0; 5];
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        let (reward, terminated) = self.transition(action, obs);
        StepResult { reward, terminated, truncated: self.sim.limit.tick() }
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    fn simulate(&mut self, action: &[f32]) {
        let t = throttle(action);
        self.fire_engines(&t);
        self.advance();
    }

    fn physics(&self) -> Option<&Physics> {
        Some(&self.sim.data)
    }

    fn instability_warnings(&self) -> u64 {
        self.sim.instability_warnings()
    }

    /// Beyond the simulation: the terrain, the shaping base (NaN before the first step), the
    /// crash flag and the still-step count.
    fn save_state(&self) -> TaskState {
        let mut s = self.sim.save_state();
        s.extra.extend(self.terrain);
        s.extra.push(self.prev_shaping.unwrap_or(f64::NAN));
        s.extra.push(if self.game_over { 1.0 } else { 0.0 });
        s.extra.push(self.still_steps as f64);
        s
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        if s.extra.len() != CHUNKS + 3 {
            let reason = format!("{} extra values, lunar keeps {}", s.extra.len(), CHUNKS + 3);
            return Err(TaskError::State { task: "lunar", reason });
        }
        self.terrain.copy_from_slice(&s.extra[..CHUNKS]);
        self.write_terrain();
        self.sim.load_state(s, "lunar")?;
        let prev = s.extra[CHUNKS];
        self.prev_shaping = (!prev.is_nan()).then_some(prev);
        self.game_over = s.extra[CHUNKS + 1] != 0.0;
        self.still_steps = s.extra[CHUNKS + 2] as usize;
        Ok(())
    }
}
