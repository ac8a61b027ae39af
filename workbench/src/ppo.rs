//! Proximal Policy Optimisation, after Stable-Baselines3's `PPO` (the seed paper's Gymnasium
//! setting), in the single-file style of CleanRL: config, rollout, GAE, update, top to bottom.

use crate::policy::Policy;
use crate::seeds;
use anyhow::{Context, Result, bail};
use candle_core::{Device, Tensor};
use methods::optim::Adam;
use methods::{Activation, Method, Regularizer, Rng, caps, l2c2};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tasks::{VecEnv, VecStep};

/// PPO hyperparameters. Defaults are Stable-Baselines3 2.x `PPO` / `ActorCriticPolicy`
/// defaults (stable_baselines3/ppo/ppo.py, common/policies.py), which the paper used for the
/// Gymnasium tasks.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Parallel environments (SB3 `make_vec_env` default: 1).
    pub n_envs: usize,
    /// Steps per environment per rollout (SB3 `n_steps=2048`).
    pub n_steps: usize,
    /// Minibatch size (SB3 `batch_size=64`).
    pub batch_size: usize,
    /// Passes over each rollout (SB3 `n_epochs=10`).
    pub n_epochs: usize,
    /// Discount (SB3 `gamma=0.99`).
    pub gamma: f64,
    /// GAE λ (SB3 `gae_lambda=0.95`).
    pub gae_lambda: f64,
    /// Surrogate clip (SB3 `clip_range=0.2`).
    pub clip_range: f64,
    /// Entropy bonus weight (SB3 `ent_coef=0.0`).
    pub ent_coef: f64,
    /// Value loss weight (SB3 `vf_coef=0.5`).
    pub vf_coef: f64,
    /// Global gradient-norm clip (SB3 `max_grad_norm=0.5`).
    pub max_grad_norm: f64,
    /// Adam learning rate, constant (SB3 `learning_rate=3e-4`).
    pub learning_rate: f64,
    /// Adam epsilon (SB3 `ActorCriticPolicy` sets 1e-5 for Adam).
    pub adam_eps: f64,
    /// Normalise advantages per minibatch (SB3 `normalize_advantage=True`).
    pub normalize_advantage: bool,
    /// Critic hidden layers (SB3 MlpPolicy `net_arch` vf=[64, 64]). The actor's shape belongs
    /// to its architecture (`params.mlp`, `params.lipsnet`, ...).
    pub value_hidden: Vec<usize>,
    /// Critic hidden activation (SB3 `activation_fn=nn.Tanh`).
    pub value_activation: Activation,
    /// Initial log standard deviation (SB3 `log_std_init=0.0`).
    pub log_std_init: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            n_envs: 1,
            n_steps: 2048,
            batch_size: 64,
            n_epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            learning_rate: 3e-4,
            adam_eps: 1e-5,
            normalize_advantage: true,
            value_hidden: vec![64, 64],
            value_activation: Activation::Tanh,
            log_std_init: 0.0,
        }
    }
}

impl PpoConfig {
    /// Reject values that cannot train, naming the field.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("ppo.n_envs", self.n_envs),
            ("ppo.n_steps", self.n_steps),
            ("ppo.batch_size", self.batch_size),
            ("ppo.n_epochs", self.n_epochs),
        ];
        for (name, v) in positive {
            if v == 0 {
                bail!("{name} must be at least 1");
            }
        }
        if self.batch_size > self.n_steps * self.n_envs {
            bail!(
                "ppo.batch_size ({}) exceeds the rollout size n_steps*n_envs ({})",
                self.batch_size,
                self.n_steps * self.n_envs
            );
        }
        for (name, v, lo, hi) in [
            ("ppo.gamma", self.gamma, 0.0, 1.0),
            ("ppo.gae_lambda", self.gae_lambda, 0.0, 1.0),
            ("ppo.clip_range", self.clip_range, 0.0, f64::INFINITY),
        ] {
            if !(v > lo && v <= hi) {
                bail!("{name} = {v} is outside ({lo}, {hi}]");
            }
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            bail!("ppo.learning_rate must be a positive number");
        }
        if self.value_hidden.contains(&0) {
            bail!("ppo.value_hidden sizes must be at least 1");
        }
        Ok(())
    }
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
    pub explained_variance: f64,
    pub std_mean: f64,
    pub fps: f64,
    /// MuJoCo instability warnings raised during this iteration's rollout.
    pub physics_warnings: u64,
    /// `reward/<term>`: each reward term's per-episode sum, averaged over the same last 100
    /// finished episodes as `ep_return_mean` (NaN before the first one ends).
    #[serde(flatten)]
    pub reward_terms: BTreeMap<String, f64>,
    /// The method's terms as they enter the loss (weighted: `caps_temporal`, `l2c2_actor`,
    /// `lipsnet_k_loss`, ...) and its statistics (`lipsnet_k_mean`, `sn_sigma`, ...).
    #[serde(flatten)]
    pub method: BTreeMap<String, f64>,
}

/// One rollout of `n_steps × n_envs` transitions, time-major (`index = t * n_envs + env`).
#[derive(Default)]
pub struct Rollout {
    pub obs: Vec<f32>,
    /// The true successor s_{t+1} of each transition (the final observation when the episode
    /// ended there; CAPS and L2C2 mask those rows).
    pub next_obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub rewards: Vec<f64>,
    /// The episode ended at this step (terminated or truncated).
    pub dones: Vec<bool>,
    pub values: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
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
fn normalize(x: &Tensor) -> candle_core::Result<Tensor> {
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
}

/// Files of a checkpoint directory.
pub const CHECKPOINT_POLICY: &str = "policy.safetensors";
pub const CHECKPOINT_STATE: &str = "state.json";

impl Trainer {
    /// Seed everything from `seed`: network init, action noise and minibatch order from one
    /// generator; each training env from its own seed (see [`seeds`]).
    pub fn new(task: &tasks::TaskParams, cfg: PpoConfig, method: Method, seed: u64) -> Result<Self> {
        cfg.validate()?;
        let mut env = VecEnv::new(task, cfg.n_envs, 0)?;
        let (obs_dim, act_dim) = (env.spec().obs_dim(), env.spec().act_dim());
        let mut rng = Rng::seed_from_u64(seed);
        let policy = Policy::new(obs_dim, act_dim, &cfg, method.architecture, &method.params, &mut rng)?;
        let optimizer = Adam::new(policy.params.vars(), cfg.learning_rate, cfg.adam_eps)?;
        let env_seeds: Vec<u64> = (0..cfg.n_envs).map(|i| seeds::train_env_seed(seed, i)).collect();
        env.reset(&env_seeds);
        let (n, n_terms) = (cfg.n_envs, env.spec().reward_terms.len());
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
        })
    }

    /// Collect `n_steps` transitions from every env with the current policy (SB3 `collect_rollouts`).
    pub fn collect_rollout(&mut self) -> Result<Rollout> {
        let (n_envs, act_dim, obs_dim) = (self.cfg.n_envs, self.policy.act_dim, self.policy.obs_dim);
        let spec = self.env.spec().clone();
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
        let mut clipped = vec![0f32; n_envs * act_dim];
        let log_std: Vec<f32> = self.policy.log_std.as_tensor().to_vec1()?;
        let std: Vec<f32> = log_std.iter().map(|l| l.exp()).collect();
        let logp_const: f64 = log_std.iter().map(|l| *l as f64).sum::<f64>() + act_dim as f64 * 0.918_938_533_204_672_7;
        for _ in 0..self.cfg.n_steps {
            let obs = self.policy.obs_tensor(&self.env.obs)?;
            let mean: Vec<f32> = self.policy.actor.forward(&obs, false)?.flatten_all()?.to_vec1()?;
            let values: Vec<f32> = self.policy.value(&obs, false)?.to_vec1()?;
            ro.obs.extend_from_slice(&self.env.obs);
            for e in 0..n_envs {
                let mut sq = 0f64;
                for j in 0..act_dim {
                    let z: f32 = StandardNormal.sample(&mut self.rng);
                    sq += (z as f64).powi(2);
                    let a = mean[e * act_dim + j] + std[j] * z;
                    ro.actions.push(a);
                    clipped[e * act_dim + j] = a;
                }
                ro.log_probs.push((-0.5 * sq - logp_const) as f32);
                spec.action.clip(&mut clipped[e * act_dim..(e + 1) * act_dim]);
            }
            self.env.step(&clipped, &mut step_out);
            // Bootstrap time-limit truncations with V(final obs), as SB3 does.
            let truncated: Vec<usize> =
                (0..n_envs).filter(|&e| step_out.truncated[e] && !step_out.terminated[e]).collect();
            let mut rewards = step_out.rewards.clone();
            if !truncated.is_empty() {
                let final_obs = self.policy.obs_tensor(&step_out.final_obs)?;
                let final_values: Vec<f32> = self.policy.value(&final_obs, false)?.to_vec1()?;
                for e in truncated {
                    rewards[e] += self.cfg.gamma * final_values[e] as f64;
                }
            }
            for e in 0..n_envs {
                let done = step_out.terminated[e] || step_out.truncated[e];
                let k = spec.reward_terms.len();
                self.episodes.record(e, step_out.rewards[e], &step_out.terms[e * k..(e + 1) * k], done);
                if done {
                    let draw = self.env.tasks()[e].randomization();
                    if !draw.is_empty() {
                        self.new_draws.push((e, draw));
                    }
                }
                ro.dones.push(done);
                let successor = if done { &step_out.final_obs } else { &self.env.obs };
                ro.next_obs.extend_from_slice(&successor[e * obs_dim..(e + 1) * obs_dim]);
            }
            ro.rewards.extend_from_slice(&rewards);
            ro.values.extend_from_slice(&values);
        }
        let last_values: Vec<f32> = self.policy.value(&self.policy.obs_tensor(&self.env.obs)?, false)?.to_vec1()?;
        let (adv, ret) =
            gae(&ro.rewards, &ro.values, &ro.dones, &last_values, n_envs, self.cfg.gamma, self.cfg.gae_lambda);
        ro.advantages = adv;
        ro.returns = ret;
        self.timesteps += total;
        Ok(ro)
    }

    /// `n_epochs` passes of shuffled minibatches over the rollout (SB3 `PPO.train`).
    pub fn update(&mut self, ro: &Rollout) -> Result<UpdateStats> {
        let (d, a) = (self.policy.obs_dim, self.policy.act_dim);
        let n = ro.rewards.len();
        let not_done: Vec<f32> = ro.dones.iter().map(|&done| if done { 0.0 } else { 1.0 }).collect();
        let mut stats = UpdateStats::default();
        let mut indices: Vec<usize> = (0..n).collect();
        for _ in 0..self.cfg.n_epochs {
            shuffle(&mut indices, &mut self.rng);
            for batch in indices.chunks(self.cfg.batch_size) {
                let b = batch.len();
                let gather = |src: &[f32], width: usize| -> Vec<f32> {
                    batch.iter().flat_map(|&i| src[i * width..(i + 1) * width].iter().copied()).collect()
                };
                let obs = Tensor::from_vec(gather(&ro.obs, d), (b, d), &Device::Cpu)?;
                let actions = Tensor::from_vec(gather(&ro.actions, a), (b, a), &Device::Cpu)?;
                let old_log_prob = Tensor::from_vec(gather(&ro.log_probs, 1), b, &Device::Cpu)?;
                let advantages = Tensor::from_vec(gather(&ro.advantages, 1), b, &Device::Cpu)?;
                let returns = Tensor::from_vec(gather(&ro.returns, 1), b, &Device::Cpu)?;

                let mean = self.policy.actor.forward(&obs, true)?;
                let log_prob = self.policy.log_prob(&mean, &actions)?;
                let values = self.policy.value(&obs, true)?;
                let advantages = if self.cfg.normalize_advantage { normalize(&advantages)? } else { advantages };
                let (policy_loss, ratio) =
                    clipped_surrogate(&log_prob, &old_log_prob, &advantages, self.cfg.clip_range)?;
                let value_loss = (returns - &values)?.sqr()?.mean_all()?;
                let entropy_loss = self.policy.entropy()?.neg()?;
                let mut loss =
                    ((&policy_loss + (&entropy_loss * self.cfg.ent_coef)?)? + (&value_loss * self.cfg.vf_coef)?)?;

                // The method's own terms, each already weighted, added to the PPO loss.
                let mut terms: Vec<(&'static str, Tensor)> = Vec::new();
                if let Some(aux) = self.policy.actor.aux_loss(&obs)? {
                    terms.push((self.policy.actor.aux_loss_name(), aux));
                }
                if self.method.regularizer != Regularizer::None {
                    let next_obs = Tensor::from_vec(gather(&ro.next_obs, d), (b, d), &Device::Cpu)?;
                    let not_done = Tensor::from_vec(gather(&not_done, 1), b, &Device::Cpu)?;
                    let actor = &self.policy.actor;
                    let mean_fn = |x: &Tensor| actor.forward(x, true);
                    match self.method.regularizer {
                        Regularizer::Caps => {
                            let cfg = &self.method.params.caps;
                            let t = caps::caps_terms(&mean_fn, &obs, &next_obs, &not_done, &mean, cfg, &mut self.rng)?;
                            terms.push(("caps_temporal", (t.temporal * cfg.lambda_t)?));
                            terms.push(("caps_spatial", (t.spatial * cfg.lambda_s)?));
                        }
                        Regularizer::L2c2 => {
                            let critic = &self.policy;
                            let value_fn = |x: &Tensor| critic.value(x, true);
                            // The std is detached: with a state-independent std the Hellinger
                            // term would otherwise reward widening the policy, not smoothing it.
                            let log_std = self.policy.log_std.as_tensor().detach();
                            let t = l2c2::l2c2_terms(
                                &mean_fn,
                                &value_fn,
                                &obs,
                                &next_obs,
                                &not_done,
                                &mean,
                                &values,
                                &log_std,
                                &self.method.params.l2c2,
                                &mut self.rng,
                            )?;
                            terms.push(("l2c2_actor", t.actor));
                            terms.push(("l2c2_critic", t.critic));
                        }
                        Regularizer::None => unreachable!(),
                    }
                }
                for (_, t) in &terms {
                    loss = (loss + t)?;
                }

                let grad_norm = self.optimizer.step(&loss.backward()?, Some(self.cfg.max_grad_norm))?;

                let log_ratio = (&log_prob - &old_log_prob)?;
                let approx_kl = scalar(&((ratio.clone() - 1.0)? - log_ratio)?.mean_all()?)?;
                let clipped = scalar(
                    &(ratio - 1.0)?.abs()?.gt(self.cfg.clip_range)?.to_dtype(candle_core::DType::F32)?.mean_all()?,
                )?;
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
            }
        }
        Ok(stats)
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
            explained_variance: explained_variance(&ro.values, &ro.returns),
            std_mean: self.policy.std()?.iter().map(|s| *s as f64).sum::<f64>() / self.policy.act_dim as f64,
            fps: ro.rewards.len() as f64 / start.elapsed().as_secs_f64(),
            physics_warnings,
            reward_terms: self.episodes.term_means(self.env.spec().reward_terms),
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
        let (m, v) = self.optimizer.moments();
        let bits = |x: &[Vec<f32>]| x.iter().map(|v| v.iter().map(|f| f.to_bits()).collect()).collect();
        let (env_states, env_obs) = self.env.save_state();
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
        self.policy.load(&dir.join(CHECKPOINT_POLICY))?;
        let floats = |x: Vec<Vec<u32>>| x.into_iter().map(|v| v.into_iter().map(f32::from_bits).collect()).collect();
        self.optimizer
            .set_moments(floats(state.adam_m), floats(state.adam_v), state.adam_steps)
            .map_err(anyhow::Error::msg)?;
        self.env.load_state(&state.env_states, &state.env_obs)?;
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
}
