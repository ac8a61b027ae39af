//! LipsNet-L (Song et al., ICML 2023) as the actor mean: a(x) = K(x)·f(x) / (‖J_f(x)‖_F + ε).
//!
//! The reference (`xjsong99/LipsNet/lipsnet.py`) gets J_f from `vmap(jacrev(f))` and needs a
//! double backward. candle does one only with `CANDLE_GRAD_DO_NOT_DETACH=1`, unsupported upstream,
//! and without it the gradient can be silently missing (docs/rust-stack.md §2.1). Here J_f =
//! W_L·diag(φ'(z_{L−1}))·W_{L−1}⋯diag(φ'(z₁))·W₁ (docs/methods.md §4.6) is built analytically:
//! in training its norm comes from one op with a hand-derived backward ([`crate::jacobian`]),
//! and [`LipsNet::jacobian`] builds J itself from candle ops, differentiable through φ'(z), as the
//! op's reference. Both give the exact gradient of the reference's forward value.
//!
//! Differences from the reference, on purpose:
//! * the K regulariser λ·mean K² is returned by [`LipsNet::aux_loss`] for the PPO loss instead of
//!   being back-propagated inside `forward` (the zero_grad-ordering pitfall, docs/methods.md §4.3);
//! * no tanh squash of the output (`squash_action=False`, as every Gaussian-PPO port does, §4.5);
//! * K always ends with softplus (the reference constructor default `nn.Identity` is a bug, §4.4).
//!
//! Placement ([`LipsNetInput`], `params.lipsnet.input`). The output K·f/‖J_f‖ does not change when
//! f is scaled, so its size is set by the input: for a near-linear f, |f/‖J_f‖| is about the size
//! of the input's projection on J_f. On raw Pendulum observations (θdot ∈ [−8, 8]) LipsNet
//! starts with |μ| of 1–5, saturating the ±2 torque before learning anything. The paper calls
//! LipsNet a plug-and-play replacement of a feed-forward layer, and an SB3 policy keeps its
//! `mlp_extractor` (pi = [64, 64] tanh, orthogonal gain √2, zero bias) in front of `action_net`:
//! * `extractor`: that SB3 feature extractor feeds its latent h ∈ [−1, 1]^64 into LipsNet; f and
//!   K both take h and J_f = ∂f/∂h (the extractor is trained through a(h) as any layer).
//! * `obs`: f and K take the observation itself, J_f = ∂f/∂obs (LucienJi's robotics port).

use crate::activation::softplus;
use crate::frozen::{Dense, FrozenActor, FrozenMlp};
use crate::mlp::{Linear, apply_hidden, hidden_layers};
use crate::{Activation, ParamStore, Rng, init};
use candle_core::{Result, Tensor};
use serde::{Deserialize, Serialize};

/// Added under the square root of ‖J‖_F so that J = 0 (e.g. dead ReLUs, zero weights) has a finite
/// gradient; negligible next to any real Jacobian (docs/methods.md §4.6, "safe norm").
pub const NORM_TINY: f64 = 1e-12;

/// LipsNet-L hyperparameters. Defaults are the seed paper's Gymnasium values (its hyperparameter
/// table, collected in docs/methods.md §9).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LipsNetConfig {
    /// Hidden sizes of f. Seed Gymnasium: [64, 64] (docs/methods.md §4.5, §9).
    pub f_hidden: Vec<usize>,
    /// Hidden activation of f. Seed Gymnasium: ELU (docs/methods.md §4.5, §9); the reference code's
    /// default is ReLU.
    pub f_activation: Activation,
    /// Hidden sizes of the K network (its output is one unit). Seed Gymnasium: [32] (docs/methods.md §9).
    pub k_hidden: Vec<usize>,
    /// Hidden activation of K. Seed and reference: Tanh (docs/methods.md §4.1, §9).
    pub k_activation: Activation,
    /// Added to the bias of K's last Linear, before the softplus, as the reference does
    /// (`self.k[-2].bias.data += k_init`). Seed Gymnasium: 1 (docs/methods.md §4.4, §9), so
    /// K ≈ softplus(1) ≈ 1.31 at init, not 1.
    pub k_init: f64,
    /// Weight λ of the K regulariser λ·mean_b K(x_b)². Seed Gymnasium: 0.1 (docs/methods.md §4.3, §9).
    pub lambda: f64,
    /// ε in the denominator ‖J‖_F + ε. Seed and reference: 1e-4 (docs/methods.md §4.1, §9).
    pub eps: f64,
    /// What f and K see: the observation, or an SB3-style feature extractor's latent (module
    /// docs).
    pub input: LipsNetInput,
    /// Hidden sizes of the feature extractor (`input = "extractor"` only). SB3 pi = [64, 64].
    pub extractor_hidden: Vec<usize>,
    /// Activation of the feature extractor. SB3 PPO default: tanh.
    pub extractor_activation: Activation,
}

/// Where LipsNet sits in the actor (`params.lipsnet.input`, a TOML string).
///
/// Default `extractor`, chosen by measurement: Pendulum, 150k steps, the paper's Gymnasium
/// LipsNet values, CAPS `half_mse`, 100 evaluation episodes per seed, against Vanilla's
/// −941±23 (seeds 0–2). Returns (Sm as a multiple of Vanilla's):
/// * `extractor`, seeds 0–2: lipsnet −1040±65 (0.27×), lipsnet_caps −1126±73 (0.13×),
///   lipsnet_l2c2 −1061±80 (0.33×);
/// * `obs`: lipsnet −1546 / −1266 (seeds 0, 1), lipsnet_caps −1548, lipsnet_l2c2 −1551 (seed 0):
///   worse than the ≈ −1200 of runs whose action is nearly constant (CAPS `l2`, Liu-Lipschitz
///   `weights`), i.e. it learns (almost) nothing (seeds 1–2 of the hybrids were not run).
///
/// The paper has −934±445 (1.22×), −737±182 (0.40×), −870±172 (0.83×). Neither placement
/// reproduces the hybrids beating Vanilla; `extractor` is the one that learns the task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LipsNetInput {
    /// f and K take the raw observation; J_f = ∂f/∂obs.
    Obs,
    /// An SB3 `mlp_extractor` (orthogonal gain √2, zero bias) in front; f and K take its latent
    /// and J_f = ∂f/∂latent: LipsNet replaces `action_net`. The default.
    #[default]
    Extractor,
}

impl Default for LipsNetConfig {
    fn default() -> Self {
        Self {
            f_hidden: vec![64, 64],
            f_activation: Activation::Elu,
            k_hidden: vec![32],
            k_activation: Activation::Tanh,
            k_init: 1.0,
            lambda: 0.1,
            eps: 1e-4,
            input: LipsNetInput::default(),
            extractor_hidden: vec![64, 64],
            extractor_activation: Activation::Tanh,
        }
    }
}

/// A LipsNet-L actor mean. Parameters are `{name}.f.{i}.*`, `{name}.f.out.*`, `{name}.k.{i}.*`,
/// `{name}.k.out.*` (`weight` (out, in), `bias`), and with the extractor `{name}.extractor.{i}.*`.
#[derive(Clone)]
pub struct LipsNet {
    /// The feature extractor's layers (empty for `input = "obs"`: the identity).
    extractor: Vec<Linear>,
    extractor_act: Activation,
    f_hidden: Vec<Linear>,
    f_out: Linear,
    f_act: Activation,
    k_hidden: Vec<Linear>,
    k_out: Linear,
    k_act: Activation,
    lambda: f64,
    eps: f64,
}

/// One Linear with the reference's init: weight kaiming-normal (fan_in, gain √2) if the next module
/// is ReLU, otherwise xavier-normal (gain 1); bias PyTorch's default U(±1/√fan_in), plus `bias_shift`.
fn reference_linear(
    ps: &mut ParamStore,
    name: &str,
    inp: usize,
    out: usize,
    next: Option<Activation>,
    bias_shift: f64,
    rng: &mut Rng,
) -> Result<Linear> {
    let std =
        if next == Some(Activation::Relu) { (2.0 / inp as f64).sqrt() } else { (2.0 / (inp + out) as f64).sqrt() };
    let w: Vec<f32> = init::standard_normal(out * inp, rng).into_iter().map(|z| (z as f64 * std) as f32).collect();
    let b: Vec<f32> = init::uniform(out, 1.0 / (inp as f64).sqrt(), rng)
        .into_iter()
        .map(|b| (b as f64 + bias_shift) as f32)
        .collect();
    let weight = ps.add(format!("{name}.weight"), w, &[out, inp])?;
    let bias = ps.add(format!("{name}.bias"), b, &[out])?;
    Ok(Linear { weight, bias })
}

/// Hidden layers with `act` before each, and a linear last layer, all initialised as the reference.
fn reference_mlp(
    ps: &mut ParamStore,
    name: &str,
    sizes: (usize, &[usize], usize),
    act: Activation,
    last_bias_shift: f64,
    rng: &mut Rng,
) -> Result<(Vec<Linear>, Linear)> {
    let (inp, hidden, out) = sizes;
    let mut layers = Vec::with_capacity(hidden.len());
    let mut prev = inp;
    for (i, &h) in hidden.iter().enumerate() {
        layers.push(reference_linear(ps, &format!("{name}.{i}"), prev, h, Some(act), 0.0, rng)?);
        prev = h;
    }
    // The last Linear is followed by Identity (f) or Softplus (K): xavier either way.
    let last = reference_linear(ps, &format!("{name}.out"), prev, out, None, last_bias_shift, rng)?;
    Ok((layers, last))
}

impl LipsNet {
    pub fn new(
        ps: &mut ParamStore,
        name: &str,
        in_dim: usize,
        out_dim: usize,
        cfg: &LipsNetConfig,
        rng: &mut Rng,
    ) -> Result<Self> {
        // The extractor first, as SB3 builds `mlp_extractor` before `action_net`.
        let extractor = match cfg.input {
            LipsNetInput::Obs => Vec::new(),
            LipsNetInput::Extractor => {
                hidden_layers(ps, &format!("{name}.extractor"), in_dim, &cfg.extractor_hidden, rng)?
            }
        };
        let in_dim = extractor.last().map_or(in_dim, Linear::out_dim);
        let (f_hidden, f_out) =
            reference_mlp(ps, &format!("{name}.f"), (in_dim, &cfg.f_hidden, out_dim), cfg.f_activation, 0.0, rng)?;
        let (k_hidden, k_out) =
            reference_mlp(ps, &format!("{name}.k"), (in_dim, &cfg.k_hidden, 1), cfg.k_activation, cfg.k_init, rng)?;
        Ok(Self {
            extractor,
            extractor_act: cfg.extractor_activation,
            f_hidden,
            f_out,
            f_act: cfg.f_activation,
            k_hidden,
            k_out,
            k_act: cfg.k_activation,
            lambda: cfg.lambda,
            eps: cfg.eps,
        })
    }

    /// What f and K see: the extractor's latent of the observation `obs`, or `obs` itself.
    pub fn latent(&self, obs: &Tensor) -> Result<Tensor> {
        apply_hidden(&self.extractor, self.extractor_act, obs)
    }

    /// f(x), shape (B, out), and J = ∂f/∂x, shape (B, out, in), for x = f's input (the latent).
    ///
    /// J = W_L·diag(φ'(z_{L−1}))·W_{L−1}⋯diag(φ'(z₁))·W₁ is accumulated from the output side
    /// (reverse mode): G ← (G·φ'(z_l)[:, None, :]) @ W_l, starting from G = W_L. Each step costs
    /// B·out·H_l·H_{l−1}, so with one action and a 64-dim latent it is 64× cheaper than carrying
    /// the (B, in, H) forward-mode Jacobian; the result is the same product. The samples' rows
    /// are stacked into one (B·out, H_l)·W_l product: candle's broadcast matmul would run B
    /// products of `out` rows each. φ'(z) is taken from z, not from the output: ELU's y + 1 would
    /// lose eᶻ's relative precision far below 0.
    fn f_and_jacobian(&self, x: &Tensor) -> Result<(Tensor, Tensor)> {
        let mut h = x.clone();
        let mut derivs = Vec::with_capacity(self.f_hidden.len());
        for layer in &self.f_hidden {
            let z = layer.forward(&h)?;
            derivs.push(self.f_act.derivative(&z)?.unsqueeze(1)?); // (B, 1, H)
            h = self.f_act.forward(&z)?;
        }
        let f = self.f_out.forward(&h)?;
        let w_out = self.f_out.weight.as_tensor(); // (out, H_L)
        let b = x.dim(0)?;
        let mut g = w_out.unsqueeze(0)?.broadcast_as((b, w_out.dim(0)?, w_out.dim(1)?))?;
        for (layer, d) in self.f_hidden.iter().zip(&derivs).rev() {
            let w = layer.weight.as_tensor(); // (H_l, H_{l−1})
            let (out, h) = (g.dim(1)?, w.dim(0)?);
            let scaled = g.broadcast_mul(d)?.reshape((b * out, h))?;
            g = crate::dense::matmul(&scaled, w)?.reshape((b, out, w.dim(1)?))?;
        }
        Ok((f, g.contiguous()?))
    }

    /// f(x), (B, out), and sqrt(‖J_f(x)‖_F² + [`NORM_TINY`]), (B, 1), the norm from the one op
    /// of [`crate::jacobian`]: the training path. [`LipsNet::jacobian`] is its reference.
    fn f_and_norm(&self, x: &Tensor) -> Result<(Tensor, Tensor)> {
        let mut h = x.clone();
        let mut zs = Vec::with_capacity(self.f_hidden.len());
        for layer in &self.f_hidden {
            let z = layer.forward(&h)?;
            h = self.f_act.forward(&z)?;
            zs.push(z);
        }
        let f = self.f_out.forward(&h)?;
        let weights: Vec<Tensor> =
            self.f_hidden.iter().chain([&self.f_out]).map(|l| l.weight.as_tensor().clone()).collect();
        Ok((f, crate::jacobian::frobenius_norm(&zs, &weights, self.f_act, NORM_TINY)?))
    }

    /// The unnormalised f(x), (B, out), of f's input x (the latent, see [`LipsNet::latent`]).
    pub fn f_value(&self, x: &Tensor) -> Result<Tensor> {
        self.f_out.forward(&apply_hidden(&self.f_hidden, self.f_act, x)?)
    }

    /// The Jacobian ∂f/∂x per sample, shape (B, out, in) (f, not the normalised output), x = f's
    /// input (the latent).
    pub fn jacobian(&self, x: &Tensor) -> Result<Tensor> {
        Ok(self.f_and_jacobian(x)?.1)
    }

    /// K(x) = softplus(MLP_K(x)), shape (B, 1), x = K's input (the latent).
    pub fn k_value(&self, x: &Tensor) -> Result<Tensor> {
        softplus(&self.k_out.forward(&apply_hidden(&self.k_hidden, self.k_act, x)?)?)
    }

    /// The action mean K(h)·f(h)/(‖J_f(h)‖_F + ε), h = [`LipsNet::latent`] of the observation,
    /// (B, out). `train` changes nothing here.
    pub fn forward(&self, obs: &Tensor, _train: bool) -> Result<Tensor> {
        let x = &self.latent(obs)?;
        let (f, norm) = self.f_and_norm(x)?;
        let denom = (norm + self.eps)?;
        self.k_value(x)?.broadcast_mul(&f)?.broadcast_div(&denom)
    }

    /// The evaluation network in plain numbers (`workbench export`).
    pub fn frozen(&self) -> Result<FrozenActor> {
        Ok(FrozenActor::LipsNet {
            extractor: self.extractor.iter().map(|l| Dense::of(l, None)).collect::<Result<_>>()?,
            extractor_activation: self.extractor_act,
            f: FrozenMlp::of(&self.f_hidden, self.f_act, &self.f_out)?,
            k: FrozenMlp::of(&self.k_hidden, self.k_act, &self.k_out)?,
            eps: self.eps,
            norm_tiny: NORM_TINY,
        })
    }

    /// λ·mean_b K(h_b)², a scalar (docs/methods.md §4.3: added once per minibatch to the PPO loss).
    pub fn aux_loss(&self, obs: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some((self.k_value(&self.latent(obs)?)?.sqr()?.mean_all()? * self.lambda)?))
    }

    /// `lipsnet_k_mean` (mean K over the batch) and `lipsnet_jacobian_norm_mean` (mean ‖J_f‖_F,
    /// w.r.t. f's input), on the observations `obs`.
    pub fn stats(&self, obs: &Tensor) -> Result<Vec<(&'static str, f64)>> {
        let x = &self.latent(obs)?;
        let k = self.k_value(x)?.mean_all()?.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()?;
        let (_, norm) = self.f_and_norm(x)?;
        let jn = norm.mean_all()?.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()?;
        Ok(vec![("lipsnet_k_mean", k), ("lipsnet_jacobian_norm_mean", jn)])
    }
}

/// LipsNet-L as an actor mean: λ·mean K² is its loss term.
impl crate::actor::ActorNet for LipsNet {
    fn forward(&self, x: &Tensor, train: bool) -> Result<Tensor> {
        LipsNet::forward(self, x, train)
    }

    fn aux_loss(&self, x: &Tensor) -> Result<Option<Tensor>> {
        LipsNet::aux_loss(self, x)
    }

    fn aux_loss_name(&self) -> &'static str {
        "lipsnet_k_loss"
    }

    fn stats(&self, x: &Tensor) -> Result<Vec<(String, f64)>> {
        Ok(LipsNet::stats(self, x)?.into_iter().map(|(n, v)| (n.to_string(), v)).collect())
    }

    fn frozen(&self) -> Result<FrozenActor> {
        LipsNet::frozen(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device, Var};
    use rand::SeedableRng;

    const IN: usize = 5;
    const OUT: usize = 3;

    /// Small f and K on the raw input (the Jacobian tests perturb f's input directly).
    fn small_cfg(act: Activation) -> LipsNetConfig {
        small_cfg_in(act, LipsNetInput::Obs)
    }

    fn small_cfg_in(act: Activation, input: LipsNetInput) -> LipsNetConfig {
        LipsNetConfig {
            f_hidden: vec![7, 6],
            f_activation: act,
            k_hidden: vec![4],
            input,
            extractor_hidden: vec![6],
            ..Default::default()
        }
    }

    fn to_f64_linear(l: &Linear) -> Linear {
        Linear {
            weight: Var::from_tensor(&l.weight.as_tensor().to_dtype(DType::F64).unwrap()).unwrap(),
            bias: Var::from_tensor(&l.bias.as_tensor().to_dtype(DType::F64).unwrap()).unwrap(),
        }
    }

    /// The same network with F64 variables, so finite differences are precise.
    fn to_f64(n: &LipsNet) -> LipsNet {
        LipsNet {
            extractor: n.extractor.iter().map(to_f64_linear).collect(),
            f_hidden: n.f_hidden.iter().map(to_f64_linear).collect(),
            f_out: to_f64_linear(&n.f_out),
            k_hidden: n.k_hidden.iter().map(to_f64_linear).collect(),
            k_out: to_f64_linear(&n.k_out),
            ..n.clone()
        }
    }

    fn vars(n: &LipsNet) -> Vec<Var> {
        let mut v = vec![];
        for l in n.extractor.iter().chain(&n.f_hidden).chain([&n.f_out]).chain(&n.k_hidden).chain([&n.k_out]) {
            v.push(l.weight.clone());
            v.push(l.bias.clone());
        }
        v
    }

    fn build(act: Activation, seed: u64) -> (LipsNet, Tensor) {
        build_with(&small_cfg(act), seed)
    }

    fn build_with(cfg: &LipsNetConfig, seed: u64) -> (LipsNet, Tensor) {
        let mut rng = Rng::seed_from_u64(seed);
        let mut ps = ParamStore::new();
        let net = LipsNet::new(&mut ps, "pi", IN, OUT, cfg, &mut rng).unwrap();
        let x: Vec<f64> = init::standard_normal(4 * IN, &mut rng).into_iter().map(|v| v as f64).collect();
        let x = Tensor::from_vec(x, (4, IN), &Device::Cpu).unwrap();
        (net, x)
    }

    fn flat(t: &Tensor) -> Vec<f64> {
        t.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap()
    }

    fn set_elem(v: &Var, i: usize, value: f64) {
        let mut data = flat(v.as_tensor());
        data[i] = value;
        v.set(&Tensor::from_vec(data, v.shape(), &Device::Cpu).unwrap()).unwrap();
    }

    /// max |a − b| / max |b| (the plain max |a − b| when b is all zero).
    fn rel_err(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(0f64, |m, v| m.max(v.abs()));
        a.iter().zip(b).fold(0f64, |m, (x, y)| m.max((x - y).abs())) / if scale > 0.0 { scale } else { 1.0 }
    }

    fn check_jacobian(act: Activation) {
        let (net, x) = build(act, 11);
        let net = to_f64(&net);
        let j = flat(&net.jacobian(&x).unwrap()); // (B, OUT, IN)
        let xs = flat(&x);
        let b = x.dim(0).unwrap();
        let h = 1e-6;
        let mut fd = vec![0.0; b * OUT * IN];
        for k in 0..IN {
            let shifted = |s: f64| {
                let mut v = xs.clone();
                for r in 0..b {
                    v[r * IN + k] += s;
                }
                flat(&net.f_value(&Tensor::from_vec(v, (b, IN), &Device::Cpu).unwrap()).unwrap())
            };
            let (fp, fm) = (shifted(h), shifted(-h));
            for r in 0..b {
                for o in 0..OUT {
                    fd[(r * OUT + o) * IN + k] = (fp[r * OUT + o] - fm[r * OUT + o]) / (2.0 * h);
                }
            }
        }
        let e = rel_err(&j, &fd);
        assert!(e < 1e-6, "{act:?}: analytic Jacobian vs central differences, relative error {e}");
        // The f32 network (what training uses) agrees with the f64 reference to f32 precision.
        let (net32, _) = build(act, 11);
        let j32 = flat(&net32.jacobian(&x.to_dtype(DType::F32).unwrap()).unwrap());
        let e32 = rel_err(&j32, &fd);
        assert!(e32 < 1e-4, "{act:?}: f32 Jacobian relative error {e32}");
    }

    #[test]
    fn jacobian_matches_finite_differences_elu() {
        check_jacobian(Activation::Elu);
    }

    #[test]
    fn jacobian_matches_finite_differences_tanh() {
        check_jacobian(Activation::Tanh);
    }

    #[test]
    fn jacobian_matches_finite_differences_relu() {
        check_jacobian(Activation::Relu);
    }

    /// sqrt(Σ J² + tiny) per sample, (B, 1), from candle ops on the (B, out, in) Jacobian: the
    /// implementation before [`crate::jacobian`], kept as its reference.
    fn reference_norm(net: &LipsNet, x: &Tensor) -> Tensor {
        (net.jacobian(x).unwrap().sqr().unwrap().sum((1, 2)).unwrap() + NORM_TINY).unwrap().sqrt().unwrap()
    }

    /// Σ_b c_b·N_b with fixed weights c_b = 1 + b/4, so every sample's gradient differs.
    fn weighted_norms(norm: &Tensor) -> Tensor {
        let b = norm.dim(0).unwrap();
        let c: Vec<f64> = (0..b).map(|i| 1.0 + i as f64 / 4.0).collect();
        let c = Tensor::from_vec(c, b, &Device::Cpu).unwrap().to_dtype(norm.dtype()).unwrap();
        (norm.flatten_all().unwrap() * c).unwrap().sum_all().unwrap()
    }

    /// The hand-derived op against the candle reference (value, and the gradients w.r.t. x and
    /// every f parameter) and against central differences, in f64: f of 1, 2 and 3 hidden layers.
    #[test]
    fn the_norm_op_matches_the_candle_reference_and_finite_differences() {
        for act in [Activation::Elu, Activation::Tanh, Activation::Relu] {
            for f_hidden in [vec![7], vec![7, 6], vec![8, 7, 6]] {
                let cfg = LipsNetConfig { f_hidden: f_hidden.clone(), ..small_cfg(act) };
                let (net, x) = build_with(&cfg, 23);
                let net = to_f64(&net);
                let xv = Var::from_tensor(&x).unwrap();
                let op = net.f_and_norm(xv.as_tensor()).unwrap().1;
                let reference = reference_norm(&net, xv.as_tensor());
                let e = rel_err(&flat(&op), &flat(&reference));
                assert!(e < 1e-12, "{act:?} {f_hidden:?}: norm vs the reference, relative error {e}");

                let f_vars: Vec<Var> = net
                    .f_hidden
                    .iter()
                    .chain([&net.f_out])
                    .flat_map(|l| [l.weight.clone(), l.bias.clone()])
                    .chain([xv.clone()])
                    .collect();
                let g_op = weighted_norms(&op).backward().unwrap();
                let g_ref = weighted_norms(&reference).backward().unwrap();
                let value = |net: &LipsNet, x: &Tensor| {
                    weighted_norms(&net.f_and_norm(x).unwrap().1).to_scalar::<f64>().unwrap()
                };
                for (vi, v) in f_vars.iter().enumerate() {
                    // f_out's bias does not enter J: neither implementation gives it a gradient.
                    let Some(g) = g_op.get(v).map(flat) else {
                        assert!(g_ref.get(v).is_none_or(|r| flat(r).iter().all(|r| *r == 0.0)), "{vi}");
                        continue;
                    };
                    // ReLU's φ' is a comparison that candle does not differentiate: no gradient = 0.
                    let r = g_ref.get(v).map_or(vec![0.0; g.len()], flat);
                    let e = rel_err(&g, &r);
                    assert!(e < 1e-10, "{act:?} {f_hidden:?} var {vi}: gradient vs the reference, {e}");
                    let base = flat(v.as_tensor());
                    let h = 1e-6;
                    let fd: Vec<f64> = (0..base.len())
                        .map(|i| {
                            set_elem(v, i, base[i] + h);
                            let p = value(&net, xv.as_tensor());
                            set_elem(v, i, base[i] - h);
                            let m = value(&net, xv.as_tensor());
                            set_elem(v, i, base[i]);
                            (p - m) / (2.0 * h)
                        })
                        .collect();
                    let e = rel_err(&g, &fd);
                    assert!(e < 1e-5, "{act:?} {f_hidden:?} var {vi}: gradient vs finite differences, {e}");
                }
            }
        }
    }

    /// The op's value and gradients are the same bits on 1 thread and on 2 matrix threads, at a
    /// size where its passes and products split.
    #[test]
    fn the_norm_op_gives_the_same_bits_on_two_matrix_threads() {
        let cfg = LipsNetConfig { f_hidden: vec![192, 96], ..small_cfg(Activation::Elu) };
        let mut rng = Rng::seed_from_u64(3);
        let mut ps = ParamStore::new();
        let net = LipsNet::new(&mut ps, "pi", IN, 12, &cfg, &mut rng).unwrap();
        let x: Vec<f32> = init::standard_normal(256 * IN, &mut rng);
        let x = Tensor::from_vec(x, (256, IN), &Device::Cpu).unwrap();
        let run = || {
            let norm = net.f_and_norm(&x).unwrap().1;
            let grads = weighted_norms(&norm).backward().unwrap();
            let mut all = flat(&norm);
            for v in ps.vars().iter().filter(|v| grads.get(v).is_some()) {
                all.extend(flat(grads.get(v).unwrap()));
            }
            all
        };
        let one = run();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let two = pool.install(|| crate::dense::with_matrix_threads(2, run));
        assert!(one.len() > 256 && one.iter().zip(&two).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    /// Σ a(x)² plus the K loss: touches f through f and through ‖J‖, and K.
    fn objective(net: &LipsNet, x: &Tensor) -> Tensor {
        let a = net.forward(x, true).unwrap();
        (a.sqr().unwrap().sum_all().unwrap() + net.aux_loss(x).unwrap().unwrap()).unwrap()
    }

    fn check_param_gradients(act: Activation, input: LipsNetInput) {
        let (net, x) = build_with(&small_cfg_in(act, input), 5);
        let net = to_f64(&net);
        let grads = objective(&net, &x).backward().unwrap();
        let h = 1e-6;
        for (vi, v) in vars(&net).iter().enumerate() {
            let g = flat(grads.get(v).expect("every parameter gets a gradient"));
            let base = flat(v.as_tensor());
            let mut fd = vec![0.0; base.len()];
            for i in 0..base.len() {
                set_elem(v, i, base[i] + h);
                let lp = objective(&net, &x).to_scalar::<f64>().unwrap();
                set_elem(v, i, base[i] - h);
                let lm = objective(&net, &x).to_scalar::<f64>().unwrap();
                set_elem(v, i, base[i]);
                fd[i] = (lp - lm) / (2.0 * h);
            }
            let e = rel_err(&g, &fd);
            assert!(e < 1e-5, "{act:?} {input:?}: parameter {vi}: autodiff vs finite differences, relative error {e}");
        }
    }

    #[test]
    fn parameter_gradients_match_finite_differences_elu() {
        check_param_gradients(Activation::Elu, LipsNetInput::Obs);
    }

    #[test]
    fn parameter_gradients_match_finite_differences_tanh() {
        check_param_gradients(Activation::Tanh, LipsNetInput::Obs);
    }

    #[test]
    fn parameter_gradients_match_finite_differences_behind_the_extractor() {
        // Includes the extractor's own weights, trained through K(h), f(h) and ‖∂f/∂h‖.
        check_param_gradients(Activation::Elu, LipsNetInput::Extractor);
        check_param_gradients(Activation::Tanh, LipsNetInput::Extractor);
    }

    #[test]
    fn zero_f_weights_give_finite_gradients() {
        for act in [Activation::Elu, Activation::Tanh, Activation::Relu] {
            let (net, x) = build(act, 2);
            for l in net.f_hidden.iter().chain([&net.f_out]) {
                l.weight.set(&l.weight.zeros_like().unwrap()).unwrap();
            }
            let x = x.to_dtype(DType::F32).unwrap();
            let a = net.forward(&x, true).unwrap();
            assert!(flat(&a).iter().all(|v| v.is_finite()));
            let grads = objective(&net, &x).backward().unwrap();
            for v in vars(&net) {
                let g = flat(grads.get(&v).unwrap());
                assert!(g.iter().all(|v| v.is_finite()), "{act:?}: non-finite gradient {g:?}");
            }
        }
    }

    #[test]
    fn output_is_k_times_unit_jacobian_direction_and_defaults_hold() {
        let cfg = LipsNetConfig::default();
        assert_eq!(
            (cfg.f_hidden.clone(), cfg.f_activation, cfg.k_hidden.clone()),
            (vec![64, 64], Activation::Elu, vec![32])
        );
        assert_eq!((cfg.k_init, cfg.lambda, cfg.eps), (1.0, 0.1, 1e-4));
        let mut rng = Rng::seed_from_u64(0);
        let mut ps = ParamStore::new();
        assert_eq!(cfg.input, LipsNetInput::Extractor, "the measured default (see LipsNetInput)");
        assert_eq!((cfg.extractor_hidden.clone(), cfg.extractor_activation), (vec![64, 64], Activation::Tanh));
        let net = LipsNet::new(&mut ps, "pi", IN, OUT, &cfg, &mut rng).unwrap();
        // 2 extractor + 2 f hidden + f out + 1 K hidden + K out, weight and bias each, all
        // distinct names (ParamStore panics on a duplicate).
        assert_eq!(ps.named().len(), 14);
        assert!(ps.get("pi.k.out.bias").is_some() && ps.get("pi.f.1.weight").is_some());
        assert_eq!(ps.get("pi.extractor.1.weight").unwrap().dims(), &[64, 64]);
        assert_eq!(ps.get("pi.f.0.weight").unwrap().dims(), &[64, 64], "f takes the 64-dim latent");
        let mut ps_obs = ParamStore::new();
        LipsNet::new(&mut ps_obs, "pi", IN, OUT, &LipsNetConfig { input: LipsNetInput::Obs, ..cfg.clone() }, &mut rng)
            .unwrap();
        assert_eq!(ps_obs.named().len(), 10);
        assert!(ps_obs.named().iter().all(|(n, _)| !n.contains("extractor")));
        let obs = Tensor::from_vec(init::standard_normal(8 * IN, &mut rng), (8, IN), &Device::Cpu).unwrap();
        let a = net.forward(&obs, false).unwrap();
        assert_eq!(a.dims(), &[8, OUT]);
        // The latent is the SB3 extractor: tanh layers, so it lies in (−1, 1).
        let x = net.latent(&obs).unwrap();
        assert_eq!(x.dims(), &[8, 64]);
        assert!(flat(&x).iter().all(|v| v.abs() < 1.0));
        // a = K·f/(‖J‖+ε) recomputed from the public pieces.
        let k = flat(&net.k_value(&x).unwrap());
        let f = flat(&net.f_value(&x).unwrap());
        let j = flat(&net.jacobian(&x).unwrap());
        let a = flat(&a);
        for r in 0..8 {
            let jn = j[r * OUT * 64..(r + 1) * OUT * 64].iter().map(|v| v * v).sum::<f64>().sqrt();
            for o in 0..OUT {
                let want = k[r] * f[r * OUT + o] / (jn + 1e-4);
                assert!((a[r * OUT + o] - want).abs() < 1e-5 * want.abs().max(1.0));
            }
        }
        // k_init = 1 enters before the softplus: K ≈ softplus(1 + small) at init, positive.
        let k_mean = net.stats(&obs).unwrap()[0].1;
        assert!(k.iter().all(|v| *v > 0.0) && (0.6..2.5).contains(&k_mean), "K mean {k_mean}");
        let aux = net.aux_loss(&obs).unwrap().unwrap().to_scalar::<f32>().unwrap() as f64;
        let want = 0.1 * k.iter().map(|v| v * v).sum::<f64>() / 8.0;
        assert!((aux - want).abs() < 1e-6);
    }

    #[test]
    fn is_send_and_sync() {
        fn check<T: Send + Sync>() {}
        check::<LipsNet>();
    }

    /// `n` Pendulum observations (cos θ, sin θ, θdot), θ ~ U(−π, π), θdot ~ U(−8, 8).
    fn pendulum_obs(n: usize, rng: &mut Rng) -> Tensor {
        let th = init::uniform(n, std::f64::consts::PI, rng);
        let dth = init::uniform(n, 8.0, rng);
        let v: Vec<f32> = (0..n).flat_map(|i| [th[i].cos(), th[i].sin(), dth[i]]).collect();
        Tensor::from_vec(v, (n, 3), &Device::Cpu).unwrap()
    }

    fn pendulum_net(input: LipsNetInput, seed: u64) -> (LipsNet, Tensor) {
        let mut rng = Rng::seed_from_u64(seed);
        let mut ps = ParamStore::new();
        let cfg = LipsNetConfig { input, ..Default::default() };
        let net = LipsNet::new(&mut ps, "pi", 3, 1, &cfg, &mut rng).unwrap();
        (net, pendulum_obs(256, &mut rng))
    }

    fn mean_abs(t: &Tensor) -> f64 {
        let v = flat(t);
        v.iter().map(|x| x.abs()).sum::<f64>() / v.len() as f64
    }

    #[test]
    fn output_does_not_change_when_f_is_scaled() {
        // K·f/(‖J_f‖ + ε) is invariant to f's scale up to ε = 1e-4 against ‖J_f‖, so scaling f
        // cannot shrink the initial actions: only the input's size can. Scaling f's output layer
        // by 0.01 multiplies each row by exactly (‖J‖ + ε)/(‖J‖ + 100ε).
        for input in [LipsNetInput::Extractor, LipsNetInput::Obs] {
            for seed in 0..3 {
                let (net, obs) = pendulum_net(input, seed);
                let before = flat(&net.forward(&obs, false).unwrap());
                let j = flat(&net.jacobian(&net.latent(&obs).unwrap()).unwrap());
                let per_row = j.len() / before.len();
                for v in [&net.f_out.weight, &net.f_out.bias] {
                    v.set(&(v.as_tensor() * 0.01).unwrap()).unwrap();
                }
                let after = flat(&net.forward(&obs, false).unwrap());
                for (r, (a, b)) in after.iter().zip(&before).enumerate() {
                    let jn = j[r * per_row..(r + 1) * per_row].iter().map(|v| v * v).sum::<f64>().sqrt();
                    let want = b * (jn + 1e-4) / (jn + 1e-2);
                    assert!((a - want).abs() <= 1e-4 * b.abs() + 1e-7, "{input:?} seed {seed} row {r}: {a} vs {want}");
                }
                if input == LipsNetInput::Extractor {
                    // The default placement: ‖J_f‖ w.r.t. the latent is large enough that ε is negligible.
                    let e = rel_err(&after, &before);
                    assert!(e < 0.02, "{input:?} seed {seed}: scaling f's last layer by 0.01 changed a by {e}");
                }
            }
        }
    }

    #[test]
    fn behind_the_extractor_initial_actions_are_small_on_pendulum() {
        let mut on_obs = Vec::new();
        for seed in 0..5 {
            let (net, obs) = pendulum_net(LipsNetInput::Extractor, seed);
            let m = mean_abs(&net.forward(&obs, false).unwrap());
            assert!(m < 1.0, "seed {seed}: mean |μ| = {m} at init behind the extractor");
            let (net, obs) = pendulum_net(LipsNetInput::Obs, seed);
            on_obs.push(mean_abs(&net.forward(&obs, false).unwrap()));
        }
        // What the extractor fixes: on raw observations the same LipsNet starts far larger.
        let mean_obs = on_obs.iter().sum::<f64>() / on_obs.len() as f64;
        assert!(mean_obs > 1.0, "on raw observations mean |μ| = {on_obs:?}");
    }
}
