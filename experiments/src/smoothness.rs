//! The smoothness metric Sm of CAPS (Mysore et al. 2021), in the two conventions in use.
//!
//! Both weight the one-sided FFT amplitude spectrum of each action dimension by its normalised
//! frequency, `Sm_dim = mean_k M_k · w_k` with `w = linspace(0, 1, n)` over the first `n = N//2`
//! bins (no window, no detrending), then average over dimensions. They differ in scale:
//!
//! * [`Convention::Paper`] (the default): `M = |FFT(a)|` **unnormalised**, on the actions in the
//!   **environment's own units** (clipped to the action bounds, not rescaled), Sm computed per
//!   episode on that episode's own length and then averaged over episodes. This is the scale of
//!   the seed paper's table (Christmann et al. 2024; Vanilla Pendulum 0.77, Ant 1.94): docs/methods.md
//!   §1.3. It grows with the episode length and the action units, so compare within a task only.
//! * [`Convention::Caps`]: exactly the CAPS authors' code (`bmabsout/CAPS_plotting/utils.py`,
//!   docs/methods.md §1.2): `M = 2/N·|FFT(a)|` on actions mapped onto [-1, 1] from the action bounds;
//!   several episodes are truncated to the median length (shorter ones dropped). Sm is linear in
//!   M, so the mean of those per-episode values is the Sm of the mean spectrum, as there.

use rustfft::{FftPlanner, num_complex::Complex};
use serde::{Deserialize, Serialize};

/// Which Sm scale to compute (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Convention {
    /// The seed paper's scale: |FFT| of env-unit actions, per episode on its own length.
    #[default]
    Paper,
    /// The CAPS code's scale: 2/N·|FFT| of actions on [-1, 1], episodes cut to the median length.
    Caps,
}

impl Convention {
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Caps => "caps",
        }
    }

    /// The spectrum this convention weights, of one action dimension's signal (already in the
    /// convention's units: see [`Convention::signal`]).
    pub fn spectrum(self, signal: &[f64]) -> Vec<f64> {
        match self {
            Self::Paper => fft_magnitudes(signal),
            Self::Caps => amplitude_spectrum(signal),
        }
    }

    /// An applied action (env units, inside `[low, high]`) in this convention's units.
    pub fn signal(self, action: &[f64], low: &[f32], high: &[f32]) -> Vec<f64> {
        match self {
            Self::Paper => action.to_vec(),
            Self::Caps => action
                .iter()
                .zip(low.iter().zip(high))
                .map(|(v, (lo, hi))| 2.0 * (v - *lo as f64) / (*hi as f64 - *lo as f64) - 1.0)
                .collect(),
        }
    }

    /// Sm of one trajectory (rows in this convention's units): the mean over dimensions.
    pub fn smoothness(self, traj: &[Vec<f64>]) -> f64 {
        let per_dim = self.spectra(traj);
        if per_dim.is_empty() {
            return 0.0;
        }
        per_dim.iter().map(|s| smoothness_of_spectrum(s)).sum::<f64>() / per_dim.len() as f64
    }

    /// Per-dimension spectra of a trajectory (`[dim][bin]`).
    pub fn spectra(self, traj: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let dims = traj.first().map_or(0, |s| s.len());
        (0..dims).map(|j| self.spectrum(&traj.iter().map(|s| s[j]).collect::<Vec<_>>())).collect()
    }

    /// Per-episode Sm over a set of episodes, the way this convention aggregates them; the
    /// mean of the result is the reported Sm. Returns `(sm_per_counted_episode, length)`, where
    /// `length` is the median length the caps convention truncates to (for the paper convention,
    /// the median length, for information: every episode of at least 2 steps counts at its own
    /// length).
    pub fn episode_smoothness(self, episodes: &[Trajectory]) -> (Vec<f64>, usize) {
        let median = median_length(&episodes.iter().map(|e| e.len()).collect::<Vec<_>>());
        let per_episode = match self {
            Self::Paper => episodes.iter().filter(|e| e.len() >= 2).map(|e| self.smoothness(e)).collect(),
            Self::Caps => episodes
                .iter()
                .filter(|e| e.len() >= median && median >= 2)
                .map(|e| self.smoothness(&e[..median]))
                .collect(),
        };
        (per_episode, median)
    }
}

/// `|FFT(x)|` over the first `N//2` bins of a real signal, unnormalised (the paper convention).
pub fn fft_magnitudes(signal: &[f64]) -> Vec<f64> {
    let n = signal.len();
    if n < 2 {
        return Vec::new();
    }
    let mut buf: Vec<Complex<f64>> = signal.iter().map(|x| Complex::new(*x, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    buf[..n / 2].iter().map(|c| c.norm()).collect()
}

/// One-sided amplitude spectrum `2/N·|FFT(x)|[0..N/2]` of a real signal (the caps convention).
pub fn amplitude_spectrum(signal: &[f64]) -> Vec<f64> {
    let scale = 2.0 / signal.len() as f64;
    fft_magnitudes(signal).into_iter().map(|m| m * scale).collect()
}

/// Sm of one spectrum: `mean_k M_k · k/(n-1)`.
pub fn smoothness_of_spectrum(spectrum: &[f64]) -> f64 {
    let n = spectrum.len();
    if n < 2 {
        return 0.0;
    }
    spectrum.iter().enumerate().map(|(k, m)| m * k as f64 / (n - 1) as f64).sum::<f64>() / n as f64
}

/// Frequencies in Hz of the spectrum's bins, `linspace(0, rate/2, n)` as the reference code
/// labels them (so the last kept bin maps to Nyquist).
pub fn bin_frequencies(n_bins: usize, rate_hz: f64) -> Vec<f64> {
    match n_bins {
        0 => Vec::new(),
        1 => vec![0.0],
        _ => (0..n_bins).map(|k| rate_hz / 2.0 * k as f64 / (n_bins - 1) as f64).collect(),
    }
}

/// A trajectory of actions, `steps[t][j]` is dimension `j` at step `t`, in a convention's units.
pub type Trajectory = Vec<Vec<f64>>;

/// Median episode length, as numpy's median rounded down to a whole step count.
pub fn median_length(lengths: &[usize]) -> usize {
    if lengths.is_empty() {
        return 0;
    }
    let mut sorted = lengths.to_vec();
    sorted.sort_unstable();
    let n = sorted.len();
    if n % 2 == 1 { sorted[n / 2] } else { (sorted[n / 2 - 1] + sorted[n / 2]) / 2 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn column(x: &[f64]) -> Trajectory {
        x.iter().map(|v| vec![*v]).collect()
    }

    fn sine(n: usize, k0: usize, a: f64) -> Vec<f64> {
        (0..n).map(|t| a * (2.0 * PI * k0 as f64 * t as f64 / n as f64).sin()).collect()
    }

    #[test]
    fn constant_signal_has_zero_smoothness_in_both_conventions() {
        let traj: Trajectory = (0..128).map(|_| vec![0.7, -0.3]).collect();
        for c in [Convention::Paper, Convention::Caps] {
            assert!(c.smoothness(&traj).abs() < 1e-12, "{c:?}");
        }
    }

    #[test]
    fn sine_on_a_bin_has_the_closed_form_value() {
        // a·sin(2π·k0·t/N) puts |FFT| = a·N/2 in bin k0 and nothing elsewhere. With n = N/2 bins:
        // paper Sm = (a·N/2)·k0/(n−1)/n = a·k0/(n−1); caps Sm = a·k0/(n−1)/n.
        let (n_samples, k0, a) = (256usize, 19usize, 0.8);
        let x = sine(n_samples, k0, a);
        let caps = amplitude_spectrum(&x);
        let raw = fft_magnitudes(&x);
        assert_eq!((caps.len(), raw.len()), (128, 128));
        assert!((caps[k0] - a).abs() < 1e-12);
        assert!((raw[k0] - a * 128.0).abs() < 1e-9);
        let n = 128.0;
        let paper = Convention::Paper.smoothness(&column(&x));
        assert!((paper - a * 19.0 / 127.0).abs() < 1e-12, "paper {paper}");
        assert!((paper - 0.119_685_039_370_078_74).abs() < 1e-12, "hand value 0.8·19/127");
        let caps_sm = Convention::Caps.smoothness(&column(&x));
        assert!((caps_sm - a * k0 as f64 / (n - 1.0) / n).abs() < 1e-12, "caps {caps_sm}");
    }

    #[test]
    fn paper_convention_scores_each_episode_on_its_own_length() {
        // The same 0.8-amplitude sine at 1/8 cycles per sample, over 256 and 64 steps, plus a
        // 40-step episode: paper Sm per episode is a·k0/(n−1) on its own N (k0 = N/8), none
        // truncated or dropped; caps truncates to the median length and drops shorter ones.
        let a = 0.8;
        let episodes = vec![column(&sine(256, 32, a)), column(&sine(64, 8, a)), column(&sine(40, 5, a))];
        let (paper, median) = Convention::Paper.episode_smoothness(&episodes);
        assert_eq!(median, 64);
        let want = [a * 32.0 / 127.0, a * 8.0 / 31.0, a * 5.0 / 19.0];
        assert_eq!(paper.len(), 3);
        for (got, want) in paper.iter().zip(want) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        let (caps, _) = Convention::Caps.episode_smoothness(&episodes);
        assert_eq!(caps.len(), 2, "caps keeps only episodes of at least the median length");
        assert!((caps[0] - Convention::Caps.smoothness(&episodes[0][..64])).abs() < 1e-15);
        // Broadband content grows with N on the paper scale (|FFT| of noise ~ √N), not on caps'.
        let noise = |n: usize| -> Vec<f64> {
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
        };
        let (short, long) = (column(&noise(128)), column(&noise(2048)));
        assert!(Convention::Paper.smoothness(&long) > 2.0 * Convention::Paper.smoothness(&short));
        assert!(Convention::Caps.smoothness(&long) < Convention::Caps.smoothness(&short));
    }

    #[test]
    fn signal_units_follow_the_convention() {
        let (low, high) = ([-2.0f32, 0.0], [2.0f32, 10.0]);
        assert_eq!(Convention::Paper.signal(&[1.0, 5.0], &low, &high), vec![1.0, 5.0]);
        assert_eq!(Convention::Caps.signal(&[1.0, 5.0], &low, &high), vec![0.5, 0.0]);
    }

    #[test]
    fn higher_frequency_is_less_smooth_and_dimensions_average() {
        let (slow, fast) = (sine(200, 2, 1.0), sine(200, 40, 1.0));
        for c in [Convention::Paper, Convention::Caps] {
            let one = |x: &[f64]| c.smoothness(&column(x));
            assert!(one(&fast) > 10.0 * one(&slow));
            let both: Trajectory = slow.iter().zip(&fast).map(|(a, b)| vec![*a, *b]).collect();
            assert!((c.smoothness(&both) - (one(&slow) + one(&fast)) / 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn caps_episodes_truncate_to_the_median_and_drop_shorter_ones() {
        let ep = |len: usize, k: f64| -> Trajectory { (0..len).map(|t| vec![(k * t as f64).sin()]).collect() };
        let episodes = vec![ep(100, 0.3), ep(50, 0.3), ep(80, 1.1)];
        let (per, median) = Convention::Caps.episode_smoothness(&episodes);
        assert_eq!(median, 80);
        assert_eq!(per.len(), 2);
        assert!((per[0] - Convention::Caps.smoothness(&episodes[0][..80])).abs() < 1e-15);
        assert!((per[1] - Convention::Caps.smoothness(&episodes[2])).abs() < 1e-15);
        assert_eq!(median_length(&[3, 1, 4, 2]), 2);
    }

    #[test]
    fn bin_frequencies_span_zero_to_nyquist() {
        assert_eq!(bin_frequencies(5, 20.0), vec![0.0, 2.5, 5.0, 7.5, 10.0]);
    }
}
