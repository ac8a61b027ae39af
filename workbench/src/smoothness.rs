//! The smoothness metric Sm of CAPS (Mysore et al. 2021), as the seed paper uses it.
//!
//! Exactly the CAPS authors' computation (`bmabsout/CAPS_plotting/utils.py`, methods.md §1):
//! per action dimension, actions on [-1, 1], `M = 2/N·|FFT(a)|` over the first `N//2` bins (no
//! window, no detrending), weights `linspace(0, 1, n)`, `Sm = mean(M·w)`; then the mean over
//! dimensions. Several episodes are truncated to the median length (shorter ones dropped) and
//! their amplitude spectra averaged — Sm is linear in M, so that equals the mean per-episode Sm.

use rustfft::{FftPlanner, num_complex::Complex};

/// One-sided amplitude spectrum `2/N·|FFT(x)|[0..N/2]` of a real signal.
pub fn amplitude_spectrum(signal: &[f64]) -> Vec<f64> {
    let n = signal.len();
    if n < 2 {
        return Vec::new();
    }
    let mut buf: Vec<Complex<f64>> = signal.iter().map(|x| Complex::new(*x, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    buf[..n / 2].iter().map(|c| 2.0 / n as f64 * c.norm()).collect()
}

/// Sm of one amplitude spectrum: `mean_k M_k · k/(n-1)`.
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

/// A trajectory of actions already on [-1, 1]: `steps[t][j]` is dimension `j` at step `t`.
pub type Trajectory = Vec<Vec<f64>>;

/// Sm of one trajectory: the mean over dimensions of each dimension's Sm.
pub fn smoothness(traj: &[Vec<f64>]) -> f64 {
    let dims = traj.first().map_or(0, |s| s.len());
    if dims == 0 {
        return 0.0;
    }
    (0..dims)
        .map(|j| {
            let column: Vec<f64> = traj.iter().map(|step| step[j]).collect();
            smoothness_of_spectrum(&amplitude_spectrum(&column))
        })
        .sum::<f64>()
        / dims as f64
}

/// Per-dimension amplitude spectra of a trajectory (`[dim][bin]`).
pub fn spectra(traj: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let dims = traj.first().map_or(0, |s| s.len());
    (0..dims).map(|j| amplitude_spectrum(&traj.iter().map(|s| s[j]).collect::<Vec<_>>())).collect()
}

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

/// Per-episode Sm over a set of episodes, following the reference: keep episodes at least the
/// median length, truncate them to it, Sm each. The mean of the result is the Sm of the mean
/// spectrum. Returns `(sm_per_kept_episode, median_length)`.
pub fn episode_smoothness(episodes: &[Trajectory]) -> (Vec<f64>, usize) {
    let median = median_length(&episodes.iter().map(|e| e.len()).collect::<Vec<_>>());
    let per_episode =
        episodes.iter().filter(|e| e.len() >= median && median >= 2).map(|e| smoothness(&e[..median])).collect();
    (per_episode, median)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn constant_signal_has_zero_smoothness() {
        let traj: Trajectory = (0..128).map(|_| vec![0.7, -0.3]).collect();
        assert!(smoothness(&traj).abs() < 1e-12);
    }

    #[test]
    fn sine_on_a_bin_has_the_closed_form_value() {
        // a·sin(2π·k0·t/N) puts amplitude a in bin k0 and nothing elsewhere, so
        // Sm = a · k0/(n-1) / n with n = N/2.
        let (n_samples, k0, a) = (256usize, 19usize, 0.8);
        let x: Vec<f64> =
            (0..n_samples).map(|t| a * (2.0 * PI * k0 as f64 * t as f64 / n_samples as f64).sin()).collect();
        let spectrum = amplitude_spectrum(&x);
        assert_eq!(spectrum.len(), 128);
        assert!((spectrum[k0] - a).abs() < 1e-12);
        let n = 128.0;
        let want = a * k0 as f64 / (n - 1.0) / n;
        let got = smoothness(&x.iter().map(|v| vec![*v]).collect::<Vec<_>>());
        assert!((got - want).abs() < 1e-12, "got {got}, want {want}");
    }

    #[test]
    fn higher_frequency_is_less_smooth_and_dimensions_average() {
        let sine = |k: f64| -> Vec<f64> { (0..200).map(|t| (2.0 * PI * k * t as f64 / 200.0).sin()).collect() };
        let (slow, fast) = (sine(2.0), sine(40.0));
        let one = |x: &[f64]| smoothness(&x.iter().map(|v| vec![*v]).collect::<Vec<_>>());
        assert!(one(&fast) > 10.0 * one(&slow));
        let both: Trajectory = slow.iter().zip(&fast).map(|(a, b)| vec![*a, *b]).collect();
        assert!((smoothness(&both) - (one(&slow) + one(&fast)) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn episodes_truncate_to_the_median_and_drop_shorter_ones() {
        let ep = |len: usize, k: f64| -> Trajectory { (0..len).map(|t| vec![(k * t as f64).sin()]).collect() };
        let episodes = vec![ep(100, 0.3), ep(50, 0.3), ep(80, 1.1)];
        let (per, median) = episode_smoothness(&episodes);
        assert_eq!(median, 80);
        assert_eq!(per.len(), 2);
        assert!((per[0] - smoothness(&episodes[0][..80])).abs() < 1e-15);
        assert!((per[1] - smoothness(&episodes[2])).abs() < 1e-15);
        assert_eq!(median_length(&[3, 1, 4, 2]), 2);
    }

    #[test]
    fn bin_frequencies_span_zero_to_nyquist() {
        assert_eq!(bin_frequencies(5, 20.0), vec![0.0, 2.5, 5.0, 7.5, 10.0]);
    }
}
