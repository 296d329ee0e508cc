//! 2-D convolution as a candle custom op: im2col + GEMM forward, and both backward passes
//! (input gradient by `col2im(Wᵀ·∂y)`, weight gradient by `∂y·colᵀ`).
//!
//! For one image and group `g`, with `col = im2col(x)` of shape `(C_g·kh·kw, Ho·Wo)`:
//!
//! * forward `y_g = W_g · col_g`,
//! * `∂L/∂W_g = Σ_n ∂y_{n,g} · col_{n,g}ᵀ`,
//! * `∂L/∂x_n = col2im(W_gᵀ · ∂y_{n,g})`.
//!
//! Any stride, zero padding, group count and odd spatial size is supported (dilation 1).
//! The column matrices computed by the forward pass are kept with the op and reused by the
//! weight gradient. The whole batch is one column matrix `(C_g·kh·kw, N·Ho·Wo)`, so each pass
//! is one large GEMM per group (parallel inside the GEMM, which splits only output blocks, so
//! results do not depend on scheduling). Depthwise layers (`groups = C = O`) take the
//! direct kernels of [`depthwise`](super::depthwise) instead.

use super::depthwise;
use super::kernels::{ConvGeom, MatRef, col2im, gemm, im2col};
use super::util::{dispatch_float, slice};
use candle_core::{CpuStorage, CustomOp1, CustomOp2, CustomOp3, Layout, Shape, Tensor, WithDType};
use rayon::prelude::*;
use std::sync::Mutex;

/// Stride, padding and groups of a convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Conv2dParams {
    /// Stride `(sh, sw)`.
    pub stride: (usize, usize),
    /// Zero padding `(ph, pw)` on each side.
    pub padding: (usize, usize),
    /// Number of channel groups (`C` and `O` must be multiples of it).
    pub groups: usize,
}

impl Default for Conv2dParams {
    fn default() -> Self {
        Self {
            stride: (1, 1),
            padding: (0, 0),
            groups: 1,
        }
    }
}

/// Columns saved by the forward pass for the weight gradient.
enum Cols {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

struct Conv2dOp {
    p: Conv2dParams,
    cols: Mutex<Option<Cols>>,
    /// Whether a backward pass may follow (keep the columns); `false` under
    /// [`no_grad`](super::no_grad), which also switches to the cache-friendly chunked forward.
    train: bool,
}

impl Conv2dOp {
    fn new(p: Conv2dParams, train: bool) -> Self {
        Self {
            p,
            cols: Mutex::new(None),
            train,
        }
    }

    fn run<T: ColsCache>(&self, d: &Dims, x: &[T], w: &[T], b: Option<&[T]>) -> Vec<T> {
        if d.depthwise() {
            depthwise::forward(&d.g, d.n, x, w, b)
        } else if self.train {
            let (y, cols) = forward(d, x, w, b);
            *self.cols.lock().expect("conv cache poisoned") = Some(T::wrap_cols(cols));
            y
        } else {
            forward_chunked(d, x, w, b)
        }
    }
}

/// Inference forward: the batch in chunks whose column matrix stays cache-sized
/// (~256 Ki elements), chunks in parallel; nothing is kept for a backward pass.
fn forward_chunked<T: WithDType>(d: &Dims, x: &[T], w: &[T], bias: Option<&[T]>) -> Vec<T> {
    const TARGET: usize = 1 << 18;
    let (in_len, out_len) = (d.g.c * d.g.h * d.g.w, d.o * d.hw());
    let threads = super::kernels::num_threads();
    let per = (TARGET / d.col_len().max(1))
        .max(1)
        .min(d.n.div_ceil(threads).max(1));
    if per >= d.n || in_len == 0 || out_len == 0 {
        return forward(d, x, w, bias).0;
    }
    let mut y = vec![T::from_f64(0.0); d.n * out_len];
    y.par_chunks_mut(per * out_len)
        .zip(x.par_chunks(per * in_len))
        .for_each(|(yc, xc)| {
            let dc = Dims {
                n: xc.len() / in_len,
                ..*d
            };
            yc.copy_from_slice(&forward(&dc, xc, w, bias).0);
        });
    y
}

/// Problem sizes derived from the two operand shapes.
#[derive(Clone, Copy)]
pub(super) struct Dims {
    pub(super) n: usize,
    pub(super) o: usize,
    pub(super) groups: usize,
    pub(super) g: ConvGeom,
}

impl Dims {
    pub(super) fn new(xs: &[usize], ws: &[usize], p: &Conv2dParams) -> candle_core::Result<Self> {
        let (&[n, c, h, w], &[o, cg, kh, kw]) = (xs, ws) else {
            candle_core::bail!(
                "conv2d: input must be (N,C,H,W) and weight (O,C/g,kh,kw), got {xs:?} and {ws:?}"
            )
        };
        let groups = p.groups;
        if groups == 0 || c % groups != 0 || o % groups != 0 || cg * groups != c {
            candle_core::bail!(
                "conv2d: groups {groups} incompatible with input channels {c}, weight {ws:?}"
            );
        }
        let g = ConvGeom::new(c, h, w, kh, kw, p.stride.0, p.stride.1, p.padding.0, p.padding.1)
            .ok_or_else(|| {
                candle_core::Error::Msg(format!(
                    "conv2d: kernel {kh}x{kw} with stride {:?} and padding {:?} does not fit input {h}x{w}",
                    p.stride, p.padding
                ))
            })?;
        Ok(Self { n, o, groups, g })
    }
    /// One input and one output channel per group: the direct depthwise kernels apply.
    pub(super) fn depthwise(&self) -> bool {
        self.groups == self.g.c && self.o == self.g.c && self.groups > 1
    }
    fn ckk_g(&self) -> usize {
        self.g.col_rows() / self.groups
    }
    fn og(&self) -> usize {
        self.o / self.groups
    }
    pub(super) fn hw(&self) -> usize {
        self.g.col_cols()
    }
    pub(super) fn col_len(&self) -> usize {
        self.g.col_rows() * self.hw()
    }
    fn out_shape(&self) -> Shape {
        (self.n, self.o, self.g.ho, self.g.wo).into()
    }
}

/// `(N, O, HW)` ↔ `(O, N·HW)` layout change (`to_batched = true` goes right).
pub(super) fn relayout<T: WithDType>(
    src: &[T],
    n: usize,
    o: usize,
    hw: usize,
    to_batched: bool,
) -> Vec<T> {
    relayout_bias(src, n, o, hw, to_batched, None)
}

/// [`relayout`], adding `bias[o]` to every element of channel `o` on the way.
fn relayout_bias<T: WithDType>(
    src: &[T],
    n: usize,
    o: usize,
    hw: usize,
    to_batched: bool,
    bias: Option<&[T]>,
) -> Vec<T> {
    let mut dst = vec![T::from_f64(0.0); n * o * hw];
    if dst.is_empty() {
        return dst;
    }
    if to_batched {
        dst.par_chunks_mut(n * hw)
            .enumerate()
            .for_each(|(oc, row)| {
                for b in 0..n {
                    row[b * hw..(b + 1) * hw]
                        .copy_from_slice(&src[(b * o + oc) * hw..(b * o + oc + 1) * hw]);
                }
            });
    } else {
        dst.par_chunks_mut(o * hw).enumerate().for_each(|(b, img)| {
            for oc in 0..o {
                let (d, sr) = (
                    &mut img[oc * hw..(oc + 1) * hw],
                    &src[oc * n * hw + b * hw..oc * n * hw + (b + 1) * hw],
                );
                match bias {
                    Some(bs) => d.iter_mut().zip(sr).for_each(|(v, &u)| *v = u + bs[oc]),
                    None => d.copy_from_slice(sr),
                }
            }
        });
    }
    dst
}

/// Forward: `cols = im2col(x)` `(C·k², N·HW)`, `Y = W_g · cols_g` per group `(O, N·HW)`,
/// then back to `(N, O, Ho, Wo)`. One large GEMM per group (parallel inside).
pub(super) fn forward<T: WithDType>(
    d: &Dims,
    x: &[T],
    w: &[T],
    bias: Option<&[T]>,
) -> (Vec<T>, Vec<T>) {
    let zero = T::from_f64(0.0);
    let (og, ck, hw) = (d.og(), d.ckk_g(), d.hw());
    let ld = d.n * hw;
    let mut cols = vec![zero; d.n * d.col_len()];
    im2col(x, d.n, &d.g, &mut cols);
    let mut yt = vec![zero; d.o * ld];
    if ld > 0 {
        for gi in 0..d.groups {
            let wg = MatRef::dense(&w[gi * og * ck..(gi + 1) * og * ck], og, ck);
            let cg = MatRef::dense(&cols[gi * ck * ld..(gi + 1) * ck * ld], ck, ld);
            gemm(
                &mut yt[gi * og * ld..(gi + 1) * og * ld],
                ld,
                wg,
                cg,
                false,
                true,
            );
        }
    }
    (relayout_bias(&yt, d.n, d.o, hw, false, bias), cols)
}

/// `∂W_g = ∂Y_g · cols_gᵀ` with `∂Y` in `(O, N·HW)` layout (one GEMM, K = N·HW).
pub(super) fn weight_grad<T: WithDType>(d: &Dims, gyt: &[T], cols: &[T]) -> Vec<T> {
    let (og, ck) = (d.og(), d.ckk_g());
    let ld = d.n * d.hw();
    let mut dw = vec![T::from_f64(0.0); d.o * ck];
    for gi in 0..d.groups {
        let gyg = MatRef::dense(&gyt[gi * og * ld..(gi + 1) * og * ld], og, ld);
        let cg = MatRef::dense(&cols[gi * ck * ld..(gi + 1) * ck * ld], ck, ld);
        gemm(
            &mut dw[gi * og * ck..(gi + 1) * og * ck],
            ck,
            gyg,
            cg.t(),
            false,
            true,
        );
    }
    dw
}

/// `∂x = col2im(W_gᵀ · ∂Y_g)`.
pub(super) fn input_grad<T: WithDType>(d: &Dims, gyt: &[T], w: &[T]) -> Vec<T> {
    let zero = T::from_f64(0.0);
    let (og, ck) = (d.og(), d.ckk_g());
    let ld = d.n * d.hw();
    let mut dcols = vec![zero; d.n * d.col_len()];
    if ld > 0 {
        for gi in 0..d.groups {
            let wg = MatRef::dense(&w[gi * og * ck..(gi + 1) * og * ck], og, ck);
            let gyg = MatRef::dense(&gyt[gi * og * ld..(gi + 1) * og * ld], og, ld);
            gemm(
                &mut dcols[gi * ck * ld..(gi + 1) * ck * ld],
                ld,
                wg.t(),
                gyg,
                false,
                true,
            );
        }
    }
    let mut dx = vec![zero; d.n * d.g.c * d.g.h * d.g.w];
    col2im(&dcols, d.n, &d.g, &mut dx);
    dx
}

impl CustomOp2 for Conv2dOp {
    fn name(&self) -> &'static str {
        "actinf-conv2d"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let d = Dims::new(l1.dims(), l2.dims(), &self.p)?;
        dispatch_float!(s1, "conv2d", |T| {
            let x = slice::<T>(s1, l1, "conv2d")?;
            let w = slice::<T>(s2, l2, "conv2d")?;
            let y = self.run(&d, x, w, None);
            Ok((T::to_cpu_storage_owned(y), d.out_shape()))
        })
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let grad = grad.contiguous()?;
        let dx = if x.track_op() {
            Some(grad.apply_op2_no_bwd(
                w,
                &InputGrad {
                    p: self.p,
                    x_dims: x.dims().to_vec(),
                },
            )?)
        } else {
            None
        };
        let dw = if w.track_op() {
            Some(grad.apply_op2_no_bwd(
                x,
                &WeightGrad {
                    op: self,
                    w_dims: w.dims().to_vec(),
                },
            )?)
        } else {
            None
        };
        Ok((dx, dw))
    }
}

/// Convolution plus per-channel bias `y = W ⋆ x + b`, the bias fused into the output
/// relayout (forward) and its gradient `∂b_o = Σ_{n,p} ∂y_{n,o,p}` a single pass.
struct Conv2dBiasOp(Conv2dOp);

impl CustomOp3 for Conv2dBiasOp {
    fn name(&self) -> &'static str {
        "actinf-conv2d-bias"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let d = Dims::new(l1.dims(), l2.dims(), &self.0.p)?;
        if l3.dims() != [d.o] {
            candle_core::bail!("conv2d: bias must be ({}), got {:?}", d.o, l3.dims());
        }
        dispatch_float!(s1, "conv2d", |T| {
            let x = slice::<T>(s1, l1, "conv2d")?;
            let w = slice::<T>(s2, l2, "conv2d")?;
            let b = slice::<T>(s3, l3, "conv2d")?;
            let y = self.0.run(&d, x, w, Some(b));
            Ok((T::to_cpu_storage_owned(y), d.out_shape()))
        })
    }
    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        b: &Tensor,
        res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (dx, dw) = self.0.bwd(x, w, res, grad)?;
        let db = if b.track_op() {
            Some(grad.contiguous()?.apply_op1_no_bwd(&BiasGrad)?)
        } else {
            None
        };
        Ok((dx, dw, db))
    }
}

/// `∂y (N, O, H, W) ↦ Σ_{n,h,w} ∂y` `(O)`.
struct BiasGrad;

impl CustomOp1 for BiasGrad {
    fn name(&self) -> &'static str {
        "actinf-conv2d-bias-grad"
    }
    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let &[n, o, h, w] = l.dims() else {
            candle_core::bail!("conv2d bias grad: expected 4-D, got {:?}", l.dims())
        };
        dispatch_float!(s, "conv2d-bias-grad", |T| {
            let g = slice::<T>(s, l, "conv2d-bias-grad")?;
            let hw = h * w;
            let mut db = vec![T::from_f64(0.0); o];
            for b in 0..n {
                for (oc, acc) in db.iter_mut().enumerate() {
                    let row = &g[(b * o + oc) * hw..(b * o + oc + 1) * hw];
                    let mut sacc = T::from_f64(0.0);
                    for &v in row {
                        sacc += v;
                    }
                    *acc += sacc;
                }
            }
            Ok((T::to_cpu_storage_owned(db), Shape::from(o)))
        })
    }
}

/// Conversion between the typed column buffer and its cache slot.
trait ColsCache: WithDType {
    fn wrap_cols(v: Vec<Self>) -> Cols;
    fn unwrap_cols(c: &Cols) -> Option<&[Self]>;
}
impl ColsCache for f32 {
    fn wrap_cols(v: Vec<Self>) -> Cols {
        Cols::F32(v)
    }
    fn unwrap_cols(c: &Cols) -> Option<&[Self]> {
        match c {
            Cols::F32(v) => Some(v),
            Cols::F64(_) => None,
        }
    }
}
impl ColsCache for f64 {
    fn wrap_cols(v: Vec<Self>) -> Cols {
        Cols::F64(v)
    }
    fn unwrap_cols(c: &Cols) -> Option<&[Self]> {
        match c {
            Cols::F64(v) => Some(v),
            Cols::F32(_) => None,
        }
    }
}

/// `(∂y, W) ↦ ∂x`.
struct InputGrad {
    p: Conv2dParams,
    x_dims: Vec<usize>,
}

impl CustomOp2 for InputGrad {
    fn name(&self) -> &'static str {
        "actinf-conv2d-input-grad"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let d = Dims::new(&self.x_dims, l2.dims(), &self.p)?;
        dispatch_float!(s1, "conv2d-input-grad", |T| {
            let gy = slice::<T>(s1, l1, "conv2d-input-grad")?;
            let w = slice::<T>(s2, l2, "conv2d-input-grad")?;
            let dx = if d.depthwise() {
                depthwise::input_grad(&d.g, d.n, gy, w)
            } else {
                input_grad(&d, &relayout(gy, d.n, d.o, d.hw(), true), w)
            };
            Ok((
                T::to_cpu_storage_owned(dx),
                Shape::from(self.x_dims.clone()),
            ))
        })
    }
}

/// `(∂y, x) ↦ ∂W`, reusing the forward columns when available.
struct WeightGrad<'a> {
    op: &'a Conv2dOp,
    w_dims: Vec<usize>,
}

impl CustomOp2 for WeightGrad<'_> {
    fn name(&self) -> &'static str {
        "actinf-conv2d-weight-grad"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let d = Dims::new(l2.dims(), &self.w_dims, &self.op.p)?;
        dispatch_float!(s1, "conv2d-weight-grad", |T| {
            let gy = slice::<T>(s1, l1, "conv2d-weight-grad")?;
            if d.depthwise() {
                let x = slice::<T>(s2, l2, "conv2d-weight-grad")?;
                return Ok((
                    T::to_cpu_storage_owned(depthwise::weight_grad(&d.g, d.n, gy, x)),
                    Shape::from(self.w_dims.clone()),
                ));
            }
            let guard = self.op.cols.lock().expect("conv cache poisoned");
            let cached = guard
                .as_ref()
                .and_then(T::unwrap_cols)
                .filter(|c| c.len() == d.n * d.col_len());
            let gyt = relayout(gy, d.n, d.o, d.hw(), true);
            let dw = match cached {
                Some(cols) => weight_grad(&d, &gyt, cols),
                None => {
                    let x = slice::<T>(s2, l2, "conv2d-weight-grad")?;
                    let mut cols = vec![T::from_f64(0.0); d.n * d.col_len()];
                    im2col(x, d.n, &d.g, &mut cols);
                    weight_grad(&d, &gyt, &cols)
                }
            };
            Ok((
                T::to_cpu_storage_owned(dw),
                Shape::from(self.w_dims.clone()),
            ))
        })
    }
}

/// 2-D convolution of `x` `(N, C, H, W)` with `w` `(O, C/groups, kh, kw)`, no bias, as a
/// differentiable candle op (f32 or f64, CPU).
///
/// Output `(N, O, Ho, Wo)` with `Ho = ⌊(H + 2·ph − kh)/sh⌋ + 1` (likewise `Wo`), the
/// cross-correlation convention of PyTorch and candle.
///
/// # Errors
/// Shape or group mismatches, kernels that do not fit, non-CPU devices, other dtypes.
///
/// # Example
/// ```
/// use actinf::generative::neural::ops::{conv2d, Conv2dParams};
/// use candle_core::{Device, Tensor};
/// let x = Tensor::ones((1, 1, 4, 4), candle_core::DType::F32, &Device::Cpu)?;
/// let w = Tensor::ones((1, 1, 3, 3), candle_core::DType::F32, &Device::Cpu)?;
/// let p = Conv2dParams { stride: (1, 1), padding: (1, 1), groups: 1 };
/// let y = conv2d(&x, &w, p)?;
/// assert_eq!(y.dims(), &[1, 1, 4, 4]);
/// assert_eq!(y.get(0)?.get(0)?.get(0)?.get(0)?.to_scalar::<f32>()?, 4.0);
/// # Ok::<(), candle_core::Error>(())
/// ```
pub fn conv2d(x: &Tensor, w: &Tensor, p: Conv2dParams) -> candle_core::Result<Tensor> {
    let x = x.contiguous()?;
    let w = w.contiguous()?;
    if super::grad_enabled() {
        x.apply_op2(&w, Conv2dOp::new(p, true))
    } else {
        x.apply_op2_no_bwd(&w, &Conv2dOp::new(p, false))
    }
}

/// [`conv2d`] plus a per-channel bias `b` `(O)`: `y[n, o] = (W ⋆ x)[n, o] + b[o]`, with the
/// bias fused into the op (one pass less forward and backward than a broadcast add).
///
/// # Errors
/// As [`conv2d`], and a bias whose length is not `O`.
pub fn conv2d_bias(
    x: &Tensor,
    w: &Tensor,
    b: &Tensor,
    p: Conv2dParams,
) -> candle_core::Result<Tensor> {
    let x = x.contiguous()?;
    let w = w.contiguous()?;
    let b = b.contiguous()?;
    if super::grad_enabled() {
        x.apply_op3(&w, &b, Conv2dBiasOp(Conv2dOp::new(p, true)))
    } else {
        x.apply_op3_no_bwd(&w, &b, &Conv2dBiasOp(Conv2dOp::new(p, false)))
    }
}
