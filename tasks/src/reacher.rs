//! Gymnasium `Reacher-v4` (gymnasium/envs/mujoco/reacher_v4.py) on our models/reacher.xml.
//!
//! A two-link planar arm moves its fingertip to a random target. v4 semantics: the distance
//! term is measured *before* the simulation step (fixed only in v5), the observation carries
//! the fingertip-target vector in xyz (z is always 0), episodes never terminate.

use crate::mujoco_env::{Physics, Sim, shared_model, sum_squares};
use crate::{StepResult, Task, TaskError, TaskSpec, TaskState, reseed};
use rand::Rng;

#[derive(Debug, Clone)]
pub struct ReacherConfig {
    /// Gymnasium v4: `frame_skip=2` on a 0.01 s timestep -> 0.02 s control period.
    pub frame_skip: usize,
    pub max_episode_steps: usize,
}

impl Default for ReacherConfig {
    fn default() -> Self {
        Self { frame_skip: 2, max_episode_steps: 50 }
    }
}

pub struct Reacher {
    sim: Sim,
    spec: TaskSpec,
    fingertip: usize,
    target: usize,
    terms: [f64; 2],
}

pub const OBS_DIM: usize = 11;
pub const ACT_DIM: usize = 2;

impl Reacher {
    pub fn new(cfg: ReacherConfig) -> Result<Self, TaskError> {
        let sim = Sim::new(shared_model("reacher", "reacher")?, cfg.frame_skip, cfg.max_episode_steps);
        let spec = sim.spec("reacher", OBS_DIM, ACT_DIM, 1.0, &["reward_dist", "reward_ctrl"]);
        let (fingertip, target) = (sim.body_id("fingertip"), sim.body_id("target"));
        Ok(Self { sim, spec, fingertip, target, terms: [0.0; 2] })
    }

    /// Gymnasium's `set_state(qpos, qvel)`, returning the observation into `obs`.
    pub fn set_state(&mut self, qpos: &[f64], qvel: &[f64], obs: &mut [f32]) {
        self.sim.set_state(qpos, qvel);
        self.observe(obs);
    }

    fn fingertip_to_target(&self) -> [f64; 3] {
        let (f, t) = (self.sim.body_xpos(self.fingertip), self.sim.body_xpos(self.target));
        [f[0] - t[0], f[1] - t[1], f[2] - t[2]]
    }

    /// cos(q0, q1), sin(q0, q1), target xy, arm joint velocities, fingertip - target (xyz).
    fn observe(&self, obs: &mut [f32]) {
        let qpos = self.sim.data.qpos();
        let qvel = self.sim.data.qvel();
        let v = self.fingertip_to_target();
        let values = [
            qpos[0].cos(),
            qpos[1].cos(),
            qpos[0].sin(),
            qpos[1].sin(),
            qpos[2],
            qpos[3],
            qvel[0],
            qvel[1],
            v[0],
            v[1],
            v[2],
        ];
        for (o, x) in obs.iter_mut().zip(values) {
            *o = x as f32;
        }
    }
}

/// `-‖fingertip - target‖`.
pub fn reward_dist(fingertip_to_target: [f64; 3]) -> f64 {
    -fingertip_to_target.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// `-Σ a²` on the action as given (MuJoCo clamps ctrl, the cost does not).
pub fn reward_ctrl(action: &[f32]) -> f64 {
    -sum_squares(action)
}

impl Task for Reacher {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.sim.rng, seed);
        let mut qpos: Vec<f64> = self.sim.init_qpos.iter().map(|q| q + self.sim.rng.random_range(-0.1..0.1)).collect();
        let goal = loop {
            let g: [f64; 2] = [self.sim.rng.random_range(-0.2..0.2), self.sim.rng.random_range(-0.2..0.2)];
            if (g[0] * g[0] + g[1] * g[1]).sqrt() < 0.2 {
                break g;
            }
        };
        qpos[2..4].copy_from_slice(&goal);
        let mut qvel: Vec<f64> =
            self.sim.init_qvel.iter().map(|v| v + self.sim.rng.random_range(-0.005..0.005)).collect();
        qvel[2..4].fill(0.0);
        self.sim.limit.restart();
        self.set_state(&qpos, &qvel, obs);
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        self.terms = [reward_dist(self.fingertip_to_target()), reward_ctrl(action)];
        let reward = self.terms.iter().sum();
        self.sim.do_simulation(action);
        self.observe(obs);
        StepResult { reward, terminated: false, truncated: self.sim.limit.tick() }
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    fn save_state(&self) -> TaskState {
        self.sim.save_state()
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        self.sim.load_state(s, "reacher")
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
