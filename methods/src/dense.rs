//! The dense layer `y = φ(x Wᵀ + b)` as one candle op, forward and backward.
//!
//! Why a custom op: candle runs a layer as a matmul, a broadcast add and the activation, each
//! allocating its output, and differentiates ELU through nine element-wise ops; in the velocity
//! update those maps took as much time as the matrix products (results/perf/NOTES.md). Here the
//! forward is one `gemm` (the kernel candle itself calls) into a buffer pre-filled with the
//! bias, then the activation in place; the backward is one pass for `φ'(z)·∂y` from the saved
//! output, then two matrix products and a column sum.
//!
//! φ' is taken from the output y, not from z: tanh' = 1 − y², ELU' = y + 1 below 0 (= eᶻ),
//! ReLU' = 1[y > 0] (PyTorch's 0 at z = 0).

use crate::Activation;
use crate::fast_tanh::tanh_f32;
use candle_core::{CpuStorage, CustomOp2, CustomOp3, Layout, Result, Shape, Tensor, bail};
use gemm::Parallelism;
use std::cell::Cell;

thread_local! {
    /// Floating-point operations of the matrix products this thread ran through this module
    /// (2·m·n·k each), for `workbench perf --update-cost`'s achieved GFLOP/s. Per thread, so
    /// that an update on one thread is counted apart from rollouts on others.
    static MATMUL_FLOPS: Cell<u64> = const { Cell::new(0) };
}

/// This thread's running count of matrix-product FLOPs; take differences around the work.
pub fn matmul_flops() -> u64 {
    MATMUL_FLOPS.with(Cell::get)
}

/// `φ(x Wᵀ + b)` for x `(B, in)`, W `(out, in)` (PyTorch's layout), b `(out,)`; `act = None`
/// is the affine layer alone.
pub fn dense(x: &Tensor, weight: &Tensor, bias: &Tensor, act: Option<Activation>) -> Result<Tensor> {
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, Dense { act })
}

/// Element types the layer runs in: f32 (training) and f64 (the finite-difference tests).
pub(crate) trait Real:
    Copy
    + Send
    + Sync
    + PartialOrd
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::AddAssign
    + std::ops::MulAssign
    + 'static
{
    const ZERO: Self;
    const ONE: Self;
    fn tanh(self) -> Self;
    fn exp(self) -> Self;
    fn min(self, other: Self) -> Self;
    fn max(self, other: Self) -> Self;
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn tanh(self) -> Self {
        tanh_f32(self) // the same tanh as [`crate::fast_tanh::tanh`]
    }
    fn exp(self) -> Self {
        exp_f32(self)
    }
    fn min(self, other: Self) -> Self {
        f32::min(self, other)
    }
    fn max(self, other: Self) -> Self {
        f32::max(self, other)
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
}

/// eˣ for f32 in plain arithmetic the compiler vectorises (libm's `expf` is a call per
/// element; it was 9 % of velocity training): Cephes' `expf`, a degree-6 polynomial on
/// x − n·ln 2 with n rounded by the 1.5·2²³ trick, times 2ⁿ built from its bits. Within 2 ulp
/// of `expf` on [−87.3, 88]; clamped outside (the layers need x ≤ 0 only).
#[inline]
pub fn exp_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const ROUND: f32 = 12_582_912.0; // 1.5·2²³: adding it rounds to an integer
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.336_55, 88.0);
    let n = (x * LOG2E + ROUND) - ROUND;
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 0.166_666_65;
    p = p * r + 0.5;
    let e = p * r * r + r + 1.0;
    e * f32::from_bits(((n as i32 + 127) << 23) as u32)
}

/// φ over `v` in place, one branch-free loop per activation.
#[inline(always)]
fn activate<T: Real>(act: Activation, v: &mut [T]) {
    match act {
        Activation::Tanh => v.iter_mut().for_each(|x| *x = x.tanh()),
        Activation::Relu => v.iter_mut().for_each(|x| *x = x.max(T::ZERO)),
        // candle's elu (α = 1): z above 0, eᶻ − 1 below
        Activation::Elu => v.iter_mut().for_each(|x| {
            let z = *x;
            let below = z.min(T::ZERO).exp() - T::ONE;
            *x = if z > T::ZERO { z } else { below };
        }),
    }
}

/// `g ← g·φ'(z)` in place, φ' from the output y.
#[inline(always)]
fn scale_by_derivative<T: Real>(act: Activation, g: &mut [T], y: &[T]) {
    let pairs = g.iter_mut().zip(y);
    // One loop per activation, so that each vectorises.
    match act {
        Activation::Tanh => pairs.for_each(|(g, y)| *g *= derivative_from_output(Activation::Tanh, *y)),
        Activation::Relu => pairs.for_each(|(g, y)| *g *= derivative_from_output(Activation::Relu, *y)),
        Activation::Elu => pairs.for_each(|(g, y)| *g *= derivative_from_output(Activation::Elu, *y)),
    }
}

/// Element-wise passes split into chunks of this many values on the matrix threads.
const ELEMENTWISE_CHUNK: usize = 1 << 15;

/// An element-wise pass of the layer.
#[derive(Clone, Copy)]
enum Pass {
    /// v ← φ(v).
    Activate(Activation),
    /// v ← v·φ'(z), φ' from the outputs w.
    ScaleByDerivative(Activation),
}

#[inline(always)]
fn run_pass<T: Real>(pass: Pass, v: &mut [T], w: &[T]) {
    match pass {
        Pass::Activate(act) => activate(act, v),
        Pass::ScaleByDerivative(act) => scale_by_derivative(act, v, w),
    }
}

/// [`run_pass`] compiled for AVX2 (twice SSE2's vector width; the loops inline into it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_pass_avx2<T: Real>(pass: Pass, v: &mut [T], w: &[T]) {
    run_pass(pass, v, w)
}

/// `pass` over the whole of `v` (with the matching values of `w`, if any), on this thread's
/// matrix threads when there is enough work, in AVX2 where the CPU has it. Both are the same
/// arithmetic element by element (no fused multiply-add), so the bits do not change.
fn elementwise<T: Real>(pass: Pass, v: &mut [T], w: &[T]) {
    let run = |v: &mut [T], w: &[T]| {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { run_pass_avx2(pass, v, w) };
        }
        run_pass(pass, v, w)
    };
    if MATRIX_THREADS.with(Cell::get) == 1 || v.len() < 2 * ELEMENTWISE_CHUNK {
        return run(v, w);
    }
    let w_chunk =
        |i: usize| if w.is_empty() { w } else { &w[i * ELEMENTWISE_CHUNK..((i + 1) * ELEMENTWISE_CHUNK).min(w.len())] };
    rayon::scope(|scope| {
        for (i, chunk) in v.chunks_mut(ELEMENTWISE_CHUNK).enumerate() {
            let (run, other) = (&run, w_chunk(i));
            scope.spawn(move |_| run(chunk, other));
        }
    });
}

/// φ'(z) from y = φ(z), without branches (ELU: 1 above 0, y + 1 = eᶻ below).
fn derivative_from_output<T: Real>(act: Activation, y: T) -> T {
    match act {
        Activation::Tanh => T::ONE - y * y,
        Activation::Relu => {
            if y > T::ZERO {
                T::ONE
            } else {
                T::ZERO
            }
        }
        Activation::Elu => (y + T::ONE).min(T::ONE),
    }
}

thread_local! {
    /// Whether this thread hands the blocks of its large products (and element-wise passes) to
    /// the current rayon pool: more than 1 inside [`with_matrix_threads`], 1 (in sequence) on
    /// every other thread, rollout workers included.
    static MATRIX_THREADS: Cell<usize> = const { Cell::new(1) };
}

/// Products below this many multiply-adds run whole: splitting them costs more than it gains.
const SPLIT_MIN_MACS: usize = 1 << 20;

/// Larger products are computed in blocks of about this many output rows (or columns), whatever
/// the thread count, so that the numbers do not depend on it: gemm's own blocking of the inner
/// dimension follows the shape it is given, and its own threading would change that shape.
const SPLIT_BLOCK: usize = 192;

/// The rows (or columns) of one block of a product `len` long: an even number of blocks of at
/// most [`SPLIT_BLOCK`], from the shape alone, so that two threads get equal shares (3 blocks of
/// a 512-row product left one thread idle for a third of it).
fn split_block(len: usize) -> usize {
    let count = 2 * len.div_ceil(2 * SPLIT_BLOCK);
    len.div_ceil(count).next_multiple_of(8)
}

/// This thread's matrix-thread count (1 outside [`with_matrix_threads`]).
pub(crate) fn matrix_threads() -> usize {
    MATRIX_THREADS.with(Cell::get)
}

/// Run `f` with this thread's large matrix products spread block by block ([`SPLIT_BLOCK`])
/// over the current rayon pool when `threads` > 1: the learner's way to use every core. The
/// blocks, and so the numbers, are the same for any `threads`.
pub fn with_matrix_threads<R>(threads: usize, f: impl FnOnce() -> R) -> R {
    struct Restore(usize);
    impl Drop for Restore {
        fn drop(&mut self) {
            MATRIX_THREADS.with(|c| c.set(self.0));
        }
    }
    let _restore = Restore(MATRIX_THREADS.with(|c| c.replace(threads.max(1))));
    f()
}

/// A strided read-only matrix: element (i, j) at `ptr + i·rs + j·cs`.
#[derive(Clone, Copy)]
pub(crate) struct View<T> {
    pub(crate) ptr: *const T,
    pub(crate) rs: isize,
    pub(crate) cs: isize,
}

// SAFETY: a View only reads, and the buffers it points into outlive every task that uses it
// (the tasks of one `gemm_into` call end before it returns).
unsafe impl<T: Sync> Send for View<T> {}
unsafe impl<T: Sync> Sync for View<T> {}

impl<T> View<T> {
    /// The sub-matrix from row `i`, column `j` on.
    fn at(self, i: usize, j: usize) -> Self {
        // SAFETY: callers stay inside the matrix the view was made for.
        Self { ptr: unsafe { self.ptr.offset(i as isize * self.rs + j as isize * self.cs) }, ..self }
    }
}

/// Where one block of a product's row-major destination starts.
#[derive(Clone, Copy)]
struct DstPtr<T>(*mut T);
// SAFETY: the blocks of one product write disjoint elements.
unsafe impl<T: Send> Send for DstPtr<T> {}
unsafe impl<T: Send> Sync for DstPtr<T> {}

impl<T> DstPtr<T> {
    /// # Safety
    /// `offset` stays inside the destination.
    unsafe fn add(self, offset: usize) -> Self {
        Self(unsafe { self.0.add(offset) })
    }
}

impl<T: candle_core::WithDType> View<T> {
    /// The (rows, cols) matrix of a 2-D layout, any strides.
    fn of(s: &CpuStorage, l: &Layout) -> Result<(Self, (usize, usize))> {
        let dims = l.shape().dims2()?;
        let data = s.as_slice::<T>()?;
        let [rs, cs] = l.stride() else { bail!("matmul: a matrix has two strides") };
        let (rs, cs) = (*rs as isize, *cs as isize);
        let last = l.start_offset() + (dims.0.max(1) - 1) * (rs as usize) + (dims.1.max(1) - 1) * (cs as usize);
        if dims.0 * dims.1 > 0 && last >= data.len() {
            bail!("matmul: layout outside its storage");
        }
        Ok((Self { ptr: data[l.start_offset()..].as_ptr(), rs, cs }, dims))
    }
}

/// `dst (m, n, row-major) = [dst +] lhs (m, k) · rhs (k, n)`, counted in [`MATMUL_FLOPS`].
pub(crate) fn gemm_into<T: Real>(
    dst: &mut [T],
    (m, n, k): (usize, usize, usize),
    lhs: View<T>,
    rhs: View<T>,
    accumulate: bool,
) {
    assert_eq!(dst.len(), m * n, "gemm_into: destination size");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            dst.fill(T::ZERO);
        }
        return;
    }
    MATMUL_FLOPS.with(|c| c.set(c.get() + 2 * (m * n * k) as u64));
    let dst_ptr = DstPtr(dst.as_mut_ptr());
    // Blocks of whole rows (or columns, for a wide short product).
    let by_rows = m >= n;
    let len = if by_rows { m } else { n };
    let step = split_block(len);
    let block = |start: usize| {
        let size = step.min(len - start);
        let (i, j) = if by_rows { (start, 0) } else { (0, start) };
        let shape = if by_rows { (size, n, k) } else { (m, size, k) };
        // SAFETY: dst holds m·n elements, row-major, and [i.., j..] is one block of it, disjoint
        // from the others; the views were bounds-checked when made.
        unsafe { gemm_block(dst_ptr.add(i * n + j), n, shape, lhs.at(i, 0), rhs.at(0, j), accumulate) };
    };
    if m * n * k < SPLIT_MIN_MACS {
        // SAFETY: as above, for the whole product.
        return unsafe { gemm_block(dst_ptr, n, (m, n, k), lhs, rhs, accumulate) };
    }
    if MATRIX_THREADS.with(Cell::get) == 1 {
        (0..len).step_by(step).for_each(block);
    } else {
        rayon::scope(|scope| {
            for start in (0..len).step_by(step) {
                scope.spawn(move |_| block(start));
            }
        });
    }
}

/// One `gemm` on this thread: `dst (m, n), rows `dst_rs` apart = [dst +] lhs · rhs`.
///
/// # Safety
/// `dst` must address an m×n block with row stride `dst_rs`, and the views m×k and k×n matrices.
unsafe fn gemm_block<T: Real>(
    dst: DstPtr<T>,
    dst_rs: usize,
    (m, n, k): (usize, usize, usize),
    lhs: View<T>,
    rhs: View<T>,
    accumulate: bool,
) {
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.0,
            1,
            dst_rs as isize,
            accumulate,
            lhs.ptr,
            lhs.cs,
            lhs.rs,
            rhs.ptr,
            rhs.cs,
            rhs.rs,
            T::ONE,
            T::ONE,
            false,
            false,
            false,
            Parallelism::None,
        )
    }
}

/// `a (M, K) · b (K, N)` for 2-D tensors of any strides (transposes included): one counted
/// gemm, and its backward two more.
pub fn matmul(a: &Tensor, b: &Tensor) -> Result<Tensor> {
    a.apply_op2(b, Matmul)
}

struct Matmul;

fn matmul_fwd<T: Real + candle_core::WithDType>(
    (s1, l1): (&CpuStorage, &Layout),
    (s2, l2): (&CpuStorage, &Layout),
) -> Result<(Vec<T>, Shape)> {
    let (a, (m, k)) = View::<T>::of(s1, l1)?;
    let (b, (k2, n)) = View::<T>::of(s2, l2)?;
    if k != k2 {
        bail!("matmul: {:?} · {:?} do not fit", l1.shape(), l2.shape());
    }
    let mut out = vec![T::ZERO; m * n];
    gemm_into(&mut out, (m, n, k), a, b, false);
    Ok((out, Shape::from((m, n))))
}

impl CustomOp2 for Matmul {
    fn name(&self) -> &'static str {
        "counted-matmul"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        match s1 {
            CpuStorage::F32(_) => {
                let (v, shape) = matmul_fwd::<f32>((s1, l1), (s2, l2))?;
                Ok((CpuStorage::F32(v), shape))
            }
            CpuStorage::F64(_) => {
                let (v, shape) = matmul_fwd::<f64>((s1, l1), (s2, l2))?;
                Ok((CpuStorage::F64(v), shape))
            }
            _ => bail!("matmul supports f32 and f64 tensors only"),
        }
    }

    fn bwd(&self, a: &Tensor, b: &Tensor, _res: &Tensor, grad: &Tensor) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let da = if a.track_op() { Some(grad.apply_op2_no_bwd(&b.t()?, &Matmul)?) } else { None };
        let db = if b.track_op() { Some(a.t()?.apply_op2_no_bwd(grad, &Matmul)?) } else { None };
        Ok((da, db))
    }
}

struct Dense {
    act: Option<Activation>,
}

pub(crate) fn slice<'a, T: candle_core::WithDType>(s: &'a CpuStorage, l: &Layout, name: &str) -> Result<&'a [T]> {
    let Some((start, end)) = l.contiguous_offsets() else { bail!("dense: {name} must be contiguous") };
    Ok(&s.as_slice::<T>()?[start..end])
}

fn forward<T: Real + candle_core::WithDType>(
    act: Option<Activation>,
    (s1, l1): (&CpuStorage, &Layout),
    (s2, l2): (&CpuStorage, &Layout),
    (s3, l3): (&CpuStorage, &Layout),
) -> Result<(Vec<T>, Shape)> {
    let (b, inp) = l1.shape().dims2()?;
    let (out, w_in) = l2.shape().dims2()?;
    if w_in != inp || l3.shape().dims1()? != out {
        bail!("dense: x {:?}, W {:?}, b {:?} do not fit", l1.shape(), l2.shape(), l3.shape());
    }
    let (x, w, bias) = (slice::<T>(s1, l1, "x")?, slice::<T>(s2, l2, "W")?, slice::<T>(s3, l3, "b")?);
    let mut y: Vec<T> = Vec::with_capacity(b * out);
    for _ in 0..b {
        y.extend_from_slice(bias);
    }
    // y (B, out) += x (B, in) · Wᵀ, Wᵀ's (k, j) being W[j·in + k].
    let x_view = View { ptr: x.as_ptr(), rs: inp as isize, cs: 1 };
    let w_t = View { ptr: w.as_ptr(), rs: 1, cs: inp as isize };
    gemm_into(&mut y, (b, out, inp), x_view, w_t, true);
    if let Some(act) = act {
        elementwise(Pass::Activate(act), &mut y, &[]);
    }
    Ok((y, Shape::from((b, out))))
}

impl CustomOp3 for Dense {
    fn name(&self) -> &'static str {
        "dense"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        match s1 {
            CpuStorage::F32(_) => {
                let (y, shape) = forward::<f32>(self.act, (s1, l1), (s2, l2), (s3, l3))?;
                Ok((CpuStorage::F32(y), shape))
            }
            CpuStorage::F64(_) => {
                let (y, shape) = forward::<f64>(self.act, (s1, l1), (s2, l2), (s3, l3))?;
                Ok((CpuStorage::F64(y), shape))
            }
            _ => bail!("dense supports f32 and f64 tensors only"),
        }
    }

    fn bwd(
        &self,
        x: &Tensor,
        weight: &Tensor,
        bias: &Tensor,
        y: &Tensor,
        grad_y: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let dz = match self.act {
            None => grad_y.clone(),
            Some(act) => grad_y.contiguous()?.apply_op2_no_bwd(y, &ActGrad { act })?,
        };
        // The input's gradient only where something upstream needs it (not for observations).
        let dx = if x.track_op() { Some(dz.apply_op2_no_bwd(weight, &Matmul)?) } else { None };
        let dw = if weight.track_op() { Some(dz.t()?.apply_op2_no_bwd(x, &Matmul)?) } else { None };
        let db = if bias.track_op() { Some(dz.contiguous()?.apply_op1_no_bwd(&ColumnSum)?) } else { None };
        Ok((dx, dw, db))
    }
}

/// The sum over rows of a (B, out) matrix, row after row (candle's strided `sum(0)` was 7 % of
/// velocity training): the bias gradient.
struct ColumnSum;

fn column_sum<T: Real + candle_core::WithDType>(s: &CpuStorage, l: &Layout) -> Result<(Vec<T>, Shape)> {
    let (_, cols) = l.shape().dims2()?;
    let mut acc = vec![T::ZERO; cols];
    for row in slice::<T>(s, l, "∂z")?.chunks_exact(cols.max(1)) {
        acc.iter_mut().zip(row).for_each(|(a, v)| *a += *v);
    }
    Ok((acc, Shape::from(cols)))
}

impl candle_core::CustomOp1 for ColumnSum {
    fn name(&self) -> &'static str {
        "column-sum"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        match s {
            CpuStorage::F32(_) => column_sum::<f32>(s, l).map(|(v, sh)| (CpuStorage::F32(v), sh)),
            CpuStorage::F64(_) => column_sum::<f64>(s, l).map(|(v, sh)| (CpuStorage::F64(v), sh)),
            _ => bail!("dense supports f32 and f64 tensors only"),
        }
    }
}

/// `∂y · φ'(z)`, φ' from the layer's output y.
struct ActGrad {
    act: Activation,
}

fn act_grad<T: Real + candle_core::WithDType>(
    act: Activation,
    (s1, l1): (&CpuStorage, &Layout),
    (s2, l2): (&CpuStorage, &Layout),
) -> Result<Vec<T>> {
    let (g, y) = (slice::<T>(s1, l1, "∂y")?, slice::<T>(s2, l2, "y")?);
    let mut out = g.to_vec();
    elementwise(Pass::ScaleByDerivative(act), &mut out, y);
    Ok(out)
}

impl CustomOp2 for ActGrad {
    fn name(&self) -> &'static str {
        "dense-act-grad"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let data = match s1 {
            CpuStorage::F32(_) => CpuStorage::F32(act_grad::<f32>(self.act, (s1, l1), (s2, l2))?),
            CpuStorage::F64(_) => CpuStorage::F64(act_grad::<f64>(self.act, (s1, l1), (s2, l2))?),
            _ => bail!("dense supports f32 and f64 tensors only"),
        };
        Ok((data, l1.shape().clone()))
    }
}

/// The f32 rate of this module's matrix kernel on one `(m, k) · (k, n)` product, in GFLOP/s:
/// the best of `reps` runs, on `threads` threads of a pool of its own (1: no pool). The
/// machine's peak that `workbench perf --update-cost` sets the learner against.
pub fn peak_gflops((m, n, k): (usize, usize, usize), threads: usize, reps: usize) -> f64 {
    let a: Vec<f32> = (0..m * k).map(|i| ((i % 97) as f32 - 48.0) / 97.0).collect();
    let b: Vec<f32> = (0..k * n).map(|i| ((i % 89) as f32 - 44.0) / 89.0).collect();
    let mut c = vec![0f32; m * n];
    let par = if threads > 1 { Parallelism::Rayon(threads) } else { Parallelism::None };
    let run = |c: &mut [f32]| {
        let t0 = std::time::Instant::now();
        // SAFETY: a, b, c are row-major buffers of the stated sizes.
        unsafe {
            gemm::gemm(
                m,
                n,
                k,
                c.as_mut_ptr(),
                1,
                n as isize,
                false,
                a.as_ptr(),
                1,
                k as isize,
                b.as_ptr(),
                1,
                n as isize,
                1.0,
                1.0,
                false,
                false,
                false,
                par,
            )
        }
        2.0 * (m * n * k) as f64 / t0.elapsed().as_secs_f64() / 1e9
    };
    let best = |c: &mut [f32]| (0..reps.max(1) + 1).map(|_| run(c)).skip(1).fold(0.0, f64::max);
    if threads > 1 {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
        pool.install(|| best(&mut c))
    } else {
        best(&mut c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device, Var};
    use rand::SeedableRng;

    fn random(shape: (usize, usize), scale: f64, rng: &mut crate::Rng, dtype: DType) -> Tensor {
        let v: Vec<f64> =
            crate::init::standard_normal(shape.0 * shape.1, rng).into_iter().map(|z| z as f64 * scale).collect();
        Tensor::from_vec(v, shape, &Device::Cpu).unwrap().to_dtype(dtype).unwrap()
    }

    fn flat(t: &Tensor) -> Vec<f64> {
        t.to_dtype(DType::F64).unwrap().flatten_all().unwrap().to_vec1().unwrap()
    }

    /// candle's own ops: the layer as the workbench computed it before this module.
    fn reference(x: &Tensor, w: &Tensor, b: &Tensor, act: Option<Activation>) -> Tensor {
        let z = x.matmul(&w.t().unwrap()).unwrap().broadcast_add(b).unwrap();
        act.map_or(z.clone(), |a| a.forward(&z).unwrap())
    }

    /// Value and gradients (x, W, b) of Σ sin(layer) with `layer`; sin makes every output's
    /// weight in the loss different.
    fn value_and_grads(
        layer: impl Fn(&Tensor, &Tensor, &Tensor) -> Tensor,
        (x, w, b): (&Tensor, &Tensor, &Tensor),
    ) -> (Vec<f64>, [Vec<f64>; 3]) {
        let vars = [x, w, b].map(|t| Var::from_tensor(t).unwrap());
        let y = layer(vars[0].as_tensor(), vars[1].as_tensor(), vars[2].as_tensor());
        let grads = y.sin().unwrap().sum_all().unwrap().backward().unwrap();
        (flat(&y), vars.map(|v| flat(grads.get(&v).unwrap())))
    }

    fn max_rel_gap(a: &[f64], b: &[f64]) -> f64 {
        let scale = b.iter().fold(1e-3f64, |m, v| m.max(v.abs()));
        a.iter().zip(b).map(|(x, y)| (x - y).abs() / scale).fold(0.0, f64::max)
    }

    const ACTS: [Option<Activation>; 4] = [None, Some(Activation::Tanh), Some(Activation::Elu), Some(Activation::Relu)];

    #[test]
    fn value_and_gradients_match_candle_autodiff() {
        let mut rng = crate::Rng::seed_from_u64(3);
        for (dtype, tol) in [(DType::F64, 1e-12), (DType::F32, 1e-5)] {
            for act in ACTS {
                let (x, w, b) = (
                    random((9, 7), 1.0, &mut rng, dtype),
                    random((5, 7), 0.5, &mut rng, dtype),
                    random((1, 5), 0.3, &mut rng, dtype),
                );
                let b = b.flatten_all().unwrap();
                let fused = value_and_grads(|x, w, b| dense(x, w, b, act).unwrap(), (&x, &w, &b));
                let candle = value_and_grads(|x, w, b| reference(x, w, b, act), (&x, &w, &b));
                assert!(max_rel_gap(&fused.0, &candle.0) < tol, "{act:?} {dtype:?}: values");
                for (i, name) in ["x", "W", "b"].iter().enumerate() {
                    let gap = max_rel_gap(&fused.1[i], &candle.1[i]);
                    assert!(gap < tol, "{act:?} {dtype:?}: ∂{name} differs by {gap}");
                }
            }
        }
    }

    #[test]
    fn gradients_match_finite_differences_in_f64() {
        let mut rng = crate::Rng::seed_from_u64(4);
        let (x, w) = (random((4, 3), 1.0, &mut rng, DType::F64), random((2, 3), 0.7, &mut rng, DType::F64));
        let b = random((1, 2), 0.3, &mut rng, DType::F64).flatten_all().unwrap();
        for act in [Some(Activation::Tanh), Some(Activation::Elu)] {
            let loss = |w: &Tensor| flat(&dense(&x, w, &b, act).unwrap().sin().unwrap().sum_all().unwrap())[0];
            let (_, [_, dw, _]) = value_and_grads(|x, w, b| dense(x, w, b, act).unwrap(), (&x, &w, &b));
            let w0 = flat(&w);
            for i in 0..w0.len() {
                let at = |h: f64| {
                    let mut v = w0.clone();
                    v[i] += h;
                    loss(&Tensor::from_vec(v, (2, 3), &Device::Cpu).unwrap())
                };
                let fd = (at(1e-6) - at(-1e-6)) / 2e-6;
                assert!((dw[i] - fd).abs() < 1e-7, "{act:?} ∂W[{i}] = {} vs {fd}", dw[i]);
            }
        }
    }

    #[test]
    fn matmul_takes_any_strides_and_differentiates_like_candle() {
        let mut rng = crate::Rng::seed_from_u64(5);
        let a = random((6, 4), 1.0, &mut rng, DType::F64);
        let bt = random((3, 4), 1.0, &mut rng, DType::F64); // b = btᵀ, a strided view
        let via = |f: &dyn Fn(&Tensor, &Tensor) -> Tensor| {
            let (va, vb) = (Var::from_tensor(&a).unwrap(), Var::from_tensor(&bt).unwrap());
            let y = f(va.as_tensor(), &vb.as_tensor().t().unwrap());
            let g = y.sin().unwrap().sum_all().unwrap().backward().unwrap();
            (flat(&y), flat(g.get(&va).unwrap()), flat(g.get(&vb).unwrap()))
        };
        let ours = via(&|a, b| matmul(a, b).unwrap());
        let candle = via(&|a, b| a.matmul(b).unwrap());
        assert!(max_rel_gap(&ours.0, &candle.0) < 1e-12);
        assert!(max_rel_gap(&ours.1, &candle.1) < 1e-12 && max_rel_gap(&ours.2, &candle.2) < 1e-12);
    }

    #[test]
    fn exp_stays_within_two_ulp_of_libm() {
        let mut worst = 0f64;
        for i in -873_365..=880_000 {
            let x = i as f32 * 1e-4;
            let (ours, libm) = (exp_f32(x) as f64, (x as f64).exp());
            worst = worst.max((ours - libm).abs() / libm);
        }
        assert!(worst < 2.5e-7, "worst relative error {worst}");
        assert_eq!(exp_f32(0.0), 1.0);
        assert!(exp_f32(-200.0) > 0.0 && exp_f32(-200.0) < 1e-37, "clamped below, not 0 or NaN");
    }

    #[test]
    fn flops_are_counted_per_product() {
        let mut rng = crate::Rng::seed_from_u64(6);
        let x = random((8, 5), 1.0, &mut rng, DType::F32);
        let w = Var::from_tensor(&random((3, 5), 1.0, &mut rng, DType::F32)).unwrap();
        let b = Var::from_tensor(&Tensor::zeros(3, DType::F32, &Device::Cpu).unwrap()).unwrap();
        let before = matmul_flops();
        let y = dense(&x, w.as_tensor(), b.as_tensor(), Some(Activation::Elu)).unwrap();
        assert_eq!(matmul_flops() - before, 2 * 8 * 3 * 5, "forward");
        y.sum_all().unwrap().backward().unwrap();
        // The observations need no gradient: only ∂W is a product.
        assert_eq!(matmul_flops() - before, 2 * (2 * 8 * 3 * 5), "forward and ∂W");
    }
}
