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
//! weight gradient. Batches are split over images (one sequential GEMM per image per thread);
//! a batch of one uses the GEMM's own parallelism. Reductions over images use a fixed
//! partition, so results depend only on the thread count.

use super::kernels::{ConvGeom, MatRef, col2im, gemm, im2col, num_threads};
use super::util::{dispatch_float, slice, split_ranges};
use candle_core::{CpuStorage, CustomOp2, Layout, Shape, Tensor, WithDType};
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
}

/// Problem sizes derived from the two operand shapes.
#[derive(Clone, Copy)]
struct Dims {
    n: usize,
    o: usize,
    groups: usize,
    g: ConvGeom,
}

impl Dims {
    fn new(xs: &[usize], ws: &[usize], p: &Conv2dParams) -> candle_core::Result<Self> {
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
    fn ckk_g(&self) -> usize {
        self.g.col_rows() / self.groups
    }
    fn og(&self) -> usize {
        self.o / self.groups
    }
    fn hw(&self) -> usize {
        self.g.col_cols()
    }
    fn col_len(&self) -> usize {
        self.g.col_rows() * self.hw()
    }
    fn out_shape(&self) -> Shape {
        (self.n, self.o, self.g.ho, self.g.wo).into()
    }
}

/// `y_n = W · im2col(x_n)` for every group, writing `col_n` as a by-product.
fn forward_one<T: WithDType>(d: &Dims, x: &[T], w: &[T], y: &mut [T], col: &mut [T], par: bool) {
    im2col(x, &d.g, col);
    let (og, ck, hw) = (d.og(), d.ckk_g(), d.hw());
    for gi in 0..d.groups {
        let wg = MatRef::dense(&w[gi * og * ck..(gi + 1) * og * ck], og, ck);
        let cg = MatRef::dense(&col[gi * ck * hw..(gi + 1) * ck * hw], ck, hw);
        gemm(
            &mut y[gi * og * hw..(gi + 1) * og * hw],
            hw,
            wg,
            cg,
            false,
            par,
        );
    }
}

fn forward<T: WithDType>(d: &Dims, x: &[T], w: &[T]) -> (Vec<T>, Vec<T>) {
    let zero = T::from_f64(0.0);
    let (in_len, out_len, col_len) = (d.g.c * d.g.h * d.g.w, d.o * d.hw(), d.col_len());
    let mut y = vec![zero; d.n * out_len];
    let mut cols = vec![zero; d.n * col_len];
    if d.n == 0 || out_len == 0 {
        return (y, cols);
    }
    if d.n >= 2 && num_threads() > 1 {
        y.par_chunks_mut(out_len)
            .zip(cols.par_chunks_mut(col_len.max(1)))
            .enumerate()
            .for_each(|(i, (yi, ci))| {
                forward_one(d, &x[i * in_len..(i + 1) * in_len], w, yi, ci, false)
            });
    } else {
        for i in 0..d.n {
            let (yi, ci) = (
                &mut y[i * out_len..(i + 1) * out_len],
                &mut cols[i * col_len..(i + 1) * col_len],
            );
            forward_one(d, &x[i * in_len..(i + 1) * in_len], w, yi, ci, true);
        }
    }
    (y, cols)
}

/// `∂W = Σ_n ∂y_n · col_nᵀ`, accumulated over a fixed partition of the batch.
fn weight_grad<T: WithDType>(d: &Dims, gy: &[T], cols: &[T]) -> Vec<T> {
    let (og, ck, hw) = (d.og(), d.ckk_g(), d.hw());
    let wlen = d.o * ck;
    let out_len = d.o * hw;
    let col_len = d.col_len();
    let threads = num_threads();
    let parts = if d.n >= 2 && threads > 1 {
        split_ranges(d.n, threads)
    } else {
        vec![0..d.n]
    };
    let par_gemm = parts.len() == 1;
    let partial = |r: std::ops::Range<usize>| {
        let mut dw = vec![T::from_f64(0.0); wlen];
        for (k, i) in r.enumerate() {
            for gi in 0..d.groups {
                let gyg = MatRef::dense(
                    &gy[i * out_len + gi * og * hw..i * out_len + (gi + 1) * og * hw],
                    og,
                    hw,
                );
                let cg = MatRef::dense(
                    &cols[i * col_len + gi * ck * hw..i * col_len + (gi + 1) * ck * hw],
                    ck,
                    hw,
                );
                gemm(
                    &mut dw[gi * og * ck..(gi + 1) * og * ck],
                    ck,
                    gyg,
                    cg.t(),
                    k > 0,
                    par_gemm,
                );
            }
        }
        dw
    };
    let mut parts: Vec<Vec<T>> = if par_gemm {
        parts.into_iter().map(partial).collect()
    } else {
        parts.into_par_iter().map(partial).collect()
    };
    let mut dw = parts.remove(0);
    for p in parts {
        for (a, b) in dw.iter_mut().zip(p) {
            *a += b;
        }
    }
    dw
}

/// `∂x_n = col2im(Wᵀ · ∂y_n)`.
fn input_grad<T: WithDType>(d: &Dims, gy: &[T], w: &[T]) -> Vec<T> {
    let zero = T::from_f64(0.0);
    let (og, ck, hw) = (d.og(), d.ckk_g(), d.hw());
    let in_len = d.g.c * d.g.h * d.g.w;
    let out_len = d.o * hw;
    let mut dx = vec![zero; d.n * in_len];
    if in_len == 0 {
        return dx;
    }
    let one = |i: usize, dxi: &mut [T], dcol: &mut Vec<T>, par: bool| {
        for gi in 0..d.groups {
            let wg = MatRef::dense(&w[gi * og * ck..(gi + 1) * og * ck], og, ck);
            let gyg = MatRef::dense(
                &gy[i * out_len + gi * og * hw..i * out_len + (gi + 1) * og * hw],
                og,
                hw,
            );
            gemm(
                &mut dcol[gi * ck * hw..(gi + 1) * ck * hw],
                hw,
                wg.t(),
                gyg,
                false,
                par,
            );
        }
        col2im(dcol, &d.g, dxi);
    };
    if d.n >= 2 && num_threads() > 1 {
        dx.par_chunks_mut(in_len).enumerate().for_each_init(
            || vec![zero; d.col_len()],
            |dcol, (i, dxi)| one(i, dxi, dcol, false),
        );
    } else {
        let mut dcol = vec![zero; d.col_len()];
        for (i, dxi) in dx.chunks_mut(in_len).enumerate() {
            one(i, dxi, &mut dcol, true);
        }
    }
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
            let (y, cols) = forward(&d, x, w);
            *self.cols.lock().expect("conv cache poisoned") = Some(T::wrap_cols(cols));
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
            let dx = input_grad(&d, gy, w);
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
            let guard = self.op.cols.lock().expect("conv cache poisoned");
            let cached = guard
                .as_ref()
                .and_then(T::unwrap_cols)
                .filter(|c| c.len() == d.n * d.col_len());
            let dw = match cached {
                Some(cols) => weight_grad(&d, gy, cols),
                None => {
                    let x = slice::<T>(s2, l2, "conv2d-weight-grad")?;
                    let col_len = d.col_len();
                    let in_len = d.g.c * d.g.h * d.g.w;
                    let mut cols = vec![T::from_f64(0.0); d.n * col_len];
                    for i in 0..d.n {
                        im2col(
                            &x[i * in_len..(i + 1) * in_len],
                            &d.g,
                            &mut cols[i * col_len..(i + 1) * col_len],
                        );
                    }
                    weight_grad(&d, gy, &cols)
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
    x.apply_op2(
        &w,
        Conv2dOp {
            p,
            cols: Mutex::new(None),
        },
    )
}
