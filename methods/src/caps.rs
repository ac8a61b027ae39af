//! CAPS, Conditioning for Action Policy Smoothness (Mysore, Mabsout, Mancuso, Saenko; ICRA 2021),
//! as the seed paper (Christmann et al., arXiv:2410.16632, eq. "caps") uses it on PPO:
//!
//! ```text
//! L_T = D(μ(s_t), μ(s_{t+1}))            temporal: consecutive states
//! L_S = D(μ(s_t), μ(s̄_t)),  s̄_t ~ N(s_t, σ²I)   spatial: a Gaussian neighbour
//! L_CAPS = λ_T L_T + λ_S L_S             added to the PPO loss (actor only)
//! ```
//!
//! Conventions (docs/methods.md §2.2–2.4):
//! * μ is the deterministic actor mean. The state-independent log-std and the critic are not
//!   touched ("CAPS modifies only the actor loss function", CAPS thesis).
//! * D is configurable, [`CapsDistance`] (docs/methods.md §2.3):
//!   - `l2`: the unsquared Euclidean distance per sample, averaged over the batch, as the CAPS
//!     thesis words it ("In practice, we use Euclidean distances for D_T and D_S", §2.1). Its
//!     gradient has a constant size (1/B per row, whatever the gap): a total-variation-like
//!     penalty that keeps pulling even when the actions are already close.
//!   - `mse`: mean over the batch **and** the action dims of the squared difference, PyTorch's
//!     `F.mse_loss`, as public SB3 ports compute it.
//!   - `half_mse`: ½·`mse`, exactly the ASAP port's `0.5*F.mse_loss` (§2.3). The default: it
//!     is the form that comes closest to the paper's Pendulum CAPS row (measurements at
//!     [`CapsDistance`]).
//!
//!   The forms differ by more than a constant factor (squared vs unsquared, and a 1/n_act), so
//!   **λ values do not carry between them**: the paper's λ_T 0.1 / λ_S 0.5 mean something else
//!   under each.
//! * s_{t+1} is the true successor from rollout storage, never a neighbouring row of a shuffled
//!   minibatch (the ASAP port's bug, §2.4), and transitions that cross an episode boundary are
//!   masked out of L_T.
//! * ε is drawn from the caller's seeded RNG, fresh on every call (candle's RNG cannot be seeded).
//!   σ is in the units of the network input, i.e. after observation normalisation if the
//!   normaliser feeds the network (§2.4; the seed paper does not say).

use crate::{Rng, init};
use candle_core::{DType, Result, Tensor};
use serde::{Deserialize, Serialize};

/// CAPS hyperparameters. `Default` is the seed paper's Gymnasium column.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CapsConfig {
    /// Standard deviation of the spatial perturbation s̄ = s + σ·ε, in network-input units.
    pub sigma: f64,
    /// Weight of the temporal term L_T.
    pub lambda_t: f64,
    /// Weight of the spatial term L_S.
    pub lambda_s: f64,
    /// The distance D of both terms. λ_T and λ_S do not carry between distances.
    pub distance: CapsDistance,
}

/// The distance D(μ, μ̄) between two action-mean batches `(B, n_act)`, before the mean over rows
/// (docs/methods.md §2.3). λ values tuned for one form do not carry to another.
///
/// Default `half_mse`, chosen by measurement: Pendulum, 150k steps, the paper's λ_T 0.1 / λ_S 0.5 /
/// σ 0.1, seeds 0–2, 100 evaluation episodes each, against Vanilla's −941±23 on the same seeds
/// (paper: CAPS −940±51 with Sm 0.95× Vanilla's):
/// `l2` −1213±15 at 0.02× Vanilla's Sm (smoothed into a near-constant action), `mse` −1042±50 at
/// 0.63×, `half_mse` −977±16 at 0.77×. `half_mse` is the closest to the paper on both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CapsDistance {
    /// ‖μ_b − μ̄_b‖₂ per row (the CAPS thesis' "Euclidean distance"); gradient of unit norm per
    /// row whatever the gap.
    L2,
    /// mean_j (μ_bj − μ̄_bj)² per row, so that the mean over rows is `F.mse_loss` (mean over batch
    /// and action dims), as public SB3 ports compute it.
    Mse,
    /// ½·`mse`: ASAP's `0.5*F.mse_loss(pi_s, pi_s_next)`. The default.
    #[default]
    HalfMse,
}

impl CapsDistance {
    /// Per-row distance of the difference `d = μ − μ̄` `(B, n_act) → (B,)`; the batch mean of it
    /// is the CAPS term.
    pub fn rows(self, d: &Tensor) -> Result<Tensor> {
        match self {
            Self::L2 => l2_rows(d),
            Self::Mse => d.sqr()?.mean(1),
            Self::HalfMse => d.sqr()?.mean(1)?.affine(0.5, 0.0),
        }
    }
}

impl Default for CapsConfig {
    /// Seed paper Table "Hyperparameters used during training", CAPS × Gymnasium:
    /// σ 0.1, λ_T 0.1, λ_S 0.5 (taken there from the original CAPS paper).
    fn default() -> Self {
        Self { sigma: 0.1, lambda_t: 0.1, lambda_s: 0.5, distance: CapsDistance::default() }
    }
}

impl CapsConfig {
    /// Seed paper, CAPS × ShadowHand / Motion Imitation / Velocity / Handstand (all equal):
    /// σ 0.2, λ_T 0.01, λ_S 0.05. Also the third-party ASAP `caps_sac.py` defaults.
    pub fn robotics() -> Self {
        Self { sigma: 0.2, lambda_t: 0.01, lambda_s: 0.05, distance: CapsDistance::default() }
    }

    /// Every value must be finite and non-negative (a negative λ would reward jerkiness).
    pub fn validate(&self) -> std::result::Result<(), String> {
        for (name, v) in [("sigma", self.sigma), ("lambda_t", self.lambda_t), ("lambda_s", self.lambda_s)] {
            if !v.is_finite() || v < 0.0 {
                return Err(format!("CAPS {name} must be finite and >= 0, got {v}"));
            }
        }
        Ok(())
    }

    /// A warning when this configuration makes CAPS contribute nothing to the loss, so a run
    /// labelled "CAPS" would silently be Vanilla PPO: both weights zero, or the temporal weight
    /// zero while σ = 0 makes s̄ = s and hence L_S ≡ 0.
    pub fn is_noop(&self) -> Option<String> {
        if self.lambda_t == 0.0 && self.lambda_s == 0.0 {
            Some("CAPS is disabled: lambda_t = lambda_s = 0, the run is Vanilla PPO".into())
        } else if self.lambda_t == 0.0 && self.sigma == 0.0 {
            Some("CAPS is disabled: lambda_t = 0 and sigma = 0 (s̄ = s, so L_S = 0), the run is Vanilla PPO".into())
        } else {
            None
        }
    }
}

/// The two unweighted CAPS terms of one minibatch, as 0-d f32 tensors carrying the graph.
#[derive(Debug, Clone)]
pub struct CapsTerms {
    /// L_T: mean over the valid (not-done) rows of D(μ(s), μ(s')).
    pub temporal: Tensor,
    /// L_S: mean over all rows of D(μ(s), μ(s + σε)).
    pub spatial: Tensor,
}

impl CapsTerms {
    /// λ_T·L_T + λ_S·L_S, the term added to the PPO loss.
    pub fn total(&self, cfg: &CapsConfig) -> Result<Tensor> {
        self.temporal.affine(cfg.lambda_t, 0.0)? + self.spatial.affine(cfg.lambda_s, 0.0)?
    }
}

/// The CAPS terms for one minibatch, drawing ε ~ N(0, I) (shape of `obs`) from `rng`.
///
/// * `mean`: the actor mean network, `(n, n_obs) → (n, n_act)`, row-wise (each output row
///   depends only on its input row). It is called **once**, on `[s'; s̄]` stacked (2B rows), so
///   networks with per-forward costs (LipsNet's Jacobian) pay one forward, not two.
/// * `obs` s `(B, n_obs)`; `next_obs` the true successor s' `(B, n_obs)` from rollout storage.
/// * `not_done` `(B,)` (or `(B, 1)`): 1 − done_t, 0 where s' is not the successor of s (episode
///   boundary). Those rows contribute nothing to L_T whatever `next_obs` holds there, even
///   NaN or ±inf: s' is replaced by s before μ is evaluated, then the row is weighted by 0.
/// * `mean_obs` = μ(s) `(B, n_act)`, the caller's own forward (reused, not recomputed). It
///   must be the live tensor, not detached: the gradient flows through all three μ
///   evaluations, as in the paper.
///
/// Normalisers: L_T = Σ_b m_b D_b(μ(s_b), μ(s'_b)) / max(Σ_b m_b, 1), the mean over **valid**
/// rows (D_b the per-row distance of [`CapsDistance::rows`]), rather than docs/methods.md §2.2's
/// literal mean over all rows of (D_b·m_b). With the
/// all-rows mean the effective λ_T would shrink by the fraction of valid rows, so it would vary
/// between minibatches and be weakest exactly when episodes are short (early training, frequent
/// falls); the valid-row mean keeps λ_T a per-transition weight. The max(·, 1) only matters
/// when no row is valid (then L_T = 0, not NaN). L_S needs no mask (s̄ always exists) and is
/// the plain mean over all B rows.
pub fn caps_terms(
    mean: &dyn Fn(&Tensor) -> Result<Tensor>,
    obs: &Tensor,
    next_obs: &Tensor,
    not_done: &Tensor,
    mean_obs: &Tensor,
    cfg: &CapsConfig,
    rng: &mut Rng,
) -> Result<CapsTerms> {
    let noise = Tensor::from_vec(init::standard_normal(obs.elem_count(), rng), obs.shape(), obs.device())?;
    caps_terms_with_noise(mean, obs, next_obs, not_done, mean_obs, cfg, &noise)
}

/// CAPS as a regulariser of PPO, with these settings: λ_T·L_T and λ_S·L_S.
impl crate::regularizer::LossTerms for CapsConfig {
    fn name(&self) -> &'static str {
        "caps"
    }

    fn check(&self) -> std::result::Result<Vec<String>, String> {
        self.validate()?;
        Ok(self.is_noop().into_iter().collect())
    }

    fn loss_terms(&self, b: &crate::regularizer::Minibatch, rng: &mut Rng) -> Result<Vec<(&'static str, Tensor)>> {
        let t = caps_terms(b.mean, b.obs, b.next_obs, b.not_done, b.mean_obs, self, rng)?;
        Ok(vec![("caps_temporal", (t.temporal * self.lambda_t)?), ("caps_spatial", (t.spatial * self.lambda_s)?)])
    }
}

/// [`caps_terms`] with the standard-normal draw ε `(B, n_obs)` given explicitly
/// (s̄ = s + σ·ε), so tests can reproduce the value by hand.
pub fn caps_terms_with_noise(
    mean: &dyn Fn(&Tensor) -> Result<Tensor>,
    obs: &Tensor,
    next_obs: &Tensor,
    not_done: &Tensor,
    mean_obs: &Tensor,
    cfg: &CapsConfig,
    noise: &Tensor,
) -> Result<CapsTerms> {
    let (b, _) = obs.dims2()?;
    check_same(obs, next_obs, "next_obs")?;
    check_same(obs, noise, "noise")?;
    let (bm, _) = mean_obs.dims2()?;
    if bm != b {
        candle_core::bail!("CAPS: mean_obs has {bm} rows, obs has {b}");
    }
    let mask = row_mask(not_done, b)?;

    let succ = masked_successor(obs, next_obs, &mask)?;
    let perturbed = (obs + noise.affine(cfg.sigma, 0.0)?)?;
    let both = mean(&Tensor::cat(&[&succ, &perturbed], 0)?)?;
    if both.dims() != [2 * b, mean_obs.dims()[1]] {
        candle_core::bail!(
            "CAPS: mean returned {:?} for {} rows, expected (_, {})",
            both.dims(),
            2 * b,
            mean_obs.dims()[1]
        );
    }
    let mean_next = both.narrow(0, 0, b)?;
    let mean_bar = both.narrow(0, b, b)?;

    let temporal = valid_row_mean(&cfg.distance.rows(&(mean_obs - mean_next)?)?, &mask)?;
    let spatial = cfg.distance.rows(&(mean_obs - mean_bar)?)?.mean_all()?;
    Ok(CapsTerms { temporal, spatial })
}

/// Per-row Euclidean norm `(B, k) → (B,)`, exact in value, with a zero gradient at a zero row.
///
/// Why not `sqrt(Σd² + 1e-12)`: that adds up to 1e-6 to every distance (a constant offset in
/// the logged loss, and a value that no longer matches the paper's formula), and rounds the
/// kink of ‖·‖ at 0. The plain `sqrt(Σd²)` has an infinite derivative at Σd² = 0, and candle's
/// chain rule then multiplies inf by the zero gradient of Σd² → NaN. So rows with Σd² = 0 take
/// the square root of a dummy 1 (whose gradient is discarded) and are then replaced by 0: the
/// value is exactly ‖d‖₂, and the gradient at d = 0 is 0, a valid subgradient of the norm.
/// Such rows are common: masked transitions (s' := s), repeated states, σ = 0. The test is
/// `Σd² == 0`, not `Σd² > 0`, so a NaN row stays NaN instead of being silently zeroed.
pub fn l2_rows(d: &Tensor) -> Result<Tensor> {
    let sq = d.sqr()?.sum(1)?;
    let zero = sq.eq(0.0)?;
    let safe = zero.where_cond(&sq.ones_like()?, &sq)?.sqrt()?;
    zero.where_cond(&sq.zeros_like()?, &safe)
}

/// The done mask as a `(B,)` f32 tensor; `(B,)` and `(B, 1)` inputs are accepted.
pub(crate) fn row_mask(not_done: &Tensor, b: usize) -> Result<Tensor> {
    if not_done.elem_count() != b || not_done.rank() > 2 {
        candle_core::bail!("not_done must have shape ({b},), got {:?}", not_done.dims());
    }
    not_done.reshape(b)?.to_dtype(DType::F32)
}

/// s' where the row is valid (`mask > 0`), s elsewhere: an invalid row's s' is never fed to a
/// network, so garbage there (NaN, ±inf, the next episode's reset state) cannot leak through
/// 0·NaN = NaN into the loss or the gradient.
pub(crate) fn masked_successor(obs: &Tensor, next_obs: &Tensor, mask: &Tensor) -> Result<Tensor> {
    let valid = mask.gt(0.0)?.unsqueeze(1)?.broadcast_as(obs.shape())?.contiguous()?;
    valid.where_cond(next_obs, obs)
}

/// Σ_b m_b x_b / max(Σ_b m_b, 1): the mean over valid rows (0 if none is valid). The
/// per-row weights are constants, so no gradient flows into the mask.
pub(crate) fn valid_row_mean(x: &Tensor, mask: &Tensor) -> Result<Tensor> {
    let n_valid = mask.sum_all()?.to_scalar::<f32>()? as f64;
    (x * mask)?.sum_all()?.affine(1.0 / n_valid.max(1.0), 0.0)
}

fn check_same(obs: &Tensor, other: &Tensor, name: &str) -> Result<()> {
    if other.dims() != obs.dims() {
        candle_core::bail!("{name} has shape {:?}, obs has {:?}", other.dims(), obs.dims());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};
    use rand::SeedableRng;
    use std::cell::Cell;

    const A: [[f32; 3]; 2] = [[1.0, 2.0, 0.0], [0.0, -1.0, 3.0]];

    /// The Gymnasium column with the thesis' unsquared L2 distance (the hand values below).
    fn l2_cfg() -> CapsConfig {
        CapsConfig { distance: CapsDistance::L2, ..CapsConfig::default() }
    }

    /// μ(s) = s Aᵀ with the fixed 2×3 matrix `A`.
    fn linear_mean(x: &Tensor) -> Result<Tensor> {
        let a = Tensor::new(&A, &Device::Cpu)?;
        x.matmul(&a.t()?)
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

    // s − s' = (−1, 2, 2) → A(s − s') = (−1 + 4, −2 + 6) = (3, 4), norm 5.
    // s − s' = (−2, 4, 4) → A(s − s') = (6, 8), norm 10.
    const OBS: [[f32; 3]; 2] = [[0.5, 1.0, -1.0], [1.0, 0.0, 2.0]];
    const NEXT: [[f32; 3]; 2] = [[1.5, -1.0, -3.0], [3.0, -4.0, -2.0]];
    // A ε: row 0 (2 + 2, −1 + 3) = (4, 2), norm √20; row 1 (0, 3), norm 3.
    const NOISE: [[f32; 3]; 2] = [[2.0, 1.0, 1.0], [0.0, 0.0, 1.0]];

    #[test]
    fn terms_match_hand_computation() {
        let cfg = l2_cfg(); // σ 0.1
        let obs = t2(&OBS);
        let mean_obs = linear_mean(&obs).unwrap();
        let terms =
            caps_terms_with_noise(&linear_mean, &obs, &t2(&NEXT), &t1(&[1.0, 1.0]), &mean_obs, &cfg, &t2(&NOISE))
                .unwrap();
        // L_T = (5 + 10) / 2; L_S = mean_b ‖A(σε_b)‖ = σ(√20 + 3) / 2.
        let lt = (5.0 + 10.0) / 2.0;
        let ls = 0.1 * (20f64.sqrt() + 3.0) / 2.0;
        assert!((scalar(&terms.temporal) - lt).abs() < 1e-5, "L_T {}", scalar(&terms.temporal));
        assert!((scalar(&terms.spatial) - ls).abs() < 1e-6, "L_S {}", scalar(&terms.spatial));
        let total = scalar(&terms.total(&cfg).unwrap());
        assert!((total - (0.1 * lt + 0.5 * ls)).abs() < 1e-5, "total {total}");
        assert_eq!(terms.temporal.dims(), &[] as &[usize]);
    }

    #[test]
    fn seeded_noise_is_reproduced_and_fresh_per_call() {
        let cfg = CapsConfig::robotics();
        let obs = t2(&OBS);
        let next = t2(&NEXT);
        let nd = t1(&[1.0, 1.0]);
        let mean_obs = linear_mean(&obs).unwrap();
        let mut rng = Rng::seed_from_u64(7);
        let first = caps_terms(&linear_mean, &obs, &next, &nd, &mean_obs, &cfg, &mut rng).unwrap();
        let second = caps_terms(&linear_mean, &obs, &next, &nd, &mean_obs, &cfg, &mut rng).unwrap();

        let mut twin = Rng::seed_from_u64(7);
        let noise = Tensor::from_vec(init::standard_normal(6, &mut twin), (2, 3), &Device::Cpu).unwrap();
        let expect = caps_terms_with_noise(&linear_mean, &obs, &next, &nd, &mean_obs, &cfg, &noise).unwrap();
        assert_eq!(scalar(&first.spatial), scalar(&expect.spatial));
        assert_eq!(scalar(&first.temporal), scalar(&expect.temporal));
        assert_ne!(scalar(&first.spatial), scalar(&second.spatial), "noise must be redrawn every call");
    }

    #[test]
    fn mean_is_called_once_and_mean_obs_is_reused() {
        let calls = Cell::new(0);
        let rows = Cell::new(0);
        let counting = |x: &Tensor| {
            calls.set(calls.get() + 1);
            rows.set(x.dims()[0]);
            linear_mean(x)
        };
        let obs = t2(&OBS);
        // A deliberately wrong μ(s): if it is used (not recomputed), L_T changes accordingly.
        let mean_obs = (linear_mean(&obs).unwrap() + 1.0).unwrap();
        let next = obs.clone();
        let terms =
            caps_terms_with_noise(&counting, &obs, &next, &t1(&[1.0, 1.0]), &mean_obs, &l2_cfg(), &t2(&NOISE)).unwrap();
        assert_eq!((calls.get(), rows.get()), (1, 4));
        // s' = s, so L_T = ‖(1, 1)‖ = √2 comes only from the offset in mean_obs.
        assert!((scalar(&terms.temporal) - 2f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn done_rows_do_not_contribute_to_the_temporal_term() {
        let obs = t2(&OBS);
        let mean_obs = linear_mean(&obs).unwrap();
        let nd = t1(&[1.0, 0.0]);
        for garbage in [1e6f32, f32::NAN, f32::INFINITY] {
            let next = t2(&[NEXT[0], [garbage, -garbage, garbage]]);
            let terms =
                caps_terms_with_noise(&linear_mean, &obs, &next, &nd, &mean_obs, &l2_cfg(), &t2(&NOISE)).unwrap();
            // Only row 0 is valid: Σ m_b ‖·‖ / Σ m_b = 5 / 1.
            assert!((scalar(&terms.temporal) - 5.0).abs() < 1e-5, "garbage {garbage}: {}", scalar(&terms.temporal));
        }
        // No valid row at all: L_T = 0 (normaliser max(Σm, 1)), not NaN.
        let terms = caps_terms_with_noise(
            &linear_mean,
            &obs,
            &t2(&NEXT),
            &t1(&[0.0, 0.0]),
            &mean_obs,
            &CapsConfig::default(),
            &t2(&NOISE),
        )
        .unwrap();
        assert_eq!(scalar(&terms.temporal), 0.0);
    }

    /// μ(s) = s Wᵀ + b with trainable W (2×3) and b (2).
    fn var_linear() -> (Var, Var) {
        let w =
            Var::from_tensor(&Tensor::new(&[[0.3f32, -0.2, 0.5], [0.1, 0.4, -0.6]], &Device::Cpu).unwrap()).unwrap();
        let b = Var::from_tensor(&t1(&[0.05, -0.1])).unwrap();
        (w, b)
    }

    fn grads_of(obs: &Tensor, next: &Tensor, nd: &Tensor, cfg: &CapsConfig, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let (w, b) = var_linear();
        let mean = |x: &Tensor| x.matmul(&w.as_tensor().t()?)?.broadcast_add(b.as_tensor());
        let mean_obs = mean(obs).unwrap();
        let mut rng = Rng::seed_from_u64(seed);
        let terms = caps_terms(&mean, obs, next, nd, &mean_obs, cfg, &mut rng).unwrap();
        let grads = terms.total(cfg).unwrap().backward().unwrap();
        let gw = grads.get(w.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let gb = grads.get(b.as_tensor()).map(|g| g.to_vec1::<f32>().unwrap()).unwrap_or(vec![0.0; 2]);
        (gw, gb)
    }

    #[test]
    fn gradient_reaches_the_mean_parameters() {
        let (gw, gb) = grads_of(&t2(&OBS), &t2(&NEXT), &t1(&[1.0, 1.0]), &CapsConfig::default(), 1);
        assert!(gw.iter().chain(&gb).all(|g| g.is_finite()), "{gw:?} {gb:?}");
        assert!(gw.iter().any(|g| g.abs() > 1e-4), "no gradient on W: {gw:?}");
        // b cancels in every difference μ(s) − μ(·), so its gradient is exactly 0.
        assert!(gb.iter().all(|g| g.abs() < 1e-6), "{gb:?}");
    }

    #[test]
    fn identical_inputs_give_finite_gradients() {
        // s = s' and σ → 0 (tiny, and exactly 0): every distance is (numerically) zero,
        // where a naive sqrt would produce inf·0 = NaN.
        let obs = Tensor::zeros((2, 3), DType::F32, &Device::Cpu).unwrap();
        for sigma in [1e-30, 0.0] {
            let cfg = CapsConfig { sigma, ..l2_cfg() };
            let (gw, gb) = grads_of(&obs, &obs, &t1(&[1.0, 0.0]), &cfg, 2);
            assert!(gw.iter().chain(&gb).all(|g| g.is_finite()), "σ {sigma}: {gw:?} {gb:?}");
        }
        // A masked row with NaN successor must not poison the gradient either.
        let next = t2(&[NEXT[0], [f32::NAN; 3]]);
        let (gw, _) = grads_of(&t2(&OBS), &next, &t1(&[1.0, 0.0]), &CapsConfig::default(), 3);
        assert!(gw.iter().all(|g| g.is_finite()), "{gw:?}");
    }

    #[test]
    fn l2_rows_is_exact_and_safe_at_zero() {
        let d = Var::from_tensor(&Tensor::new(&[[3f32, 4.0], [0.0, 0.0]], &Device::Cpu).unwrap()).unwrap();
        let n = l2_rows(d.as_tensor()).unwrap();
        assert_eq!(n.to_vec1::<f32>().unwrap(), vec![5.0, 0.0]);
        let g = n.sum_all().unwrap().backward().unwrap();
        let g = g.get(d.as_tensor()).unwrap().to_vec2::<f32>().unwrap();
        assert_eq!(g, vec![vec![0.6, 0.8], vec![0.0, 0.0]]);
        // NaN is not mistaken for a zero row.
        let n = l2_rows(&Tensor::new(&[[f32::NAN, 0.0]], &Device::Cpu).unwrap()).unwrap();
        assert!(n.to_vec1::<f32>().unwrap()[0].is_nan());
    }

    #[test]
    fn presets_and_noop_detection() {
        let d = CapsDistance::default();
        assert_eq!(d, CapsDistance::HalfMse, "the measured default (see CapsDistance)");
        assert_eq!(CapsConfig::default(), CapsConfig { sigma: 0.1, lambda_t: 0.1, lambda_s: 0.5, distance: d });
        assert_eq!(CapsConfig::robotics(), CapsConfig { sigma: 0.2, lambda_t: 0.01, lambda_s: 0.05, distance: d });
        assert!(CapsConfig::default().is_noop().is_none());
        assert!(CapsConfig::robotics().validate().is_ok());
        assert!(CapsConfig { lambda_t: 0.0, lambda_s: 0.0, ..CapsConfig::default() }.is_noop().is_some());
        assert!(CapsConfig { sigma: 0.0, lambda_t: 0.0, ..CapsConfig::default() }.is_noop().is_some());
        // σ = 0 alone still leaves the temporal term active.
        assert!(CapsConfig { sigma: 0.0, ..CapsConfig::default() }.is_noop().is_none());
        assert!(CapsConfig { lambda_s: -0.1, ..CapsConfig::default() }.validate().is_err());
        assert!(CapsConfig { sigma: f64::NAN, ..CapsConfig::default() }.validate().is_err());
    }

    #[test]
    fn every_distance_matches_its_hand_value() {
        // Per row, A(s − s') = (3, 4) and (6, 8); Aσε = σ(4, 2) and σ(0, 3), σ = 0.1.
        let obs = t2(&OBS);
        let mean_obs = linear_mean(&obs).unwrap();
        let nd = t1(&[1.0, 1.0]);
        let mse_t = ((9.0 + 16.0) / 2.0 + (36.0 + 64.0) / 2.0) / 2.0; // 31.25
        let mse_s = 0.01 * ((16.0 + 4.0) / 2.0 + 9.0 / 2.0) / 2.0; // 0.0725
        for (distance, lt, ls) in [
            (CapsDistance::L2, 7.5, 0.1 * (20f64.sqrt() + 3.0) / 2.0),
            (CapsDistance::Mse, mse_t, mse_s),
            (CapsDistance::HalfMse, 0.5 * mse_t, 0.5 * mse_s),
        ] {
            let cfg = CapsConfig { distance, ..CapsConfig::default() };
            let terms =
                caps_terms_with_noise(&linear_mean, &obs, &t2(&NEXT), &nd, &mean_obs, &cfg, &t2(&NOISE)).unwrap();
            let (gt, gs) = (scalar(&terms.temporal), scalar(&terms.spatial));
            assert!((gt - lt).abs() < 1e-5 * lt, "{distance:?}: L_T {gt}, expected {lt}");
            assert!((gs - ls).abs() < 1e-5 * ls, "{distance:?}: L_S {gs}, expected {ls}");
        }
        // mse is torch's F.mse_loss: mean over batch and action dims.
        let d = Tensor::new(&[[1f32, -2.0, 3.0], [0.0, 4.0, -1.0]], &Device::Cpu).unwrap();
        let mse = scalar(&CapsDistance::Mse.rows(&d).unwrap().mean_all().unwrap());
        assert!((mse - (1.0 + 4.0 + 9.0 + 0.0 + 16.0 + 1.0) / 6.0).abs() < 1e-6, "{mse}");
    }

    #[test]
    fn distance_gradients_at_small_gaps_are_the_analytic_ones() {
        // μ(s) is a variable; μ(s') and μ(s̄) are constants Δ = 1e-3·signs away from it, with
        // one masked row (its temporal gradient must be 0; the valid-row mean divides by 2).
        const B: usize = 3;
        const N: usize = 2;
        let mu: Vec<f32> = vec![0.3, -0.2, 1.0, 0.5, -0.7, 0.1];
        let delta: Vec<f32> = vec![1e-3, -1e-3, -1e-3, 0.0, 1e-3, 1e-3];
        let other: Vec<f32> = mu.iter().zip(&delta).map(|(m, d)| m - d).collect();
        let nd = t1(&[1.0, 1.0, 0.0]);
        let obs = Tensor::zeros((B, 3), DType::F32, &Device::Cpu).unwrap();
        // μ(s') = μ(s̄) = μ − Δ for every row (the masked row's s' := s is still given μ − Δ,
        // but it is weighted out).
        let both = Tensor::from_vec([other.clone(), other].concat(), (2 * B, N), &Device::Cpu).unwrap();
        let fixed = |_: &Tensor| Ok(both.clone());
        for distance in [CapsDistance::L2, CapsDistance::Mse, CapsDistance::HalfMse] {
            let m = Var::from_tensor(&Tensor::from_vec(mu.clone(), (B, N), &Device::Cpu).unwrap()).unwrap();
            let cfg = CapsConfig { distance, sigma: 0.0, ..CapsConfig::default() };
            let terms = caps_terms_with_noise(&fixed, &obs, &obs, &nd, m.as_tensor(), &cfg, &obs).unwrap();
            for (which, term, rows) in [("temporal", &terms.temporal, 2.0), ("spatial", &terms.spatial, B as f64)] {
                let g = term.backward().unwrap();
                let g: Vec<f32> = g.get(m.as_tensor()).unwrap().flatten_all().unwrap().to_vec1().unwrap();
                for b in 0..B {
                    let d = &delta[b * N..(b + 1) * N];
                    let masked = which == "temporal" && b == 2;
                    let norm = d.iter().map(|x| (x * x) as f64).sum::<f64>().sqrt();
                    for j in 0..N {
                        let want = if masked {
                            0.0
                        } else {
                            match distance {
                                // unit-norm direction per row, / number of rows averaged
                                CapsDistance::L2 => d[j] as f64 / norm / rows,
                                CapsDistance::Mse => 2.0 * d[j] as f64 / (rows * N as f64),
                                CapsDistance::HalfMse => d[j] as f64 / (rows * N as f64),
                            }
                        };
                        let got = g[b * N + j] as f64;
                        assert!(
                            (got - want).abs() <= 1e-3 * want.abs() + 1e-9,
                            "{distance:?} {which} row {b} dim {j}: autodiff {got}, analytic {want}"
                        );
                    }
                }
                if distance == CapsDistance::L2 && which == "spatial" {
                    // Constant-size gradient: ‖∂L/∂μ_b‖ = 1/B for a 1e-3 gap, 1000× the mse one.
                    let row0 = (g[0] as f64).hypot(g[1] as f64);
                    assert!((row0 - 1.0 / B as f64).abs() < 1e-4, "{row0}");
                }
            }
        }
    }

    #[test]
    fn distance_parses_from_snake_case() {
        use serde::de::IntoDeserializer;
        let parse = |s: &str| {
            CapsDistance::deserialize(IntoDeserializer::<serde::de::value::Error>::into_deserializer(s))
                .map_err(|e| e.to_string())
        };
        assert_eq!(parse("l2"), Ok(CapsDistance::L2));
        assert_eq!(parse("mse"), Ok(CapsDistance::Mse));
        assert_eq!(parse("half_mse"), Ok(CapsDistance::HalfMse));
        let e = parse("MSE").unwrap_err();
        assert!(e.contains("half_mse"), "{e}");
    }
}
