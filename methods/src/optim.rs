//! Adam exactly as `torch.optim.Adam` (no weight decay), with global gradient-norm clipping as
//! `torch.nn.utils.clip_grad_norm_`, computed on plain vectors.
//!
//! The policies here have a few thousand parameters: one pass over flat `f32` buffers costs far
//! less than the ~10 small candle ops per variable a tensor formulation needs, and it keeps
//! the moments as plain data a checkpoint can carry (candle-nn's AdamW keeps them private).

use candle_core::{Result, Var, backprop::GradStore};

pub struct Adam {
    vars: Vec<Var>,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub steps: u64,
}

impl Adam {
    pub fn new(vars: Vec<Var>, lr: f64, eps: f64) -> Result<Self> {
        let m: Vec<Vec<f32>> = vars.iter().map(|v| vec![0.0; v.elem_count()]).collect();
        let v = m.clone();
        Ok(Self { vars, m, v, lr, beta1: 0.9, beta2: 0.999, eps, steps: 0 })
    }

    /// Clip the gradients to a global L2 norm of `max_grad_norm` (if given), then one Adam
    /// update. Variables without a gradient are left alone, moments included. Returns the
    /// gradient norm before clipping.
    pub fn step(&mut self, grads: &GradStore, max_grad_norm: Option<f64>) -> Result<f64> {
        // Detach: a variable's gradient can still reference forward tensors in candle.
        let g: Vec<Option<Vec<f32>>> = self
            .vars
            .iter()
            .map(|var| grads.get(var).map(|g| g.detach().flatten_all()?.to_vec1::<f32>()).transpose())
            .collect::<Result<_>>()?;
        let norm = g.iter().flatten().flat_map(|g| g.iter()).map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
        // torch: clip_coef = max_norm / (total_norm + 1e-6), applied when below 1
        let scale = match max_grad_norm {
            Some(max) if max / (norm + 1e-6) < 1.0 => (max / (norm + 1e-6)) as f32,
            _ => 1.0,
        };
        self.steps += 1;
        let t = self.steps as i32;
        let step_size = (self.lr / (1.0 - self.beta1.powi(t))) as f32;
        let bias2_sqrt = (1.0 - self.beta2.powi(t)).sqrt() as f32;
        let (b1, b2, eps) = (self.beta1 as f32, self.beta2 as f32, self.eps as f32);
        for (i, g) in g.iter().enumerate() {
            let Some(g) = g else { continue };
            let step = AdamStep {
                grad: g,
                moments: std::cell::RefCell::new((&mut self.m[i], &mut self.v[i])),
                scale,
                betas: (b1, b2),
                step_size,
                bias2_sqrt,
                eps,
            };
            self.vars[i].as_tensor().inplace_op1(&step)?;
        }
        Ok(norm)
    }

    /// First and second moments, in variable order.
    pub fn moments(&self) -> (&[Vec<f32>], &[Vec<f32>]) {
        (&self.m, &self.v)
    }

    /// Restore moments saved from an optimiser over the same variables.
    pub fn set_moments(&mut self, m: Vec<Vec<f32>>, v: Vec<Vec<f32>>, steps: u64) -> std::result::Result<(), String> {
        let sizes: Vec<usize> = self.m.iter().map(|x| x.len()).collect();
        if m.iter().map(|x| x.len()).collect::<Vec<_>>() != sizes
            || v.iter().map(|x| x.len()).collect::<Vec<_>>() != sizes
        {
            return Err("optimiser state does not match the model's parameters".into());
        }
        self.m = m;
        self.v = v;
        self.steps = steps;
        Ok(())
    }
}

/// One Adam update of a variable's values in place (no copy of the parameters out and back).
struct AdamStep<'a> {
    grad: &'a [f32],
    moments: std::cell::RefCell<(&'a mut Vec<f32>, &'a mut Vec<f32>)>,
    scale: f32,
    betas: (f32, f32),
    step_size: f32,
    bias2_sqrt: f32,
    eps: f32,
}

impl candle_core::InplaceOp1 for AdamStep<'_> {
    fn name(&self) -> &'static str {
        "adam-step"
    }

    fn cpu_fwd(&self, storage: &mut candle_core::CpuStorage, layout: &candle_core::Layout) -> Result<()> {
        let candle_core::CpuStorage::F32(data) = storage else { candle_core::bail!("Adam updates f32 variables only") };
        let Some((start, end)) = layout.contiguous_offsets() else {
            candle_core::bail!("Adam: a variable is not contiguous")
        };
        let theta = &mut data[start..end];
        let (m, v) = &mut *self.moments.borrow_mut();
        let (b1, b2) = self.betas;
        for (((p, gi), m), v) in theta.iter_mut().zip(self.grad).zip(m.iter_mut()).zip(v.iter_mut()) {
            let gi = gi * self.scale;
            *m = b1 * *m + (1.0 - b1) * gi;
            *v = b2 * *v + (1.0 - b2) * gi * gi;
            *p -= self.step_size * *m / (v.sqrt() / self.bias2_sqrt + self.eps);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Tensor};

    #[test]
    fn adam_moves_each_coordinate_by_lr_while_the_gradient_sign_holds() {
        // Bias-corrected Adam with a constant-sign gradient: m̂/sqrt(v̂) ≈ ±1 each step.
        let x = Var::new(&[0.0f32, 1.0], &Device::Cpu).unwrap();
        let mut opt = Adam::new(vec![x.clone()], 0.1, 1e-8).unwrap();
        for _ in 0..3 {
            let loss = (x.as_tensor().exp().unwrap().sum_all().unwrap() * 0.5).unwrap();
            opt.step(&loss.backward().unwrap(), None).unwrap();
        }
        let got: Vec<f32> = x.as_tensor().to_vec1().unwrap();
        assert!((got[0] + 0.3).abs() < 2e-3 && (got[1] - 0.7).abs() < 2e-3, "{got:?}");
    }

    #[test]
    fn first_step_matches_torch_formula_and_clipping_scales_the_gradient() {
        // loss = 3·x0 + 4·x1 → g = (3, 4), |g| = 5. With max norm 1 the clipped g is (0.6, 0.8);
        // step 1: m = 0.1·g, v = 0.001·g², m̂ = g, v̂ = g² → Δ = -lr·g/(|g| + eps).
        let x = Var::new(&[1.0f32, 2.0], &Device::Cpu).unwrap();
        let mut opt = Adam::new(vec![x.clone()], 0.01, 1e-5).unwrap();
        let loss = ((x.as_tensor() * &Tensor::new(&[3.0f32, 4.0], &Device::Cpu).unwrap()).unwrap()).sum_all().unwrap();
        let norm = opt.step(&loss.backward().unwrap(), Some(1.0)).unwrap();
        assert!((norm - 5.0).abs() < 1e-6);
        let got: Vec<f32> = x.as_tensor().to_vec1().unwrap();
        let want = [1.0 - 0.01 * 0.6 / (0.6 + 1e-5), 2.0 - 0.01 * 0.8 / (0.8 + 1e-5)];
        assert!((got[0] - want[0] as f32).abs() < 1e-6 && (got[1] - want[1] as f32).abs() < 1e-6, "{got:?}");
        let (m, _) = opt.moments();
        assert!((m[0][0] - 0.06).abs() < 1e-7, "moments hold the clipped gradient");
    }
}
