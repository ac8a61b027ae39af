//! Gymnasium `Ant-v4` (gymnasium/envs/mujoco/ant_v4.py) on our models/ant.xml.
//!
//! A four-legged body runs along +x. Defaults of v4: no contact forces in the observation
//! (27 dims: qpos[2:] and qvel), and the healthy reward paid on every step because
//! `terminate_when_unhealthy` is true (an unhealthy step ends the episode but is still paid).

use crate::mujoco_env::{Physics, Sim, shared_model, sum_squares};
use crate::{StepResult, Task, TaskError, TaskSpec, TaskState, reseed};
use rand::Rng;
use rand_distr::StandardNormal;

#[derive(Debug, Clone)]
pub struct AntConfig {
    /// `frame_skip=5` on a 0.01 s timestep -> 0.05 s control period.
    pub frame_skip: usize,
    pub max_episode_steps: usize,
    pub ctrl_cost_weight: f64,
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    /// Torso height (qpos[2]) range that counts as healthy.
    pub healthy_z_range: (f64, f64),
    pub reset_noise_scale: f64,
}

impl Default for AntConfig {
    fn default() -> Self {
        Self {
            frame_skip: 5,
            max_episode_steps: 1000,
            ctrl_cost_weight: 0.5,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (0.2, 1.0),
            reset_noise_scale: 0.1,
        }
    }
}

pub struct Ant {
    cfg: AntConfig,
    sim: Sim,
    spec: TaskSpec,
    torso: usize,
    /// Last step's forward, survive and (negative) control terms.
    terms: [f64; 3],
}

pub const OBS_DIM: usize = 27;
pub const ACT_DIM: usize = 8;

impl Ant {
    pub fn new(cfg: AntConfig) -> Result<Self, TaskError> {
        let sim = Sim::new(shared_model("ant", "ant")?, cfg.frame_skip, cfg.max_episode_steps);
        let spec = sim.spec("ant", OBS_DIM, ACT_DIM, 1.0, &["reward_forward", "reward_survive", "reward_ctrl"]);
        let torso = sim.body_id("torso");
        Ok(Self { cfg, sim, spec, torso, terms: [0.0; 3] })
    }

    /// Gymnasium's `set_state(qpos, qvel)`, returning the observation into `obs`.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64], obs: &mut [f32]) {
        self.sim.set_state(qpos, qvel);
        self.observe(obs);
    }

    /// `qpos[2:]` (torso z, quaternion wxyz, 8 joint angles) then `qvel` (14).
    fn observe(&self, obs: &mut [f32]) {
        let values = self.sim.data.qpos()[2..].iter().chain(self.sim.data.qvel());
        for (o, x) in obs.iter_mut().zip(values) {
            *o = *x as f32;
        }
    }

    /// Finite state and torso height inside `healthy_z_range`.
    pub fn is_healthy(&self) -> bool {
        let (qpos, qvel) = (self.sim.data.qpos(), self.sim.data.qvel());
        let finite = qpos.iter().chain(qvel).all(|x| x.is_finite());
        let (lo, hi) = self.cfg.healthy_z_range;
        finite && (lo..=hi).contains(&qpos[2])
    }
}

/// Torso x-velocity over the control step, from the body-frame position before and after.
pub fn forward_reward(x_before: f64, x_after: f64, dt: f64) -> f64 {
    (x_after - x_before) / dt
}

/// v4 pays `healthy_reward` when healthy *or* when unhealthiness terminates (the default),
/// so with defaults it is paid on every step, including the terminating one.
pub fn healthy_reward(cfg: &AntConfig, healthy: bool) -> f64 {
    if healthy || cfg.terminate_when_unhealthy { cfg.healthy_reward } else { 0.0 }
}

/// `ctrl_cost_weight * Σ a²` on the action as given.
pub fn ctrl_cost(cfg: &AntConfig, action: &[f32]) -> f64 {
    cfg.ctrl_cost_weight * sum_squares(action)
}

impl Task for Ant {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.sim.rng, seed);
        let s = self.cfg.reset_noise_scale;
        let qpos: Vec<f64> = self.sim.init_qpos.iter().map(|q| q + self.sim.rng.random_range(-s..s)).collect();
        let qvel: Vec<f64> =
            self.sim.init_qvel.iter().map(|v| v + s * self.sim.rng.sample::<f64, _>(StandardNormal)).collect();
        self.sim.limit.restart();
        self.set_state(&qpos, &qvel, obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        let x_before = self.sim.body_xpos(self.torso)[0];
        self.sim.do_simulation(action);
        let x_after = self.sim.body_xpos(self.torso)[0];
        let healthy = self.is_healthy();
        self.terms = [
            forward_reward(x_before, x_after, self.sim.dt()),
            healthy_reward(&self.cfg, healthy),
            -ctrl_cost(&self.cfg, action),
        ];
        let reward = self.terms.iter().sum();
        self.observe(obs);
        let terminated = self.cfg.terminate_when_unhealthy && !healthy;
        StepResult { reward, terminated, truncated: self.sim.limit.tick() }
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    fn save_state(&self) -> TaskState {
        self.sim.save_state()
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        self.sim.load_state(s, "ant")
    }

    fn simulate(&mut self, action: &[f32]) {
        self.sim.do_simulation(action);
    }

    fn physics(&self) -> Option<&Physics> {
        Some(&self.sim.data)
    }

    fn instability_warnings(&self) -> u64 {
        self.sim.instability_warnings()
    }
}
