//! The PPO agent: a diagonal-Gaussian actor (mean network + state-independent log-std) and a
//! separate critic MLP, as Stable-Baselines3's `MlpPolicy` with `net_arch=dict(pi=[64,64],
//! vf=[64,64])`.

use crate::ppo::PpoConfig;
use candle_core::{Device, Result, Tensor, Var};
use methods::{ActorMean, Architecture, MethodParams, Mlp, ParamStore, Rng};
use std::path::Path;

/// Checkpoint names of non-trainable buffers get this prefix.
const BUFFER_PREFIX: &str = "buffer.";
/// ... and the critic's buffers this one after it.
const CRITIC_PREFIX: &str = "critic.";

pub struct Policy {
    pub actor: ActorMean,
    pub log_std: Var,
    /// The value network: a plain MLP, or (with `params.local_sn.critic`) one whose output layer
    /// is spectrally normalised; the actor-mean enum serves both, as they share their forms.
    pub critic: ActorMean,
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
        let critic = if arch == Architecture::LocalSn && method.local_sn.critic {
            let sn = methods::local_sn::LocalSnConfig {
                hidden: cfg.value_hidden.clone(),
                activation: cfg.value_activation,
                ..method.local_sn.clone()
            };
            ActorMean::LocalSn(methods::local_sn::LocalSn::new(&mut params, "critic", obs_dim, 1, &sn, rng)?)
        } else {
            let mlp = Mlp::new(&mut params, "critic", (obs_dim, &cfg.value_hidden, 1), cfg.value_activation, 1.0, rng)?;
            ActorMean::Mlp(mlp)
        };
        Ok(Self { actor, log_std, critic, params, obs_dim, act_dim })
    }

    /// Observations as a `(B, obs_dim)` tensor.
    pub fn obs_tensor(&self, obs: &[f32]) -> Result<Tensor> {
        Tensor::from_slice(obs, (obs.len() / self.obs_dim, self.obs_dim), &Device::Cpu)
    }

    /// `V(s)` as `(B,)`; `train` marks a forward of the PPO update (as for the actor).
    pub fn value(&self, obs: &Tensor, train: bool) -> Result<Tensor> {
        self.critic.forward(obs, train)?.squeeze(1)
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
        let critic = self.critic.buffers().into_iter().map(|(n, v)| (format!("{CRITIC_PREFIX}{n}"), v));
        for (name, values) in self.actor.buffers().into_iter().map(|(n, v)| (n.to_string(), v)).chain(critic) {
            let n = values.len();
            map.insert(format!("{BUFFER_PREFIX}{name}"), Tensor::from_vec(values, n, &Device::Cpu)?);
        }
        candle_core::safetensors::save(&map, path)
    }

    pub fn load(&self, path: &Path) -> Result<()> {
        let map = candle_core::safetensors::load(path, &Device::Cpu)?;
        self.params.load_map(&map)?;
        self.actor.set_buffers(&|name| map.get(&format!("{BUFFER_PREFIX}{name}")).and_then(|t| t.to_vec1().ok()))?;
        self.critic.set_buffers(&|name| {
            map.get(&format!("{BUFFER_PREFIX}{CRITIC_PREFIX}{name}")).and_then(|t| t.to_vec1().ok())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn local_sn_critic_is_normalised_and_its_buffers_round_trip() {
        let mut method = MethodParams::default();
        method.local_sn.critic = true;
        let cfg = PpoConfig::default();
        let policy = Policy::new(3, 1, &cfg, Architecture::LocalSn, &method, &mut Rng::seed_from_u64(1)).unwrap();
        let ActorMean::LocalSn(sn) = &policy.critic else { panic!("the critic is not spectrally normalised") };
        // Straight after construction (15 warm-up iterations) the output layer has norm 1.
        let w = sn.normalized_output_weight().unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let norm = w.iter().map(|x| (x * x) as f64).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-3, "‖W_sn‖ = {norm}");
        // Without the option, and for other architectures, the critic stays a plain MLP.
        let plain =
            Policy::new(3, 1, &cfg, Architecture::LocalSn, &MethodParams::default(), &mut Rng::seed_from_u64(1));
        assert!(matches!(plain.unwrap().critic, ActorMean::Mlp(_)));
        // Save, then load into a differently seeded policy: the critic's u, v come back.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.safetensors");
        let x = policy.obs_tensor(&[0.5, -0.2, 3.0]).unwrap();
        policy.value(&x, true).unwrap(); // a training forward moves u, v
        policy.save(&path).unwrap();
        let other = Policy::new(3, 1, &cfg, Architecture::LocalSn, &method, &mut Rng::seed_from_u64(9)).unwrap();
        other.load(&path).unwrap();
        assert_eq!(other.critic.buffers(), policy.critic.buffers());
        let v = |p: &Policy| p.value(&x, false).unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(v(&other), v(&policy));
    }
}
