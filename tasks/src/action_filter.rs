//! Low-pass filters on the commanded actions, the practitioners' smoothing: an exponential
//! moving average, or a Butterworth low-pass (Peng et al.'s motion-imitation code filters every
//! action with a 2nd-order 4 Hz one). A task's `action_filter` option wraps it in
//! [`Filtered`], which filters the policy's clipped action at the control rate and hands the
//! result, clipped again to the action bounds, to the task; training, `eval`, `deploy` and
//! `view` all step tasks through it, so the same option filters at evaluation only
//! (`eval --set task.action_filter.kind=ema ...`) or in the training loop too.
//!
//! Both filters are one linear recursion, `a(z) y = b(z) x`, run in scipy's `lfilter` form
//! (direct form II transposed), per action dimension. At each episode's first step the state is
//! set to the steady state of that first action (scipy's `lfilter_zi` times it), as if it had
//! been held forever: the filter adds no start-up transient towards zero.

use crate::{StepResult, Task, TaskError, TaskSpec, TaskState, mujoco_env};
use serde::{Deserialize, Serialize};

/// The option key that wraps a task in a filter.
pub const OPTION: &str = "action_filter";

/// `task.action_filter`: which filter, and its strength.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FilterSpec {
    /// `y = alpha x + (1 - alpha) y_prev`: `alpha` is the weight of the new action, in (0, 1];
    /// smaller is smoother (and later).
    Ema { alpha: f64 },
    /// scipy's `butter(order, cutoff_hz, fs=control rate)`, a digital low-pass.
    Butterworth { order: usize, cutoff_hz: f64 },
}

impl FilterSpec {
    /// The recursion's coefficients `(b, a)`, `a[0] = 1`, at control period `dt`; an error
    /// names the bad field.
    pub fn coefficients(&self, dt: f64) -> Result<(Vec<f64>, Vec<f64>), String> {
        match *self {
            Self::Ema { alpha } => {
                if !(alpha > 0.0 && alpha <= 1.0) {
                    return Err(format!("task.action_filter.alpha = {alpha}: must be in (0, 1] (1 is no filter)"));
                }
                Ok((vec![alpha, 0.0], vec![1.0, alpha - 1.0]))
            }
            Self::Butterworth { order, cutoff_hz } => {
                let nyquist = 0.5 / dt;
                if !(1..=8).contains(&order) {
                    return Err(format!("task.action_filter.order = {order}: must be 1 to 8"));
                }
                if !(cutoff_hz > 0.0 && cutoff_hz < nyquist) {
                    return Err(format!(
                        "task.action_filter.cutoff_hz = {cutoff_hz}: must be above 0 and below the control rate's \
                         Nyquist frequency, {nyquist} Hz"
                    ));
                }
                Ok(butterworth(order, cutoff_hz / nyquist))
            }
        }
    }

    /// A short name for tables and folder names: `ema(0.2)`, `butter(2,4Hz)`.
    pub fn label(&self) -> String {
        match self {
            Self::Ema { alpha } => format!("ema({alpha})"),
            Self::Butterworth { order, cutoff_hz } => format!("butter({order},{cutoff_hz}Hz)"),
        }
    }

    /// As a TOML inline table, the value of a `task.action_filter=...` override.
    pub fn to_toml(&self) -> String {
        toml::Value::try_from(self).expect("a filter serialises").to_string()
    }

    /// Parse [`FilterSpec::to_toml`]'s text.
    pub fn from_toml(text: &str) -> Option<Self> {
        let mut t: toml::Table = format!("f = {text}").parse().ok()?;
        t.remove("f")?.try_into().ok()
    }

    /// The group delay at 0 Hz in seconds: how late a slow change comes out.
    pub fn group_delay_s(&self, dt: f64) -> Result<f64, String> {
        let (b, a) = self.coefficients(dt)?;
        // For H = B/A, the group delay at z = 1 is (Σ n b_n)/(Σ b_n) − (Σ n a_n)/(Σ a_n) samples.
        let moment = |c: &[f64]| c.iter().enumerate().map(|(n, v)| n as f64 * v).sum::<f64>() / c.iter().sum::<f64>();
        Ok((moment(&b) - moment(&a)) * dt)
    }
}

/// scipy.signal.butter's digital low-pass, `wn` the cutoff as a fraction of Nyquist: the analog
/// prototype's poles, pre-warped to the cutoff, mapped by the bilinear transform, expanded to
/// polynomials. Written out (four steps) because sci-rs, the crate that has it, would bring a
/// second nalgebra (0.33) and its Kalman and least-squares crates.
pub fn butterworth(order: usize, wn: f64) -> (Vec<f64>, Vec<f64>) {
    use num_complex::Complex64 as C;
    let n = order as f64;
    // buttap: p_k = -exp(i π m / (2N)), m = -N+1, -N+3, ..., N-1.
    let proto: Vec<C> = (0..order)
        .map(|k| {
            let m = -n + 1.0 + 2.0 * k as f64;
            -C::from_polar(1.0, std::f64::consts::PI * m / (2.0 * n))
        })
        .collect();
    // Pre-warp (fs = 2 as scipy normalises) and scale the poles: lp2lp_zpk.
    let fs = 2.0;
    let warped = 2.0 * fs * (std::f64::consts::PI * wn / fs).tan();
    let analog: Vec<C> = proto.iter().map(|p| p * warped).collect();
    let k_analog = warped.powi(order as i32);
    // bilinear_zpk: z = (2fs + s)/(2fs - s); the N zeros at infinity go to -1.
    let fs2 = 2.0 * fs;
    let poles: Vec<C> = analog.iter().map(|p| (fs2 + p) / (fs2 - p)).collect();
    let gain = k_analog * (C::new(1.0, 0.0) / analog.iter().map(|p| fs2 - p).product::<C>()).re;
    let zeros = vec![C::new(-1.0, 0.0); order];
    let b: Vec<f64> = poly(&zeros).iter().map(|c| gain * c.re).collect();
    let a: Vec<f64> = poly(&poles).iter().map(|c| c.re).collect();
    (b, a)
}

/// numpy.poly: the coefficients of Π (x − r), highest power first.
fn poly(roots: &[num_complex::Complex64]) -> Vec<num_complex::Complex64> {
    let mut c = vec![num_complex::Complex64::new(1.0, 0.0)];
    for r in roots {
        let mut next = c.clone();
        next.push(num_complex::Complex64::new(0.0, 0.0));
        for (i, v) in c.iter().enumerate() {
            next[i + 1] -= r * v;
        }
        c = next;
    }
    c
}

/// The running filter over `dims` action dimensions.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionFilter {
    b: Vec<f64>,
    a: Vec<f64>,
    /// `dims × (len − 1)` DF2T state, row per dimension.
    state: Vec<f64>,
    dims: usize,
    /// The next input starts an episode: the state is set from it.
    fresh: bool,
}

impl ActionFilter {
    pub fn new(b: Vec<f64>, a: Vec<f64>, dims: usize) -> Self {
        assert!(b.len() == a.len() && a[0] == 1.0, "normalised coefficients of one length");
        let order = a.len() - 1;
        Self { b, a, state: vec![0.0; dims * order], dims, fresh: true }
    }

    /// The next input starts an episode.
    pub fn reset(&mut self) {
        self.fresh = true;
    }

    /// Filter one step of every dimension in place.
    pub fn apply(&mut self, x: &mut [f64]) {
        let order = self.a.len() - 1;
        if self.fresh {
            self.fresh = false;
            let dc = self.b.iter().sum::<f64>() / self.a.iter().sum::<f64>();
            for (d, &x0) in x.iter().enumerate().take(self.dims) {
                self.set_steady_state(d, x0, x0 * dc);
            }
        }
        for (d, v) in x.iter_mut().enumerate().take(self.dims) {
            let z = &mut self.state[d * order..(d + 1) * order];
            let input = *v;
            let y = self.b[0] * input + z.first().copied().unwrap_or(0.0);
            for i in 0..order {
                let next = if i + 1 < order { z[i + 1] } else { 0.0 };
                z[i] = self.b[i + 1] * input - self.a[i + 1] * y + next;
            }
            *v = y;
        }
    }

    /// The DF2T state that constant input `x0` with output `y0` holds.
    fn set_steady_state(&mut self, d: usize, x0: f64, y0: f64) {
        let order = self.a.len() - 1;
        let z = &mut self.state[d * order..(d + 1) * order];
        let mut next = 0.0;
        for i in (0..order).rev() {
            z[i] = self.b[i + 1] * x0 - self.a[i + 1] * y0 + next;
            next = z[i];
        }
    }

    /// The state, for a checkpoint: the DF2T values, then 1.0 if the next input starts an episode.
    pub fn save(&self) -> Vec<f64> {
        let mut v = self.state.clone();
        v.push(if self.fresh { 1.0 } else { 0.0 });
        v
    }

    pub fn load(&mut self, saved: &[f64]) -> Result<(), String> {
        if saved.len() != self.state.len() + 1 {
            return Err(format!("an action filter state of {} values, not {}", saved.len(), self.state.len() + 1));
        }
        let n = self.state.len();
        self.state.copy_from_slice(&saved[..n]);
        self.fresh = saved[n] != 0.0;
        Ok(())
    }
}

/// A task whose actions pass through an [`ActionFilter`] first.
pub struct Filtered {
    inner: Box<dyn Task>,
    filter: ActionFilter,
    buffer: Vec<f64>,
    applied: Vec<f32>,
}

impl Filtered {
    /// Wrap `inner` in the filter `spec` describes (an error names the bad field).
    pub fn new(inner: Box<dyn Task>, spec: &FilterSpec) -> Result<Self, TaskError> {
        let task = inner.spec().name;
        let (b, a) = spec.coefficients(inner.spec().control_dt).map_err(|reason| TaskError::Config { task, reason })?;
        let dims = inner.spec().act_dim();
        Ok(Self { inner, filter: ActionFilter::new(b, a, dims), buffer: vec![0.0; dims], applied: vec![0.0; dims] })
    }

    fn filter(&mut self, action: &[f32]) {
        for (b, a) in self.buffer.iter_mut().zip(action) {
            *b = f64::from(*a);
        }
        self.filter.apply(&mut self.buffer);
        for (out, v) in self.applied.iter_mut().zip(&self.buffer) {
            *out = *v as f32;
        }
        // A Butterworth filter overshoots a step: the actuators still get only what they can take.
        self.inner.spec().action.clip(&mut self.applied);
    }
}

impl Task for Filtered {
    fn spec(&self) -> &TaskSpec {
        self.inner.spec()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) {
        self.filter.reset();
        self.inner.reset(seed, obs);
    }
    fn step(&mut self, action: &[f32], obs: &mut [f32]) -> StepResult {
        self.filter(action);
        self.inner.step(&self.applied, obs)
    }
    fn applied_action(&self) -> Option<&[f32]> {
        Some(&self.applied)
    }
    fn last_reward_terms(&self) -> &[f64] {
        self.inner.last_reward_terms()
    }
    fn critic_observation(&self, out: &mut [f32]) {
        self.inner.critic_observation(out)
    }
    fn episode_metrics(&self) -> Vec<(&'static str, f64)> {
        self.inner.episode_metrics()
    }
    fn randomization(&self) -> Vec<(String, f64)> {
        self.inner.randomization()
    }
    fn simulate(&mut self, action: &[f32]) {
        self.filter(action);
        self.inner.simulate(&self.applied)
    }
    fn physics(&self) -> Option<&mujoco_env::Physics> {
        self.inner.physics()
    }
    fn save_state(&self) -> TaskState {
        // The inner task's own serde state and the filter's, side by side.
        let mut state = self.inner.save_state();
        let inner = state.task.take();
        state.task = Some(serde_json::json!({ "inner": inner, OPTION: self.filter.save() }));
        state
    }
    fn load_state(&mut self, state: &TaskState) -> Result<(), TaskError> {
        let task = self.inner.spec().name;
        let bad = |reason: String| TaskError::Config { task, reason };
        let mut saved = state.task.clone().unwrap_or_default();
        let filter: Vec<f64> = serde_json::from_value(saved[OPTION].take()).map_err(|_| {
            bad("the saved state has no action filter state, but the task has task.action_filter".into())
        })?;
        self.filter.load(&filter).map_err(bad)?;
        let inner = serde_json::from_value(saved["inner"].take()).map_err(|e| bad(e.to_string()))?;
        self.inner.load_state(&TaskState { task: inner, ..state.clone() })
    }
    fn instability_warnings(&self) -> u64 {
        self.inner.instability_warnings()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ema_on_a_hand_computed_step() {
        // alpha 0.25 from a held 0 (the first input sets the state), then a step to 1.
        let mut f = ActionFilter::new(vec![0.25, 0.0], vec![1.0, -0.75], 1);
        let ys: Vec<f64> = [0.0, 1.0, 1.0, 1.0]
            .iter()
            .map(|&x| {
                let mut v = [x];
                f.apply(&mut v);
                v[0]
            })
            .collect();
        assert_eq!(ys, [0.0, 0.25, 0.4375, 0.578125]);
        // Reset: the next episode's first input is held, not filtered from the old state.
        f.reset();
        let mut v = [-2.0];
        f.apply(&mut v);
        assert_eq!(v, [-2.0]);
        assert!((FilterSpec::Ema { alpha: 0.25 }.group_delay_s(0.02).unwrap() - 3.0 * 0.02).abs() < 1e-12);
    }

    #[test]
    fn bad_filters_name_the_field() {
        let e = FilterSpec::Ema { alpha: 0.0 }.coefficients(0.05).unwrap_err();
        assert!(e.contains("task.action_filter.alpha"), "{e}");
        let e = FilterSpec::Butterworth { order: 2, cutoff_hz: 10.0 }.coefficients(0.05).unwrap_err();
        assert!(e.contains("cutoff_hz") && e.contains("10 Hz"), "{e}");
        let e = FilterSpec::Butterworth { order: 0, cutoff_hz: 1.0 }.coefficients(0.05).unwrap_err();
        assert!(e.contains("order"), "{e}");
    }
}
