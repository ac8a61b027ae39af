//! A running observation normaliser, after rsl_rl's `EmpiricalNormalization`
//! (rsl_rl/networks/normalization.py, used by legged_gym's `empirical_normalization`).
//!
//! Count, mean and (population) variance over every observation seen, merged batch by batch
//! with the exact parallel update (Chan et al.), so feeding the data in chunks gives the
//! two-pass statistics. The output is `(x − mean) / (sqrt(var) + eps)` with rsl_rl's
//! `eps = 1e-2` (added to the std, not the variance). The statistics start at mean 0, var 1,
//! count 0, as rsl_rl's buffers do. Everything is kept in f64 so a checkpoint stores it
//! bitwise; [`ObsNorm::normalize`] never changes it (evaluation freezes it by only
//! normalising).

use anyhow::{Result, bail};

/// rsl_rl `EmpiricalNormalization(eps=1e-2)`.
pub const EPS: f64 = 1e-2;

#[derive(Debug, Clone, PartialEq)]
pub struct ObsNorm {
    pub count: u64,
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
}

impl ObsNorm {
    pub fn new(dim: usize) -> Self {
        Self { count: 0, mean: vec![0.0; dim], var: vec![1.0; dim] }
    }

    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Merge a batch of rows (`x.len() = rows · dim`) into the statistics (rsl_rl `update`).
    pub fn update(&mut self, x: &[f32]) {
        let d = self.dim();
        let n = x.len() / d;
        if n == 0 {
            return;
        }
        let mut mean_x = vec![0f64; d];
        for row in x.chunks(d) {
            for (m, v) in mean_x.iter_mut().zip(row) {
                *m += *v as f64;
            }
        }
        mean_x.iter_mut().for_each(|m| *m /= n as f64);
        let mut var_x = vec![0f64; d];
        for row in x.chunks(d) {
            for ((s, v), m) in var_x.iter_mut().zip(row).zip(&mean_x) {
                *s += (*v as f64 - m).powi(2);
            }
        }
        var_x.iter_mut().for_each(|s| *s /= n as f64);
        self.count += n as u64;
        let rate = n as f64 / self.count as f64;
        for j in 0..d {
            let delta = mean_x[j] - self.mean[j];
            self.mean[j] += rate * delta;
            self.var[j] += rate * (var_x[j] - self.var[j] + delta * (mean_x[j] - self.mean[j]));
        }
    }

    /// 1 / (std + eps) per dimension.
    pub fn scale(&self) -> Vec<f64> {
        self.var.iter().map(|v| 1.0 / (v.sqrt() + EPS)).collect()
    }

    /// `(x − mean) / (std + eps)` row by row, in f64, rounded to f32.
    pub fn normalize(&self, x: &[f32]) -> Vec<f32> {
        let scale = self.scale();
        let d = self.dim();
        x.iter().enumerate().map(|(i, v)| ((*v as f64 - self.mean[i % d]) * scale[i % d]) as f32).collect()
    }

    /// The statistics as named f64 buffers (`count` as one f64, exact below 2⁵³).
    pub fn buffers(&self) -> Vec<(&'static str, Vec<f64>)> {
        vec![("count", vec![self.count as f64]), ("mean", self.mean.clone()), ("var", self.var.clone())]
    }

    /// Restore from [`ObsNorm::buffers`]; `get` returns a buffer by name.
    pub fn set_buffers(&mut self, get: &dyn Fn(&str) -> Option<Vec<f64>>) -> Result<()> {
        let d = self.dim();
        let (Some(count), Some(mean), Some(var)) = (get("count"), get("mean"), get("var")) else {
            bail!("the observation normaliser's statistics (obs_norm.count/mean/var) are missing");
        };
        if count.len() != 1 || mean.len() != d || var.len() != d {
            bail!("the observation normaliser's statistics do not match the observation size {d}");
        }
        self.count = count[0] as u64;
        self.mean = mean;
        self.var = var;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random(n: usize, d: usize, seed: u64) -> Vec<f32> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n * d).map(|i| rng.random_range(-3.0f32..5.0) * (1 + i % d) as f32 + i as f32 % 7.0).collect()
    }

    #[test]
    fn chunked_statistics_match_a_two_pass_mean_and_variance() {
        let d = 3;
        let x = random(1000, d, 1);
        let mut norm = ObsNorm::new(d);
        for chunk in [&x[..3 * d], &x[3 * d..400 * d], &x[400 * d..401 * d], &x[401 * d..]] {
            norm.update(chunk);
        }
        assert_eq!(norm.count, 1000);
        for j in 0..d {
            let col: Vec<f64> = x.chunks(d).map(|r| r[j] as f64).collect();
            let m = col.iter().sum::<f64>() / col.len() as f64;
            let v = col.iter().map(|c| (c - m).powi(2)).sum::<f64>() / col.len() as f64;
            assert!((norm.mean[j] - m).abs() < 1e-9 * m.abs().max(1.0), "mean {j}: {} vs {m}", norm.mean[j]);
            assert!((norm.var[j] - v).abs() < 1e-9 * v, "var {j}: {} vs {v}", norm.var[j]);
        }
        // The output is (x − mean)/(std + 1e-2).
        let y = norm.normalize(&x[..d]);
        for j in 0..d {
            let want = (x[j] as f64 - norm.mean[j]) / (norm.var[j].sqrt() + 1e-2);
            assert_eq!(y[j], want as f32);
        }
    }

    #[test]
    fn fresh_statistics_are_the_identity_up_to_eps_and_normalising_freezes_them() {
        let mut norm = ObsNorm::new(2);
        assert_eq!(norm.normalize(&[1.01, -2.02]), vec![1.0, -2.0]);
        norm.update(&random(10, 2, 2));
        let before = norm.clone();
        for _ in 0..3 {
            norm.normalize(&random(5, 2, 3));
        }
        assert_eq!(norm, before, "normalising must not move the statistics");
    }

    #[test]
    fn buffers_round_trip_bitwise_and_mismatches_are_refused() {
        let mut norm = ObsNorm::new(4);
        norm.update(&random(37, 4, 4));
        let saved = norm.buffers();
        let mut other = ObsNorm::new(4);
        other.set_buffers(&|n| saved.iter().find(|(k, _)| *k == n).map(|(_, v)| v.clone())).unwrap();
        assert_eq!(other, norm);
        let mut small = ObsNorm::new(3);
        assert!(small.set_buffers(&|n| saved.iter().find(|(k, _)| *k == n).map(|(_, v)| v.clone())).is_err());
        assert!(small.set_buffers(&|_| None).unwrap_err().to_string().contains("missing"));
    }
}
