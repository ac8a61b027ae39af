//! Gymnasium `Pendulum-v1`, analytic (gymnasium/envs/classic_control/pendulum.py).
//!
//! The dynamics are integrated in Rust rather than MuJoCo: the ±8 rad/s clip sits between the
//! velocity and the position update, which `mj_step` cannot reproduce (docs/tasks.md §1.1).
//! Arithmetic follows the reference's numpy types: state in f64, the action in f32.

use crate::{BoxSpace, StepResult, Task, TaskError, TaskRng, TaskSpec, TaskState, TimeLimit, reseed};
use rand::{Rng, SeedableRng};

/// Constants of Pendulum-v1 (`g` is its constructor default).
#[derive(Debug, Clone)]
pub struct PendulumConfig {
    pub max_speed: f64,
    pub max_torque: f32,
    pub dt: f64,
    pub g: f64,
    pub m: f64,
    pub l: f64,
    /// Reset draws `th ~ U(-x, x)`, `thdot ~ U(-y, y)` (`DEFAULT_X`, `DEFAULT_Y`).
    pub init_th: f64,
    pub init_thdot: f64,
    pub max_episode_steps: usize,
}

impl Default for PendulumConfig {
    fn default() -> Self {
        Self {
            max_speed: 8.0,
            max_torque: 2.0,
            dt: 0.05,
            g: 10.0,
            m: 1.0,
            l: 1.0,
            init_th: std::f64::consts::PI,
            init_thdot: 1.0,
            max_episode_steps: 200,
        }
    }
}

pub struct Pendulum {
    cfg: PendulumConfig,
    spec: TaskSpec,
    /// `(th, thdot)`; `th = 0` is upright.
    pub state: [f64; 2],
    rng: TaskRng,
    limit: TimeLimit,
    /// The last step's three cost terms, negated.
    terms: [f64; 3],
}

impl Pendulum {
    pub fn new(cfg: PendulumConfig) -> Self {
        let spec = TaskSpec {
            name: "pendulum",
            observation: BoxSpace::new(vec![-1.0, -1.0, -cfg.max_speed as f32], vec![1.0, 1.0, cfg.max_speed as f32]),
            action: BoxSpace::symmetric(1, cfg.max_torque),
            control_dt: cfg.dt,
            max_episode_steps: cfg.max_episode_steps,
            substeps: 0,
            reward_terms: &["angle", "speed", "torque"],
            critic_obs_dim: 0,
        };
        let limit = TimeLimit::new(cfg.max_episode_steps);
        Self { cfg, spec, state: [0.0, 0.0], rng: TaskRng::seed_from_u64(0), limit, terms: [0.0; 3] }
    }

    /// Set the state directly (Gymnasium: `env.unwrapped.state = ...`) and return the observation.
    pub fn set_state(&mut self, th: f64, thdot: f64, obs: &mut [f32]) {
        self.state = [th, thdot];
        self.observe(obs);
    }

    fn observe(&self, obs: &mut [f32]) {
        let [th, thdot] = self.state;
        obs[0] = th.cos() as f32;
        obs[1] = th.sin() as f32;
        obs[2] = thdot as f32;
    }
}

/// `((x + pi) mod 2pi) - pi` with Python's sign convention for `%`.
pub fn angle_normalize(x: f64) -> f64 {
    use std::f64::consts::PI;
    (x + PI).rem_euclid(2.0 * PI) - PI
}

/// Cost of the pre-step state and the clipped torque (the reward is its negative).
fn cost(th: f64, thdot: f64, u: f32) -> f64 {
    cost_terms(th, thdot, u).iter().sum()
}

/// The angle, speed and torque costs, summed in Gymnasium's order.
fn cost_terms(th: f64, thdot: f64, u: f32) -> [f64; 3] {
    // numpy keeps `0.001 * u**2` in float32 because `u` is a float32 scalar.
    [angle_normalize(th).powi(2), 0.1 * thdot.powi(2), (0.001f32 * (u * u)) as f64]
}

impl Task for Pendulum {
    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        reseed(&mut self.rng, seed);
        let th = self.rng.random_range(-self.cfg.init_th..self.cfg.init_th);
        let thdot = self.rng.random_range(-self.cfg.init_thdot..self.cfg.init_thdot);
        self.state = [th, thdot];
        self.limit.restart();
        self.observe(obs);
    }

    fn last_reward_terms(&self) -> &[f64] {
        &self.terms
    }

    fn save_state(&self) -> TaskState {
        TaskState {
            rng: self.rng.clone(),
            elapsed: self.limit.elapsed,
            values: self.state.to_vec(),
            extra: Vec::new(),
            task: None,
        }
    }

    fn load_state(&mut self, s: &TaskState) -> Result<(), TaskError> {
        let [th, thdot] = s.values[..] else {
            return Err(TaskError::State {
                task: "pendulum",
                reason: format!("{} values, expected 2", s.values.len()),
            });
        };
        self.state = [th, thdot];
        self.rng = s.rng.clone();
        self.limit.elapsed = s.elapsed;
        Ok(())
    }

    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        let c = &self.cfg;
        let [th, thdot] = self.state;
        let u = action[0].clamp(-c.max_torque, c.max_torque);
        let reward = -cost(th, thdot, u);
        self.terms = cost_terms(th, thdot, u).map(|c| -c);
        // As in numpy: the torque term is a float32 product, promoted when added to the f64 term.
        let torque_term = (3.0 / (c.m * c.l * c.l)) as f32 * u;
        let accel = 3.0 * c.g / (2.0 * c.l) * th.sin() + torque_term as f64;
        let new_thdot = (thdot + accel * c.dt).clamp(-c.max_speed, c.max_speed);
        let new_th = th + new_thdot * c.dt;
        self.state = [new_th, new_thdot];
        self.observe(obs);
        StepResult { reward, terminated: false, truncated: self.limit.tick() }
    }
}
