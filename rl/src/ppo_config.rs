//! PPO's hyperparameters in one serde struct, each with its source: SB3's defaults, and
//! rsl_rl's for the robotics families ([`PpoConfig::robotics`]). Apart from the loop in
//! `ppo.rs` so that what only reads the settings (the policy, the config) does not depend on
//! the trainer.

use anyhow::{Result, bail};
use methods::Activation;
use serde::{Deserialize, Serialize};

/// PPO hyperparameters. Defaults are Stable-Baselines3 2.x `PPO` / `ActorCriticPolicy`
/// defaults (stable_baselines3/ppo/ppo.py, common/policies.py), which the paper used for the
/// Gymnasium tasks; [`PpoConfig::robotics`] is rsl_rl's PPO as legged_gym configures it, which
/// the robotics families default to (see `config.rs`). Every option added for rsl_rl defaults
/// to SB3's behaviour, so `PpoConfig::default()` trains exactly as before.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Parallel environments (SB3 `make_vec_env` default: 1).
    pub n_envs: usize,
    /// Steps per environment per rollout (SB3 `n_steps=2048`).
    pub n_steps: usize,
    /// Minibatch size (SB3 `batch_size=64`). Ignored when `num_minibatches` is set.
    pub batch_size: usize,
    /// Split each epoch into this many equal minibatches of `n_envs·n_steps / num_minibatches`
    /// samples, dropping the remainder (rsl_rl `num_mini_batches`, legged_gym 4), so the
    /// minibatch size follows `n_envs`. Unset (default): minibatches of `batch_size` (SB3).
    pub num_minibatches: Option<usize>,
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
    /// Adam learning rate (SB3 `learning_rate=3e-4`); the initial one under `adaptive_kl`.
    pub learning_rate: f64,
    /// `constant` (SB3) or `adaptive_kl` (rsl_rl `schedule="adaptive"`, see [`adapt_learning_rate`]).
    pub lr_schedule: LrSchedule,
    /// Target KL of `adaptive_kl` (rsl_rl / legged_gym `desired_kl=0.01`).
    pub desired_kl: f64,
    /// Clip the value loss around the rollout's values with `clip_range` (rsl_rl
    /// `use_clipped_value_loss`); see [`value_loss`]. SB3's `clip_range_vf=None` is off.
    pub clip_value_loss: bool,
    /// Adam epsilon (SB3 `ActorCriticPolicy` sets 1e-5 for Adam).
    pub adam_eps: f64,
    /// Normalise advantages (SB3 `normalize_advantage=True`), over `advantage_norm`.
    pub normalize_advantage: bool,
    /// Over what `normalize_advantage` normalises: each `minibatch` (SB3; rsl_rl
    /// `normalize_advantage_per_mini_batch=True`) or the whole rollout once, the `batch`
    /// (rsl_rl's default, in `compute_returns`). Both use the unbiased std + 1e-8.
    pub advantage_norm: AdvantageNorm,
    /// A running observation normaliser in front of actor and critic (rsl_rl
    /// `EmpiricalNormalization`, legged_gym `empirical_normalization`; [`crate::obs_norm`]).
    /// Its statistics are updated from every rollout step's observations before the policy
    /// acts, and the rollout stores the normalised observations (as rsl_rl's runner does), so
    /// the update sees frozen statistics — and CAPS's σ and L2C2's ε then act in normalised
    /// units, not the task's. Evaluation applies the saved statistics without updating them.
    pub obs_norm: bool,
    /// Threads of the update (the learner), a pool of its own: its large matrix products and
    /// element-wise passes are cut into fixed blocks that the threads share
    /// (`methods::dense::with_matrix_threads`); the rollout keeps the env pool. The blocks do
    /// not depend on this count, so neither do the numbers
    /// (`ppo::tests::learner_threads_change_no_bit`). 1 (default) suits the 64-wide Gymnasium
    /// nets, whose products are too small to cut.
    pub learner_threads: usize,
    /// Critic hidden layers (SB3 MlpPolicy `net_arch` vf=[64, 64]). The actor's shape belongs
    /// to its architecture (`params.mlp`, `params.lipsnet`, ...).
    pub value_hidden: Vec<usize>,
    /// Critic hidden activation (SB3 `activation_fn=nn.Tanh`).
    pub value_activation: Activation,
    /// Initial log standard deviation (SB3 `log_std_init=0.0`).
    pub log_std_init: f64,
    /// Rewards are multiplied by this before the returns and advantages (rl_games
    /// `reward_shaper.scale_value`; SB3 and rsl_rl have none: 1). The logged returns are the
    /// task's own.
    pub reward_scale: f64,
    /// Weight of rl_games' action-bounds loss (`bounds_loss_coef`; 1e-4 in IsaacGymEnvs'
    /// `ShadowHandPPO.yaml`, the paper's PPO for its IsaacGym tasks; SB3 and rsl_rl have none:
    /// 0). See [`bounds_loss`]: it penalises the actor mean beyond 1.1× the action bounds,
    /// where the environment's clip leaves the surrogate no gradient to pull it back.
    pub bounds_loss_coef: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            n_envs: 1,
            n_steps: 2048,
            batch_size: 64,
            num_minibatches: None,
            n_epochs: 10,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            ent_coef: 0.0,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            learning_rate: 3e-4,
            lr_schedule: LrSchedule::Constant,
            desired_kl: 0.01,
            clip_value_loss: false,
            adam_eps: 1e-5,
            normalize_advantage: true,
            advantage_norm: AdvantageNorm::Minibatch,
            obs_norm: false,
            learner_threads: 1,
            value_hidden: vec![64, 64],
            value_activation: Activation::Tanh,
            log_std_init: 0.0,
            reward_scale: 1.0,
            bounds_loss_coef: 0.0,
        }
    }
}

/// How the learning rate moves during training.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LrSchedule {
    Constant,
    AdaptiveKl,
}

/// Where advantages are normalised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdvantageNorm {
    Minibatch,
    Batch,
}

impl PpoConfig {
    /// rsl_rl's PPO with legged_gym's `LeggedRobotCfgPPO` (and rsl_rl's `ActorCritic` init):
    /// the defaults of the robotics families. legged_gym runs 4096 envs on a GPU; 128 here is
    /// what our Go1 velocity runs walked with on 2 CPU cores (results/velocity), and enough
    /// for a rollout to keep two cores busy (`perf`) — raise `n_envs` where there are more.
    pub fn robotics() -> Self {
        Self {
            n_envs: 128,
            n_steps: 24,
            batch_size: 128 * 24 / 4,
            num_minibatches: Some(4),
            n_epochs: 5,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_range: 0.2,
            ent_coef: 0.01,
            vf_coef: 1.0,
            max_grad_norm: 1.0,
            learning_rate: 1e-3,
            lr_schedule: LrSchedule::AdaptiveKl,
            desired_kl: 0.01,
            clip_value_loss: true,
            adam_eps: 1e-5,
            normalize_advantage: true,
            advantage_norm: AdvantageNorm::Batch,
            obs_norm: true,
            learner_threads: 2,
            value_hidden: vec![512, 256, 128],
            value_activation: Activation::Elu,
            // rsl_rl init_noise_std = 1.0
            log_std_init: 0.0,
            reward_scale: 1.0,
            bounds_loss_coef: 0.0,
        }
    }

    /// Samples per minibatch and minibatches per epoch for a rollout of `n` samples.
    pub fn minibatches(&self, n: usize) -> (usize, usize) {
        match self.num_minibatches {
            Some(k) => (n / k, k),
            None => (self.batch_size, n.div_ceil(self.batch_size)),
        }
    }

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
        match self.num_minibatches {
            Some(0) => bail!("ppo.num_minibatches must be at least 1"),
            Some(k) if k > self.n_steps * self.n_envs => bail!(
                "ppo.num_minibatches ({k}) exceeds the rollout size n_steps*n_envs ({})",
                self.n_steps * self.n_envs
            ),
            Some(_) => {}
            None if self.batch_size > self.n_steps * self.n_envs => bail!(
                "ppo.batch_size ({}) exceeds the rollout size n_steps*n_envs ({})",
                self.batch_size,
                self.n_steps * self.n_envs
            ),
            None => {}
        }
        if self.learner_threads == 0 {
            bail!("ppo.learner_threads must be at least 1");
        }
        if self.lr_schedule == LrSchedule::AdaptiveKl && !(self.desired_kl > 0.0 && self.desired_kl.is_finite()) {
            bail!("ppo.desired_kl must be a positive number");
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
        if !(self.bounds_loss_coef >= 0.0 && self.bounds_loss_coef.is_finite()) {
            bail!("ppo.bounds_loss_coef must be a number ≥ 0 (0 turns it off)");
        }
        if self.value_hidden.contains(&0) {
            bail!("ppo.value_hidden sizes must be at least 1");
        }
        Ok(())
    }
}
