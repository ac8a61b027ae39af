//! ‖J_f(x)‖_F per sample, and its gradient, as one op: LipsNet's denominator.
//!
//! For f = W_o·φ(z_m), z_l = W_l·h_{l−1} + b_l, the Jacobian J = W_o·D_m·W_m⋯D_1·W_1 with
//! D_l = diag(φ'(z_l)) is accumulated from the output side, one (B·out, H_l)·W_l product per
//! layer. The backward is derived by hand: per layer two products (∂W_l and the gradient of the
//! scaled rows) and one pass that turns it into ∂z_l through φ''. Built from candle ops, the
//! same work recorded a dozen broadcast copies and reductions over (B, out, H) tensors per
//! layer, a third of LipsNet's update (results/perf/NOTES.md).
//!
//! The op takes the pre-activations z_l (so autodiff carries ∂z_l on to x, W_l and b_l through
//! the ordinary forward) and the weights, and keeps what its backward needs from its forward.

use crate::Activation;
use crate::dense::{Real, View, gemm_into, matrix_threads, slice};
use candle_core::{CpuStorage, CustomOp2, DType, Layout, Result, Shape, Tensor, WithDType, bail};
use std::sync::Mutex;

/// sqrt(‖J_f‖_F² + `tiny`) per sample, shape (B, 1), for the hidden pre-activations `zs`
/// ((B, H_l) each, first layer first) and the weights `weights` (PyTorch's (out, in): the
/// hidden layers' W_1…W_m, then the output layer's W_o).
pub fn frobenius_norm(zs: &[Tensor], weights: &[Tensor], act: Activation, tiny: f64) -> Result<Tensor> {
    if zs.is_empty() || weights.len() != zs.len() + 1 {
        bail!("jacobian: {} pre-activations need {} weights, got {}", zs.len(), zs.len() + 1, weights.len());
    }
    let mut sizes = vec![weights[0].dims2()?.1];
    for (l, w) in weights.iter().enumerate() {
        let (out, inp) = w.dims2()?;
        if inp != sizes[l] {
            bail!("jacobian: weight {l} is {:?}, its input should be {}", w.dims(), sizes[l]);
        }
        sizes.push(out);
    }
    let rows = zs[0].dims2()?.0;
    for (l, z) in zs.iter().enumerate() {
        if z.dims2()? != (rows, sizes[l + 1]) {
            bail!("jacobian: pre-activation {l} is {:?}, expected ({rows}, {})", z.dims(), sizes[l + 1]);
        }
    }
    let z = if zs.len() == 1 { zs[0].contiguous()? } else { Tensor::cat(zs, 1)? };
    let flat: Vec<Tensor> = weights.iter().map(Tensor::flatten_all).collect::<Result<_>>()?;
    let w = Tensor::cat(&flat, 0)?;
    match z.dtype() {
        DType::F32 => z.apply_op2(&w, JacobianNorm::<f32>::new(act, sizes, tiny)),
        DType::F64 => z.apply_op2(&w, JacobianNorm::<f64>::new(act, sizes, tiny)),
        other => bail!("jacobian: f32 and f64 only, got {other:?}"),
    }
}

struct JacobianNorm<T> {
    act: Activation,
    /// H_0 (f's input), H_1…H_m (hidden), out.
    sizes: Vec<usize>,
    tiny: f64,
    saved: Mutex<Option<Saved<T>>>,
}

/// The forward's intermediates, per hidden layer l = 0…m−1 (row b·out + o of each matrix is
/// output o of sample b).
struct Saved<T> {
    /// φ'(z_l) and φ''(z_l), (B, H_{l+1}).
    d1: Vec<Vec<T>>,
    d2: Vec<Vec<T>>,
    /// G_l: the rows before their scaling by φ'(z_l), (B·out, H_{l+1}); the last is W_o for
    /// every sample and is not stored.
    g: Vec<Vec<T>>,
    /// S_l = G_l·D_l, the left operand of layer l's product.
    s: Vec<Vec<T>>,
    /// J, (B·out, H_0), and the norms, (B,).
    j: Vec<T>,
    norm: Vec<T>,
    weights: Vec<T>,
}

impl<T> JacobianNorm<T> {
    fn new(act: Activation, sizes: Vec<usize>, tiny: f64) -> Self {
        Self { act, sizes, tiny, saved: Mutex::new(None) }
    }

    fn hidden(&self) -> usize {
        self.sizes.len() - 2
    }

    fn out(&self) -> usize {
        self.sizes[self.sizes.len() - 1]
    }

    /// Where weight l starts in the flat weights.
    fn weight_offset(&self, l: usize) -> usize {
        (0..l).map(|i| self.sizes[i] * self.sizes[i + 1]).sum()
    }
}

/// Element-wise passes over whole samples are split into tasks of at least this many values.
const PASS_CHUNK: usize = 1 << 15;

/// `f(first sample, a's rows, b's rows)` over blocks of whole samples (`a_per`, `b_per` values
/// each), on the matrix threads when there is enough work. Each sample's values come out the
/// same however the samples are split.
fn over_samples<T: Send>(
    a: &mut [T],
    a_per: usize,
    b: &mut [T],
    b_per: usize,
    f: impl Fn(usize, &mut [T], &mut [T]) + Sync,
) {
    let samples = a.len() / a_per.max(1);
    let per_task = (PASS_CHUNK / a_per.max(1)).max(1);
    if matrix_threads() == 1 || samples < 2 * per_task {
        return f(0, a, b);
    }
    let f = &f;
    rayon::scope(|scope| {
        let b_chunks: Box<dyn Iterator<Item = &mut [T]>> = if b_per == 0 {
            Box::new(std::iter::repeat_with(|| &mut [][..]))
        } else {
            Box::new(b.chunks_mut(per_task * b_per))
        };
        for (i, (a, b)) in a.chunks_mut(per_task * a_per).zip(b_chunks).enumerate() {
            scope.spawn(move |_| f(i * per_task, a, b));
        }
    });
}

/// φ'(z) and φ''(z) into `d1`, `d2`, with φ as in [`crate::dense`] and
/// [`Activation::derivative`] (ReLU' = 1[z > 0], ELU's exponent clamped at 0).
fn derivatives<T: Real>(act: Activation, z: &[T], d1: &mut [T], d2: &mut [T]) {
    let two = T::ONE + T::ONE;
    for ((z, d1), d2) in z.iter().zip(d1).zip(d2) {
        let z = *z;
        (*d1, *d2) = match act {
            Activation::Tanh => {
                let t = z.tanh();
                let d = T::ONE - t * t;
                (d, T::ZERO - two * t * d)
            }
            Activation::Relu => (if z > T::ZERO { T::ONE } else { T::ZERO }, T::ZERO),
            Activation::Elu => {
                let e = z.min(T::ZERO).exp();
                if z > T::ZERO { (T::ONE, T::ZERO) } else { (e, e) }
            }
        };
    }
}

/// `rows (B·out, h) ·= d (B, h)` sample by sample.
fn scale_rows<T: Real>(rows: &mut [T], d: &[T], out: usize, h: usize) {
    for (sample, d) in rows.chunks_mut(out * h).zip(d.chunks(h)) {
        for row in sample.chunks_mut(h) {
            row.iter_mut().zip(d).for_each(|(v, d)| *v *= *d);
        }
    }
}

impl<T: Real + WithDType> JacobianNorm<T> {
    fn forward(&self, z: &[T], w: &[T], rows: usize) -> Saved<T> {
        let (m, out) = (self.hidden(), self.out());
        let z_width: usize = self.sizes[1..=m].iter().sum();
        // φ', φ'' per layer, from z's column block of that layer.
        let (mut d1, mut d2) = (Vec::with_capacity(m), Vec::with_capacity(m));
        let mut col = 0;
        for l in 0..m {
            let h = self.sizes[l + 1];
            let (mut a, mut b) = (vec![T::ZERO; rows * h], vec![T::ZERO; rows * h]);
            for r in 0..rows {
                let zr = &z[r * z_width + col..][..h];
                derivatives(self.act, zr, &mut a[r * h..][..h], &mut b[r * h..][..h]);
            }
            col += h;
            d1.push(a);
            d2.push(b);
        }
        // S_{m−1} = W_o·D_{m−1}, for every sample.
        let (h_last, w_out) = (self.sizes[m], &w[self.weight_offset(m)..]);
        let mut s_last = vec![T::ZERO; rows * out * h_last];
        over_samples(&mut s_last, out * h_last, &mut [], 0, |first, chunk, _| {
            for (i, sample) in chunk.chunks_mut(out * h_last).enumerate() {
                let d = &d1[m - 1][(first + i) * h_last..][..h_last];
                for (row, w_row) in sample.chunks_mut(h_last).zip(w_out.chunks(h_last)) {
                    row.iter_mut().zip(w_row).zip(d).for_each(|((s, w), d)| *s = *w * *d);
                }
            }
        });
        let mut s: Vec<Vec<T>> = vec![Vec::new(); m];
        let mut g: Vec<Vec<T>> = vec![Vec::new(); m.saturating_sub(1)];
        s[m - 1] = s_last;
        let mut j = Vec::new();
        for l in (0..m).rev() {
            // P = S_l · W_l: (B·out, H_{l+1}) · (H_{l+1}, H_l).
            let (h_in, h_out) = (self.sizes[l], self.sizes[l + 1]);
            let mut p = vec![T::ZERO; rows * out * h_in];
            let lhs = View { ptr: s[l].as_ptr(), rs: h_out as isize, cs: 1 };
            let rhs = View { ptr: w[self.weight_offset(l)..].as_ptr(), rs: h_in as isize, cs: 1 };
            gemm_into(&mut p, (rows * out, h_in, h_out), lhs, rhs, false);
            if l == 0 {
                j = p;
            } else {
                let mut scaled = p.clone();
                let d = &d1[l - 1];
                over_samples(&mut scaled, out * h_in, &mut [], 0, |first, chunk, _| {
                    scale_rows(chunk, &d[first * h_in..], out, h_in)
                });
                g[l - 1] = p;
                s[l - 1] = scaled;
            }
        }
        let per = out * self.sizes[0];
        let tiny = T::from_f64(self.tiny);
        let norm = j
            .chunks(per)
            .map(|sample| T::from_f64((sample.iter().fold(T::ZERO, |acc, v| acc + *v * *v) + tiny).to_f64().sqrt()))
            .collect();
        Saved { d1, d2, g, s, j, norm, weights: w.to_vec() }
    }

    /// ∂z (B, ΣH) and ∂W (flat, as the weights) for the norms' gradient `grad` (B,).
    fn backward(&self, saved: &Saved<T>, grad: &[T]) -> (Vec<T>, Vec<T>) {
        let (m, out, rows) = (self.hidden(), self.out(), grad.len());
        let w = &saved.weights;
        let mut dw = vec![T::ZERO; w.len()];
        let mut dz_layers: Vec<Vec<T>> = Vec::with_capacity(m);
        // ∂J = (∂N / N)·J, sample by sample.
        let per = out * self.sizes[0];
        let mut upstream = saved.j.clone();
        over_samples(&mut upstream, per, &mut [], 0, |first, chunk, _| {
            for (i, sample) in chunk.chunks_mut(per).enumerate() {
                let coef = grad[first + i] / saved.norm[first + i];
                sample.iter_mut().for_each(|v| *v *= coef);
            }
        });
        let w_out = &w[self.weight_offset(m)..];
        for l in 0..m {
            // `upstream` is ∂P_l, (B·out, H_l), for P_l = S_l·W_l.
            let (h_in, h_out) = (self.sizes[l], self.sizes[l + 1]);
            let w_l = &w[self.weight_offset(l)..][..h_in * h_out];
            // ∂W_l = S_lᵀ·∂P_l: (H_{l+1}, B·out)·(B·out, H_l).
            let s_t = View { ptr: saved.s[l].as_ptr(), rs: 1, cs: h_out as isize };
            let dp = View { ptr: upstream.as_ptr(), rs: h_in as isize, cs: 1 };
            gemm_into(&mut dw[self.weight_offset(l)..][..h_in * h_out], (h_out, h_in, rows * out), s_t, dp, false);
            // ∂S_l = ∂P_l·W_lᵀ: (B·out, H_l)·(H_l, H_{l+1}).
            let mut ds = vec![T::ZERO; rows * out * h_out];
            let w_t = View { ptr: w_l.as_ptr(), rs: 1, cs: h_in as isize };
            gemm_into(&mut ds, (rows * out, h_out, h_in), dp, w_t, false);
            // ∂z_l = φ''(z_l)·Σ_o ∂S_l⊙G_l, and ∂G_l = ∂S_l·φ'(z_l) in place.
            let mut dz = vec![T::ZERO; rows * h_out];
            let (d1, d2) = (&saved.d1[l], &saved.d2[l]);
            let g_l = saved.g.get(l);
            over_samples(&mut ds, out * h_out, &mut dz, h_out, |first, chunk, dz| {
                for (i, (sample, dz)) in chunk.chunks_mut(out * h_out).zip(dz.chunks_mut(h_out)).enumerate() {
                    let b = first + i;
                    let (d1, d2) = (&d1[b * h_out..][..h_out], &d2[b * h_out..][..h_out]);
                    for (o, row) in sample.chunks_mut(h_out).enumerate() {
                        let g_row = match g_l {
                            Some(g) => &g[(b * out + o) * h_out..][..h_out],
                            None => &w_out[o * h_out..][..h_out],
                        };
                        for k in 0..h_out {
                            dz[k] += row[k] * g_row[k];
                            row[k] *= d1[k];
                        }
                    }
                    dz.iter_mut().zip(d2).for_each(|(v, d2)| *v *= *d2);
                }
            });
            dz_layers.push(dz);
            upstream = ds;
        }
        // G_{m−1} = W_o for every sample: ∂W_o is the sum of its rows' gradients over samples.
        let h_last = self.sizes[m];
        let dw_out = &mut dw[self.weight_offset(m)..];
        for sample in upstream.chunks(out * h_last) {
            dw_out.iter_mut().zip(sample).for_each(|(a, v)| *a += *v);
        }
        // ∂z in z's layout: the layers' column blocks side by side.
        let z_width: usize = self.sizes[1..=m].iter().sum();
        let mut dz = Vec::with_capacity(rows * z_width);
        for r in 0..rows {
            for (l, layer) in dz_layers.iter().enumerate() {
                let h = self.sizes[l + 1];
                dz.extend_from_slice(&layer[r * h..][..h]);
            }
        }
        (dz, dw)
    }
}

impl<T: Real + WithDType> CustomOp2 for JacobianNorm<T> {
    fn name(&self) -> &'static str {
        "jacobian-frobenius-norm"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let (rows, width) = l1.shape().dims2()?;
        let (z, w) = (slice::<T>(s1, l1, "z")?, slice::<T>(s2, l2, "W")?);
        if width != self.sizes[1..=self.hidden()].iter().sum::<usize>()
            || w.len() != self.weight_offset(self.hidden() + 1)
        {
            bail!("jacobian: z {:?} and {} weights do not fit the layers {:?}", l1.shape(), w.len(), self.sizes);
        }
        let saved = self.forward(z, w, rows);
        let norm = saved.norm.clone();
        *self.saved.lock().expect("the op's saved state") = Some(saved);
        Ok((T::to_cpu_storage_owned(norm), Shape::from((rows, 1))))
    }

    fn bwd(&self, z: &Tensor, w: &Tensor, _res: &Tensor, grad: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let guard = self.saved.lock().expect("the op's saved state");
        let Some(saved) = guard.as_ref() else { bail!("jacobian: backward before forward") };
        let grad: Vec<T> = grad.flatten_all()?.to_vec1()?;
        let (dz, dw) = self.backward(saved, &grad);
        let dz = if z.track_op() { Some(Tensor::from_vec(dz, z.shape(), z.device())?) } else { None };
        let dw = if w.track_op() { Some(Tensor::from_vec(dw, w.shape(), w.device())?) } else { None };
        Ok((dz, dw))
    }
}
