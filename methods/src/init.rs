//! Seeded initialisers (candle's own initialisers draw from an unseedable RNG).

use crate::Rng;
use nalgebra::DMatrix;
use rand_distr::{Distribution, StandardNormal};

/// An `(rows, cols)` matrix with orthonormal rows or columns, scaled by `gain`, row-major —
/// `torch.nn.init.orthogonal_`: QR of a Gaussian matrix with the signs of diag(R) fixed.
pub fn orthogonal(rows: usize, cols: usize, gain: f64, rng: &mut Rng) -> Vec<f32> {
    // QR needs a tall matrix; build it for the transpose when the shape is wide.
    let (r, c) = if rows < cols { (cols, rows) } else { (rows, cols) };
    let a = DMatrix::<f64>::from_fn(r, c, |_, _| StandardNormal.sample(rng));
    let qr = a.qr();
    let mut q = qr.q();
    let diag = qr.r().diagonal();
    for j in 0..c {
        if diag[j] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    let q = if rows < cols { q.transpose() } else { q };
    let mut out = Vec::with_capacity(rows * cols);
    for i in 0..rows {
        for j in 0..cols {
            out.push((gain * q[(i, j)]) as f32);
        }
    }
    out
}

/// `n` draws from N(0, 1) as f32.
pub fn standard_normal(n: usize, rng: &mut Rng) -> Vec<f32> {
    (0..n).map(|_| StandardNormal.sample(rng)).collect()
}

/// `n` draws from U(-bound, bound), as PyTorch's default `Linear` bias init.
pub fn uniform(n: usize, bound: f64, rng: &mut Rng) -> Vec<f32> {
    use rand::Rng as _;
    (0..n).map(|_| rng.random_range(-bound..bound) as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn orthogonal_rows_or_columns_are_orthonormal_and_scaled() {
        let mut rng = Rng::seed_from_u64(3);
        for (rows, cols) in [(64, 3), (3, 64), (8, 8)] {
            let w = orthogonal(rows, cols, 2.0, &mut rng);
            let m = DMatrix::from_row_slice(rows, cols, &w.iter().map(|x| *x as f64).collect::<Vec<_>>());
            let gram = if rows >= cols { m.transpose() * &m } else { &m * m.transpose() };
            let k = rows.min(cols);
            let expect = DMatrix::<f64>::identity(k, k) * 4.0;
            assert!((gram - expect).abs().max() < 1e-5, "{rows}x{cols} not orthogonal");
        }
    }
}
