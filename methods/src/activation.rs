//! Hidden-layer activations, with the derivative each needs for analytic Jacobians.

use candle_core::{Result, Tensor};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    Tanh,
    Relu,
    /// ELU with alpha = 1.
    Elu,
}

impl Activation {
    pub fn forward(self, x: &Tensor) -> Result<Tensor> {
        match self {
            Activation::Tanh => crate::fast_tanh::tanh(x),
            Activation::Relu => x.relu(),
            Activation::Elu => x.elu(1.0),
        }
    }

    /// φ'(z), itself a differentiable function of `z`: LipsNet back-propagates through its
    /// analytic Jacobian, so the second derivative must come out right (docs/methods.md §4.6).
    pub fn derivative(self, z: &Tensor) -> Result<Tensor> {
        match self {
            // 1 − tanh²(z) with the same tanh as `forward`, so J is the Jacobian of the very f
            // that is evaluated; autodiff gives −2·tanh·(1 − tanh²).
            Activation::Tanh => self.forward(z)?.sqr()?.affine(-1.0, 1.0),
            // 1[z > 0] (PyTorch: 0 at z = 0); piecewise constant, so no gradient is right.
            Activation::Relu => z.gt(0.0)?.to_dtype(z.dtype()),
            // 1 for z > 0, e^z otherwise. The exponent is clamped at 0 so a large z cannot give
            // e^z = inf, whose masked-out backward would be 0·inf = NaN.
            Activation::Elu => z.gt(0.0)?.where_cond(&z.ones_like()?, &z.minimum(0.0)?.exp()?),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Activation::Tanh => "tanh",
            Activation::Relu => "relu",
            Activation::Elu => "elu",
        }
    }
}

/// softplus(x) = log(1 + eˣ) in the overflow-free form relu(x) + log(1 + e^−|x|); candle has none.
/// Its autodiff gradient is sigmoid(x) everywhere, including 0.5 at x = 0.
pub fn softplus(x: &Tensor) -> Result<Tensor> {
    x.relu()? + (x.abs()?.neg()?.exp()? + 1.0)?.log()?
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device, Var};

    fn flat(t: &Tensor) -> Vec<f64> {
        t.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap()
    }

    // Points away from the kink at 0, where finite differences of ReLU/ELU' are meaningless.
    const ZS: [f64; 8] = [-3.0, -1.2, -0.4, -0.05, 0.07, 0.5, 1.3, 4.0];

    #[test]
    fn derivative_and_its_gradient_match_finite_differences() {
        let h = 1e-6;
        let z = Tensor::new(&ZS, &Device::Cpu).unwrap();
        for act in [Activation::Tanh, Activation::Elu, Activation::Relu] {
            let at = |s: f64| flat(&act.forward(&(&z + s).unwrap()).unwrap());
            let d = flat(&act.derivative(&z).unwrap());
            for (i, (p, m)) in at(h).iter().zip(at(-h)).enumerate() {
                let fd = (p - m) / (2.0 * h);
                assert!((d[i] - fd).abs() < 1e-8, "{act:?} φ'({}) = {} vs {fd}", ZS[i], d[i]);
            }
            // φ'' by autodiff through `derivative` vs differences of `derivative`.
            let zv = Var::new(&ZS, &Device::Cpu).unwrap();
            let grads = act.derivative(zv.as_tensor()).unwrap().sum_all().unwrap().backward().unwrap();
            // ReLU's mask is a comparison, which candle does not differentiate: no gradient = 0.
            let g = grads.get(&zv).map(flat).unwrap_or(vec![0.0; ZS.len()]);
            let dat = |s: f64| flat(&act.derivative(&(&z + s).unwrap()).unwrap());
            for (i, (p, m)) in dat(h).iter().zip(dat(-h)).enumerate() {
                let fd = (p - m) / (2.0 * h);
                assert!((g[i] - fd).abs() < 1e-7, "{act:?} φ''({}) = {} vs {fd}", ZS[i], g[i]);
            }
        }
    }

    #[test]
    fn elu_derivative_has_finite_gradient_for_huge_inputs() {
        let zv = Var::new(&[200f32, -200.0, 0.0], &Device::Cpu).unwrap();
        let d = Activation::Elu.derivative(zv.as_tensor()).unwrap();
        assert_eq!(flat(&d)[..2], [1.0, 0.0]);
        let g = flat(d.sum_all().unwrap().backward().unwrap().get(&zv).unwrap());
        assert!(g.iter().all(|v| v.is_finite()), "{g:?}");
    }

    #[test]
    fn softplus_is_stable_and_its_gradient_is_sigmoid() {
        let xs = [-100f64, -3.0, -0.5, 0.0, 0.5, 3.0, 100.0];
        let xv = Var::new(&xs, &Device::Cpu).unwrap();
        let y = softplus(xv.as_tensor()).unwrap();
        let g = flat(y.sum_all().unwrap().backward().unwrap().get(&xv).unwrap());
        for (i, (x, y)) in xs.iter().zip(flat(&y)).enumerate() {
            let want = x.max(0.0) + (-x.abs()).exp().ln_1p();
            assert!((y - want).abs() < 1e-12 && y.is_finite(), "softplus({x}) = {y}");
            let sig = 1.0 / (1.0 + (-x).exp());
            assert!((g[i] - sig).abs() < 1e-12, "softplus'({x}) = {} vs {sig}", g[i]);
        }
        // f32 at large |x|: no overflow to inf.
        let big = flat(&softplus(&Tensor::new(&[100f32, -100.0], &Device::Cpu).unwrap()).unwrap());
        assert!((big[0] - 100.0).abs() < 1e-4 && big[1] >= 0.0 && big[1] < 1e-30);
    }
}
