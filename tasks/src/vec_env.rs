//! N copies of a task stepped in parallel (one MuJoCo `MjData` each), with automatic reset
//! as Stable-Baselines3's `VecEnv`: a finished episode's last observation is kept in
//! `final_obs` (for bootstrapping truncated episodes) and the env restarts at once.

use crate::{Task, TaskError, TaskParams, TaskSpec, registry};
use rayon::prelude::*;

pub struct VecEnv {
    envs: Vec<Box<dyn Task>>,
    spec: TaskSpec,
    /// Current observations, row-major `[n_envs, obs_dim]`.
    pub obs: Vec<f32>,
    /// Current privileged critic observations, `[n_envs, critic_obs_dim]` (empty without).
    pub critic_obs: Vec<f32>,
    /// Per-env step outputs besides the observation, reused every step.
    slots: Vec<EnvSlot>,
    /// Our own pool: the global rayon pool is kept to one thread for candle (see .cargo/config.toml).
    pool: Option<rayon::ThreadPool>,
}

/// The environment variable that caps the cores env stepping uses ([`cores`]); `bench` sets it
/// for each cell so concurrent cells share the machine instead of oversubscribing it.
pub const THREADS_ENV: &str = "WORKBENCH_THREADS";

/// Cores this process may step envs on: `WORKBENCH_THREADS` if set, else all of them.
pub fn cores() -> usize {
    let all = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::env::var(THREADS_ENV).ok().and_then(|v| v.parse::<usize>().ok()).filter(|n| *n > 0).unwrap_or(all)
}

/// One env's share of a step: the task, its observation, action and final-observation rows,
/// and its slot.
type StepArgs<'a> = ((((&'a mut Box<dyn Task>, &'a mut [f32]), &'a [f32]), &'a mut [f32]), &'a mut EnvSlot);

/// Per-env results of one vectorised step.
#[derive(Debug, Clone, Default)]
pub struct VecStep {
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// Row-major `[n_envs, obs_dim]`; meaningful only for envs whose episode just ended.
    pub final_obs: Vec<f32>,
    /// The same for the critic observation, `[n_envs, critic_obs_dim]`.
    pub final_critic_obs: Vec<f32>,
    /// This step's reward terms, `[n_envs, spec.reward_terms.len()]`.
    pub terms: Vec<f64>,
    /// `Task::episode_metrics` of each env whose episode just ended (read before its reset);
    /// empty for the others.
    pub metrics: Vec<Vec<(&'static str, f64)>>,
}

impl VecEnv {
    /// `n` copies of the task `params` names, with its options; `threads` workers (0 = [`cores`]).
    pub fn new(params: &TaskParams, n: usize, threads: usize) -> Result<Self, TaskError> {
        let envs = (0..n).map(|_| registry::make_with(params)).collect::<Result<Vec<_>, _>>()?;
        Ok(Self::from_tasks(envs, threads))
    }

    pub fn from_tasks(envs: Vec<Box<dyn Task>>, threads: usize) -> Self {
        assert!(!envs.is_empty(), "a VecEnv needs at least one task");
        let spec = envs[0].spec().clone();
        let obs = vec![0.0; envs.len() * spec.obs_dim()];
        let critic_obs = vec![0.0; envs.len() * spec.critic_obs_dim];
        let slots = (0..envs.len()).map(|_| EnvSlot::new(spec.critic_obs_dim, spec.reward_terms.len())).collect();
        let mut env = Self { envs, spec, obs, critic_obs, slots, pool: None };
        env.set_threads(threads);
        env
    }

    /// Step on `threads` workers from now on (0 = [`cores`]); results do not depend on it.
    pub fn set_threads(&mut self, threads: usize) {
        let threads = if threads == 0 { cores() } else { threads };
        // Analytic tasks step in well under a microsecond: threads would only add overhead.
        let parallel = self.envs.len() > 1 && threads > 1 && self.spec.substeps > 0;
        self.pool =
            parallel.then(|| rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("env thread pool"));
    }

    pub fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    pub fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn tasks(&self) -> &[Box<dyn Task>] {
        &self.envs
    }

    /// Reset env `i` with `seeds[i]`.
    pub fn reset(&mut self, seeds: &[u64]) -> &[f32] {
        assert_eq!(seeds.len(), self.envs.len(), "one seed per environment");
        let d = self.spec.obs_dim();
        for ((env, obs), seed) in self.envs.iter_mut().zip(self.obs.chunks_mut(d)).zip(seeds) {
            env.reset(Some(*seed), obs);
        }
        self.refresh_critic_obs();
        &self.obs
    }

    fn refresh_critic_obs(&mut self) {
        let c = self.spec.critic_obs_dim;
        if c > 0 {
            for (env, out) in self.envs.iter().zip(self.critic_obs.chunks_mut(c)) {
                env.critic_observation(out);
            }
        }
    }

    /// Step every env with its row of `actions` (`[n_envs, act_dim]`), resetting finished ones.
    pub fn step(&mut self, actions: &[f32], out: &mut VecStep) {
        let mut actions = actions.to_vec();
        let fill_nothing = |_: usize, _: &mut [f32]| Ok::<(), std::convert::Infallible>(());
        match self.act_and_step(1, &mut actions, fill_nothing, out) {
            Ok(()) => {}
            Err(never) => match never {},
        }
    }

    /// Fill `actions` (`[n_envs, act_dim]`) block by block on the env workers, then step every
    /// env with its row: `act(first_env, rows)` fills the rows of `block` consecutive envs. The
    /// caller's policy thus runs on every core, as the physics does. Blocks are fixed by `block`,
    /// not by the thread count, so a policy that batches over a block gives the same numbers on
    /// any number of threads. The physics is spread env by env, not by block, as envs' step
    /// costs differ (contacts, resets).
    pub fn act_and_step<E: Send>(
        &mut self,
        block: usize,
        actions: &mut [f32],
        act: impl Fn(usize, &mut [f32]) -> Result<(), E> + Sync,
        out: &mut VecStep,
    ) -> Result<(), E> {
        let (n, d, a) = (self.envs.len(), self.spec.obs_dim(), self.spec.act_dim());
        let (c, k) = (self.spec.critic_obs_dim, self.spec.reward_terms.len());
        assert_eq!(actions.len(), n * a, "actions must be [n_envs, act_dim]");
        assert!(block > 0, "blocks hold at least one env");
        out.rewards.resize(n, 0.0);
        out.terminated.resize(n, false);
        out.truncated.resize(n, false);
        out.final_obs.resize(n * d, 0.0);
        out.final_critic_obs.resize(n * c, 0.0);
        out.terms.resize(n * k, 0.0);
        out.metrics.resize(n, Vec::new());
        let step_one = |((((env, obs), act), fin), slot): StepArgs| {
            slot.result = env.step(act, obs);
            slot.terms.copy_from_slice(env.last_reward_terms());
            slot.metrics.clear();
            if slot.result.done() {
                slot.metrics = env.episode_metrics();
                fin.copy_from_slice(obs);
                env.critic_observation(&mut slot.final_critic);
                env.reset(None, obs);
            }
            env.critic_observation(&mut slot.critic);
        };
        match &self.pool {
            Some(pool) => pool.install(|| {
                actions.par_chunks_mut(block * a).enumerate().try_for_each(|(b, rows)| act(b * block, rows))?;
                self.envs
                    .par_iter_mut()
                    .zip(self.obs.par_chunks_mut(d))
                    .zip(actions.par_chunks(a))
                    .zip(out.final_obs.par_chunks_mut(d))
                    .zip(self.slots.par_iter_mut())
                    .for_each(step_one);
                Ok(())
            })?,
            None => {
                actions.chunks_mut(block * a).enumerate().try_for_each(|(b, rows)| act(b * block, rows))?;
                self.envs
                    .iter_mut()
                    .zip(self.obs.chunks_mut(d))
                    .zip(actions.chunks(a))
                    .zip(out.final_obs.chunks_mut(d))
                    .zip(self.slots.iter_mut())
                    .for_each(step_one);
            }
        }
        for (i, slot) in self.slots.iter().enumerate() {
            let r = slot.result;
            out.rewards[i] = r.reward;
            out.terminated[i] = r.terminated;
            out.truncated[i] = r.truncated;
            out.terms[i * k..(i + 1) * k].copy_from_slice(&slot.terms);
            out.metrics[i].clone_from(&slot.metrics);
            if c > 0 {
                self.critic_obs[i * c..(i + 1) * c].copy_from_slice(&slot.critic);
                if r.done() {
                    out.final_critic_obs[i * c..(i + 1) * c].copy_from_slice(&slot.final_critic);
                }
            }
        }
        Ok(())
    }

    /// Every env's state and the current observations (a checkpoint).
    pub fn save_state(&self) -> VecEnvState {
        VecEnvState {
            tasks: self.envs.iter().map(|e| e.save_state()).collect(),
            obs: self.obs.clone(),
            critic_obs: self.critic_obs.clone(),
        }
    }

    /// Restore [`VecEnv::save_state`]. The critic observations are restored as saved, not
    /// recomputed: after `mj_step` the sensors hold the step's pre-integration values, which
    /// a fresh forward pass would not reproduce.
    pub fn load_state(&mut self, s: &VecEnvState) -> Result<(), TaskError> {
        if s.tasks.len() != self.envs.len() || s.obs.len() != self.obs.len() {
            return Err(TaskError::State {
                task: self.spec.name,
                reason: format!("{} env states for {} envs", s.tasks.len(), self.envs.len()),
            });
        }
        for (env, t) in self.envs.iter_mut().zip(&s.tasks) {
            env.load_state(t)?;
        }
        self.obs.copy_from_slice(&s.obs);
        if s.critic_obs.len() == self.critic_obs.len() {
            self.critic_obs.copy_from_slice(&s.critic_obs);
        } else {
            self.refresh_critic_obs();
        }
        Ok(())
    }

    /// Total MuJoCo instability warnings over all envs.
    pub fn instability_warnings(&self) -> u64 {
        self.envs.iter().map(|e| e.instability_warnings()).sum()
    }
}

/// A [`VecEnv`] checkpoint: each env's state and the observations the policy acts on next.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct VecEnvState {
    pub tasks: Vec<crate::TaskState>,
    pub obs: Vec<f32>,
    #[serde(default)]
    pub critic_obs: Vec<f32>,
}

/// What one env's step writes besides its observation rows.
struct EnvSlot {
    result: crate::StepResult,
    terms: Vec<f64>,
    metrics: Vec<(&'static str, f64)>,
    critic: Vec<f32>,
    final_critic: Vec<f32>,
}

impl EnvSlot {
    fn new(critic_dim: usize, n_terms: usize) -> Self {
        Self {
            result: crate::StepResult { reward: 0.0, terminated: false, truncated: false },
            terms: vec![0.0; n_terms],
            metrics: Vec::new(),
            critic: vec![0.0; critic_dim],
            final_critic: vec![0.0; critic_dim],
        }
    }
}
