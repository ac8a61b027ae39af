//! Liu-Lipschitz MLP (Liu, Williams, Jacobson, Fidler, Litany; SIGGRAPH 2022) as the actor mean
//! (docs/methods.md §5). Every layer i, output layer included, has a learnable scalar c_i and uses
//!
//!   Ŵ_i = W_i · min(1, softplus(c_i) / absrowsum_i)[:, None],   absrowsum_i = Σ_k |W_i[:, k]|,
//!
//! so ‖Ŵ_i‖_∞ ≤ softplus(c_i) and the network's ∞-norm Lipschitz bound is Π_i softplus(c_i)
//! (times the activations' constants, 1 for tanh/ReLU/ELU), which the aux loss λ·Π softplus(c_i)
//! pushes down. Biases are not normalised.
//!
//! Initial c_i ([`CInit`], `params.liu_lipschitz.c_init`, with the value
//! `params.liu_lipschitz.initial_lipschitz` = v where one is needed):
//! * `per_layer`: softplus(c_i) = v for every layer (the seed's "initial Lipschitz constant 10"
//!   read per layer). Under SB3's orthogonal init the row L1 sums of a [64, 64] tanh actor on a
//!   3-dim observation are ≈ 0.43 (3 → 64, gain √2), 9.1 (64 → 64, gain √2) and 0.065
//!   (64 → 1, gain 0.01): a bound of 10 clips no row, and α = 1e-6 barely moves c, so the
//!   network is Vanilla until a row sum grows past 10.
//! * `network`: the network bound Π_i softplus(c_i) = v, split evenly: softplus(c_i) = v^(1/L)
//!   for L layers (10^(1/3) ≈ 2.15 for three layers, which clips the 64 → 64 layer).
//! * `weights`: softplus(c_i) = max_r Σ_k |W_i[r, k]| of the initial weights, the reference's
//!   data-dependent init (jaxgptoolbox `lipschitz_mlp`, docs/methods.md §5): every layer starts with
//!   its bound tight on its largest row, so any growth of that row is clipped unless c_i grows
//!   with it. (The reference sets the *raw* c_i to that sum, so its bound is softplus(sum),
//!   looser by log(1 + e^−sum): 0.73 instead of 0.065 for the output layer. Here the bound
//!   itself equals the sum.) v is not used.

use crate::Rng;
use crate::activation::softplus;
use crate::mlp::{Linear, Mlp};
use crate::{Activation, ParamStore};
use candle_core::{DType, Result, Tensor, Var};
use serde::{Deserialize, Serialize};

/// Floor on absrowsum so an all-zero row gives scale 1 with a finite gradient instead of
/// softplus(c)/0 = inf, whose backward is 0·inf = NaN.
const ROWSUM_TINY: f64 = 1e-12;

/// Liu-Lipschitz hyperparameters. Defaults: the seed paper's Gymnasium values (its hyperparameter
/// table, collected in docs/methods.md §9) and the vanilla actor's shape.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LiuLipschitzConfig {
    /// Hidden sizes; as the vanilla actor, [64, 64].
    pub hidden: Vec<usize>,
    /// Hidden activation; as the vanilla actor, tanh (the official demo uses ReLU, docs/methods.md §5).
    pub activation: Activation,
    /// Weight α of the loss α·Π_i softplus(c_i). Seed Gymnasium and official demo: 1e-6
    /// (docs/methods.md §5, §9).
    pub lambda: f64,
    /// The seed's "initial Lipschitz constant" v: 10 (Gymnasium, ShadowHand, Motion Imitation,
    /// Handstand), 1 (Velocity), from the seed paper's hyperparameter table (docs/methods.md §9).
    /// How it sets c_i depends on [`LiuLipschitzConfig::c_init`]; `weights` ignores it. Values are softplus values: with `per_layer`, c_i = softplus⁻¹(10)
    /// ≈ 9.9999546 (the other reading, c_i = 10, differs by 4.5e-5).
    pub initial_lipschitz: f64,
    /// How the c_i start: `"per_layer"`, `"network"` or `"weights"` (see [`CInit`]), e.g.
    /// `--set params.liu_lipschitz.c_init='"weights"'`.
    pub c_init: CInit,
}

/// How the per-layer c_i are initialised (`params.liu_lipschitz.c_init`, a TOML string). The
/// value v is `params.liu_lipschitz.initial_lipschitz`.
///
/// Default `network`, chosen by measurement: Pendulum, 150k steps, α 1e-6, v 10, seeds 0–2, 100
/// evaluation episodes each, against Vanilla's −941±23 on the same seeds (paper: Liu-Lipschitz
/// −1056±111 with Sm 0.64× Vanilla's): `per_layer` −937±27 at 1.04× (it is Vanilla), `network`
/// −1136±19 at 0.34×, `weights` −1202±2 at 0.04× (a near-constant action). None reproduces
/// the paper's 0.64×; `network` is the closest in Sm and its return is within the paper's sd.
/// It is also a literal reading of the paper's "initial Lipschitz constant" (a property of the
/// network, not of a layer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CInit {
    /// softplus(c_i) = v for every layer: the network bound starts at v^L.
    PerLayer,
    /// Π_i softplus(c_i) = v, split evenly: softplus(c_i) = v^(1/L). The default.
    #[default]
    Network,
    /// softplus(c_i) = max row L1 sum of the initial W_i (the reference's init); v unused.
    Weights,
}

impl Default for LiuLipschitzConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            lambda: 1e-6,
            initial_lipschitz: 10.0,
            c_init: CInit::default(),
        }
    }
}

/// log(eʸ − 1), the c with softplus(c) = y (y > 0), without overflow for large y.
fn inverse_softplus(y: f64) -> f64 {
    y + (-(-y).exp()).ln_1p()
}

/// A Liu-Lipschitz actor mean. Parameters as [`Mlp`] (`{name}.{i}.*`, `{name}.out.*`), plus one
/// scalar per layer: `{name}.{i}.c` for the hidden layers and `{name}.out.c` for the output layer.
#[derive(Clone)]
pub struct LiuLipschitz {
    mlp: Mlp,
    /// c_i in layer order, the output layer last.
    cs: Vec<Var>,
    lambda: f64,
}

impl LiuLipschitz {
    /// SB3 init for W (orthogonal: hidden gain √2, output gain 0.01; zero biases), then the c_i
    /// as `cfg.c_init` says (module docs).
    pub fn new(
        ps: &mut ParamStore,
        name: &str,
        in_dim: usize,
        out_dim: usize,
        cfg: &LiuLipschitzConfig,
        rng: &mut Rng,
    ) -> Result<Self> {
        if cfg.initial_lipschitz <= 0.0 {
            return Err(candle_core::Error::Msg(format!(
                "liu_lipschitz.initial_lipschitz must be > 0 (it is a softplus value), got {}",
                cfg.initial_lipschitz
            )));
        }
        let mlp = Mlp::new(ps, name, (in_dim, &cfg.hidden, out_dim), cfg.activation, 0.01, rng)?;
        let n_layers = cfg.hidden.len() + 1;
        let mut bounds = Vec::with_capacity(n_layers);
        for layer in mlp.hidden.iter().chain(std::iter::once(&mlp.output)) {
            bounds.push(match cfg.c_init {
                CInit::PerLayer => cfg.initial_lipschitz,
                CInit::Network => cfg.initial_lipschitz.powf(1.0 / n_layers as f64),
                CInit::Weights => abs_row_sums(layer)?.into_iter().fold(0.0, f64::max).max(ROWSUM_TINY),
            });
        }
        let mut cs = Vec::with_capacity(n_layers);
        for (i, bound) in bounds.into_iter().enumerate() {
            let label = if i + 1 == n_layers { "out".to_string() } else { i.to_string() };
            cs.push(ps.add(format!("{name}.{label}.c"), vec![inverse_softplus(bound) as f32], &[1])?);
        }
        Ok(Self { mlp, cs, lambda: cfg.lambda })
    }

    /// Per layer (output last), the fraction of rows the normalisation scales down, i.e. with
    /// softplus(c_i)/absrowsum < 1.
    pub fn clip_fractions(&self) -> Result<Vec<f64>> {
        self.layers()
            .zip(&self.cs)
            .map(|(l, c)| {
                let bound = softplus(c.as_tensor())?.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?[0];
                let sums = abs_row_sums(l)?;
                Ok(sums.iter().filter(|s| bound / s.max(ROWSUM_TINY) < 1.0).count() as f64 / sums.len() as f64)
            })
            .collect()
    }

    fn layers(&self) -> impl Iterator<Item = &Linear> {
        self.mlp.hidden.iter().chain(std::iter::once(&self.mlp.output))
    }

    /// Ŵ = W · min(1, softplus(c)/absrowsum)[:, None].
    fn normalize(layer: &Linear, c: &Var) -> Result<Tensor> {
        let w = layer.weight.as_tensor();
        let rowsum = w.abs()?.sum_keepdim(1)?.maximum(ROWSUM_TINY)?; // (out, 1)
        let bound = softplus(c.as_tensor())?.reshape((1, 1))?;
        let scale = bound.broadcast_div(&rowsum)?.minimum(1.0)?;
        w.broadcast_mul(&scale)
    }

    /// The normalised weights Ŵ_i, in layer order (output last).
    pub fn normalized_weights(&self) -> Result<Vec<Tensor>> {
        self.layers().zip(&self.cs).map(|(l, c)| Self::normalize(l, c)).collect()
    }

    /// Π_i softplus(c_i), a scalar tensor.
    pub fn lipschitz_bound(&self) -> Result<Tensor> {
        let mut bound = softplus(self.cs[0].as_tensor())?;
        for c in &self.cs[1..] {
            bound = (bound * softplus(c.as_tensor())?)?;
        }
        bound.reshape(())
    }

    /// The underlying MLP (its output weight unnormalised).
    pub(crate) fn mlp(&self) -> &Mlp {
        &self.mlp
    }

    /// The action mean, (B, out). `train` changes nothing here.
    pub fn forward(&self, x: &Tensor, _train: bool) -> Result<Tensor> {
        let mut h = x.clone();
        for (layer, c) in self.mlp.hidden.iter().zip(&self.cs) {
            let weight = Self::normalize(layer, c)?;
            h = crate::dense::dense(&h, &weight, layer.bias.as_tensor(), Some(self.mlp.activation))?;
        }
        let out = &self.mlp.output;
        out.forward_with(&h, &Self::normalize(out, self.cs.last().expect("the output layer has a c"))?)
    }

    /// λ·Π_i softplus(c_i), a scalar (docs/methods.md §5).
    pub fn aux_loss(&self, _x: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some((self.lipschitz_bound()? * self.lambda)?))
    }

    /// `liu_lipschitz_bound`: Π_i softplus(c_i); `liu_clip_frac_{i}` (hidden layer i) and
    /// `liu_clip_frac_out`: the fraction of that layer's rows the bound scales down.
    pub fn stats(&self, _x: &Tensor) -> Result<Vec<(String, f64)>> {
        let mut out = vec![(
            "liu_lipschitz_bound".to_string(),
            self.lipschitz_bound()?.to_dtype(DType::F64)?.to_scalar::<f64>()?,
        )];
        let fracs = self.clip_fractions()?;
        let n = fracs.len();
        for (i, f) in fracs.into_iter().enumerate() {
            let label = if i + 1 == n { "out".to_string() } else { i.to_string() };
            out.push((format!("liu_clip_frac_{label}"), f));
        }
        Ok(out)
    }
}

/// Σ_k |W[r, k]| for every row r, in f64.
fn abs_row_sums(layer: &Linear) -> Result<Vec<f64>> {
    layer.weight.as_tensor().abs()?.sum(1)?.to_dtype(DType::F64)?.to_vec1::<f64>()
}

/// Liu-Lipschitz as an actor mean: λ·Π softplus(c) is its loss term, and export folds the
/// normalised weights in.
impl crate::actor::ActorNet for LiuLipschitz {
    fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        LiuLipschitz::forward(self, x, train)
    }

    fn aux_loss(&self, x: &Tensor) -> Result<Option<Tensor>> {
        LiuLipschitz::aux_loss(self, x)
    }

    fn aux_loss_name(&self) -> &'static str {
        "liu_lipschitz_loss"
    }

    fn stats(&self, x: &Tensor) -> Result<Vec<(String, f64)>> {
        LiuLipschitz::stats(self, x)
    }

    fn frozen(&self) -> Result<crate::frozen::FrozenActor> {
        use crate::frozen::{Dense, FrozenActor, FrozenMlp};
        let mlp = self.mlp();
        let weights = self.normalized_weights()?;
        let (out_w, hidden_w) = weights.split_last().expect("the output layer has a weight");
        Ok(FrozenActor::Mlp(FrozenMlp {
            hidden: mlp.hidden.iter().zip(hidden_w).map(|(l, w)| Dense::of(l, Some(w))).collect::<Result<_>>()?,
            activation: mlp.activation,
            output: Dense::of(&mlp.output, Some(out_w))?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::init;
    use candle_core::Device;
    use rand::SeedableRng;

    const IN: usize = 4;
    const OUT: usize = 2;

    fn build(seed: u64, hidden: Vec<usize>) -> (LiuLipschitz, ParamStore, Rng) {
        let mut rng = Rng::seed_from_u64(seed);
        let mut ps = ParamStore::new();
        let cfg = LiuLipschitzConfig { hidden, ..Default::default() };
        let net = LiuLipschitz::new(&mut ps, "pi", IN, OUT, &cfg, &mut rng).unwrap();
        (net, ps, rng)
    }

    fn flat(t: &Tensor) -> Vec<f64> {
        t.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap()
    }

    fn sp(c: f64) -> f64 {
        c.max(0.0) + (-c.abs()).exp().ln_1p()
    }

    /// Scale every W to N(0, scale²) entries so most rows exceed their bound.
    fn enlarge(net: &LiuLipschitz, scale: f64, rng: &mut Rng) {
        for l in net.layers() {
            let (o, i) = l.weight.dims2().unwrap();
            let w = Tensor::from_vec(init::standard_normal(o * i, rng), (o, i), &Device::Cpu).unwrap();
            l.weight.set(&(w * scale).unwrap()).unwrap();
        }
    }

    fn to_f64(net: &LiuLipschitz) -> LiuLipschitz {
        let v64 = |v: &Var| Var::from_tensor(&v.as_tensor().to_dtype(DType::F64).unwrap()).unwrap();
        let mut mlp = net.mlp.clone();
        for l in mlp.hidden.iter_mut().chain([&mut mlp.output]) {
            l.weight = v64(&l.weight);
            l.bias = v64(&l.bias);
        }
        LiuLipschitz { mlp, cs: net.cs.iter().map(v64).collect(), lambda: net.lambda }
    }

    #[test]
    fn per_layer_init_registers_c_per_layer_at_bound_ten() {
        let cfg = LiuLipschitzConfig::default();
        assert_eq!(
            (cfg.hidden.clone(), cfg.activation, cfg.lambda, cfg.initial_lipschitz),
            (vec![64, 64], Activation::Tanh, 1e-6, 10.0)
        );
        let mut rng = Rng::seed_from_u64(0);
        let mut ps = ParamStore::new();
        let cfg = LiuLipschitzConfig { c_init: CInit::PerLayer, ..cfg };
        let net = LiuLipschitz::new(&mut ps, "pi", IN, OUT, &cfg, &mut rng).unwrap();
        for name in ["pi.0.c", "pi.1.c", "pi.out.c"] {
            let c = ps.get(name).unwrap_or_else(|| panic!("{name} not registered"));
            assert_eq!(c.dims(), &[1]);
            let bound = flat(&softplus(c.as_tensor()).unwrap())[0];
            assert!((bound - 10.0).abs() < 1e-5, "{name}: softplus(c) = {bound}");
        }
        let stats = net.stats(&Tensor::zeros((1, IN), DType::F32, &Device::Cpu).unwrap()).unwrap();
        let names: Vec<&str> = stats.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["liu_lipschitz_bound", "liu_clip_frac_0", "liu_clip_frac_1", "liu_clip_frac_out"]);
        assert!((stats[0].1 - 1000.0).abs() < 1e-2, "{stats:?}");
        let aux = net.aux_loss(&Tensor::zeros((1, IN), DType::F32, &Device::Cpu).unwrap()).unwrap().unwrap();
        assert_eq!(aux.dims(), &[] as &[usize]);
        assert!((aux.to_scalar::<f32>().unwrap() as f64 - 1e-3).abs() < 1e-8);
        assert_eq!(
            net.forward(&Tensor::zeros((5, IN), DType::F32, &Device::Cpu).unwrap(), true).unwrap().dims(),
            &[5, OUT]
        );
    }

    /// The Pendulum-sized actor (3 → [64, 64] tanh → 1) under `c_init`.
    fn pendulum(c_init: CInit, seed: u64) -> (LiuLipschitz, ParamStore) {
        let mut rng = Rng::seed_from_u64(seed);
        let mut ps = ParamStore::new();
        let cfg = LiuLipschitzConfig { c_init, ..Default::default() };
        (LiuLipschitz::new(&mut ps, "pi", 3, 1, &cfg, &mut rng).unwrap(), ps)
    }

    fn bounds(net: &LiuLipschitz) -> Vec<f64> {
        net.cs.iter().map(|c| sp(flat(c.as_tensor())[0])).collect()
    }

    #[test]
    fn each_c_init_starts_where_it_says() {
        for seed in 0..3 {
            // per_layer(10): a bound of 10 on every layer clips nothing under SB3's init.
            let (net, _) = pendulum(CInit::PerLayer, seed);
            assert!(bounds(&net).iter().all(|b| (b - 10.0).abs() < 1e-5), "{:?}", bounds(&net));
            assert_eq!(net.clip_fractions().unwrap(), vec![0.0; 3], "per_layer(10) should clip no row");
            // network(10): 10^(1/3) per layer, product 10; the 64 → 64 layer (row sums ≈ 9) is clipped.
            let (net, _) = pendulum(CInit::Network, seed);
            let b = bounds(&net);
            assert!(b.iter().all(|b| (b - 10f64.powf(1.0 / 3.0)).abs() < 1e-5), "{b:?}");
            assert!((b.iter().product::<f64>() - 10.0).abs() < 1e-4);
            let f = net.clip_fractions().unwrap();
            assert!(f[1] > 0.9 && f[0] == 0.0 && f[2] == 0.0, "network(10) clip fractions {f:?}");
            // weights: each bound equals its layer's largest initial row sum, so it is tight.
            let (net, _) = pendulum(CInit::Weights, seed);
            for ((l, b), want_max) in net.layers().zip(bounds(&net)).zip([1.5, 12.0, 0.2]) {
                let sums = abs_row_sums(l).unwrap();
                let max = sums.iter().cloned().fold(0.0, f64::max);
                assert!((b - max).abs() < 1e-5 * max, "bound {b} vs max row sum {max}");
                assert!(max < want_max, "max row sum {max} larger than expected under SB3 init");
            }
        }
    }

    #[test]
    fn normalised_rows_respect_their_bound() {
        let (net, _, mut rng) = build(1, vec![16, 8]);
        enlarge(&net, 3.0, &mut rng);
        let (mut constrained, mut free) = (0, 0);
        for bounds in [[0.5, 1.0, 3.0], [10.0, 10.0, 10.0], [40.0, 0.2, 1.0]] {
            for (c, b) in net.cs.iter().zip(bounds) {
                c.set(&Tensor::new(&[inverse_softplus(b) as f32], &Device::Cpu).unwrap()).unwrap();
            }
            for ((layer, w_hat), c) in net.layers().zip(net.normalized_weights().unwrap()).zip(&net.cs) {
                let bound = sp(flat(c.as_tensor())[0]);
                let (o, i) = w_hat.dims2().unwrap();
                let (w, w_hat) = (flat(layer.weight.as_tensor()), flat(&w_hat));
                for r in 0..o {
                    let row = r * i..(r + 1) * i;
                    let raw: f64 = w[row.clone()].iter().map(|v| v.abs()).sum();
                    let got: f64 = w_hat[row.clone()].iter().map(|v| v.abs()).sum();
                    assert!(got <= bound + 1e-6 * bound.max(1.0), "row {r}: Σ|Ŵ| = {got} > softplus(c) = {bound}");
                    if raw > bound {
                        // Constrained rows sit on the bound, in W's direction.
                        constrained += 1;
                        assert!((got - bound).abs() < 1e-5 * bound, "row {r}: Σ|Ŵ| = {got}, bound {bound}");
                        for k in row {
                            assert!((w_hat[k] - w[k] * bound / raw).abs() < 1e-5 * w[k].abs().max(1e-3));
                        }
                    } else {
                        free += 1;
                        assert_eq!(&w_hat[row.clone()], &w[row], "an unconstrained row must be W itself");
                    }
                }
            }
        }
        // Both branches of the min were exercised.
        assert!(constrained > 0 && free > 0, "{constrained} constrained rows, {free} free rows");
    }

    #[test]
    fn aux_loss_gradient_matches_finite_differences() {
        let (net, _, _) = build(2, vec![8, 8]);
        let net = to_f64(&net);
        for (c, v) in net.cs.iter().zip([9.0, 0.3, -1.5]) {
            c.set(&Tensor::new(&[v], &Device::Cpu).unwrap()).unwrap();
        }
        let x = Tensor::zeros((1, IN), DType::F64, &Device::Cpu).unwrap();
        let aux = |n: &LiuLipschitz| n.aux_loss(&x).unwrap().unwrap().to_scalar::<f64>().unwrap();
        let grads = net.aux_loss(&x).unwrap().unwrap().backward().unwrap();
        let cs: Vec<f64> = net.cs.iter().map(|c| flat(c.as_tensor())[0]).collect();
        let prod: f64 = cs.iter().map(|c| sp(*c)).product();
        let h = 1e-5;
        for (i, c) in net.cs.iter().enumerate() {
            let g = flat(grads.get(c).unwrap())[0];
            c.set(&Tensor::new(&[cs[i] + h], &Device::Cpu).unwrap()).unwrap();
            let lp = aux(&net);
            c.set(&Tensor::new(&[cs[i] - h], &Device::Cpu).unwrap()).unwrap();
            let lm = aux(&net);
            c.set(&Tensor::new(&[cs[i]], &Device::Cpu).unwrap()).unwrap();
            let fd = (lp - lm) / (2.0 * h);
            assert!((g - fd).abs() < 1e-7 * fd.abs(), "c_{i}: autodiff {g} vs fd {fd}");
            // α·Π/softplus(c_i)·sigmoid(c_i) (docs/methods.md §5).
            let closed = 1e-6 * prod / sp(cs[i]) / (1.0 + (-cs[i]).exp());
            assert!((g - closed).abs() < 1e-9 * closed.abs(), "c_{i}: autodiff {g} vs closed form {closed}");
        }
    }

    #[test]
    fn task_gradients_through_the_normalisation_match_finite_differences() {
        let (net, _, mut rng) = build(4, vec![5]);
        enlarge(&net, 2.0, &mut rng);
        for (c, b) in net.cs.iter().zip([2.0, 1.5]) {
            c.set(&Tensor::new(&[inverse_softplus(b) as f32], &Device::Cpu).unwrap()).unwrap();
        }
        let net = to_f64(&net);
        let x = Tensor::from_vec(init::standard_normal(3 * IN, &mut rng), (3, IN), &Device::Cpu)
            .unwrap()
            .to_dtype(DType::F64)
            .unwrap();
        let loss = |n: &LiuLipschitz| n.forward(&x, true).unwrap().sin().unwrap().sum_all().unwrap();
        let grads = loss(&net).backward().unwrap();
        let mut vars: Vec<Var> = net.cs.clone();
        for l in net.layers() {
            vars.push(l.weight.clone());
        }
        let h = 1e-6;
        for (vi, v) in vars.iter().enumerate() {
            let g = flat(grads.get(v).unwrap());
            let base = flat(v.as_tensor());
            for i in 0..base.len() {
                let mut p = base.clone();
                p[i] += h;
                v.set(&Tensor::from_vec(p.clone(), v.shape(), &Device::Cpu).unwrap()).unwrap();
                let lp = loss(&net).to_scalar::<f64>().unwrap();
                p[i] -= 2.0 * h;
                v.set(&Tensor::from_vec(p, v.shape(), &Device::Cpu).unwrap()).unwrap();
                let lm = loss(&net).to_scalar::<f64>().unwrap();
                v.set(&Tensor::from_vec(base.clone(), v.shape(), &Device::Cpu).unwrap()).unwrap();
                let fd = (lp - lm) / (2.0 * h);
                assert!((g[i] - fd).abs() < 1e-6 * fd.abs().max(1.0), "var {vi}[{i}]: autodiff {} vs fd {fd}", g[i]);
            }
        }
    }

    #[test]
    fn zero_rows_have_finite_gradients() {
        let (net, _, _) = build(5, vec![6]);
        for l in net.layers() {
            l.weight.set(&l.weight.zeros_like().unwrap()).unwrap();
        }
        let x = Tensor::ones((2, IN), DType::F32, &Device::Cpu).unwrap();
        let grads = net.forward(&x, true).unwrap().sum_all().unwrap().backward().unwrap();
        for l in net.layers() {
            assert!(flat(grads.get(&l.weight).unwrap()).iter().all(|g| g.is_finite()));
        }
    }

    #[test]
    fn inverse_softplus_inverts() {
        for y in [1e-3, 0.5, 1.0, 10.0, 100.0] {
            assert!((sp(inverse_softplus(y)) - y).abs() < 1e-12 * y.max(1.0), "{y}");
        }
    }

    #[test]
    fn is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<LiuLipschitz>();
    }

    #[test]
    fn the_default_init_clips_rows_at_step_zero() {
        // The Pendulum-sized actor under the default config: a bound that clips nothing leaves
        // the method Vanilla (what per_layer(10) did).
        assert_eq!(LiuLipschitzConfig::default().c_init, CInit::Network);
        for seed in 0..3 {
            let (net, _) = pendulum(LiuLipschitzConfig::default().c_init, seed);
            let f = net.clip_fractions().unwrap();
            assert!(f.iter().any(|f| *f > 0.0), "seed {seed}: no row clipped at step 0: {f:?}");
            let stats = net.stats(&Tensor::zeros((1, 3), DType::F32, &Device::Cpu).unwrap()).unwrap();
            assert!((stats[0].1 - 10.0).abs() < 1e-3, "network bound {}", stats[0].1);
            assert_eq!(stats[2], ("liu_clip_frac_1".to_string(), f[1]));
        }
    }
}
