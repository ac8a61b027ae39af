//! The PPO agent: a diagonal-Gaussian actor (mean network + state-independent log-std) and a
//! separate critic MLP, as Stable-Baselines3's `MlpPolicy` with `net_arch=dict(pi=[64,64],
//! vf=[64,64])`.

use crate::obs_norm::ObsNorm;
use crate::ppo_config::PpoConfig;
use candle_core::{DType, Device, Result, Tensor, Var};
use methods::{ActorMean, Architecture, MethodParams, Mlp, ParamStore, Rng};
use std::path::Path;

/// Checkpoint names of non-trainable buffers get this prefix.
const BUFFER_PREFIX: &str = "buffer.";
/// ... and the critic's buffers this one after it.
const CRITIC_PREFIX: &str = "critic.";
/// ... and the observation normaliser's statistics (f64) this one.
const OBS_NORM_PREFIX: &str = "obs_norm.";
/// ... and the privileged critic observation's normaliser this one.
const CRITIC_OBS_NORM_PREFIX: &str = "critic_obs_norm.";

pub struct Policy {
    pub actor: ActorMean,
    pub log_std: Var,
    /// The value network: a plain MLP, or (with `params.local_sn.critic`) one whose output layer
    /// is spectrally normalised; the boxed actor-mean network serves both, as they share their forms.
    pub critic: ActorMean,
    pub params: ParamStore,
    /// With `ppo.obs_norm`: the running normaliser in front of actor and critic. Training
    /// updates it while collecting a rollout; everything else only applies it
    /// ([`Policy::normalize_obs`], [`Policy::act_mean`]).
    pub obs_norm: Option<ObsNorm>,
    /// With a privileged critic observation (`Task::critic_observation`): its size, and its own
    /// normaliser under `ppo.obs_norm`. `None` = the critic sees the policy's observation.
    pub critic_obs_dim: Option<usize>,
    pub critic_obs_norm: Option<ObsNorm>,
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
        Self::asymmetric(obs_dim, None, act_dim, cfg, arch, method, rng)
    }

    /// [`Policy::new`] with a critic on a privileged observation of `critic_obs_dim` values
    /// (asymmetric actor-critic) when given.
    pub fn asymmetric(
        obs_dim: usize,
        critic_obs_dim: Option<usize>,
        act_dim: usize,
        cfg: &PpoConfig,
        arch: Architecture,
        method: &MethodParams,
        rng: &mut Rng,
    ) -> Result<Self> {
        let critic_in = critic_obs_dim.unwrap_or(obs_dim);
        let mut params = ParamStore::new();
        let actor = arch.build(&mut params, "actor", (obs_dim, act_dim), method, rng)?;
        let log_std = params.add("log_std", vec![cfg.log_std_init as f32; act_dim], &[act_dim])?;
        let critic = if arch == Architecture::LocalSn && method.local_sn.critic {
            let sn = methods::local_sn::LocalSnConfig {
                hidden: cfg.value_hidden.clone(),
                activation: cfg.value_activation,
                ..method.local_sn.clone()
            };
            ActorMean::of(methods::local_sn::LocalSn::new(&mut params, "critic", critic_in, 1, &sn, rng)?)
        } else {
            let mlp =
                Mlp::new(&mut params, "critic", (critic_in, &cfg.value_hidden, 1), cfg.value_activation, 1.0, rng)?;
            ActorMean::of(mlp)
        };
        let obs_norm = cfg.obs_norm.then(|| ObsNorm::new(obs_dim));
        let critic_obs_norm = critic_obs_dim.filter(|_| cfg.obs_norm).map(ObsNorm::new);
        Ok(Self { actor, log_std, critic, params, obs_norm, critic_obs_dim, critic_obs_norm, obs_dim, act_dim })
    }

    /// Raw observations as the networks see them: through the frozen normaliser when there is
    /// one, unchanged (borrowed) otherwise.
    pub fn normalize_obs<'a>(&self, obs: &'a [f32]) -> std::borrow::Cow<'a, [f32]> {
        match &self.obs_norm {
            Some(n) => std::borrow::Cow::Owned(n.normalize(obs)),
            None => std::borrow::Cow::Borrowed(obs),
        }
    }

    /// The deterministic action (the actor's mean) for raw observations, row-major `(B, act_dim)`;
    /// what evaluation and the viewers run.
    pub fn act_mean(&self, obs: &[f32]) -> Result<Vec<f32>> {
        let x = self.obs_tensor(&self.normalize_obs(obs))?;
        self.actor.forward(&x, false)?.flatten_all()?.to_vec1()
    }

    /// Privileged critic observations as the critic sees them (through their normaliser).
    pub fn normalize_critic_obs<'a>(&self, obs: &'a [f32]) -> std::borrow::Cow<'a, [f32]> {
        match &self.critic_obs_norm {
            Some(n) => std::borrow::Cow::Owned(n.normalize(obs)),
            None => std::borrow::Cow::Borrowed(obs),
        }
    }

    /// Critic inputs as a `(B, critic input)` tensor.
    pub fn critic_tensor(&self, obs: &[f32]) -> Result<Tensor> {
        let d = self.critic_obs_dim.unwrap_or(self.obs_dim);
        Tensor::from_slice(obs, (obs.len() / d, d), &Device::Cpu)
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
        for (prefix, norm) in [(OBS_NORM_PREFIX, &self.obs_norm), (CRITIC_OBS_NORM_PREFIX, &self.critic_obs_norm)] {
            for (name, values) in norm.iter().flat_map(|n| n.buffers()) {
                let n = values.len();
                map.insert(format!("{BUFFER_PREFIX}{prefix}{name}"), Tensor::from_vec(values, n, &Device::Cpu)?);
            }
        }
        candle_core::safetensors::save(&map, path)
    }

    /// Load [`Policy::save`]'s file into a policy of the same configuration. The normaliser's
    /// statistics must be there exactly when this policy has one.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let map = candle_core::safetensors::load(path, &Device::Cpu)?;
        self.params.load_map(&map)?;
        self.actor.set_buffers(&|name| map.get(&format!("{BUFFER_PREFIX}{name}")).and_then(|t| t.to_vec1().ok()))?;
        self.critic.set_buffers(&|name| {
            map.get(&format!("{BUFFER_PREFIX}{CRITIC_PREFIX}{name}")).and_then(|t| t.to_vec1().ok())
        })?;
        if let Some(norm) = &mut self.critic_obs_norm {
            let key = |name: &str| format!("{BUFFER_PREFIX}{CRITIC_OBS_NORM_PREFIX}{name}");
            norm.set_buffers(&|name| {
                map.get(&key(name)).filter(|t| t.dtype() == DType::F64).and_then(|t| t.to_vec1().ok())
            })
            .map_err(|e| candle_core::Error::Msg(format!("{e} (privileged critic observation)")))?;
        }
        let norm_key = |name: &str| format!("{BUFFER_PREFIX}{OBS_NORM_PREFIX}{name}");
        match &mut self.obs_norm {
            Some(norm) => norm
                .set_buffers(&|name| {
                    map.get(&norm_key(name)).filter(|t| t.dtype() == DType::F64).and_then(|t| t.to_vec1().ok())
                })
                .map_err(|e| candle_core::Error::Msg(format!("{e} (ppo.obs_norm = true)"))),
            None if map.contains_key(&norm_key("mean")) => Err(candle_core::Error::Msg(
                "the file holds observation-normaliser statistics but ppo.obs_norm = false".into(),
            )),
            None => Ok(()),
        }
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
        let Some(sn) = policy.critic.downcast_ref::<methods::local_sn::LocalSn>() else {
            panic!("the critic is not spectrally normalised")
        };
        // Straight after construction (15 warm-up iterations) the output layer has norm 1.
        let w = sn.normalized_output_weight().unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let norm = w.iter().map(|x| (x * x) as f64).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-3, "‖W_sn‖ = {norm}");
        // Without the option, and for other architectures, the critic stays a plain MLP.
        let plain =
            Policy::new(3, 1, &cfg, Architecture::LocalSn, &MethodParams::default(), &mut Rng::seed_from_u64(1));
        assert!(plain.unwrap().critic.downcast_ref::<Mlp>().is_some());
        // Save, then load into a differently seeded policy: the critic's u, v come back.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.safetensors");
        let x = policy.obs_tensor(&[0.5, -0.2, 3.0]).unwrap();
        policy.value(&x, true).unwrap(); // a training forward moves u, v
        policy.save(&path).unwrap();
        let mut other = Policy::new(3, 1, &cfg, Architecture::LocalSn, &method, &mut Rng::seed_from_u64(9)).unwrap();
        other.load(&path).unwrap();
        assert_eq!(other.critic.buffers(), policy.critic.buffers());
        let v = |p: &Policy| p.value(&x, false).unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(v(&other), v(&policy));
    }

    #[test]
    fn obs_norm_statistics_round_trip_bitwise_through_save_and_load() {
        let cfg = PpoConfig { obs_norm: true, ..PpoConfig::default() };
        let mut policy =
            Policy::new(3, 2, &cfg, Architecture::Mlp, &MethodParams::default(), &mut Rng::seed_from_u64(1)).unwrap();
        let raw = [0.5f32, -0.2, 3.0, 1.5, 7.0, -3.3, 0.1, 0.2, 0.3];
        policy.obs_norm.as_mut().unwrap().update(&raw);
        policy.obs_norm.as_mut().unwrap().update(&raw[..3]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.safetensors");
        policy.save(&path).unwrap();
        let mut other =
            Policy::new(3, 2, &cfg, Architecture::Mlp, &MethodParams::default(), &mut Rng::seed_from_u64(9)).unwrap();
        assert_ne!(other.obs_norm, policy.obs_norm);
        other.load(&path).unwrap();
        let (a, b) = (policy.obs_norm.as_ref().unwrap(), other.obs_norm.as_ref().unwrap());
        assert_eq!(a.count, b.count);
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!((bits(&a.mean), bits(&a.var)), (bits(&b.mean), bits(&b.var)));
        // The action goes through the normaliser: same as the actor on normalised inputs.
        let x = policy.obs_tensor(&a.normalize(&raw)).unwrap();
        let direct: Vec<f32> = policy.actor.forward(&x, false).unwrap().flatten_all().unwrap().to_vec1().unwrap();
        assert_eq!(other.act_mean(&raw).unwrap(), direct);
        assert_ne!(other.act_mean(&raw).unwrap(), {
            let x = policy.obs_tensor(&raw).unwrap();
            policy.actor.forward(&x, false).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap()
        });
        // A policy configured without the normaliser refuses the file, and vice versa.
        let mut plain = Policy::new(
            3,
            2,
            &PpoConfig::default(),
            Architecture::Mlp,
            &MethodParams::default(),
            &mut Rng::seed_from_u64(1),
        )
        .unwrap();
        assert!(plain.load(&path).unwrap_err().to_string().contains("obs_norm = false"));
        plain.save(&path).unwrap();
        assert!(other.load(&path).unwrap_err().to_string().contains("missing"));
    }
}
