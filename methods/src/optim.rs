//! Adam exactly as `torch.optim.Adam` (no weight decay), with its moments exposed so a
//! checkpoint can carry them. candle-nn's AdamW keeps them private.

use candle_core::{Result, Tensor, Var, backprop::GradStore};

pub struct Adam {
    vars: Vec<Var>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub steps: u64,
}

impl Adam {
    pub fn new(vars: Vec<Var>, lr: f64, eps: f64) -> Result<Self> {
        let m = vars.iter().map(|v| v.zeros_like()).collect::<Result<Vec<_>>>()?;
        let v = m.clone();
        Ok(Self { vars, m, v, lr, beta1: 0.9, beta2: 0.999, eps, steps: 0 })
    }

    /// One update; variables without a gradient are left alone (their moments too).
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.steps += 1;
        let t = self.steps as i32;
        let bias1 = 1.0 - self.beta1.powi(t);
        let bias2 = 1.0 - self.beta2.powi(t);
        for ((var, m), v) in self.vars.iter().zip(&mut self.m).zip(&mut self.v) {
            let Some(g) = grads.get(var) else { continue };
            *m = ((&*m * self.beta1)? + (g * (1.0 - self.beta1))?)?;
            *v = ((&*v * self.beta2)? + (g.sqr()? * (1.0 - self.beta2))?)?;
            // torch: θ -= lr/bias1 · m / (sqrt(v)/sqrt(bias2) + eps)
            let denom = ((v.sqrt()? / bias2.sqrt())? + self.eps)?;
            let update = ((&*m / denom)? * (self.lr / bias1))?;
            var.set(&var.as_tensor().sub(&update)?)?;
        }
        Ok(())
    }

    /// Moments as tensors, in variable order: `[m_0, v_0, m_1, v_1, ...]`.
    pub fn moments(&self) -> Vec<Tensor> {
        self.m.iter().zip(&self.v).flat_map(|(m, v)| [m.clone(), v.clone()]).collect()
    }

    pub fn set_moments(&mut self, moments: &[Tensor], steps: u64) {
        assert_eq!(moments.len(), 2 * self.vars.len(), "optimiser state does not match the model");
        for (i, pair) in moments.chunks(2).enumerate() {
            self.m[i] = pair[0].clone();
            self.v[i] = pair[1].clone();
        }
        self.steps = steps;
    }
}

/// Scale `grads` so their global L2 norm is at most `max_norm` (torch `clip_grad_norm_`);
/// returns the norm before clipping.
pub fn clip_grad_norm(vars: &[Var], grads: &mut GradStore, max_norm: f64) -> Result<f64> {
    let mut sq = 0f64;
    for v in vars {
        if let Some(g) = grads.get(v) {
            sq += g.sqr()?.sum_all()?.to_scalar::<f32>()? as f64;
        }
    }
    let norm = sq.sqrt();
    // torch: clip_coef = max_norm / (total_norm + 1e-6), applied when < 1
    let coef = max_norm / (norm + 1e-6);
    if coef < 1.0 {
        for v in vars {
            if let Some(g) = grads.remove(v) {
                grads.insert(v, (g * coef)?);
            }
        }
    }
    Ok(norm)
}
