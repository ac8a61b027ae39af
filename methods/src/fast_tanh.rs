//! `tanh` as a candle custom op with a rational approximation for f32.
//!
//! candle's CPU `tanh` calls libm's `tanhf` per element, and glibc's goes through `expm1f`:
//! profiling PPO on Pendulum put 38 % of all training time there. This op uses the rational
//! minimax approximation of Eigen's `generic_fast_tanh_float` (a few ulp from tanh, exact
//! saturation to ±1), in a loop the compiler vectorises. f64 tensors use `f64::tanh`.
//! The backward pass is `grad·(1 − y²)` in ordinary ops, so gradients through it stay
//! differentiable (LipsNet's analytic Jacobian needs that).

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

/// Rational approximation of tanh for f32, after Eigen (MathFunctionsImpl.h); saturates
/// within 1e-7 of ±1 beyond |x| ≈ 8.
#[inline]
pub fn tanh_f32(x: f32) -> f32 {
    const CLAMP: f32 = 7.998_811_7;
    const A1: f32 = 4.893_524_6e-3;
    const A3: f32 = 6.372_619_3e-4;
    const A5: f32 = 1.485_722_4e-5;
    const A7: f32 = 5.122_297e-8;
    const A9: f32 = -8.604_672e-11;
    const A11: f32 = 2.000_188e-13;
    const A13: f32 = -2.760_768_5e-16;
    const B0: f32 = 4.893_525e-3;
    const B2: f32 = 2.268_434_6e-3;
    const B4: f32 = 1.185_347e-4;
    const B6: f32 = 1.198_258_4e-6;
    let tiny = x.abs() < 4e-4;
    let x_in = x;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    // Plain mul/add: `mul_add` becomes a libm call unless the build targets FMA hardware.
    let mut p = x2 * A13 + A11;
    p = x2 * p + A9;
    p = x2 * p + A7;
    p = x2 * p + A5;
    p = x2 * p + A3;
    p = x2 * p + A1;
    p *= x;
    let mut q = x2 * B6 + B4;
    q = x2 * q + B2;
    q = x2 * q + B0;
    // A select, not an early return, so that loops over it vectorise.
    if tiny { x_in } else { (p / q).clamp(-1.0, 1.0) }
}

struct FastTanh;

/// Apply `f` to a contiguous layout ([`tanh`] makes its input contiguous first).
fn map<T: Copy, U>(data: &[T], layout: &Layout, f: impl Fn(T) -> U) -> Result<Vec<U>> {
    let Some((start, end)) = layout.contiguous_offsets() else {
        candle_core::bail!("fast-tanh needs a contiguous input");
    };
    Ok(data[start..end].iter().map(|x| f(*x)).collect())
}

impl CustomOp1 for FastTanh {
    fn name(&self) -> &'static str {
        "fast-tanh"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let out = match storage {
            CpuStorage::F32(v) => CpuStorage::F32(map(v, layout, tanh_f32)?),
            CpuStorage::F64(v) => CpuStorage::F64(map(v, layout, f64::tanh)?),
            _ => candle_core::bail!("fast-tanh supports f32 and f64 tensors only"),
        };
        Ok((out, layout.shape().clone()))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        Ok(Some(grad_res.mul(&res.sqr()?.affine(-1.0, 1.0)?)?))
    }
}

/// Element-wise tanh with a fast f32 path and an exact gradient.
pub fn tanh(x: &Tensor) -> Result<Tensor> {
    x.contiguous()?.apply_op1(FastTanh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn approximation_stays_within_a_few_ulp_of_tanh() {
        let mut worst = 0f64;
        for i in -200_000..=200_000 {
            let x = i as f32 * 5e-5;
            let exact = (x as f64).tanh();
            let err = (tanh_f32(x) as f64 - exact).abs() / exact.abs().max(1e-30);
            worst = worst.max(err);
        }
        assert!(worst < 1e-6, "worst relative error {worst}");
        for x in [-50.0f32, -9.0, 9.0, 1e4, f32::MAX] {
            let y = tanh_f32(x);
            assert!(y.abs() <= 1.0 && 1.0 - y.abs() < 2e-7 && y.signum() == x.signum(), "tanh({x}) = {y}");
        }
    }

    #[test]
    fn gradient_is_one_minus_tanh_squared() {
        let x = Var::new(&[-1.5f32, 0.0, 0.3, 2.0], &Device::Cpu).unwrap();
        let y = tanh(x.as_tensor()).unwrap();
        let g: Vec<f32> = y.sum_all().unwrap().backward().unwrap().get(&x).unwrap().to_vec1().unwrap();
        for (gi, xi) in g.iter().zip([-1.5f64, 0.0, 0.3, 2.0]) {
            assert!((*gi as f64 - (1.0 - xi.tanh().powi(2))).abs() < 1e-6);
        }
        let strided = Tensor::new(&[[1f32, 2.0], [3.0, 4.0]], &Device::Cpu).unwrap().t().unwrap();
        let t: Vec<Vec<f32>> = tanh(&strided).unwrap().to_vec2().unwrap();
        assert!((t[0][1] as f64 - 3f64.tanh()).abs() < 1e-6, "strided layouts follow the logical order");
    }
}
