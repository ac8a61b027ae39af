//! Local SN (Takase et al., arXiv:2012.13744, as used by the seed paper): the vanilla actor-mean
//! MLP with its OUTPUT layer spectrally normalised, W_sn = δ·W/σ(W) (docs/methods.md §6).
//!
//! σ is estimated as `torch.nn.utils.parametrizations.spectral_norm` does (docs/methods.md §6.1):
//! persistent vectors u (out) and v (in), 15 power iterations at construction, then one power
//! iteration without gradient per training forward, and σ = uᵀWv — **signed**, differentiable
//! w.r.t. W only. Rollout/eval forwards use the stored u, v and do not advance them (SB3 puts the
//! policy in eval mode for rollouts, §6.2).
//!
//! Why the warm-up and the sign matter: with random u, v and no iteration yet (the first
//! rollout of PPO runs before any training forward), uᵀWv is a random projection that can be
//! tiny or negative. Clamping it with max(σ, 1e-12) turned a negative estimate into 1e-12 and
//! W/σ into a 1e12-scaled layer. PyTorch divides by the signed uᵀWv (a negative estimate just
//! flips the layer's sign, its norm stays |σ_max/σ|) and the parametrization API converges u, v
//! before the first forward. After any power iteration uᵀWv = ‖Wv‖ ≥ 0 anyway.

use crate::mlp::Mlp;
use crate::{Activation, ParamStore, Rng, init};
use candle_core::{DType, Result, Tensor};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};

/// `normalize(x) = x / max(‖x‖, eps)` as PyTorch's `eps=1e-12` (docs/methods.md §6.1), and the σ guard:
/// only |σ| < 1e-12 is replaced, by ±1e-12 with σ's sign (+ for σ = 0).
const SN_EPS: f64 = 1e-12;

/// Local SN hyperparameters. Defaults: the seed paper's Gymnasium values (its hyperparameter
/// table: output layer only, δ = 1; docs/methods.md §6, §9) and PyTorch's `spectral_norm` defaults.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LocalSnConfig {
    /// Hidden sizes; as the vanilla actor, [64, 64] (the seed compares against the same MLP).
    pub hidden: Vec<usize>,
    /// Hidden activation; as the vanilla actor, tanh (SB3 PPO default).
    pub activation: Activation,
    /// Target spectral norm δ of the output layer: W_sn = δ·W/σ. Seed: 1 (docs/methods.md §6, §9).
    pub delta: f64,
    /// Power iterations per training forward. PyTorch `n_power_iterations` default: 1
    /// (docs/methods.md §6.1, §9).
    pub power_iterations: usize,
    /// Power iterations run once at construction. Default 15 = the current
    /// `torch.nn.utils.parametrizations.spectral_norm`, which runs 15 at registration, so the
    /// very first (rollout) forward already divides by ≈ σ_max(W). 0 = the old hook API
    /// `torch.nn.utils.spectral_norm` (no warm-up): until the first training forward, σ is the
    /// random projection uᵀWv of random unit u, v, which underestimates σ_max, possibly by a lot
    /// (docs/methods.md §6.1).
    pub warmup_iterations: usize,
    /// Also spectrally normalise the critic's output layer (SB3's `value_net`). The seed paper
    /// says only "the output layer"; Takase et al. normalise the policy. Off by default; a
    /// hypothesis for the paper's Local SN numbers (see results/gymnasium/NOTES.md).
    pub critic: bool,
    /// Orthogonal-init gain of the unnormalised output weight W. Default 0.01, SB3's gain for
    /// the action head. W/σ does not depend on W's scale, but Adam's steps (≈ lr per entry) do
    /// not shrink with it, so a small W turns W/σ further per step. A PyTorch build that
    /// registers SN before SB3's init keeps `nn.Linear`'s default init instead (σ ≈ 0.8 on
    /// Ant's 8×64 head); a hypothesis for the paper's Local SN numbers (results/gymnasium/NOTES.md).
    /// Left out of a config file at its default, so earlier runs' configs read back the same.
    #[serde(skip_serializing_if = "is_sb3_output_gain")]
    pub output_gain: f64,
}

/// SB3's orthogonal-init gain for the action head (`ActorCriticPolicy._build`).
const SB3_OUTPUT_GAIN: f64 = 0.01;

fn is_sb3_output_gain(gain: &f64) -> bool {
    *gain == SB3_OUTPUT_GAIN
}

impl Default for LocalSnConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            delta: 1.0,
            power_iterations: 1,
            warmup_iterations: 15,
            critic: false,
            output_gain: SB3_OUTPUT_GAIN,
        }
    }
}

/// The power-iteration vectors: u ∈ R^out, v ∈ R^in.
#[derive(Debug, Clone, PartialEq)]
struct PowerState {
    u: Vec<f32>,
    v: Vec<f32>,
}

/// A Local-SN actor mean. Parameters as [`Mlp`] (`{name}.{i}.*`, `{name}.out.*`, the latter being
/// the unnormalised W). Cloning gives another handle to the same network: weights (`Var`s) and
/// power-iteration state are shared, so a clone never drifts from the original.
#[derive(Clone)]
pub struct LocalSn {
    mlp: Mlp,
    delta: f64,
    power_iterations: usize,
    state: Arc<Mutex<PowerState>>,
}

fn normalize(x: &mut [f64]) {
    let n = x.iter().map(|v| v * v).sum::<f64>().sqrt().max(SN_EPS);
    x.iter_mut().for_each(|v| *v /= n);
}

/// `iterations` steps of v ← normalize(Wᵀu), u ← normalize(Wv) on a row-major (out, in) W,
/// in f64 on the host (W is tiny; this is the no-grad part).
fn power_iterate(w: &[f64], out: usize, inp: usize, state: &mut PowerState, iterations: usize) {
    let mut u: Vec<f64> = state.u.iter().map(|x| *x as f64).collect();
    let mut v: Vec<f64> = state.v.iter().map(|x| *x as f64).collect();
    for _ in 0..iterations {
        for (k, vk) in v.iter_mut().enumerate() {
            *vk = (0..out).map(|i| w[i * inp + k] * u[i]).sum();
        }
        normalize(&mut v);
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = (0..inp).map(|k| w[i * inp + k] * v[k]).sum();
        }
        normalize(&mut u);
    }
    state.u = u.into_iter().map(|x| x as f32).collect();
    state.v = v.into_iter().map(|x| x as f32).collect();
}

fn random_unit(n: usize, rng: &mut Rng) -> Vec<f32> {
    let mut x: Vec<f64> = init::standard_normal(n, rng).into_iter().map(|v| v as f64).collect();
    normalize(&mut x);
    x.into_iter().map(|v| v as f32).collect()
}

impl LocalSn {
    /// SB3 init (hidden orthogonal gain √2, output gain `cfg.output_gain`, 0.01 by default;
    /// zero biases), then u, v =
    /// normalize(N(0, I)) drawn from `rng` (PyTorch draws them at registration, §6.1).
    pub fn new(
        ps: &mut ParamStore,
        name: &str,
        in_dim: usize,
        out_dim: usize,
        cfg: &LocalSnConfig,
        rng: &mut Rng,
    ) -> Result<Self> {
        let mlp = Mlp::new(ps, name, (in_dim, &cfg.hidden, out_dim), cfg.activation, cfg.output_gain, rng)?;
        let out = mlp.output.out_dim();
        let inp = mlp.output.in_dim();
        let state = PowerState { u: random_unit(out, rng), v: random_unit(inp, rng) };
        let net =
            Self { mlp, delta: cfg.delta, power_iterations: cfg.power_iterations, state: Arc::new(Mutex::new(state)) };
        if cfg.warmup_iterations > 0 {
            net.iterate(cfg.warmup_iterations)?;
        }
        Ok(net)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, PowerState> {
        // The state is two plain vectors, always consistent between statements: a panic elsewhere
        // while holding the lock cannot leave it half-written, so poisoning is ignored.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn iterate(&self, iterations: usize) -> Result<()> {
        let w = self.mlp.output.weight.as_tensor();
        let (out, inp) = w.dims2()?;
        let w = w.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?;
        power_iterate(&w, out, inp, &mut self.lock(), iterations);
        Ok(())
    }

    /// σ = uᵀWv from the stored u, v (constants), differentiable w.r.t. W; (1, 1). Signed, as
    /// PyTorch: only |σ| < 1e-12 is replaced, by sign(σ)·1e-12 (+1e-12 for σ = 0).
    fn sigma(&self) -> Result<Tensor> {
        let w = self.mlp.output.weight.as_tensor();
        let (out, inp) = w.dims2()?;
        let (u, v) = {
            let s = self.lock();
            (s.u.clone(), s.v.clone())
        };
        let dev = w.device();
        let u = Tensor::from_vec(u, (1, out), dev)?.to_dtype(w.dtype())?;
        let v = Tensor::from_vec(v, (inp, 1), dev)?.to_dtype(w.dtype())?;
        let sigma = u.matmul(w)?.matmul(&v)?;
        let tiny = sigma.abs()?.lt(SN_EPS)?;
        // +eps where σ ≥ 0, −eps where σ < 0.
        let signed_eps = sigma.ge(0.0)?.to_dtype(sigma.dtype())?.affine(2.0 * SN_EPS, -SN_EPS)?;
        tiny.where_cond(&signed_eps, &sigma)
    }

    /// δ·W/σ with the stored u, v — the output weight a rollout forward uses.
    pub fn normalized_output_weight(&self) -> Result<Tensor> {
        self.mlp.output.weight.as_tensor().broadcast_div(&self.sigma()?)? * self.delta
    }

    /// The underlying MLP (its output weight unnormalised).
    pub(crate) fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The action mean, (B, out). A training forward first advances the power iteration.
    pub fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        if train && self.power_iterations > 0 {
            self.iterate(self.power_iterations)?;
        }
        let h = self.mlp.features(x)?;
        self.mlp.output.forward_with(&h, &self.normalized_output_weight()?)
    }

    /// Local SN has no extra loss term.
    pub fn aux_loss(&self, _x: &Tensor) -> Result<Option<Tensor>> {
        Ok(None)
    }

    /// `sn_sigma`: the current estimate uᵀWv of the unnormalised output layer's spectral norm
    /// (signed; negative only before the first power iteration).
    pub fn stats(&self, _x: &Tensor) -> Result<Vec<(&'static str, f64)>> {
        let s = self.sigma()?.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?[0];
        Ok(vec![("sn_sigma", s)])
    }

    /// (u, v), for checkpoints (PyTorch saves them as the buffers `weight_u`, `weight_v`).
    pub fn power_state(&self) -> (Vec<f32>, Vec<f32>) {
        let s = self.lock();
        (s.u.clone(), s.v.clone())
    }

    /// Restore (u, v) from a checkpoint; lengths must be (out, in) of the output layer.
    pub fn set_power_state(&self, u: Vec<f32>, v: Vec<f32>) -> Result<()> {
        let (out, inp) = (self.mlp.output.out_dim(), self.mlp.output.in_dim());
        if u.len() != out || v.len() != inp {
            return Err(candle_core::Error::Msg(format!(
                "spectral-norm state has |u| = {}, |v| = {}; the output layer is {out}×{inp}",
                u.len(),
                v.len()
            )));
        }
        *self.lock() = PowerState { u, v };
        Ok(())
    }
}

/// Local SN as an actor mean (or critic): its power-iteration vectors are checkpointed, and
/// export folds δ·W/σ into the output layer.
impl crate::actor::ActorNet for LocalSn {
    fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        LocalSn::forward(self, x, train)
    }

    fn stats(&self, x: &Tensor) -> Result<Vec<(String, f64)>> {
        Ok(LocalSn::stats(self, x)?.into_iter().map(|(n, v)| (n.to_string(), v)).collect())
    }

    fn buffers(&self) -> Vec<(&'static str, Vec<f32>)> {
        let (u, v) = self.power_state();
        vec![("sn_u", u), ("sn_v", v)]
    }

    fn set_buffers(&self, get: &dyn Fn(&str) -> Option<Vec<f32>>) -> Result<()> {
        let missing = |n: &str| candle_core::Error::Msg(format!("checkpoint lacks the Local SN buffer '{n}'"));
        self.set_power_state(get("sn_u").ok_or_else(|| missing("sn_u"))?, get("sn_v").ok_or_else(|| missing("sn_v"))?)
    }

    fn frozen(&self) -> Result<crate::frozen::FrozenActor> {
        let mlp = self.mlp();
        let mut frozen = crate::frozen::FrozenMlp::of(&mlp.hidden, mlp.activation, &mlp.output)?;
        frozen.output = crate::frozen::Dense::of(&mlp.output, Some(&self.normalized_output_weight()?))?;
        Ok(crate::frozen::FrozenActor::Mlp(frozen))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use nalgebra::DMatrix;
    use rand::SeedableRng;

    const IN: usize = 6;
    const OUT: usize = 3;
    const LR: f64 = 1e-3;

    fn build(seed: u64, cfg: &LocalSnConfig) -> (LocalSn, ParamStore, Rng) {
        let mut rng = Rng::seed_from_u64(seed);
        let mut ps = ParamStore::new();
        let net = LocalSn::new(&mut ps, "pi", IN, OUT, cfg, &mut rng).unwrap();
        (net, ps, rng)
    }

    fn flat(t: &Tensor) -> Vec<f64> {
        t.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap()
    }

    fn largest_singular_value(w: &Tensor) -> f64 {
        let (r, c) = w.dims2().unwrap();
        DMatrix::from_row_slice(r, c, &flat(w)).singular_values().max()
    }

    fn batch(rng: &mut Rng, b: usize) -> Tensor {
        Tensor::from_vec(init::standard_normal(b * IN, rng), (b, IN), &Device::Cpu).unwrap()
    }

    #[test]
    fn output_gain_sets_the_unnormalised_weights_scale_and_is_left_out_of_configs_at_its_default() {
        let (sb3, _, _) = build(7, &LocalSnConfig::default());
        let (torch, _, _) = build(7, &LocalSnConfig { output_gain: 1.0, ..LocalSnConfig::default() });
        let sigma = |n: &LocalSn| largest_singular_value(n.mlp.output.weight.as_tensor());
        assert!((sigma(&sb3) - 0.01).abs() < 1e-6 && (sigma(&torch) - 1.0).abs() < 1e-4);
        // The same direction: W/σ, and so every action, is the same at the start.
        let close = |a: &Tensor, b: &Tensor| flat(a).iter().zip(flat(b)).all(|(x, y)| (x - y).abs() < 1e-4);
        assert!(close(&sb3.normalized_output_weight().unwrap(), &torch.normalized_output_weight().unwrap()));
        let text = |c: &LocalSnConfig| toml::to_string(c).unwrap();
        assert!(!text(&LocalSnConfig::default()).contains("output_gain"), "earlier configs would read back changed");
        let gain1 = LocalSnConfig { output_gain: 1.0, ..LocalSnConfig::default() };
        assert!(text(&gain1).contains("output_gain = 1.0"));
        assert_eq!(toml::from_str::<LocalSnConfig>(&text(&gain1)).unwrap(), gain1);
    }

    #[test]
    fn training_keeps_output_spectral_norm_at_delta_and_rollouts_leave_u_v_alone() {
        let (net, ps, mut rng) = build(7, &LocalSnConfig::default());
        // Plain SGD, so the test does not depend on the optimiser's API.
        let sgd = |grads: &candle_core::backprop::GradStore| {
            for v in ps.vars() {
                if let Some(g) = grads.get(&v) {
                    v.set(&(v.as_tensor() - (g * LR).unwrap()).unwrap()).unwrap();
                }
            }
        };
        // A target far outside what a norm-1 output layer can reach, so W keeps moving.
        let target = Tensor::from_vec(vec![5f32, -3.0, 2.0], (1, OUT), &Device::Cpu).unwrap();
        let mut sigmas = vec![largest_singular_value(net.mlp.output.weight.as_tensor())];
        for _ in 0..50 {
            let x = batch(&mut rng, 32);
            let a = net.forward(&x, true).unwrap();
            let loss = a.broadcast_sub(&target).unwrap().sqr().unwrap().mean_all().unwrap();
            sgd(&loss.backward().unwrap());
            sigmas.push(largest_singular_value(net.mlp.output.weight.as_tensor()));
        }
        // W itself has moved well away from its 0.01-gain init (σ_max = 0.01): the normalisation
        // is doing work.
        assert!(sigmas.last().unwrap() / sigmas[0] > 2.0, "W's spectral norm barely moved: {sigmas:?}");
        // The weight the next training forward uses (after its power iteration) has norm δ = 1.
        let x = batch(&mut rng, 4);
        net.forward(&x, true).unwrap();
        let s = largest_singular_value(&net.normalized_output_weight().unwrap());
        assert!((1.0 - 1e-6..=1.0 + 1e-3).contains(&s), "σ_max(W_sn) = {s}");
        // sn_sigma is the estimate of σ_max(W).
        let est = net.stats(&x).unwrap()[0].1;
        let truth = largest_singular_value(net.mlp.output.weight.as_tensor());
        assert!((est - truth).abs() <= 1e-3 * truth, "estimate {est} vs {truth}");

        // Rollout forwards (and stats) do not touch u, v; a training forward does.
        let before = net.power_state();
        let a1 = net.forward(&x, false).unwrap();
        let a2 = net.forward(&batch(&mut rng, 8), false).unwrap();
        net.stats(&x).unwrap();
        assert_eq!(net.power_state(), before);
        assert_eq!(a1.dims(), &[4, OUT]);
        assert_eq!(a2.dims(), &[8, OUT]);
        // Move W, then train-forward: the iteration follows W.
        let w = net.mlp.output.weight.as_tensor();
        let (o, i) = w.dims2().unwrap();
        let noise = Tensor::from_vec(init::standard_normal(o * i, &mut rng), (o, i), &Device::Cpu).unwrap();
        net.mlp.output.weight.set(&(w + (noise * 0.5).unwrap()).unwrap()).unwrap();
        net.forward(&x, true).unwrap();
        assert_ne!(net.power_state(), before);
    }

    #[test]
    fn without_training_forwards_the_estimate_is_stale() {
        // Guards the test above from passing trivially: a random u, v underestimate σ, so
        // W/σ has norm well above 1 until the iteration runs.
        let (net, _, _) = build(7, &LocalSnConfig { warmup_iterations: 0, ..Default::default() });
        let w = net.mlp.output.weight.as_tensor();
        let (u, v) = net.power_state();
        let u_norm = u.iter().map(|x| (x * x) as f64).sum::<f64>().sqrt();
        let v_norm = v.iter().map(|x| (x * x) as f64).sum::<f64>().sqrt();
        assert!((u_norm - 1.0).abs() < 1e-6 && (v_norm - 1.0).abs() < 1e-6);
        // Make the output layer's spectrum uneven so a random direction misses the top one.
        let scaled =
            w.broadcast_mul(&Tensor::from_vec(vec![1f32, 0.1, 0.01], (OUT, 1), &Device::Cpu).unwrap()).unwrap();
        net.mlp.output.weight.set(&scaled).unwrap();
        let stale = largest_singular_value(&net.normalized_output_weight().unwrap());
        assert!(stale > 1.01, "stale σ_max(W_sn) = {stale}");
        // A warm-up converges it.
        net.iterate(30).unwrap();
        let s = largest_singular_value(&net.normalized_output_weight().unwrap());
        assert!((s - 1.0).abs() < 1e-4, "after warm-up σ_max(W_sn) = {s}");
    }

    #[test]
    fn gradient_through_sigma_matches_finite_differences() {
        // f64 copy so central differences are exact enough; u, v fixed (rollout forward).
        let (net, _, mut rng) =
            build(3, &LocalSnConfig { hidden: vec![5], warmup_iterations: 2, ..Default::default() });
        let f64_var = |v: &Var| Var::from_tensor(&v.as_tensor().to_dtype(DType::F64).unwrap()).unwrap();
        let mut mlp = net.mlp.clone();
        for l in mlp.hidden.iter_mut().chain([&mut mlp.output]) {
            l.weight = f64_var(&l.weight);
            l.bias = f64_var(&l.bias);
        }
        let net = LocalSn { mlp, ..net };
        let x = batch(&mut rng, 4).to_dtype(DType::F64).unwrap();
        let loss = |n: &LocalSn| n.forward(&x, false).unwrap().sin().unwrap().sum_all().unwrap();
        let w = net.mlp.output.weight.clone();
        let g = flat(loss(&net).backward().unwrap().get(&w).unwrap());
        let base = flat(w.as_tensor());
        let h = 1e-6;
        for i in 0..base.len() {
            let mut p = base.clone();
            p[i] += h;
            w.set(&Tensor::from_vec(p.clone(), (OUT, 5), &Device::Cpu).unwrap()).unwrap();
            let lp = loss(&net).to_scalar::<f64>().unwrap();
            p[i] -= 2.0 * h;
            w.set(&Tensor::from_vec(p, (OUT, 5), &Device::Cpu).unwrap()).unwrap();
            let lm = loss(&net).to_scalar::<f64>().unwrap();
            w.set(&Tensor::from_vec(base.clone(), (OUT, 5), &Device::Cpu).unwrap()).unwrap();
            let fd = (lp - lm) / (2.0 * h);
            assert!((g[i] - fd).abs() < 1e-6 * fd.abs().max(1.0), "dW[{i}]: autodiff {} vs fd {fd}", g[i]);
        }
    }

    #[test]
    fn power_state_round_trips_and_checks_lengths() {
        let (net, _, _) = build(1, &LocalSnConfig::default());
        let inp = net.mlp.output.in_dim();
        assert_eq!(inp, 64, "v lives in the output layer's input space (the last hidden width)");
        let (u, v) = (vec![1.0, 0.0, 0.0], vec![0.5; inp]);
        net.set_power_state(u.clone(), v.clone()).unwrap();
        assert_eq!(net.power_state(), (u, v));
        assert!(net.set_power_state(vec![1.0], vec![0.0; inp]).is_err());
        assert!(net.set_power_state(vec![0.0; OUT], vec![0.0; IN]).is_err());
    }

    #[test]
    fn is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<LocalSn>();
    }

    #[test]
    fn output_spectral_norm_is_one_straight_after_construction() {
        // Default config (15 warm-up iterations), before any training forward: the first
        // rollout already uses a unit-norm output layer. Also the Pendulum shape (3 → 1).
        for (inp, out) in [(IN, OUT), (3, 1)] {
            for seed in 0..5 {
                let mut rng = Rng::seed_from_u64(seed);
                let mut ps = ParamStore::new();
                let net = LocalSn::new(&mut ps, "pi", inp, out, &LocalSnConfig::default(), &mut rng).unwrap();
                let s = largest_singular_value(&net.normalized_output_weight().unwrap());
                assert!((s - 1.0).abs() < 1e-3, "{inp}→{out} seed {seed}: σ_max(W_sn) = {s}");
            }
        }
    }

    #[test]
    fn a_negative_estimate_keeps_its_magnitude_and_does_not_blow_up() {
        let (net, _, mut rng) = build(5, &LocalSnConfig::default());
        let truth = largest_singular_value(net.mlp.output.weight.as_tensor());
        // Converged u, v, then u → −u: uᵀWv = −σ_max, what a random start can give.
        let (u, v) = net.power_state();
        net.set_power_state(u.iter().map(|x| -x).collect(), v).unwrap();
        let x = batch(&mut rng, 16);
        let est = net.stats(&x).unwrap()[0].1;
        assert!(est < 0.0 && (est.abs() - truth).abs() < 1e-3 * truth, "σ estimate {est}, σ_max {truth}");
        // W/σ = −W/σ_max: norm 1, and the rollout output is bounded by ‖h‖ ≤ √64 (tanh features,
        // zero bias). Clamping σ at +1e-12 instead gives a 1e12-scaled output layer.
        let s = largest_singular_value(&net.normalized_output_weight().unwrap());
        assert!((s - 1.0).abs() < 1e-3, "σ_max(W_sn) = {s}");
        let a = flat(&net.forward(&x, false).unwrap());
        assert!(a.iter().all(|v| v.is_finite() && v.abs() <= 8.0 + 1e-3), "{a:?}");
        // The next training forward's power iteration makes the estimate positive again.
        net.forward(&x, true).unwrap();
        let est = net.stats(&x).unwrap()[0].1;
        assert!((est - truth).abs() < 1e-3 * truth, "after one iteration σ = {est}, σ_max {truth}");
    }
}
