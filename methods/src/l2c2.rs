//! L2C2, Local Lipschitz Continuity Constraint (Kobayashi, IROS 2022, arXiv:2202.07152), as
//! the seed paper (Christmann et al., arXiv:2410.16632) describes it:
//!
//! ```text
//! s̄ = s + (s' − s)·u,  u ~ U(·)
//! L_L2C2 = λ_π D(π(s), π(s̄)) + λ_V D(V(s), V(s̄))
//! ```
//!
//! The seed paper omits the sampling details and names the hyperparameters σ, λ_lower (λ̲),
//! λ_upper (λ̄), β. Those names match "family A" of docs/methods.md §3.2 (the third-party ASAP
//! `L2C2PPO` port; no official code was found, §3.1), implemented here:
//!
//! ```text
//! ε   = σλ_D / (λ_U − σλ_D)
//! w   = σ + (σ − 1)ε                       = σ(λ_U − λ_D)/(λ_U − σλ_D)
//! u   ~ U(−w, w) per element, shape (B, n_obs)
//! s̄   = s + (s' − s) ⊙ u
//! d   = ‖u‖_∞ + ε                          per sample, a constant
//! λ_π = ελ_U / d  ∈ [λ_D, λ_U]             λ_U at u → 0, λ_D at ‖u‖_∞ = w
//! λ_V = βλ_π / d
//! d_π = H²(N(μ(s), σ_π²), N(μ(s̄), σ_π²))   squared Hellinger distance
//! d_V = |V(s) − V(s̄)| / 2
//! L   = Σ_b m_b (λ_π,b d_π,b + λ_V,b d_V,b) / max(Σ_b m_b, 1)
//! ```
//!
//! Deviations from the ASAP code, each deliberate:
//! * d_π uses the closed form of H² for two diagonal Gaussians with the same (state-independent)
//!   std, `1 − Π_j exp(−(μ_j − μ̄_j)²/(8σ_j²))` (docs/methods.md §3.2), instead of ASAP's 4-sample
//!   Monte-Carlo estimate `clamp(1 − ¼Σ_m exp(½[log π(a_m|s̄) − log π(a_m|s)]), 0)`, which
//!   estimates the same quantity: the closed form is exact, has no sampling noise (and needs no
//!   clamp, being in [0, 1) by construction), and consumes no random numbers.
//! * d is `‖u‖_∞ + ε` directly. ASAP recovers u as `(s̄ − s)/(s' − s + 1e-8)`, which equals u
//!   except in dimensions where s' = s (there it gives 0); the brief specifies ‖u‖_∞.
//! * s' is the true successor from rollout storage with done masking (ASAP takes the next row
//!   of a shuffled minibatch, a bug, §3.2/§2.4).
//!
//! λ_lower = 0 makes ε = 0 and therefore λ_π = λ_V = 0: L2C2 is **off** under every public
//! formula (docs/methods.md §3.5; issue InternRobotics/HoST#42), although the seed paper's
//! Gymnasium column lists λ_lower = 0.0. See [`L2C2Config::paper_gymnasium`] and `Default`.

use crate::caps::{masked_successor, row_mask, valid_row_mean};
use crate::{Rng, init};
use candle_core::{DType, Result, Tensor};
use serde::{Deserialize, Serialize};

/// L2C2 hyperparameters, named as in the seed paper's table.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct L2C2Config {
    /// σ: scales the sampling range of u relative to the step s' − s.
    pub sigma: f64,
    /// λ_lower (λ̲, ASAP `lamD`): the smallest actor weight, reached at ‖u‖_∞ = w.
    pub lambda_lower: f64,
    /// λ_upper (λ̄, ASAP `lamU`): the largest actor weight, approached as u → 0.
    pub lambda_upper: f64,
    /// β: ratio of the critic weight to the actor weight (before the extra 1/d).
    pub beta: f64,
}

impl Default for L2C2Config {
    /// The seed paper's Gymnasium column **with λ_lower = 0.01 instead of 0.0**: σ 1, λ_lower
    /// 0.01, λ_upper 1, β 0.1. The table's 0.0 disables L2C2 (ε = 0). The paper's own Gymnasium
    /// numbers cannot settle which was run: every L2C2 cell is within 1 sd of Vanilla (returns
    /// Pendulum −962±44 vs −944±57, Ant 791±104 vs 833±110, Reacher −6.14±0.49 vs −6.05±0.46,
    /// Lunar 192±32 vs 170±49; Sm Pendulum 0.73±0.08 vs 0.77±0.04, Ant 1.49±0.43 vs 1.94±0.57,
    /// Reacher 0.56±0.09 vs 0.62±1.08, Lunar 5.43±0.78 vs 6.24±7.05), which is what an L2C2 that
    /// is off would also give. We keep 0.01, the value of every other column and of the
    /// reference port (ASAP, pendulum: σ 1, λ_D 0.01, λ_U 1, β 0.1), so that "l2c2" is L2C2
    /// (docs/methods.md §3.5, §9); [`L2C2Config::paper_gymnasium`] is the literal table. Numerically
    /// equal to [`L2C2Config::robotics`].
    fn default() -> Self {
        Self { lambda_lower: 0.01, ..Self::paper_gymnasium() }
    }
}

impl L2C2Config {
    /// Exactly the seed paper's Gymnasium column: σ 1, λ_lower **0.0**, λ_upper 1, β 0.1.
    /// With λ_lower = 0 the regulariser is a no-op ([`L2C2Config::is_noop`] says so); kept to
    /// reproduce the table literally, e.g. to test whether the paper's runs were effectively
    /// Vanilla.
    pub fn paper_gymnasium() -> Self {
        Self { sigma: 1.0, lambda_lower: 0.0, lambda_upper: 1.0, beta: 0.1 }
    }

    /// The seed paper's ShadowHand / Motion Imitation / Velocity / Handstand columns (all
    /// equal): σ 1, λ_lower 0.01, λ_upper 1, β 0.1.
    pub fn robotics() -> Self {
        Self { sigma: 1.0, lambda_lower: 0.01, lambda_upper: 1.0, beta: 0.1 }
    }

    /// ε = σλ_D / (λ_U − σλ_D), the offset that bounds the weights (meaningful once
    /// [`L2C2Config::validate`] passes).
    pub fn epsilon(&self) -> f64 {
        self.sigma * self.lambda_lower / (self.lambda_upper - self.sigma * self.lambda_lower)
    }

    /// w = σ + (σ − 1)ε, the half-width of u's range. Algebraically σ(λ_U − λ_D)/(λ_U − σλ_D),
    /// which is exactly the ‖u‖_∞ at which λ_π = ελ_U/(‖u‖_∞ + ε) falls to λ_D.
    pub fn half_width(&self) -> f64 {
        self.sigma + (self.sigma - 1.0) * self.epsilon()
    }

    /// Rejects configurations whose formulas are undefined or whose bounds are inverted:
    /// non-finite or negative values; λ_upper ≤ σλ_lower (ε = σλ_D/(λ_U − σλ_D) negative or a
    /// division by zero; with σλ_lower = 0 this just asks λ_upper > 0); and λ_upper < λ_lower
    /// (possible for σ < 1; then w < 0 and λ_π would leave [λ_D, λ_U]).
    pub fn validate(&self) -> std::result::Result<(), String> {
        for (name, v) in [
            ("sigma", self.sigma),
            ("lambda_lower", self.lambda_lower),
            ("lambda_upper", self.lambda_upper),
            ("beta", self.beta),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(format!("L2C2 {name} must be finite and >= 0, got {v}"));
            }
        }
        let sl = self.sigma * self.lambda_lower;
        if self.lambda_upper <= sl {
            return Err(format!(
                "L2C2 needs lambda_upper > sigma * lambda_lower (eps = σλ_D/(λ_U − σλ_D) must be finite and >= 0), \
                 got lambda_upper {} <= {} * {}",
                self.lambda_upper, self.sigma, self.lambda_lower
            ));
        }
        if self.lambda_upper < self.lambda_lower {
            return Err(format!(
                "L2C2 needs lambda_upper >= lambda_lower, got {} < {}",
                self.lambda_upper, self.lambda_lower
            ));
        }
        Ok(())
    }

    /// A warning when L2C2 contributes exactly nothing, so a run labelled "L2C2" would silently
    /// be Vanilla PPO: ε = 0 (λ_lower = 0 or σ = 0 ⇒ λ_π = λ_V = 0), or w = 0 (λ_upper =
    /// λ_lower ⇒ u = 0 ⇒ s̄ = s). Invalid configurations are [`L2C2Config::validate`]'s job.
    pub fn is_noop(&self) -> Option<String> {
        if self.lambda_lower == 0.0 {
            Some(
                "L2C2 is disabled: lambda_lower = 0 gives eps = 0, so both weights are 0 and the run is Vanilla PPO \
                  (the seed paper's Gymnasium table value; see docs/methods.md §3.5)"
                    .into(),
            )
        } else if self.sigma == 0.0 {
            Some("L2C2 is disabled: sigma = 0 gives eps = 0 and u = 0, the run is Vanilla PPO".into())
        } else if self.lambda_upper == self.lambda_lower {
            Some("L2C2 is disabled: lambda_upper = lambda_lower gives a zero sampling width (s̄ = s)".into())
        } else {
            None
        }
    }
}

/// The two weighted L2C2 terms of one minibatch, as 0-d f32 tensors carrying the graph.
#[derive(Debug, Clone)]
pub struct L2C2Terms {
    /// Σ_b m_b λ_π,b d_π,b / max(Σ_b m_b, 1).
    pub actor: Tensor,
    /// Σ_b m_b λ_V,b d_V,b / max(Σ_b m_b, 1).
    pub critic: Tensor,
}

impl L2C2Terms {
    /// actor + critic, the term added to the PPO loss (the weights are already inside).
    pub fn total(&self) -> Result<Tensor> {
        &self.actor + &self.critic
    }
}

/// The L2C2 terms for one minibatch, drawing u ~ U(−w, w) (shape of `obs`) from `rng`.
///
/// * `mean`, `value`: the actor mean `(n, n_obs) → (n, n_act)` and critic `(n, n_obs) → (n,)`
///   or `(n, 1)`, both row-wise. Each is called once, on s̄.
/// * `obs` s and `next_obs` s' `(B, n_obs)`: s' is the true successor from rollout storage.
/// * `not_done` `(B,)` or `(B, 1)`: 1 − done_t. A row with 0 contributes nothing, whatever
///   `next_obs` holds there (even NaN/inf): s' := s before any network sees it, and the row
///   is weighted by 0.
/// * `mean_obs` = μ(s) `(B, n_act)` and `value_obs` = V(s) `(B,)`/`(B, 1)`: the caller's live
///   forwards, reused (gradient flows through both sides of each distance).
/// * `log_std` `(n_act,)`: the state-independent log-std of the Gaussian policy. If the
///   caller passes the live variable, d_π also pushes log_std up (a wider Gaussian makes the
///   two distributions closer), as in family A, where the log-likelihood ratio depends on
///   the std too; pass `log_std.detach()` to regularise the mean only.
///
/// Normaliser: the mean over valid rows, Σ_b m_b(…) / max(Σ_b m_b, 1), as for CAPS's L_T, so
/// the strength per transition does not depend on how many episode ends a minibatch holds.
///
/// When [`L2C2Config::is_noop`] would warn (ε = 0 or w = 0), both terms are exact 0-d zeros
/// (what the formulas give) and no random numbers are drawn. An invalid configuration
/// ([`L2C2Config::validate`]) is an error.
#[allow(clippy::too_many_arguments)] // the brief's flat signature: the PPO code passes its tensors directly
pub fn l2c2_terms(
    mean: &dyn Fn(&Tensor) -> Result<Tensor>,
    value: &dyn Fn(&Tensor) -> Result<Tensor>,
    obs: &Tensor,
    next_obs: &Tensor,
    not_done: &Tensor,
    mean_obs: &Tensor,
    value_obs: &Tensor,
    log_std: &Tensor,
    cfg: &L2C2Config,
    rng: &mut Rng,
) -> Result<L2C2Terms> {
    cfg.validate().map_err(candle_core::Error::Msg)?;
    if is_off(cfg) {
        return zero_terms(obs);
    }
    let u = Tensor::from_vec(init::uniform(obs.elem_count(), cfg.half_width(), rng), obs.shape(), obs.device())?;
    l2c2_terms_with_u(mean, value, obs, next_obs, not_done, mean_obs, value_obs, log_std, cfg, &u)
}

/// L2C2 as a regulariser of PPO, with these settings: its actor and critic terms (each already
/// weighted).
impl crate::regularizer::LossTerms for L2C2Config {
    fn name(&self) -> &'static str {
        "l2c2"
    }

    fn check(&self) -> std::result::Result<Vec<String>, String> {
        self.validate()?;
        Ok(self.is_noop().into_iter().collect())
    }

    fn loss_terms(&self, b: &crate::regularizer::Minibatch, rng: &mut Rng) -> Result<Vec<(&'static str, Tensor)>> {
        let t = l2c2_terms(b.mean, b.value, b.obs, b.next_obs, b.not_done, b.mean_obs, b.values, b.log_std, self, rng)?;
        Ok(vec![("l2c2_actor", t.actor), ("l2c2_critic", t.critic)])
    }
}

/// [`l2c2_terms`] with the interpolation factors u `(B, n_obs)` given explicitly (they should
/// lie in [−w, w], w = [`L2C2Config::half_width`], for the weight bounds to hold).
#[allow(clippy::too_many_arguments)]
pub fn l2c2_terms_with_u(
    mean: &dyn Fn(&Tensor) -> Result<Tensor>,
    value: &dyn Fn(&Tensor) -> Result<Tensor>,
    obs: &Tensor,
    next_obs: &Tensor,
    not_done: &Tensor,
    mean_obs: &Tensor,
    value_obs: &Tensor,
    log_std: &Tensor,
    cfg: &L2C2Config,
    u: &Tensor,
) -> Result<L2C2Terms> {
    cfg.validate().map_err(candle_core::Error::Msg)?;
    let (b, _) = obs.dims2()?;
    for (name, t) in [("next_obs", next_obs), ("u", u)] {
        if t.dims() != obs.dims() {
            candle_core::bail!("L2C2: {name} has shape {:?}, obs has {:?}", t.dims(), obs.dims());
        }
    }
    let (bm, n_act) = mean_obs.dims2()?;
    if bm != b || log_std.elem_count() != n_act {
        candle_core::bail!(
            "L2C2: mean_obs {:?} / log_std {:?} do not fit {b} rows of {n_act} actions",
            mean_obs.dims(),
            log_std.dims()
        );
    }
    if is_off(cfg) {
        return zero_terms(obs);
    }
    let mask = row_mask(not_done, b)?;

    let succ = masked_successor(obs, next_obs, &mask)?;
    let bar = (obs + ((succ - obs)? * u)?)?;
    let (lam_pi, lam_v) = sample_weights(u, cfg)?;

    let mean_bar = mean(&bar)?;
    if mean_bar.dims() != mean_obs.dims() {
        candle_core::bail!("L2C2: mean returned {:?}, expected {:?}", mean_bar.dims(), mean_obs.dims());
    }
    let d_pi = hellinger_sq_same_std(mean_obs, &mean_bar, log_std)?;
    let v = column(value_obs, b, "value_obs")?;
    let v_bar = column(&value(&bar)?, b, "value(s̄)")?;
    let d_v = (v - v_bar)?.abs()?.affine(0.5, 0.0)?;

    Ok(L2C2Terms { actor: valid_row_mean(&(lam_pi * d_pi)?, &mask)?, critic: valid_row_mean(&(lam_v * d_v)?, &mask)? })
}

/// The per-sample weights (λ_π, λ_V), each `(B,)`, for interpolation factors u `(B, n_obs)`:
/// d = ‖u_b‖_∞ + ε, λ_π = ελ_U/d, λ_V = βλ_π/d. Constants (no gradient). For ‖u_b‖_∞ ≤ w,
/// λ_π ∈ [λ_D, λ_U]. Requires ε > 0 (with ε = 0 and u = 0 it is 0/0).
pub fn sample_weights(u: &Tensor, cfg: &L2C2Config) -> Result<(Tensor, Tensor)> {
    let eps = cfg.epsilon();
    let d = (u.detach().abs()?.max(1)? + eps)?;
    let lam_pi = d.recip()?.affine(eps * cfg.lambda_upper, 0.0)?;
    let lam_v = (lam_pi.affine(cfg.beta, 0.0)? / &d)?;
    Ok((lam_pi, lam_v))
}

/// Squared Hellinger distance per row between N(μ_b, diag σ²) and N(μ̄_b, diag σ²), σ =
/// exp(log_std): 1 − exp(−Σ_j (μ_bj − μ̄_bj)²/(8σ_j²)). The 1 − exp(−x) step runs in f64:
/// in f32 it would round x ≲ 1e-7 (typical for nearby states) to 0 in the value; the
/// gradient, exp(−x)·dx, is accurate either way.
pub fn hellinger_sq_same_std(mu: &Tensor, mu_bar: &Tensor, log_std: &Tensor) -> Result<Tensor> {
    let n_act = mu.dims2()?.1;
    let eight_var = log_std.reshape(n_act)?.affine(2.0, 0.0)?.exp()?.affine(8.0, 0.0)?;
    let x = (mu - mu_bar)?.sqr()?.broadcast_div(&eight_var)?.sum(1)?;
    x.to_dtype(DType::F64)?.neg()?.exp()?.affine(-1.0, 1.0)?.to_dtype(DType::F32)
}

/// ε = 0 or w = 0: the formulas give exactly zero (λ = 0, or s̄ = s), so skip the work.
fn is_off(cfg: &L2C2Config) -> bool {
    cfg.epsilon() == 0.0 || cfg.half_width() == 0.0
}

fn zero_terms(obs: &Tensor) -> Result<L2C2Terms> {
    let zero = Tensor::zeros((), DType::F32, obs.device())?;
    Ok(L2C2Terms { actor: zero.clone(), critic: zero })
}

fn column(v: &Tensor, b: usize, name: &str) -> Result<Tensor> {
    if v.elem_count() != b || v.rank() > 2 {
        candle_core::bail!("L2C2: {name} must have shape ({b},) or ({b}, 1), got {:?}", v.dims());
    }
    v.reshape(b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use rand::SeedableRng;

    const A: [[f32; 3]; 2] = [[1.0, 2.0, 0.0], [0.0, -1.0, 3.0]];
    const C: [f32; 3] = [0.5, -1.0, 2.0];
    const OBS: [[f32; 3]; 2] = [[0.5, 1.0, -1.0], [1.0, 0.0, 2.0]];
    // s' − s: row 0 (1, −2, −2), row 1 (2, −4, −4).
    const NEXT: [[f32; 3]; 2] = [[1.5, -1.0, -3.0], [3.0, -4.0, -2.0]];
    const U: [[f32; 3]; 2] = [[0.5, -0.25, 0.1], [0.2, 0.1, -0.05]];

    /// μ(s) = s Aᵀ.
    fn mean(x: &Tensor) -> Result<Tensor> {
        x.matmul(&Tensor::new(&A, &Device::Cpu)?.t()?)
    }

    /// V(s) = s·c, shape (n, 1) like a critic head.
    fn value(x: &Tensor) -> Result<Tensor> {
        x.matmul(&Tensor::new(&C, &Device::Cpu)?.unsqueeze(1)?)
    }

    fn t2(rows: &[[f32; 3]]) -> Tensor {
        Tensor::from_vec(rows.concat(), (rows.len(), 3), &Device::Cpu).unwrap()
    }

    fn t1(v: &[f32]) -> Tensor {
        Tensor::new(v, &Device::Cpu).unwrap()
    }

    fn scalar(t: &Tensor) -> f64 {
        t.to_scalar::<f32>().unwrap() as f64
    }

    /// σ_π = (0.5, 1).
    fn log_std() -> Tensor {
        t1(&[0.5f32.ln(), 0.0])
    }

    fn run(obs: &Tensor, next: &Tensor, nd: &Tensor, u: &Tensor, cfg: &L2C2Config) -> L2C2Terms {
        let (mo, vo) = (mean(obs).unwrap(), value(obs).unwrap());
        l2c2_terms_with_u(&mean, &value, obs, next, nd, &mo, &vo, &log_std(), cfg, u).unwrap()
    }

    #[test]
    fn terms_match_hand_computation() {
        let cfg = L2C2Config::robotics(); // σ 1, λ_D 0.01, λ_U 1, β 0.1
        let terms = run(&t2(&OBS), &t2(&NEXT), &t1(&[1.0, 1.0]), &t2(&U), &cfg);

        let eps = 0.01 / (1.0 - 0.01); // = 1/99
        // Δs = (s' − s) ⊙ u: row 0 (0.5, 0.5, −0.2), row 1 (0.4, −0.4, 0.2).
        // AΔs: row 0 (0.5 + 1.0, −0.5 − 0.6) = (1.5, −1.1); row 1 (0.4 − 0.8, 0.4 + 0.6) = (−0.4, 1.0).
        // 8σ_π² = (2, 8): x0 = 2.25/2 + 1.21/8 = 1.27625, x1 = 0.16/2 + 1/8 = 0.205.
        let d_pi = [1.0 - (-1.27625f64).exp(), 1.0 - (-0.205f64).exp()];
        // c·Δs: row 0 0.25 − 0.5 − 0.4 = −0.65, row 1 0.2 + 0.4 + 0.4 = 1.0.
        let d_v = [0.65 / 2.0, 1.0 / 2.0];
        // ‖u‖_∞: 0.5 and 0.2.
        let d = [0.5 + eps, 0.2 + eps];
        let lam_pi = [eps * 1.0 / d[0], eps * 1.0 / d[1]];
        let lam_v = [0.1 * lam_pi[0] / d[0], 0.1 * lam_pi[1] / d[1]];
        let actor = (lam_pi[0] * d_pi[0] + lam_pi[1] * d_pi[1]) / 2.0;
        let critic = (lam_v[0] * d_v[0] + lam_v[1] * d_v[1]) / 2.0;

        let (a, c) = (scalar(&terms.actor), scalar(&terms.critic));
        assert!((a - actor).abs() < 1e-5 * actor, "actor {a} vs {actor}");
        assert!((c - critic).abs() < 1e-5 * critic, "critic {c} vs {critic}");
        assert!((scalar(&terms.total().unwrap()) - (actor + critic)).abs() < 1e-7);
        assert_eq!(terms.actor.dims(), &[] as &[usize]);
    }

    #[test]
    fn seeded_draw_is_reproduced() {
        let cfg = L2C2Config::default();
        let (obs, next, nd) = (t2(&OBS), t2(&NEXT), t1(&[1.0, 1.0]));
        let (mo, vo) = (mean(&obs).unwrap(), value(&obs).unwrap());
        let mut rng = Rng::seed_from_u64(11);
        let got = l2c2_terms(&mean, &value, &obs, &next, &nd, &mo, &vo, &log_std(), &cfg, &mut rng).unwrap();
        let again = l2c2_terms(&mean, &value, &obs, &next, &nd, &mo, &vo, &log_std(), &cfg, &mut rng).unwrap();

        let mut twin = Rng::seed_from_u64(11);
        let u = Tensor::from_vec(init::uniform(6, cfg.half_width(), &mut twin), (2, 3), &Device::Cpu).unwrap();
        let expect = run(&obs, &next, &nd, &u, &cfg);
        assert_eq!(scalar(&got.actor), scalar(&expect.actor));
        assert_eq!(scalar(&got.critic), scalar(&expect.critic));
        assert_ne!(scalar(&got.actor), scalar(&again.actor), "u must be redrawn every call");
    }

    #[test]
    fn done_rows_contribute_nothing() {
        let cfg = L2C2Config::default();
        let only_first = run(&t2(&OBS[..1]), &t2(&NEXT[..1]), &t1(&[1.0]), &t2(&U[..1]), &cfg);
        for garbage in [1e6f32, f32::NAN, f32::INFINITY] {
            let next = t2(&[NEXT[0], [garbage, -garbage, garbage]]);
            let terms = run(&t2(&OBS), &next, &t1(&[1.0, 0.0]), &t2(&U), &cfg);
            // Valid-row mean: the 2-row batch with row 1 masked equals the 1-row batch.
            assert_eq!(scalar(&terms.actor), scalar(&only_first.actor), "garbage {garbage}");
            assert_eq!(scalar(&terms.critic), scalar(&only_first.critic), "garbage {garbage}");
        }
        let none = run(&t2(&OBS), &t2(&NEXT), &t1(&[0.0, 0.0]), &t2(&U), &cfg);
        assert_eq!((scalar(&none.actor), scalar(&none.critic)), (0.0, 0.0));
    }

    #[test]
    fn lambda_lower_zero_is_an_exact_noop_and_flagged() {
        let paper = L2C2Config::paper_gymnasium();
        assert_eq!(paper, L2C2Config { sigma: 1.0, lambda_lower: 0.0, lambda_upper: 1.0, beta: 0.1 });
        assert!(paper.validate().is_ok());
        assert!(paper.is_noop().is_some());
        let (obs, next, nd) = (t2(&OBS), t2(&NEXT), t1(&[1.0, 1.0]));
        let (mo, vo) = (mean(&obs).unwrap(), value(&obs).unwrap());
        let mut rng = Rng::seed_from_u64(5);
        let terms = l2c2_terms(&mean, &value, &obs, &next, &nd, &mo, &vo, &log_std(), &paper, &mut rng).unwrap();
        assert_eq!((scalar(&terms.actor), scalar(&terms.critic)), (0.0, 0.0));
        assert_eq!(scalar(&run(&obs, &next, &nd, &t2(&U), &paper).total().unwrap()), 0.0);
        // σ = 0 likewise.
        let sigma0 = L2C2Config { sigma: 0.0, ..L2C2Config::default() };
        assert!(sigma0.is_noop().is_some());
        let terms = l2c2_terms(&mean, &value, &obs, &next, &nd, &mo, &vo, &log_std(), &sigma0, &mut rng).unwrap();
        assert_eq!(scalar(&terms.total().unwrap()), 0.0);
    }

    #[test]
    fn presets_and_validation() {
        let d = L2C2Config::default();
        assert_eq!(d, L2C2Config { lambda_lower: 0.01, ..L2C2Config::paper_gymnasium() });
        assert_eq!(d, L2C2Config::robotics());
        assert!(d.is_noop().is_none() && d.validate().is_ok());
        assert!((d.epsilon() - 1.0 / 99.0).abs() < 1e-15);
        assert_eq!(d.half_width(), 1.0);
        // λ_U ≤ σλ_D: ε undefined or negative.
        assert!(L2C2Config { lambda_upper: 0.01, ..d.clone() }.validate().is_err());
        assert!(L2C2Config { sigma: 2.0, lambda_lower: 0.5, lambda_upper: 1.0, beta: 0.1 }.validate().is_err());
        assert!(L2C2Config { lambda_upper: 0.0, lambda_lower: 0.0, ..d.clone() }.validate().is_err());
        // λ_U < λ_D with σ < 1: ε > 0 but w < 0.
        assert!(L2C2Config { sigma: 0.5, lambda_lower: 0.5, lambda_upper: 0.3, beta: 0.1 }.validate().is_err());
        assert!(L2C2Config { beta: -1.0, ..d.clone() }.validate().is_err());
        let mut rng = Rng::seed_from_u64(0);
        let obs = t2(&OBS);
        let (mo, vo) = (mean(&obs).unwrap(), value(&obs).unwrap());
        let bad = L2C2Config { lambda_upper: 0.005, ..d };
        assert!(l2c2_terms(&mean, &value, &obs, &obs, &t1(&[1.0, 1.0]), &mo, &vo, &log_std(), &bad, &mut rng).is_err());
    }

    #[test]
    fn actor_weight_lies_between_the_bounds() {
        let mut rng = Rng::seed_from_u64(9);
        for cfg in [
            L2C2Config::default(),
            L2C2Config { sigma: 0.5, lambda_lower: 0.1, lambda_upper: 2.0, beta: 0.1 },
            L2C2Config { sigma: 3.0, lambda_lower: 0.05, lambda_upper: 1.0, beta: 0.3 },
        ] {
            let w = cfg.half_width();
            let (lo, hi) = (cfg.lambda_lower, cfg.lambda_upper);
            // Random u in [−w, w], plus the two extremes u = 0 (→ λ_U) and ‖u‖_∞ = w (→ λ_D).
            let mut vals = init::uniform(64 * 4, w, &mut rng);
            vals.extend([0.0; 4]);
            vals.extend([w as f32, 0.0, -0.3 * w as f32, 0.0]);
            let u = Tensor::from_vec(vals, (66, 4), &Device::Cpu).unwrap();
            let (lam_pi, lam_v) = sample_weights(&u, &cfg).unwrap();
            let lam_pi = lam_pi.to_vec1::<f32>().unwrap();
            let lam_v = lam_v.to_vec1::<f32>().unwrap();
            for (p, v) in lam_pi.iter().zip(&lam_v) {
                let p = *p as f64;
                assert!(p >= lo * (1.0 - 1e-5) && p <= hi * (1.0 + 1e-5), "{cfg:?}: λ_π {p} outside [{lo}, {hi}]");
                assert!(*v > 0.0 && v.is_finite());
            }
            assert!((lam_pi[64] as f64 - hi).abs() < 1e-5 * hi, "u = 0 gives λ_U: {}", lam_pi[64]);
            assert!((lam_pi[65] as f64 - lo).abs() < 1e-5 * hi, "‖u‖ = w gives λ_D: {}", lam_pi[65]);
        }
    }

    #[test]
    fn hellinger_closed_form_matches_the_integral() {
        // 1-D check against a numerical ∫√(p q): μ 0 vs 0.7, σ 0.4.
        let (m1, m2, s) = (0.0f64, 0.7, 0.4);
        let pdf = |x: f64, m: f64| (-(x - m).powi(2) / (2.0 * s * s)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt());
        let h = 1e-4;
        let bc: f64 = (-60_000..60_000).map(|i| i as f64 * h).map(|x| (pdf(x, m1) * pdf(x, m2)).sqrt() * h).sum();
        let got = hellinger_sq_same_std(
            &Tensor::new(&[[m1 as f32]], &Device::Cpu).unwrap(),
            &Tensor::new(&[[m2 as f32]], &Device::Cpu).unwrap(),
            &t1(&[(s as f32).ln()]),
        )
        .unwrap()
        .to_vec1::<f32>()
        .unwrap()[0] as f64;
        assert!((got - (1.0 - bc)).abs() < 1e-6, "{got} vs {}", 1.0 - bc);
    }

    /// Trainable linear actor mean (2×3), critic (1×3) and log_std (2).
    struct Nets {
        w: Var,
        c: Var,
        log_std: Var,
    }

    impl Nets {
        fn new() -> Self {
            let w = Var::from_tensor(&Tensor::new(&[[0.3f32, -0.2, 0.5], [0.1, 0.4, -0.6]], &Device::Cpu).unwrap())
                .unwrap();
            let c = Var::from_tensor(&Tensor::new(&[[0.2f32], [-0.5], [0.7]], &Device::Cpu).unwrap()).unwrap();
            let log_std = Var::from_tensor(&t1(&[-0.5, 0.0])).unwrap();
            Self { w, c, log_std }
        }

        fn grads(&self, obs: &Tensor, next: &Tensor, nd: &Tensor) -> Vec<Vec<f32>> {
            let mean = |x: &Tensor| x.matmul(&self.w.as_tensor().t()?);
            let value = |x: &Tensor| x.matmul(self.c.as_tensor());
            let (mo, vo) = (mean(obs).unwrap(), value(obs).unwrap());
            let mut rng = Rng::seed_from_u64(4);
            let cfg = L2C2Config::default();
            let terms =
                l2c2_terms(&mean, &value, obs, next, nd, &mo, &vo, self.log_std.as_tensor(), &cfg, &mut rng).unwrap();
            let g = terms.total().unwrap().backward().unwrap();
            [&self.w, &self.c, &self.log_std]
                .iter()
                .map(|v| {
                    g.get(v.as_tensor()).map(|t| t.flatten_all().unwrap().to_vec1::<f32>().unwrap()).unwrap_or_default()
                })
                .collect()
        }
    }

    #[test]
    fn gradients_reach_actor_and_critic_and_stay_finite_at_zero_distance() {
        let nets = Nets::new();
        let g = nets.grads(&t2(&OBS), &t2(&NEXT), &t1(&[1.0, 1.0]));
        for (name, gi) in ["W", "c", "log_std"].iter().zip(&g) {
            assert!(!gi.is_empty() && gi.iter().all(|x| x.is_finite()), "{name}: {gi:?}");
            assert!(gi.iter().any(|x| x.abs() > 1e-7), "{name}: no gradient {gi:?}");
        }
        // s' = s: s̄ = s, every distance is 0 (|·| and the Hellinger term at their minimum).
        let g = nets.grads(&t2(&OBS), &t2(&OBS), &t1(&[1.0, 1.0]));
        assert!(g.iter().flatten().all(|x| x.is_finite()), "{g:?}");
        // A masked row with a NaN successor does not poison the gradient.
        let g = nets.grads(&t2(&OBS), &t2(&[NEXT[0], [f32::NAN; 3]]), &t1(&[1.0, 0.0]));
        assert!(g.iter().flatten().all(|x| x.is_finite()), "{g:?}");
    }
}
