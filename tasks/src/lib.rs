//! The Task API and the benchmark tasks.
//!
//! Semantics follow Gymnasium: `reset(seed)` returns the first observation, `step(action)`
//! returns `(obs, reward, terminated, truncated)`; `truncated` comes from the task's own time
//! limit (Gymnasium's `TimeLimit` wrapper). One file per task, each reward term a small named
//! function; [`registry`] maps names to constructors; [`VecEnv`] steps N copies on all cores.

pub mod action_filter;
pub mod ant;
pub mod commands;
pub mod deploy;
pub mod handstand;
pub mod imitation;
pub mod lunar;
pub mod mujoco_env;
pub mod params;
pub mod pendulum;
pub mod quadruped;
pub mod reacher;
pub mod registry;
mod reward_table;
pub mod robot;
pub mod rotation;
pub mod shadow_hand;
pub mod vec_env;
pub mod velocity;

pub use mujoco_rs;
pub use params::TaskParams;
pub use registry::{TaskInfo, make, make_with, registry};
pub use vec_env::{VecEnv, VecEnvState, VecStep};

/// A box-shaped space: per-dimension inclusive bounds (may be infinite).
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSpace {
    pub low: Vec<f32>,
    pub high: Vec<f32>,
}

impl BoxSpace {
    pub fn new(low: Vec<f32>, high: Vec<f32>) -> Self {
        assert_eq!(low.len(), high.len(), "BoxSpace bounds must have one entry per dimension");
        Self { low, high }
    }

    /// `dim` copies of `[-bound, bound]`.
    pub fn symmetric(dim: usize, bound: f32) -> Self {
        Self::new(vec![-bound; dim], vec![bound; dim])
    }

    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// Clip `x` into the box, in place.
    pub fn clip(&self, x: &mut [f32]) {
        for ((v, lo), hi) in x.iter_mut().zip(&self.low).zip(&self.high) {
            *v = v.clamp(*lo, *hi);
        }
    }

    /// Map `x` (inside the box) affinely onto `[-1, 1]` per dimension — the scale the
    /// smoothness metric is defined on. Needs finite bounds.
    pub fn to_unit(&self, x: &[f32]) -> Vec<f64> {
        x.iter()
            .zip(&self.low)
            .zip(&self.high)
            .map(|((v, lo), hi)| {
                let (v, lo, hi) = (*v as f64, *lo as f64, *hi as f64);
                2.0 * (v - lo) / (hi - lo) - 1.0
            })
            .collect()
    }
}

/// What a task is: its spaces, control period and time limit.
#[derive(Debug, Clone)]
pub struct TaskSpec {
    pub name: &'static str,
    pub observation: BoxSpace,
    pub action: BoxSpace,
    /// Seconds between two control steps (the sampling period of the action signal).
    pub control_dt: f64,
    /// Steps after which an episode is truncated.
    pub max_episode_steps: usize,
    /// MuJoCo substeps per control step (0 for analytic tasks).
    pub substeps: usize,
    /// Names of the reward terms, in the order of [`Task::last_reward_terms`]; they sum to the
    /// reward (before any clip the task documents).
    pub reward_terms: &'static [&'static str],
    /// Size of the privileged critic observation ([`Task::critic_observation`]); 0 = the critic
    /// sees the policy's observation.
    pub critic_obs_dim: usize,
}

impl TaskSpec {
    pub fn obs_dim(&self) -> usize {
        self.observation.dim()
    }
    pub fn act_dim(&self) -> usize {
        self.action.dim()
    }
}

/// The outcome of one control step (the observation is written into the caller's buffer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
}

impl StepResult {
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A reinforcement-learning task with Gymnasium semantics.
///
/// The in-place methods write into caller-owned buffers so the rollout hot path allocates
/// nothing; [`Task::reset_obs`] and [`Task::step_obs`] are the allocating conveniences.
pub trait Task: Send {
    fn spec(&self) -> &TaskSpec;

    /// Start an episode. `Some(seed)` reseeds the task's generator (as Gymnasium's
    /// `reset(seed=...)`); `None` continues its stream.
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]);

    /// Apply `action` for one control step. Out-of-bound actions are handled as the reference
    /// task does (Pendulum clips; MuJoCo clamps `ctrl` to `ctrlrange`).
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult;

    /// The action the last step applied, when it differs from the one given (a task wrapped in
    /// an [`action_filter::Filtered`]): what the actuators got, which Sm is measured on.
    fn applied_action(&self) -> Option<&[f32]> {
        None
    }

    /// The last step's reward terms, in the order of `spec().reward_terms` (no allocation: the
    /// rollout reads them every step).
    fn last_reward_terms(&self) -> &[f64] {
        &[]
    }

    /// The named terms of the last step's reward, for tests and inspection.
    fn reward_terms(&self) -> Vec<(&'static str, f64)> {
        self.spec().reward_terms.iter().copied().zip(self.last_reward_terms().iter().copied()).collect()
    }

    /// The privileged critic observation of the current state (`spec().critic_obs_dim` values);
    /// tasks without one write nothing.
    fn critic_observation(&self, _out: &mut [f32]) {}

    /// Task figures of the episode so far, beyond its return (velocity: tracking errors, fall);
    /// read at the episode's end, before the next reset.
    fn episode_metrics(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// The domain-randomisation draws of the current episode, by name (empty without DR).
    fn randomization(&self) -> Vec<(String, f64)> {
        Vec::new()
    }

    /// Advance the simulation one control step under `action` and nothing else: no
    /// observation, reward or reset (`workbench perf`'s raw-physics rate). MuJoCo tasks write
    /// ctrl and call `mj_step` (robots through their PD, which is part of the actuator);
    /// analytic tasks just step.
    fn simulate(&mut self, action: &[f32]) {
        let mut obs = vec![0.0; self.spec().obs_dim()];
        self.step(action, &mut obs);
    }

    /// The MuJoCo state, for tasks that have one (rendering and inspection).
    fn physics(&self) -> Option<&mujoco_env::Physics> {
        None
    }

    /// Everything the task needs to continue exactly where it is (generator, step counter,
    /// simulation state): a checkpoint of a run mid-episode.
    fn save_state(&self) -> TaskState;

    /// Restore a [`Task::save_state`] of the same task; the next steps are bitwise those
    /// the saved task would have taken.
    fn load_state(&mut self, state: &TaskState) -> Result<(), TaskError>;

    /// Count of MuJoCo instability warnings (bad qacc, ...) since the task was made.
    fn instability_warnings(&self) -> u64 {
        0
    }

    fn reset_obs(&mut self, seed: Option<u64>) -> Vec<f32> {
        let mut obs = vec![0.0; self.spec().obs_dim()];
        self.reset(seed, &mut obs);
        obs
    }

    fn step_obs(&mut self, action: &[f32]) -> (Vec<f32>, f64, bool, bool) {
        let mut obs = vec![0.0; self.spec().obs_dim()];
        let r = self.step(action, &mut obs);
        (obs, r.reward, r.terminated, r.truncated)
    }
}

/// A task's resumable state (see [`Task::save_state`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TaskState {
    pub rng: TaskRng,
    /// Steps into the current episode.
    pub elapsed: usize,
    /// The dynamic state: Pendulum's (th, thdot), MuJoCo's full integration state.
    pub values: Vec<f64>,
    /// What a task keeps beyond the simulator (commands, last actions, air times, DR draws).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra: Vec<f64>,
    /// A task's own state as serde data (the Go1 tasks' episode bookkeeping).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<serde_json::Value>,
}

/// Errors of the task layer.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("unknown task '{name}'; known tasks: {known}")]
    UnknownTask { name: String, known: String },
    #[error("MuJoCo could not load the model of task '{task}': {reason}")]
    Model { task: &'static str, reason: String },
    #[error("task '{task}': bad [task] configuration: {reason}")]
    Config { task: &'static str, reason: String },
    #[error("saved state does not fit task '{task}': {reason}")]
    State { task: &'static str, reason: String },
}

/// Gymnasium's per-episode step counter (its `TimeLimit` wrapper).
#[derive(Debug, Clone, Default)]
pub struct TimeLimit {
    pub elapsed: usize,
    pub max: usize,
}

impl TimeLimit {
    pub fn new(max: usize) -> Self {
        Self { elapsed: 0, max }
    }
    pub fn restart(&mut self) {
        self.elapsed = 0;
    }
    /// Count one step; true when the limit is reached.
    pub fn tick(&mut self) -> bool {
        self.elapsed += 1;
        self.elapsed >= self.max
    }
}

/// The task generator: seeded per reset, like Gymnasium's `np_random`.
pub type TaskRng = rand_chacha::ChaCha8Rng;

/// A generator for `seed`, or the continuation of `rng` when no seed is given.
pub(crate) fn reseed(rng: &mut TaskRng, seed: Option<u64>) {
    use rand::SeedableRng;
    if let Some(seed) = seed {
        *rng = TaskRng::seed_from_u64(seed);
    }
}
