//! The PPO agent: a diagonal-Gaussian actor (mean network + state-independent log-std) and a
//! separate critic MLP, as Stable-Baselines3's `MlpPolicy` with `net_arch=dict(pi=[64,64],
//! vf=[64,64])`.

use crate::ppo::PpoConfig;
use candle_core::{Device, Result, Tensor, Var};
use methods::{ActorMean, Architecture, MethodParams, Mlp, ParamStore, Rng};
use std::path::Path;

/// Checkpoint names of non-trainable buffers get this prefix.
const BUFFER_PREFIX: &str = "buffer.";

pub struct Policy {
    pub actor: ActorMean,
    pub log_std: Var,
    pub critic: Mlp,
    pub params: ParamStore,
    pub obs_dim: usize,
    pub act_dim: usize,
}

/// ln(2π)/2, the Gaussian log-density constant.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;

impl Policy {
    /// Builds the networks, drawing every initial weight from `rng` (critic after actor, as
    /// the parameter order fixes the stream).
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        cfg: &PpoConfig,
        arch: Architecture,
        method: &MethodParams,
        rng: &mut Rng,
    ) -> Result<Self> {
        let mut params = ParamStore::new();
        let actor = ActorMean::new(&mut params, "actor", (obs_dim, act_dim), arch, method, rng)?;
        let log_std = params.add("log_std", vec![cfg.log_std_init as f32; act_dim], &[act_dim])?;
        let critic = Mlp::new(&mut params, "critic", (obs_dim, &cfg.value_hidden, 1), cfg.value_activation, 1.0, rng)?;
        Ok(Self { actor, log_std, critic, params, obs_dim, act_dim })
    }

    /// Observations as a `(B, obs_dim)` tensor.
    pub fn obs_tensor(&self, obs: &[f32]) -> Result<Tensor> {
        Tensor::from_slice(obs, (obs.len() / self.obs_dim, self.obs_dim), &Device::Cpu)
    }

    /// `V(s)` as `(B,)`.
    pub fn value(&self, obs: &Tensor) -> Result<Tensor> {
        self.critic.forward(obs)?.squeeze(1)
    }

    /// Sum over action dimensions of the Gaussian log-density, `(B,)`.
    pub fn log_prob(&self, mean: &Tensor, actions: &Tensor) -> Result<Tensor> {
        let log_std = self.log_std.as_tensor();
        let z = actions.sub(mean)?.broadcast_div(&log_std.exp()?)?;
        let per_dim = ((z.sqr()? * -0.5)?.broadcast_sub(log_std)? - HALF_LN_2PI)?;
        per_dim.sum(1)
    }

    /// Entropy of the diagonal Gaussian (the same for every state), a scalar tensor.
    pub fn entropy(&self) -> Result<Tensor> {
        (self.log_std.as_tensor() + (0.5 + HALF_LN_2PI))?.sum_all()
    }

    /// Current standard deviations, for sampling outside the graph.
    pub fn std(&self) -> Result<Vec<f32>> {
        self.log_std.as_tensor().exp()?.to_vec1()
    }

    /// Parameters and the actor's buffers, as safetensors.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut map = self.params.tensors();
        for (name, values) in self.actor.buffers() {
            let n = values.len();
            map.insert(format!("{BUFFER_PREFIX}{name}"), Tensor::from_vec(values, n, &Device::Cpu)?);
        }
        candle_core::safetensors::save(&map, path)
    }

    pub fn load(&self, path: &Path) -> Result<()> {
        let map = candle_core::safetensors::load(path, &Device::Cpu)?;
        self.params.load_map(&map)?;
        self.actor.set_buffers(&|name| map.get(&format!("{BUFFER_PREFIX}{name}")).and_then(|t| t.to_vec1().ok()))
    }
}
