//! Proximal Policy Optimisation, after Stable-Baselines3's `PPO` (the seed paper's Gymnasium
//! setting), in the style of CleanRL: config, rollout, GAE, update, top to bottom.

use crate::policy::Policy;
pub use crate::ppo_config::{AdvantageNorm, LrSchedule, PpoConfig};
use crate::seeds;
use anyhow::{Context, Result, bail};
use candle_core::{Device, Tensor};
use methods::optim::Adam;
use methods::{Method, Rng};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Mutex;
use tasks::{VecEnv, VecStep};

/// Envs per block in a rollout: each block runs the actor and critic on its rows on an env
/// worker (then the physics is spread env by env), so the networks' forward uses every core.
/// A constant, not the thread count, so that the numbers do not depend on the cores. Below 32
/// rows candle's per-op cost shows: one core stepped the velocity rollout 1.2x slower at 16 and
/// 2x slower at 4 (`perf`, 64 and 128 envs).
pub const ROLLOUT_BLOCK: usize = 32;

/// rsl_rl's adaptive-KL bounds and factor (rsl_rl/algorithms/ppo.py).
pub const ADAPTIVE_LR_MIN: f64 = 1e-5;
pub const ADAPTIVE_LR_MAX: f64 = 1e-2;
pub const ADAPTIVE_LR_FACTOR: f64 = 1.5;

/// rsl_rl's adaptive learning rate, applied per minibatch before its step: the mean KL between
/// the rollout-time and the current Gaussian above `2·desired` divides the rate by 1.5 (not
/// below 1e-5), below `desired/2` (and positive) multiplies it by 1.5 (not above 1e-2).
pub fn adapt_learning_rate(lr: f64, kl: f64, desired_kl: f64) -> f64 {
    if kl > 2.0 * desired_kl {
        (lr / ADAPTIVE_LR_FACTOR).max(ADAPTIVE_LR_MIN)
    } else if kl < desired_kl / 2.0 && kl > 0.0 {
        (lr * ADAPTIVE_LR_FACTOR).min(ADAPTIVE_LR_MAX)
    } else {
        lr
    }
}

/// Mean over rows of KL(old ‖ new) between diagonal Gaussians, as rsl_rl computes it (with its
/// `+1e-5` inside the log): `Σ_j ln(σ/σ_old + 1e-5) + (σ_old² + (μ_old − μ)²)/(2σ²) − ½`.
/// `old_mean`, `mean` are row-major `(B, A)`; the stds are state-independent `(A,)`.
pub fn gaussian_kl(old_mean: &[f32], old_std: &[f32], mean: &[f32], std: &[f32]) -> f64 {
    let a = std.len();
    let rows = mean.len() / a;
    let per_dim: Vec<(f64, f64, f64)> = (0..a)
        .map(|j| {
            let (so, s) = (old_std[j] as f64, std[j] as f64);
            ((s / so + 1e-5).ln(), so * so, 2.0 * s * s)
        })
        .collect();
    let mut total = 0.0;
    for (i, (mo, m)) in old_mean.iter().zip(mean).enumerate() {
        let (log_ratio, so2, two_s2) = per_dim[i % a];
        total += log_ratio + (so2 + (*mo as f64 - *m as f64).powi(2)) / two_s2 - 0.5;
    }
    total / rows.max(1) as f64
}

/// The critic's loss: `mean((R − v)²)` (SB3), or with `clip = Some(ε)` rsl_rl's clipped form
/// `mean(max((v − R)², (v_old + clamp(v − v_old, −ε, ε) − R)²))`.
pub fn value_loss(
    values: &Tensor,
    old_values: &Tensor,
    returns: &Tensor,
    clip: Option<f64>,
) -> candle_core::Result<Tensor> {
    let unclipped = (returns - values)?.sqr()?;
    match clip {
        None => unclipped.mean_all(),
        Some(eps) => {
            let clipped = (old_values + (values - old_values)?.clamp(-eps, eps)?)?;
            unclipped.maximum(&(clipped - returns)?.sqr()?)?.mean_all()
        }
    }
}

/// rl_games' bounds loss (`a2c_continuous.bound_loss`): `mean_batch Σ_j max(|u_j| − 1.1, 0)²`,
/// with `u = (mean − centre) / half_range` the actor mean in units of the action bounds, so on
/// IsaacGym's [−1, 1] actions it is rl_games' own. Dimensions with an unbounded side
/// (`half_range = ∞`) contribute nothing.
pub fn bounds_loss(mean: &Tensor, centre: &Tensor, half_range: &Tensor) -> candle_core::Result<Tensor> {
    const SOFT_BOUND: f64 = 1.1;
    let u = mean.broadcast_sub(centre)?.broadcast_div(half_range)?;
    (u.abs()? - SOFT_BOUND)?.relu()?.sqr()?.sum(1)?.mean_all()
}

/// The centre and half-range of `space` as (1, dims) tensors for [`bounds_loss`]; an unbounded
/// dimension gets centre 0 and half-range ∞.
pub fn bounds_scale(space: &tasks::BoxSpace) -> candle_core::Result<(Tensor, Tensor)> {
    let (centre, half): (Vec<f32>, Vec<f32>) =
        space
            .low
            .iter()
            .zip(&space.high)
            .map(|(&lo, &hi)| {
                if lo.is_finite() && hi.is_finite() { ((hi + lo) / 2.0, (hi - lo) / 2.0) } else { (0.0, f32::INFINITY) }
            })
            .unzip();
    let dims = centre.len();
    Ok((Tensor::from_vec(centre, (1, dims), &Device::Cpu)?, Tensor::from_vec(half, (1, dims), &Device::Cpu)?))
}

/// What one PPO iteration (rollout + update) measured; one row of `metrics.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct IterationMetrics {
    pub iteration: usize,
    pub timesteps: usize,
    /// Mean return and length of the last 100 finished training episodes (SB3 `ep_info_buffer`).
    pub ep_return_mean: f64,
    pub ep_len_mean: f64,
    pub episodes: usize,
    /// Means over the update's minibatches.
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy_loss: f64,
    pub loss: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub grad_norm: f64,
    /// Adam's learning rate after the update (moves under `lr_schedule = "adaptive_kl"`).
    pub learning_rate: f64,
    pub explained_variance: f64,
    pub std_mean: f64,
    pub fps: f64,
    /// MuJoCo instability warnings raised during this iteration's rollout.
    pub physics_warnings: u64,
    /// `reward/<term>`: each reward term's per-episode sum, averaged over the same last 100
    /// finished episodes as `ep_return_mean` (NaN before the first one ends).
    #[serde(flatten)]
    pub reward_terms: BTreeMap<String, f64>,
    /// `task/<name>`: the task's episode figures (`Task::episode_metrics`: falls, tracking
    /// errors, goals reached), averaged over the same episodes.
    #[serde(flatten)]
    pub task_metrics: BTreeMap<String, f64>,
    /// The method's terms as they enter the loss (weighted: `caps_temporal`, `l2c2_actor`,
    /// `lipsnet_k_loss`, ...) and its statistics (`lipsnet_k_mean`, `sn_sigma`, ...).
    #[serde(flatten)]
    pub method: BTreeMap<String, f64>,
}

/// One rollout of `n_steps × n_envs` transitions, time-major (`index = t * n_envs + env`).
#[derive(Default)]
pub struct Rollout {
    /// What the networks saw: normalised under `obs_norm` (with the statistics of that step).
    pub obs: Vec<f32>,
    /// The true successor s_{t+1} of each transition (the final observation when the episode
    /// ended there; CAPS and L2C2 mask those rows). Under `obs_norm`, normalised with the
    /// statistics `obs` of the same transition used, so `next_obs − obs` is in one unit.
    pub next_obs: Vec<f32>,
    pub actions: Vec<f32>,
    /// The actor's mean at rollout time, `(T·N, act_dim)`, and the std then (state-independent):
    /// the "old" Gaussian of the adaptive-KL schedule.
    pub means: Vec<f32>,
    pub std: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub rewards: Vec<f64>,
    /// The episode ended at this step (terminated or truncated).
    pub dones: Vec<bool>,
    pub values: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    /// The privileged critic observations, as the critic saw them (empty without).
    pub critic_obs: Vec<f32>,
}

/// Generalised advantage estimation, SB3's `compute_returns_and_advantage`. Truncated
/// episodes were already bootstrapped into their last reward, so a done always cuts the trace.
pub fn gae(
    rewards: &[f64],
    values: &[f32],
    dones: &[bool],
    last_values: &[f32],
    n_envs: usize,
    gamma: f64,
    lambda: f64,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    let mut adv = vec![0f32; n];
    let mut last = vec![0f64; n_envs];
    for i in (0..n).rev() {
        let env = i % n_envs;
        let next_value = if i + n_envs < n { values[i + n_envs] } else { last_values[env] } as f64;
        let not_done = if dones[i] { 0.0 } else { 1.0 };
        let delta = rewards[i] + gamma * next_value * not_done - values[i] as f64;
        last[env] = delta + gamma * lambda * not_done * last[env];
        adv[i] = last[env] as f32;
    }
    let returns = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// PPO's clipped surrogate, `-mean(min(A·r, A·clip(r, 1-ε, 1+ε)))`, with `r = exp(logp - logp_old)`.
/// Returns `(loss, ratio)`.
pub fn clipped_surrogate(
    log_prob: &Tensor,
    old_log_prob: &Tensor,
    advantages: &Tensor,
    clip: f64,
) -> candle_core::Result<(Tensor, Tensor)> {
    let ratio = (log_prob - old_log_prob)?.exp()?;
    let unclipped = (advantages * &ratio)?;
    let clipped = (advantages * ratio.clamp(1.0 - clip, 1.0 + clip)?)?;
    let loss = unclipped.minimum(&clipped)?.mean_all()?.neg()?;
    Ok((loss, ratio))
}

/// `(x - mean) / (std + 1e-8)` with the unbiased std, as SB3 normalises advantages.
pub fn normalize(x: &Tensor) -> candle_core::Result<Tensor> {
    let n = x.dims1()?;
    if n < 2 {
        return Ok(x.clone());
    }
    let centered = x.broadcast_sub(&x.mean_all()?)?;
    let std = (centered.sqr()?.sum_all()? / (n - 1) as f64)?.sqrt()?;
    centered.broadcast_div(&(std + 1e-8)?)
}

fn scalar(t: &Tensor) -> candle_core::Result<f64> {
    t.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()
}

/// Everything one training run needs besides its output directory.
pub struct Trainer {
    pub cfg: PpoConfig,
    pub method: Method,
    pub env: VecEnv,
    pub policy: Policy,
    pub optimizer: Adam,
    pub rng: Rng,
    pub timesteps: usize,
    pub iteration: usize,
    episodes: EpisodeLog,
    /// Domain-randomisation draws of the episodes begun in this iteration (env, named values),
    /// for the observer of [`Trainer::run`] (the run writes them to `randomization.csv`).
    pub new_draws: Vec<(usize, Vec<(String, f64)>)>,
    /// The names of the task's episode figures, the `task/<name>` columns.
    metric_columns: Vec<String>,
    /// The update's threads (`ppo.learner_threads` > 1).
    learner_pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    /// Matrix-product FLOPs of the last update (`workbench perf --update-cost`).
    pub last_update_flops: u64,
}

impl Trainer {
    /// The draws of every env's first episode (once, for a run that starts from scratch).
    pub fn take_initial_draws(&mut self) -> Vec<(usize, Vec<(String, f64)>)> {
        self.env
            .tasks()
            .iter()
            .enumerate()
            .map(|(e, t)| (e, t.randomization()))
            .filter(|(_, d)| !d.is_empty())
            .collect()
    }
}

/// Training-episode bookkeeping: finished episodes (the last 100 kept, as SB3) and the
/// running return and length of each env's current one.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct EpisodeLog {
    pub recent: std::collections::VecDeque<(f64, usize)>,
    pub finished: usize,
    pub running_return: Vec<f64>,
    pub running_len: Vec<usize>,
    /// Per-episode sums of the reward terms: the running ones `[n_envs, n_terms]` and those of
    /// the episodes in `recent`.
    #[serde(default)]
    pub running_terms: Vec<f64>,
    #[serde(default)]
    pub recent_terms: std::collections::VecDeque<Vec<f64>>,
    /// The task's episode figures (`Task::episode_metrics`) of the last 100 finished episodes,
    /// in the order of `metric_names`; `None` for a figure the episode did not reach (NaN, which
    /// JSON cannot hold).
    #[serde(default)]
    pub metric_names: Vec<String>,
    #[serde(default)]
    pub recent_metrics: std::collections::VecDeque<Vec<Option<f64>>>,
}

impl EpisodeLog {
    fn new(n_envs: usize, n_terms: usize) -> Self {
        Self {
            running_return: vec![0.0; n_envs],
            running_len: vec![0; n_envs],
            running_terms: vec![0.0; n_envs * n_terms],
            ..Default::default()
        }
    }

    /// Count one step of env `e`; at the episode's end move its sums into the recent window.
    fn record(&mut self, e: usize, reward: f64, terms: &[f64], done: bool) {
        let k = terms.len();
        self.running_return[e] += reward;
        self.running_len[e] += 1;
        let running = &mut self.running_terms[e * k..(e + 1) * k];
        for (s, t) in running.iter_mut().zip(terms) {
            *s += t;
        }
        if done {
            self.recent.push_back((self.running_return[e], self.running_len[e]));
            self.recent_terms.push_back(running.to_vec());
            if self.recent.len() > 100 {
                self.recent.pop_front();
                self.recent_terms.pop_front();
            }
            self.finished += 1;
            self.running_return[e] = 0.0;
            self.running_len[e] = 0;
            running.fill(0.0);
        }
    }

    /// Keep a finished episode's figures (names fixed by the first episode that has any).
    fn record_metrics(&mut self, metrics: &[(&'static str, f64)]) {
        if metrics.is_empty() {
            return;
        }
        if self.metric_names.is_empty() {
            self.metric_names = metrics.iter().map(|(n, _)| n.to_string()).collect();
        }
        let values = self
            .metric_names
            .iter()
            .map(|name| metrics.iter().find(|(n, _)| n == name).map(|(_, v)| *v).filter(|v| v.is_finite()))
            .collect();
        self.recent_metrics.push_back(values);
        if self.recent_metrics.len() > 100 {
            self.recent_metrics.pop_front();
        }
    }

    /// `task/<name>` means over the recent episodes (NaN values, e.g. a figure an episode did
    /// not reach, are left out), for the columns `names`.
    fn metric_means(&self, names: &[String]) -> BTreeMap<String, f64> {
        names
            .iter()
            .map(|name| {
                let i = self.metric_names.iter().position(|n| n == name);
                let values: Vec<f64> =
                    i.map(|i| self.recent_metrics.iter().filter_map(|m| m[i]).collect()).unwrap_or_default();
                let mean = if values.is_empty() { f64::NAN } else { values.iter().sum::<f64>() / values.len() as f64 };
                (format!("task/{name}"), mean)
            })
            .collect()
    }

    /// `reward/<term>` means over the recent episodes.
    fn term_means(&self, names: &[&str]) -> BTreeMap<String, f64> {
        let n = self.recent_terms.len();
        names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let mean =
                    if n == 0 { f64::NAN } else { self.recent_terms.iter().map(|t| t[i]).sum::<f64>() / n as f64 };
                (format!("reward/{name}"), mean)
            })
            .collect()
    }
}

/// What a checkpoint holds besides the policy weights (state.json).
#[derive(Serialize, Deserialize)]
struct CheckpointState {
    timesteps: usize,
    iteration: usize,
    episodes: EpisodeLog,
    rng: Rng,
    adam_steps: u64,
    /// Adam moments as f32 bit patterns, so the round trip is exact.
    adam_m: Vec<Vec<u32>>,
    adam_v: Vec<Vec<u32>>,
    env_states: Vec<tasks::TaskState>,
    env_obs: Vec<f32>,
    /// The envs' privileged critic observations (absent in older checkpoints).
    #[serde(default)]
    env_critic_obs: Vec<f32>,
    /// Adam's current learning rate as f64 bits (it moves under `adaptive_kl`); absent in
    /// checkpoints written before the schedule existed, which ran at `ppo.learning_rate`.
    #[serde(default)]
    learning_rate_bits: Option<u64>,
    /// The sha256 of the checkpoint's policy file, checked on load (older checkpoints have none).
    #[serde(default)]
    policy_sha256: Option<String>,
}

/// One minibatch's rows of a rollout (and of the per-row vectors derived from it).
struct Rows<'a> {
    ro: &'a Rollout,
    batch: &'a [usize],
    /// The advantages the update uses (normalised over the rollout, or as collected).
    advantages: &'a [f32],
    /// 1 where the step did not end an episode.
    not_done: &'a [f32],
}

impl Rows<'_> {
    /// The minibatch's rows of a row-major `(n, width)` array, in minibatch order.
    fn gather(&self, src: &[f32], width: usize) -> Vec<f32> {
        self.batch.iter().flat_map(|&i| src[i * width..(i + 1) * width].iter().copied()).collect()
    }

    /// The same as a `(B, width)` tensor.
    fn tensor(&self, src: &[f32], width: usize) -> Result<Tensor> {
        Ok(Tensor::from_vec(self.gather(src, width), (self.batch.len(), width), &Device::Cpu)?)
    }

    /// A per-row vector's minibatch rows as a `(B,)` tensor.
    fn column(&self, src: &[f32]) -> Result<Tensor> {
        Ok(Tensor::from_vec(self.gather(src, 1), self.batch.len(), &Device::Cpu)?)
    }
}

/// What one block of envs' policy forward gives back in a rollout step.
#[derive(Default)]
struct BlockOutput {
    mean: Vec<f32>,
    /// `mean + std · z`, before clipping to the action bounds.
    actions: Vec<f32>,
    values: Vec<f32>,
}

/// Files of a checkpoint directory.
pub const CHECKPOINT_POLICY: &str = "policy.safetensors";
pub const CHECKPOINT_STATE: &str = "state.json";

impl Trainer {
    /// Seed everything from `seed`: network init, action noise and minibatch order from one
    /// generator; each training env from its own seed (see [`seeds`]).
    pub fn new(task: &tasks::TaskParams, cfg: PpoConfig, method: Method, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let learner_pool = match cfg.learner_threads {
            1 => None,
            n => Some(std::sync::Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .thread_name(|i| format!("learner-{i}"))
                    .build()
                    .context("starting the learner's threads")?,
            )),
        };
        let mut env = VecEnv::new(task, cfg.n_envs, 0)?;
        let (obs_dim, act_dim) = (env.spec().obs_dim(), env.spec().act_dim());
        let mut rng = Rng::seed_from_u64(seed);
        let critic_dim = Some(env.spec().critic_obs_dim).filter(|d| *d > 0);
        let policy =
            Policy::asymmetric(obs_dim, critic_dim, act_dim, &cfg, method.architecture, &method.params, &mut rng)?;
        let optimizer = Adam::new(policy.params.vars(), cfg.learning_rate, cfg.adam_eps)?;
        let env_seeds: Vec<u64> = (0..cfg.n_envs).map(|i| seeds::train_env_seed(seed, i)).collect();
        env.reset(&env_seeds);
        let (n, n_terms) = (cfg.n_envs, env.spec().reward_terms.len());
        // The columns of the task's figures, fixed now so every row of metrics.csv has them.
        let metric_columns = env.tasks()[0].episode_metrics().iter().map(|(name, _)| name.to_string()).collect();
        Ok(Self {
            cfg,
            method,
            env,
            policy,
            optimizer,
            rng,
            timesteps: 0,
            iteration: 0,
            episodes: EpisodeLog::new(n, n_terms),
            new_draws: Vec::new(),
            metric_columns,
            learner_pool,
            last_update_flops: 0,
        })
    }

    /// Collect `n_steps` transitions from every env with the current policy (SB3 `collect_rollouts`).
    pub fn collect_rollout(&mut self) -> Result<Rollout> {
        let (n_envs, act_dim) = (self.cfg.n_envs, self.policy.act_dim);
        let total = self.cfg.n_steps * n_envs;
        let mut ro = Rollout {
            obs: Vec::with_capacity(total * self.policy.obs_dim),
            next_obs: Vec::with_capacity(total * self.policy.obs_dim),
            actions: Vec::with_capacity(total * act_dim),
            log_probs: Vec::with_capacity(total),
            rewards: Vec::with_capacity(total),
            dones: Vec::with_capacity(total),
            values: Vec::with_capacity(total),
            ..Default::default()
        };
        let mut step_out = VecStep::default();
        let bounds = self.env.spec().action.clone();
        let log_std: Vec<f32> = self.policy.log_std.as_tensor().to_vec1()?;
        let logp_const: f64 = log_std.iter().map(|l| *l as f64).sum::<f64>() + act_dim as f64 * 0.918_938_533_204_672_7;
        ro.std = log_std.iter().map(|l| l.exp()).collect();
        for _ in 0..self.cfg.n_steps {
            let (net_obs, critic_obs) = self.network_inputs(&mut ro);
            // One noise stream for the whole step, env after env, drawn before the workers start.
            let noise: Vec<f32> = (0..n_envs * act_dim).map(|_| StandardNormal.sample(&mut self.rng)).collect();
            let values = self.act_and_step(&mut ro, &net_obs, critic_obs.as_deref(), &noise, &bounds, &mut step_out)?;
            ro.obs.extend_from_slice(&net_obs);
            for z in noise.chunks(act_dim) {
                let sq: f64 = z.iter().map(|z| (*z as f64).powi(2)).sum();
                ro.log_probs.push((-0.5 * sq - logp_const) as f32);
            }
            let rewards = self.bootstrapped_rewards(&step_out)?;
            self.record_step(&mut ro, &step_out);
            ro.rewards.extend_from_slice(&rewards);
            ro.values.extend_from_slice(&values);
        }
        // The last observation is counted into the statistics when the next rollout acts on it.
        let last_values = self.values_at(&self.env.obs, &self.env.critic_obs)?;
        let (adv, ret) =
            gae(&ro.rewards, &ro.values, &ro.dones, &last_values, n_envs, self.cfg.gamma, self.cfg.gae_lambda);
        ro.advantages = adv;
        ro.returns = ret;
        self.timesteps += total;
        Ok(ro)
    }

    /// This step's observations in network units: the normaliser updated with them first (under
    /// `obs_norm`); the critic's own, for a privileged critic, also kept in the rollout.
    fn network_inputs(&mut self, ro: &mut Rollout) -> (Vec<f32>, Option<Vec<f32>>) {
        if let Some(norm) = &mut self.policy.obs_norm {
            norm.update(&self.env.obs);
        }
        let net_obs = self.policy.normalize_obs(&self.env.obs).into_owned();
        let critic_obs = self.policy.critic_obs_dim.map(|_| {
            if let Some(norm) = &mut self.policy.critic_obs_norm {
                norm.update(&self.env.critic_obs);
            }
            let critic_obs = self.policy.normalize_critic_obs(&self.env.critic_obs).into_owned();
            ro.critic_obs.extend_from_slice(&critic_obs);
            critic_obs
        });
        (net_obs, critic_obs)
    }

    /// Act with `mean + std · noise` (clipped to `bounds` for the envs) and step every env: each block of envs runs the actor and
    /// the critic on its own rows on the env workers, and a block's means, sampled actions and
    /// values come back through its slot. Keeps the means and the (unclipped) actions in the
    /// rollout; returns the values.
    fn act_and_step(
        &mut self,
        ro: &mut Rollout,
        net_obs: &[f32],
        critic_obs: Option<&[f32]>,
        noise: &[f32],
        bounds: &tasks::BoxSpace,
        step_out: &mut VecStep,
    ) -> Result<Vec<f32>> {
        let (n_envs, act_dim, obs_dim) = (self.cfg.n_envs, self.policy.act_dim, self.policy.obs_dim);
        let mut clipped = vec![0f32; n_envs * act_dim];
        let blocks = n_envs.div_ceil(ROLLOUT_BLOCK);
        let outputs: Vec<Mutex<BlockOutput>> = (0..blocks).map(|_| Mutex::default()).collect();
        let (policy, std) = (&self.policy, &ro.std);
        let act = |first: usize, rows: &mut [f32]| -> Result<()> {
            let count = rows.len() / act_dim;
            let obs = policy.obs_tensor(&net_obs[first * obs_dim..(first + count) * obs_dim])?;
            let mean: Vec<f32> = policy.actor.forward(&obs, false)?.flatten_all()?.to_vec1()?;
            let critic_input = match critic_obs {
                None => obs,
                Some(all) => {
                    let c = all.len() / n_envs;
                    policy.critic_tensor(&all[first * c..(first + count) * c])?
                }
            };
            let values: Vec<f32> = policy.value(&critic_input, false)?.to_vec1()?;
            let z = &noise[first * act_dim..(first + count) * act_dim];
            let actions: Vec<f32> =
                mean.iter().zip(z).enumerate().map(|(i, (m, z))| m + std[i % act_dim] * z).collect();
            rows.copy_from_slice(&actions);
            for row in rows.chunks_mut(act_dim) {
                bounds.clip(row);
            }
            *outputs[first / ROLLOUT_BLOCK].lock().expect("a rollout worker panicked") =
                BlockOutput { mean, actions, values };
            Ok(())
        };
        self.env.act_and_step(ROLLOUT_BLOCK, &mut clipped, act, step_out)?;
        let mut values = Vec::with_capacity(n_envs);
        for out in outputs {
            let out = out.into_inner().expect("a rollout worker panicked");
            ro.means.extend_from_slice(&out.mean);
            ro.actions.extend_from_slice(&out.actions);
            values.extend_from_slice(&out.values);
        }
        Ok(values)
    }

    /// The step's rewards (times `reward_scale`), with each time-limit truncation bootstrapped
    /// with V(final obs), as SB3 does.
    fn bootstrapped_rewards(&self, step_out: &VecStep) -> Result<Vec<f64>> {
        let truncated: Vec<usize> =
            (0..self.cfg.n_envs).filter(|&e| step_out.truncated[e] && !step_out.terminated[e]).collect();
        let mut rewards: Vec<f64> = step_out.rewards.iter().map(|r| r * self.cfg.reward_scale).collect();
        if !truncated.is_empty() {
            let final_values = self.values_at(&step_out.final_obs, &step_out.final_critic_obs)?;
            for e in truncated {
                rewards[e] += self.cfg.gamma * final_values[e] as f64;
            }
        }
        Ok(rewards)
    }

    /// V of raw observations of every env (the critic's own, for a privileged critic), in
    /// network units with the current statistics.
    fn values_at(&self, obs: &[f32], critic_obs: &[f32]) -> Result<Vec<f32>> {
        let input = match self.policy.critic_obs_dim {
            None => self.policy.obs_tensor(&self.policy.normalize_obs(obs))?,
            Some(_) => self.policy.critic_tensor(&self.policy.normalize_critic_obs(critic_obs))?,
        };
        Ok(self.policy.value(&input, false)?.to_vec1()?)
    }

    /// Per env: the episode log, a new DR draw at an episode's end, the done flag and the
    /// successor observation (the final one where the episode ended) in network units.
    fn record_step(&mut self, ro: &mut Rollout, step_out: &VecStep) {
        let obs_dim = self.policy.obs_dim;
        let final_obs = self.policy.normalize_obs(&step_out.final_obs);
        let next_env_obs = self.policy.normalize_obs(&self.env.obs);
        let k = self.env.spec().reward_terms.len();
        for e in 0..self.cfg.n_envs {
            let done = step_out.terminated[e] || step_out.truncated[e];
            self.episodes.record(e, step_out.rewards[e], &step_out.terms[e * k..(e + 1) * k], done);
            if done {
                self.episodes.record_metrics(&step_out.metrics[e]);
                let draw = self.env.tasks()[e].randomization();
                if !draw.is_empty() {
                    self.new_draws.push((e, draw));
                }
            }
            ro.dones.push(done);
            let successor = if done { &final_obs } else { &next_env_obs };
            ro.next_obs.extend_from_slice(&successor[e * obs_dim..(e + 1) * obs_dim]);
        }
    }

    /// `n_epochs` passes of shuffled minibatches over the rollout (SB3 `PPO.train`), on the
    /// learner's threads.
    pub fn update(&mut self, ro: &Rollout) -> Result<UpdateStats> {
        let pool = self.learner_pool.clone();
        let mut counted = || {
            let before = methods::dense::matmul_flops();
            let stats = self.update_minibatches(ro);
            (stats, methods::dense::matmul_flops() - before)
        };
        let (stats, flops) = match pool {
            None => counted(),
            Some(pool) => pool.install(|| methods::dense::with_matrix_threads(pool.current_num_threads(), counted)),
        };
        self.last_update_flops = flops;
        stats
    }

    fn update_minibatches(&mut self, ro: &Rollout) -> Result<UpdateStats> {
        let n = ro.rewards.len();
        let not_done: Vec<f32> = ro.dones.iter().map(|&done| if done { 0.0 } else { 1.0 }).collect();
        let mut stats = UpdateStats::default();
        let mut indices: Vec<usize> = (0..n).collect();
        // rsl_rl normalises the advantages over the whole rollout once (`compute_returns`).
        let batch_normalized;
        let advantages = if self.cfg.normalize_advantage && self.cfg.advantage_norm == AdvantageNorm::Batch {
            let adv = Tensor::from_slice(&ro.advantages, n, &Device::Cpu)?;
            batch_normalized = normalize(&adv)?.to_vec1::<f32>()?;
            &batch_normalized
        } else {
            &ro.advantages
        };
        let bounds = if self.cfg.bounds_loss_coef > 0.0 { Some(bounds_scale(&self.env.spec().action)?) } else { None };
        let (minibatch_size, minibatches) = self.cfg.minibatches(n);
        for _ in 0..self.cfg.n_epochs {
            shuffle(&mut indices, &mut self.rng);
            for batch in indices.chunks(minibatch_size).take(minibatches) {
                let rows = Rows { ro, batch, advantages, not_done: &not_done };
                self.update_minibatch(&rows, bounds.as_ref(), &mut stats)?;
            }
        }
        Ok(stats)
    }

    /// One minibatch: the PPO losses and the method's terms, one Adam step, and their log.
    fn update_minibatch(
        &mut self,
        rows: &Rows,
        bounds: Option<&(Tensor, Tensor)>,
        stats: &mut UpdateStats,
    ) -> Result<()> {
        let (d, a, ro) = (self.policy.obs_dim, self.policy.act_dim, rows.ro);
        let obs = rows.tensor(&ro.obs, d)?;
        let actions = rows.tensor(&ro.actions, a)?;
        let old_log_prob = rows.column(&ro.log_probs)?;
        let advantages = rows.column(rows.advantages)?;
        let returns = rows.column(&ro.returns)?;

        let mean = self.policy.actor.forward(&obs, true)?;
        let log_prob = self.policy.log_prob(&mean, &actions)?;
        let values = match self.policy.critic_obs_dim {
            None => self.policy.value(&obs, true)?,
            Some(c) => self.policy.value(&rows.tensor(&ro.critic_obs, c)?, true)?,
        };

        // rsl_rl: the KL to the rollout-time policy sets this minibatch's learning rate.
        if self.cfg.lr_schedule == LrSchedule::AdaptiveKl {
            let now: Vec<f32> = mean.detach().flatten_all()?.to_vec1()?;
            let kl = gaussian_kl(&rows.gather(&ro.means, a), &ro.std, &now, &self.policy.std()?);
            self.optimizer.lr = adapt_learning_rate(self.optimizer.lr, kl, self.cfg.desired_kl);
            stats.add("adaptive_kl", kl);
        }

        let per_minibatch_norm = self.cfg.normalize_advantage && self.cfg.advantage_norm == AdvantageNorm::Minibatch;
        let advantages = if per_minibatch_norm { normalize(&advantages)? } else { advantages };
        let (policy_loss, ratio) = clipped_surrogate(&log_prob, &old_log_prob, &advantages, self.cfg.clip_range)?;
        let value_loss = if self.cfg.clip_value_loss {
            value_loss(&values, &rows.column(&ro.values)?, &returns, Some(self.cfg.clip_range))?
        } else {
            (returns - &values)?.sqr()?.mean_all()?
        };
        let entropy_loss = self.policy.entropy()?.neg()?;
        let mut loss = ((&policy_loss + (&entropy_loss * self.cfg.ent_coef)?)? + (&value_loss * self.cfg.vf_coef)?)?;
        let terms = self.method_terms(rows, &obs, &mean, &values, bounds)?;
        for (_, t) in &terms {
            loss = (loss + t)?;
        }

        let grad_norm = self.optimizer.step(&loss.backward()?, Some(self.cfg.max_grad_norm))?;

        let log_ratio = (&log_prob - &old_log_prob)?;
        let approx_kl = scalar(&((ratio.clone() - 1.0)? - log_ratio)?.mean_all()?)?;
        let clipped =
            scalar(&(ratio - 1.0)?.abs()?.gt(self.cfg.clip_range)?.to_dtype(candle_core::DType::F32)?.mean_all()?)?;
        stats.add("policy_loss", scalar(&policy_loss)?);
        stats.add("value_loss", scalar(&value_loss)?);
        stats.add("entropy_loss", scalar(&entropy_loss)?);
        stats.add("loss", scalar(&loss)?);
        stats.add("approx_kl", approx_kl);
        stats.add("clip_fraction", clipped);
        stats.add("grad_norm", grad_norm);
        for (name, t) in &terms {
            stats.add(name, scalar(t)?);
        }
        Ok(())
    }

    /// rl_games' bounds loss, the architecture's own term and the regulariser's, each already
    /// weighted, to be added to the PPO loss.
    fn method_terms(
        &mut self,
        rows: &Rows,
        obs: &Tensor,
        mean: &Tensor,
        values: &Tensor,
        bounds: Option<&(Tensor, Tensor)>,
    ) -> Result<Vec<(&'static str, Tensor)>> {
        let mut terms: Vec<(&'static str, Tensor)> = Vec::new();
        if let Some((centre, half_range)) = bounds {
            terms.push(("bounds_loss", (bounds_loss(mean, centre, half_range)? * self.cfg.bounds_loss_coef)?));
        }
        if let Some(aux) = self.policy.actor.aux_loss(obs)? {
            terms.push((self.policy.actor.aux_loss_name(), aux));
        }
        if let Some(regularizer) = self.method.regularizer.loss_terms(&self.method.params) {
            let next_obs = rows.tensor(&rows.ro.next_obs, self.policy.obs_dim)?;
            let not_done = rows.column(rows.not_done)?;
            let policy = &self.policy;
            let mean_fn = |x: &Tensor| policy.actor.forward(x, true);
            // A privileged critic does not see the policy's observation that L2C2
            // perturbs, so its term is V(s) − V(s) = 0 there.
            let value_fn = |x: &Tensor| match policy.critic_obs_dim {
                None => policy.value(x, true),
                Some(_) => Ok(values.clone()),
            };
            // The std is detached: with a state-independent std the Hellinger term
            // would otherwise reward widening the policy, not smoothing it.
            let log_std = policy.log_std.as_tensor().detach();
            let batch = methods::regularizer::Minibatch {
                mean: &mean_fn,
                value: &value_fn,
                obs,
                next_obs: &next_obs,
                not_done: &not_done,
                mean_obs: mean,
                values,
                log_std: &log_std,
            };
            terms.extend(regularizer.loss_terms(&batch, &mut self.rng)?);
        }
        Ok(terms)
    }

    /// One rollout and one update, with the metrics of both.
    pub fn iterate(&mut self) -> Result<IterationMetrics> {
        let start = std::time::Instant::now();
        let warnings_before = self.env.instability_warnings();
        let ro = self.collect_rollout()?;
        let physics_warnings = self.env.instability_warnings() - warnings_before;
        let stats = self.update(&ro)?;
        self.iteration += 1;
        let recent = &self.episodes.recent;
        let (ep_return_mean, ep_len_mean) = if recent.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            let k = recent.len() as f64;
            (recent.iter().map(|e| e.0).sum::<f64>() / k, recent.iter().map(|e| e.1 as f64).sum::<f64>() / k)
        };
        let mut means = stats.means();
        let mut take = |name: &str| means.remove(name).unwrap_or(f64::NAN);
        let core = [
            take("policy_loss"),
            take("value_loss"),
            take("entropy_loss"),
            take("loss"),
            take("approx_kl"),
            take("clip_fraction"),
            take("grad_norm"),
        ];
        // Architecture statistics on the rollout's observations (one forward, no update).
        let obs = self.policy.obs_tensor(&ro.obs)?;
        for (name, v) in self.policy.actor.stats(&obs)? {
            means.insert(name.to_string(), v);
        }
        let m = IterationMetrics {
            iteration: self.iteration,
            timesteps: self.timesteps,
            ep_return_mean,
            ep_len_mean,
            episodes: self.episodes.finished,
            policy_loss: core[0],
            value_loss: core[1],
            entropy_loss: core[2],
            loss: core[3],
            approx_kl: core[4],
            clip_fraction: core[5],
            grad_norm: core[6],
            learning_rate: self.optimizer.lr,
            explained_variance: explained_variance(&ro.values, &ro.returns),
            std_mean: self.policy.std()?.iter().map(|s| *s as f64).sum::<f64>() / self.policy.act_dim as f64,
            fps: ro.rewards.len() as f64 / start.elapsed().as_secs_f64(),
            physics_warnings,
            reward_terms: self.episodes.term_means(self.env.spec().reward_terms),
            task_metrics: self.episodes.metric_means(&self.metric_columns),
            method: means,
        };
        let named = [("policy_loss", m.policy_loss), ("value_loss", m.value_loss), ("loss", m.loss)];
        for (name, value) in named.into_iter().chain(m.method.iter().map(|(k, v)| (k.as_str(), *v))) {
            if !value.is_finite() {
                bail!("iteration {}: {name} is {value} (training diverged)", m.iteration);
            }
        }
        if physics_warnings > 0 {
            bail!(
                "iteration {}: MuJoCo reported {physics_warnings} instability warnings (bad qpos/qvel/qacc) during the rollout: the physics diverged",
                m.iteration
            );
        }
        Ok(m)
    }

    /// Write everything needed to continue bitwise into `dir` (created; must not exist).
    pub fn save_checkpoint(&self, dir: &std::path::Path) -> Result<()> {
        std::fs::create_dir_all(dir)?;
        self.policy.save(&dir.join(CHECKPOINT_POLICY))?;
        let policy_sha256 = Some(crate::digest::sha256_hex(&std::fs::read(dir.join(CHECKPOINT_POLICY))?));
        let (m, v) = self.optimizer.moments();
        let bits = |x: &[Vec<f32>]| x.iter().map(|v| v.iter().map(|f| f.to_bits()).collect()).collect();
        let tasks::VecEnvState { tasks: env_states, obs: env_obs, critic_obs: env_critic_obs } = self.env.save_state();
        let state = CheckpointState {
            timesteps: self.timesteps,
            iteration: self.iteration,
            episodes: self.episodes.clone(),
            rng: self.rng.clone(),
            adam_steps: self.optimizer.steps,
            adam_m: bits(m),
            adam_v: bits(v),
            env_states,
            env_obs,
            env_critic_obs,
            learning_rate_bits: Some(self.optimizer.lr.to_bits()),
            policy_sha256,
        };
        std::fs::write(dir.join(CHECKPOINT_STATE), serde_json::to_string(&state)?)?;
        Ok(())
    }

    /// Continue from [`Trainer::save_checkpoint`] (a trainer built with the same configuration).
    pub fn load_checkpoint(&mut self, dir: &std::path::Path) -> Result<()> {
        let path = dir.join(CHECKPOINT_STATE);
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let state: CheckpointState =
            serde_json::from_str(&text).with_context(|| format!("corrupt {}", path.display()))?;
        let policy_path = dir.join(CHECKPOINT_POLICY);
        if let Some(recorded) = &state.policy_sha256 {
            let bytes =
                std::fs::read(&policy_path).with_context(|| format!("cannot read {}", policy_path.display()))?;
            if crate::digest::sha256_hex(&bytes) != *recorded {
                bail!(
                    "{} does not match the sha256 recorded in {} when it was written: the checkpoint is damaged. \
                     Delete {} to resume from the previous checkpoint (checkpoint.old) if there is one, or train again",
                    policy_path.display(),
                    path.display(),
                    dir.display()
                );
            }
        }
        self.policy.load(&policy_path).with_context(|| format!("cannot load {}", policy_path.display()))?;
        let floats = |x: Vec<Vec<u32>>| x.into_iter().map(|v| v.into_iter().map(f32::from_bits).collect()).collect();
        self.optimizer
            .set_moments(floats(state.adam_m), floats(state.adam_v), state.adam_steps)
            .map_err(anyhow::Error::msg)?;
        self.env.load_state(&tasks::VecEnvState {
            tasks: state.env_states,
            obs: state.env_obs,
            critic_obs: state.env_critic_obs,
        })?;
        self.optimizer.lr = state.learning_rate_bits.map_or(self.cfg.learning_rate, f64::from_bits);
        self.rng = state.rng;
        self.timesteps = state.timesteps;
        self.iteration = state.iteration;
        self.episodes = state.episodes;
        // Checkpoints from before reward terms were logged carry no term sums.
        let k = self.env.spec().reward_terms.len();
        if self.episodes.running_terms.len() != self.cfg.n_envs * k {
            self.episodes.running_terms = vec![0.0; self.cfg.n_envs * k];
            self.episodes.recent_terms = self.episodes.recent.iter().map(|_| vec![f64::NAN; k]).collect();
        }
        Ok(())
    }

    /// Train until at least `total_timesteps` environment steps (whole rollouts, as SB3).
    pub fn run(
        &mut self,
        total_timesteps: usize,
        observer: &mut dyn FnMut(&Self, &IterationMetrics) -> Result<()>,
    ) -> Result<Vec<IterationMetrics>> {
        let mut all = Vec::new();
        while self.timesteps < total_timesteps {
            let m = self.iterate()?;
            observer(self, &m)?;
            self.new_draws.clear();
            all.push(m);
        }
        Ok(all)
    }
}

/// Running means of the per-minibatch losses and diagnostics, by name.
#[derive(Default)]
pub struct UpdateStats {
    sums: BTreeMap<String, (f64, usize)>,
}

impl UpdateStats {
    fn add(&mut self, name: &str, value: f64) {
        let e = self.sums.entry(name.to_string()).or_insert((0.0, 0));
        e.0 += value;
        e.1 += 1;
    }

    pub fn means(&self) -> BTreeMap<String, f64> {
        self.sums.iter().map(|(k, (s, n))| (k.clone(), s / (*n).max(1) as f64)).collect()
    }
}

/// `1 - Var(returns - values) / Var(returns)` (SB3's diagnostic).
pub fn explained_variance(values: &[f32], returns: &[f32]) -> f64 {
    let var = |x: &mut dyn Iterator<Item = f64>| -> f64 {
        let v: Vec<f64> = x.collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64
    };
    let var_y = var(&mut returns.iter().map(|r| *r as f64));
    if var_y == 0.0 {
        return f64::NAN;
    }
    1.0 - var(&mut returns.iter().zip(values).map(|(r, v)| (*r - *v) as f64)) / var_y
}

/// Fisher-Yates with our generator (the minibatch order is part of the seeded run).
fn shuffle(x: &mut [usize], rng: &mut Rng) {
    use rand::Rng as _;
    for i in (1..x.len()).rev() {
        let j = rng.random_range(0..=i);
        x.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn episode_figures_average_over_the_recent_episodes_and_survive_a_checkpoint() {
        let mut log = EpisodeLog::new(1, 0);
        let columns = vec!["fall".to_string(), "vx_error".to_string()];
        log.record_metrics(&[("fall", 1.0), ("vx_error", f64::NAN)]);
        log.record_metrics(&[("fall", 0.0), ("vx_error", 0.3)]);
        log.record_metrics(&[]);
        let means = log.metric_means(&columns);
        // A figure an episode did not reach (NaN) is left out of its mean, not averaged as 0.
        assert_eq!((means["task/fall"], means["task/vx_error"]), (0.5, 0.3));
        for _ in 0..150 {
            log.record_metrics(&[("fall", 0.0), ("vx_error", 0.1)]);
        }
        assert_eq!(log.recent_metrics.len(), 100, "the last 100 episodes, as the returns");
        assert_eq!(log.metric_means(&columns)["task/fall"], 0.0);
        let json = serde_json::to_string(&log).unwrap();
        assert_eq!(serde_json::from_str::<EpisodeLog>(&json).unwrap(), log, "NaN-free in a checkpoint");
        let empty = EpisodeLog::new(1, 0).metric_means(&columns);
        assert!(empty["task/fall"].is_nan(), "NaN before the first episode ends");
    }

    #[test]
    fn gae_matches_a_hand_computed_case_and_cuts_at_done() {
        let (adv, ret) = gae(&[1.0, 2.0, 3.0], &[0.5, 0.4, 0.3], &[false, true, false], &[0.2], 1, 0.9, 0.8);
        // t=2: 3 + 0.9·0.2 − 0.3 = 2.88; t=1 (done): 2 − 0.4 = 1.6; t=0: 1 + 0.9·0.4 − 0.5 + 0.72·1.6 = 2.012
        for (got, want) in adv.iter().zip([2.012f32, 1.6, 2.88]) {
            assert!((got - want).abs() < 1e-6, "{adv:?}");
        }
        for (got, want) in ret.iter().zip([2.512f32, 2.0, 3.18]) {
            assert!((got - want).abs() < 1e-6, "{ret:?}");
        }
    }

    #[test]
    fn gae_keeps_interleaved_envs_apart() {
        // time-major [t0e0, t0e1, t1e0, t1e1], γ = λ = 1, zero values
        let (adv, _) = gae(&[1.0, 10.0, 2.0, 20.0], &[0.0; 4], &[false; 4], &[0.0, 0.0], 2, 1.0, 1.0);
        assert_eq!(adv, vec![3.0, 30.0, 2.0, 20.0]);
    }

    #[test]
    fn clipped_surrogate_matches_a_hand_computed_case() {
        let dev = Device::Cpu;
        let logp = Tensor::new(&[0.0f32, 1.5f32.ln(), 0.5f32.ln()], &dev).unwrap();
        let old = Tensor::zeros(3, candle_core::DType::F32, &dev).unwrap();
        let adv = Tensor::new(&[1.0f32, 2.0, -1.0], &dev).unwrap();
        let (loss, ratio) = clipped_surrogate(&logp, &old, &adv, 0.2).unwrap();
        // ratios 1, 1.5, 0.5 → min(A·r, A·clip(r)) = 1, 2.4, −0.8 → loss = −2.6/3
        let got = loss.to_scalar::<f32>().unwrap();
        assert!((got + 2.6 / 3.0).abs() < 1e-6, "{got}");
        let r: Vec<f32> = ratio.to_vec1().unwrap();
        assert!((r[1] - 1.5).abs() < 1e-6 && (r[2] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn advantage_normalisation_uses_the_unbiased_std() {
        let x = Tensor::new(&[1.0f32, 2.0, 3.0], &Device::Cpu).unwrap();
        let n: Vec<f32> = normalize(&x).unwrap().to_vec1().unwrap();
        // std (n−1) of 1,2,3 is 1
        for (got, want) in n.iter().zip([-1.0f32, 0.0, 1.0]) {
            assert!((got - want).abs() < 1e-6);
        }
    }

    #[test]
    fn invalid_hyperparameters_are_named() {
        let bad = PpoConfig { batch_size: 0, ..PpoConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("ppo.batch_size"));
        let bad = PpoConfig { gamma: 1.5, ..PpoConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("ppo.gamma"));
    }

    #[test]
    fn adaptive_kl_moves_the_rate_within_its_bounds_and_holds_inside_the_band() {
        let d = 0.01;
        assert_eq!(adapt_learning_rate(1e-3, 0.05, d), 1e-3 / 1.5, "KL > 2·desired lowers");
        assert_eq!(adapt_learning_rate(1e-3, 0.001, d), 1e-3 * 1.5, "KL < desired/2 raises");
        for kl in [0.005, 0.01, 0.02] {
            assert_eq!(adapt_learning_rate(1e-3, kl, d), 1e-3, "KL {kl} is inside the band");
        }
        assert_eq!(adapt_learning_rate(1e-3, 0.0, d), 1e-3, "a zero KL (rsl_rl's `kl > 0`) leaves it");
        let (mut up, mut down) = (1e-3, 1e-3);
        for _ in 0..50 {
            up = adapt_learning_rate(up, 1e-6, d);
            down = adapt_learning_rate(down, 1.0, d);
        }
        assert_eq!((up, down), (ADAPTIVE_LR_MAX, ADAPTIVE_LR_MIN), "the rate sticks to its bounds");
    }

    #[test]
    fn gaussian_kl_matches_the_closed_form() {
        // One dim: σ_old = 1, σ = 2, μ_old − μ = 1 → ln 2 + (1 + 1)/8 − ½ (rsl_rl's +1e-5 aside).
        let kl = gaussian_kl(&[1.0, 0.0], &[1.0], &[0.0, 0.0], &[2.0]);
        let want = ((2.0f64 + 1e-5).ln() + 2.0 / 8.0 - 0.5 + (2.0f64 + 1e-5).ln() + 1.0 / 8.0 - 0.5) / 2.0;
        assert!((kl - want).abs() < 1e-12, "{kl} vs {want}");
        assert!(gaussian_kl(&[0.3, -1.0], &[0.5, 2.0], &[0.3, -1.0], &[0.5, 2.0]).abs() < 1e-4);
    }

    #[test]
    fn clipped_value_loss_matches_a_hand_computed_case() {
        let dev = Device::Cpu;
        let t = |x: &[f32]| Tensor::new(x, &dev).unwrap();
        let (v, v_old, ret) = (t(&[1.0, 0.5, 2.0]), t(&[0.0, 0.4, 2.5]), t(&[2.0, 0.0, 1.0]));
        // v_clipped = v_old + clamp(v − v_old, ±0.2) = 0.2, 0.5, 2.3
        // (v − R)² = 1, 0.25, 1; (v_clipped − R)² = 3.24, 0.25, 1.69 → max 3.24, 0.25, 1.69
        let got = value_loss(&v, &v_old, &ret, Some(0.2)).unwrap().to_scalar::<f32>().unwrap();
        assert!((got - (3.24 + 0.25 + 1.69) / 3.0).abs() < 1e-6, "{got}");
        let plain = value_loss(&v, &v_old, &ret, None).unwrap().to_scalar::<f32>().unwrap();
        assert!((plain - 2.25 / 3.0).abs() < 1e-6, "{plain}");
    }

    #[test]
    fn minibatches_follow_num_minibatches_or_batch_size() {
        let sb3 = PpoConfig::default();
        assert_eq!(sb3.minibatches(2048), (64, 32));
        assert_eq!(sb3.minibatches(100), (64, 2), "SB3 keeps the short last minibatch");
        let rsl = PpoConfig::robotics();
        assert_eq!(rsl.minibatches(64 * 24), (384, 4));
        assert_eq!(rsl.minibatches(99), (24, 4), "rsl_rl drops the remainder");
        let bad = PpoConfig { num_minibatches: Some(0), ..PpoConfig::robotics() };
        assert!(bad.validate().unwrap_err().to_string().contains("ppo.num_minibatches"));
        let bad = PpoConfig { learner_threads: 0, ..PpoConfig::default() };
        assert!(bad.validate().unwrap_err().to_string().contains("ppo.learner_threads"));
        assert!(PpoConfig::robotics().validate().is_ok());
    }

    #[test]
    fn bounds_loss_matches_a_hand_computed_case() {
        let t = |v: Vec<f32>, shape: (usize, usize)| Tensor::from_vec(v, shape, &Device::Cpu).unwrap();
        // Bounds [−1, 1], [0, 4] (centre 2, half-range 2) and [−∞, ∞].
        let space = tasks::BoxSpace::new(vec![-1.0, 0.0, f32::NEG_INFINITY], vec![1.0, 4.0, f32::INFINITY]);
        let (centre, half) = bounds_scale(&space).unwrap();
        // u = (2.1, 0.5, ·) and (−1.6, −1.2, ·): excesses (1.0, 0) and (0.5, 0.1); the
        // unbounded dimension never counts, however large.
        let mean = t(vec![2.1, 3.0, 1e6, -1.6, -0.4, -1e6], (2, 3));
        let got = bounds_loss(&mean, &centre, &half).unwrap().to_scalar::<f32>().unwrap();
        let want = (1.0f32 + 0.25 + 0.01) / 2.0;
        assert!((got - want).abs() < 1e-5, "{got} vs {want}");
        let inside = t(vec![1.1, 4.2, 0.0, -1.05, -0.2, 0.0], (2, 3));
        assert_eq!(bounds_loss(&inside, &centre, &half).unwrap().to_scalar::<f32>().unwrap(), 0.0);
        let bad = PpoConfig { bounds_loss_coef: -1e-4, ..PpoConfig::robotics() };
        assert!(bad.validate().unwrap_err().to_string().contains("ppo.bounds_loss_coef"));
    }

    /// With zero advantages the surrogate has no gradient, so only the bounds loss can move
    /// an actor mean parked at 8, far outside Pendulum's ±2: with it on, one update pulls the mean
    /// back towards ±2.2; with it off, the mean stays put.
    #[test]
    fn the_bounds_loss_pulls_the_actor_mean_back_inside_the_bounds() {
        let mean_after_update = |coef: f64| -> (f32, Option<f64>) {
            let cfg = PpoConfig { bounds_loss_coef: coef, ent_coef: 0.0, obs_norm: false, ..robotics_small() };
            let mut t = Trainer::new(&tasks::TaskParams::named("pendulum"), cfg, Method::vanilla(), 0).unwrap();
            let bias = t.policy.params.get("actor.out.bias").expect("the actor's output bias").clone();
            bias.set(&Tensor::new(&[8.0f32], &Device::Cpu).unwrap()).unwrap();
            let n = 96;
            let obs: Vec<f32> = (0..n * 3).map(|i| ((i % 7) as f32 - 3.0) * 0.1).collect();
            let ro = Rollout {
                next_obs: obs.clone(),
                actions: vec![2.0; n],
                means: t.policy.act_mean(&obs).unwrap(),
                std: t.policy.std().unwrap(),
                log_probs: vec![0.0; n],
                rewards: vec![0.0; n],
                dones: vec![false; n],
                values: vec![0.0; n],
                advantages: vec![0.0; n],
                returns: vec![0.0; n],
                critic_obs: Vec::new(),
                obs,
            };
            let stats = t.update(&ro).unwrap().means();
            let mean = t.policy.act_mean(&ro.obs).unwrap();
            (mean.iter().sum::<f32>() / n as f32, stats.get("bounds_loss").copied())
        };
        let (off, off_logged) = mean_after_update(0.0);
        let (on, on_logged) = mean_after_update(1.0);
        assert!((off - 8.0).abs() < 1e-3, "without the loss the mean moved to {off}");
        assert!(on < off - 0.3, "the loss did not pull the mean back: {on} vs {off}");
        assert_eq!(off_logged, None, "a zero weight logs no term");
        assert!(on_logged.is_some_and(|v| v > 1.0), "the weighted term is logged: {on_logged:?}");
    }

    fn robotics_small() -> PpoConfig {
        PpoConfig { n_envs: 4, n_steps: 24, value_hidden: vec![64, 64], ..PpoConfig::robotics() }
    }

    fn param_bits(t: &Trainer) -> Vec<Vec<u32>> {
        let named = t.policy.params.named();
        named
            .iter()
            .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap())
            .map(|v| v.iter().map(|x| x.to_bits()).collect())
            .collect()
    }

    #[test]
    fn pendulum_with_the_robotics_options_trains_and_resumes_bitwise() {
        let tmp = tempfile::tempdir().unwrap();
        for name in ["vanilla", "caps"] {
            let method = Method::new(name, methods::MethodParams::default()).unwrap().0;
            let cfg = robotics_small();
            let per = cfg.n_envs * cfg.n_steps;
            let mut straight =
                Trainer::new(&tasks::TaskParams::named("pendulum"), cfg.clone(), method.clone(), 5).unwrap();
            let all = straight.run(6 * per, &mut |_, _| Ok(())).unwrap();
            assert_eq!(all.len(), 6);
            for m in &all {
                assert!(m.loss.is_finite() && m.value_loss.is_finite() && m.approx_kl.is_finite(), "{name}: {m:?}");
            }
            assert!(all.iter().any(|m| m.learning_rate != 1e-3), "{name}: the adaptive rate never moved");
            let norm = straight.policy.obs_norm.as_ref().expect("obs_norm is on");
            assert_eq!(norm.count as usize, 6 * per, "every rollout step's observations are counted once");

            let mut first =
                Trainer::new(&tasks::TaskParams::named("pendulum"), cfg.clone(), method.clone(), 5).unwrap();
            first.run(3 * per, &mut |_, _| Ok(())).unwrap();
            let dir = tmp.path().join(name);
            first.save_checkpoint(&dir).unwrap();
            drop(first);
            let mut resumed = Trainer::new(&tasks::TaskParams::named("pendulum"), cfg, method, 77).unwrap();
            resumed.load_checkpoint(&dir).unwrap();
            let rest = resumed.run(6 * per, &mut |_, _| Ok(())).unwrap();
            assert_eq!(param_bits(&straight), param_bits(&resumed), "{name}: parameters differ after resume");
            assert_eq!(straight.policy.obs_norm, resumed.policy.obs_norm, "{name}: statistics differ");
            let bits = |m: &[IterationMetrics]| {
                m.iter().map(|m| (m.loss.to_bits(), m.learning_rate.to_bits())).collect::<Vec<_>>()
            };
            assert_eq!(bits(&all[3..]), bits(&rest), "{name}: iterations after the checkpoint differ");
        }
    }

    /// A trainer with the velocity family's networks for `arch` (obs 48, act 12, [512, 256, 128]
    /// ELU critic) and a random rollout of 16 envs × 24 steps (4 minibatches of 96).
    fn robotics_update(arch: methods::Architecture, learner_threads: usize) -> (Trainer, Rollout) {
        use rand::Rng as _;
        let cfg = PpoConfig { n_envs: 16, learner_threads, ..PpoConfig::robotics() };
        let mut t = Trainer::new(
            &tasks::TaskParams::named("pendulum"),
            PpoConfig { n_envs: 1, ..cfg.clone() },
            Method::vanilla(),
            0,
        )
        .unwrap();
        t.cfg = cfg.clone();
        t.learner_pool = (learner_threads > 1).then(|| {
            std::sync::Arc::new(rayon::ThreadPoolBuilder::new().num_threads(learner_threads).build().unwrap())
        });
        let params = methods::MethodParams::paper(methods::Family::Velocity);
        t.method = Method { architecture: arch, ..Method::vanilla() };
        t.method.params = params.clone();
        let (d, a, n) = (48, 12, 24 * 16);
        t.policy = Policy::new(d, a, &cfg, arch, &params, &mut t.rng).unwrap();
        t.optimizer = Adam::new(t.policy.params.vars(), cfg.learning_rate, cfg.adam_eps).unwrap();
        let mut rng = Rng::seed_from_u64(1);
        let mut r = |k: usize| (0..k).map(|_| rng.random_range(-1.0f32..1.0)).collect::<Vec<_>>();
        let ro = Rollout {
            obs: r(n * d),
            next_obs: r(n * d),
            actions: r(n * a),
            means: r(n * a),
            std: vec![1.0; a],
            log_probs: r(n).iter().map(|x| x - 11.0).collect(),
            rewards: vec![0.0; n],
            dones: vec![false; n],
            values: r(n),
            advantages: r(n),
            returns: r(n),
            critic_obs: Vec::new(),
        };
        (t, ro)
    }

    fn parameter_bits(t: &Trainer) -> Vec<Vec<u32>> {
        t.policy
            .params
            .vars()
            .iter()
            .map(|v| {
                v.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().map(|x| x.to_bits()).collect()
            })
            .collect()
    }

    #[test]
    fn learner_threads_change_no_bit() {
        // The products of these nets are large enough to be split into blocks (96·512·256
        // multiply-adds), which the threads share; the parameters after two updates must not
        // depend on how many threads computed them.
        // LipsNet adds the Jacobian-norm op's products and per-sample passes.
        for arch in [methods::Architecture::Mlp, methods::Architecture::Lipsnet] {
            let after = |threads: usize| {
                let (mut t, ro) = robotics_update(arch, threads);
                t.update(&ro).unwrap();
                t.update(&ro).unwrap();
                parameter_bits(&t)
            };
            let one = after(1);
            assert_eq!(one, after(2), "{arch:?}: 2 learner threads changed the parameters");
            assert_eq!(one, after(3), "{arch:?}: 3 learner threads changed the parameters");
        }
    }

    /// 2·rows·in·out for each layer of `sizes`, and the backward's products: ∂W always, ∂x for
    /// every layer but the first when the input needs no gradient.
    fn dense_stack_flops(rows: u64, sizes: &[u64], input_tracks: bool) -> u64 {
        sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                let one = 2 * rows * w[0] * w[1];
                one * if i == 0 && !input_tracks { 2 } else { 3 }
            })
            .sum()
    }

    #[test]
    fn the_update_flop_count_matches_a_hand_count() {
        let minibatches = 5 * 4;
        let rows = 96u64;
        // Actor and critic: obs 48 → 512 → 256 → 128 → (12 | 1); the observations need no gradient.
        let critic = dense_stack_flops(rows, &[48, 512, 256, 128, 1], false);
        let (mut t, ro) = robotics_update(methods::Architecture::Mlp, 1);
        t.update(&ro).unwrap();
        let actor = dense_stack_flops(rows, &[48, 512, 256, 128, 12], false);
        assert_eq!(t.last_update_flops, minibatches * (actor + critic), "vanilla");

        // LipsNet-L (velocity): extractor 48 → 64 → 64 (tanh), f 64 → 512 → 256 → 12 (ELU), K 64 → 32 → 1,
        // and J_f's two stacked products (96·12 rows), each with both operands' gradients.
        let (mut t, ro) = robotics_update(methods::Architecture::Lipsnet, 1);
        t.update(&ro).unwrap();
        let extractor = dense_stack_flops(rows, &[48, 64, 64], false);
        let f = dense_stack_flops(rows, &[64, 512, 256, 12], true);
        let k = dense_stack_flops(rows, &[64, 32, 1], true);
        let jacobian = 3 * 2 * (rows * 12) * (256 * 512 + 512 * 64);
        // forward(): latent, f with J_f, K; aux_loss(): latent and K again.
        let lipsnet = 2 * extractor + f + jacobian + 2 * k;
        assert_eq!(t.last_update_flops, minibatches * (lipsnet + critic), "lipsnet");
    }
}
