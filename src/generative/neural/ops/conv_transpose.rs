//! Transposed 2-D convolution (PyTorch's `conv_transpose2d`) as a candle custom op: the
//! adjoint of [`conv2d`](super::conv2d), built from the same kernels.
//!
//! Let `K` be the convolution with weight `w` `(C_in, C_out/g, kh, kw)` read as a conv2d weight
//! `(O = C_in, C = C_out/g·g, kh, kw)`, mapping `(N, C_out, Ho, Wo)` to `(N, C_in, H, W)`. Then
//! the transposed convolution is `y = Kᵀ x`, so for one group, with `col = im2col(·)` as in
//! [`conv2d`](super::conv2d):
//!
//! * forward `y = col2im(W_gᵀ · x_g)` (the input gradient of conv2d),
//! * `∂L/∂x = K ∂y = conv2d(∂y, w)` (a plain convolution of the output gradient),
//! * `∂L/∂W_g = Σ_n x_{n,g} · im2col(∂y_n)_gᵀ` (the weight gradient of conv2d with the roles
//!   of input and output exchanged).
//!
//! Output size `Ho = (H − 1)·sh − 2·ph + kh + oph` (likewise `Wo`); the output padding must
//! be smaller than the stride (dilation 1), as PyTorch requires. Depthwise layers
//! (`groups = C_in = C_out`) take the direct kernels of [`depthwise`](super::depthwise).

use super::conv::{self, Dims};
use super::depthwise;
use super::kernels::im2col;
use super::util::{dispatch_float, slice};
use super::{Conv2dParams, grad_enabled};
use candle_core::{CpuStorage, CustomOp2, CustomOp3, Layout, Shape, Tensor, WithDType};

/// Stride, padding, output padding and groups of a transposed convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvTranspose2dParams {
    /// Stride `(sh, sw)`.
    pub stride: (usize, usize),
    /// Padding `(ph, pw)` removed from each side of the full output.
    pub padding: (usize, usize),
    /// Extra rows/columns `(oph, opw)` added at the bottom/right (each `< stride`).
    pub output_padding: (usize, usize),
    /// Number of channel groups (`C_in` and `C_out` must be multiples of it).
    pub groups: usize,
}

impl Default for ConvTranspose2dParams {
    fn default() -> Self {
        Self {
            stride: (1, 1),
            padding: (0, 0),
            output_padding: (0, 0),
            groups: 1,
        }
    }
}

impl ConvTranspose2dParams {
    /// The parameters of the convolution this one is the adjoint of.
    fn conv(&self) -> Conv2dParams {
        Conv2dParams {
            stride: self.stride,
            padding: self.padding,
            groups: self.groups,
        }
    }
}

/// Output length `(n − 1)·s − 2p + k + op` of one axis, `None` when not positive.
fn out_len(n: usize, k: usize, s: usize, p: usize, op: usize) -> Option<usize> {
    ((n.checked_sub(1)? * s + k + op).checked_sub(2 * p)).filter(|&v| v > 0)
}

/// The [`Dims`] of the adjoint convolution for input `xs` `(N, C_in, H, W)` and weight `ws`
/// `(C_in, C_out/g, kh, kw)`; its input is this op's output.
fn dims(xs: &[usize], ws: &[usize], p: &ConvTranspose2dParams) -> candle_core::Result<Dims> {
    let (&[n, ci, h, w], &[wi, cog, kh, kw]) = (xs, ws) else {
        candle_core::bail!(
            "conv_transpose2d: input must be (N,C_in,H,W) and weight (C_in,C_out/g,kh,kw), got {xs:?} and {ws:?}"
        )
    };
    let g = p.groups;
    if ci != wi || g == 0 || ci % g != 0 {
        candle_core::bail!(
            "conv_transpose2d: input channels {ci}, weight {ws:?} and groups {g} do not match"
        );
    }
    let ((sh, sw), (ph, pw), (oph, opw)) = (p.stride, p.padding, p.output_padding);
    if sh == 0 || sw == 0 || oph >= sh || opw >= sw {
        candle_core::bail!(
            "conv_transpose2d: stride {:?} must be positive and exceed output padding {:?}",
            p.stride,
            p.output_padding
        );
    }
    let (Some(ho), Some(wo)) = (out_len(h, kh, sh, ph, oph), out_len(w, kw, sw, pw, opw)) else {
        candle_core::bail!(
            "conv_transpose2d: input {h}x{w}, kernel {kh}x{kw}, stride {:?}, padding {:?} give no output",
            p.stride,
            p.padding
        )
    };
    let d = Dims::new(&[n, cog * g, ho, wo], ws, &p.conv())?;
    if (d.g.ho, d.g.wo) != (h, w) {
        candle_core::bail!("conv_transpose2d: geometry {ho}x{wo} does not invert to {h}x{w}");
    }
    Ok(d)
}

/// `y (N, C_out, Ho, Wo) = Kᵀ x`.
fn forward<T: WithDType>(d: &Dims, x: &[T], w: &[T]) -> Vec<T> {
    if d.depthwise() {
        depthwise::input_grad(&d.g, d.n, x, w)
    } else {
        conv::input_grad(d, &conv::relayout(x, d.n, d.o, d.hw(), true), w)
    }
}

/// `[∂x | ∂w]` flattened (each part only when asked for) from `∂y`, `x` and `w`.
fn backward<T: WithDType>(d: &Dims, gy: &[T], x: &[T], w: &[T], want: (bool, bool)) -> Vec<T> {
    let mut out = Vec::new();
    if d.depthwise() {
        if want.0 {
            out.extend(depthwise::forward(&d.g, d.n, gy, w, None));
        }
        if want.1 {
            out.extend(depthwise::weight_grad(&d.g, d.n, x, gy));
        }
        return out;
    }
    let cols = if want.0 {
        let (dx, cols) = conv::forward(d, gy, w, None);
        out.extend(dx);
        cols
    } else {
        let mut cols = vec![T::from_f64(0.0); d.n * d.col_len()];
        im2col(gy, d.n, &d.g, &mut cols);
        cols
    };
    if want.1 {
        let xt = conv::relayout(x, d.n, d.o, d.hw(), true);
        out.extend(conv::weight_grad(d, &xt, &cols));
    }
    out
}

struct ConvTranspose2dOp(ConvTranspose2dParams);

impl CustomOp2 for ConvTranspose2dOp {
    fn name(&self) -> &'static str {
        "actinf-conv-transpose2d"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let d = dims(l1.dims(), l2.dims(), &self.0)?;
        dispatch_float!(s1, "conv_transpose2d", |T| {
            let x = slice::<T>(s1, l1, "conv_transpose2d")?;
            let w = slice::<T>(s2, l2, "conv_transpose2d")?;
            let y = forward(&d, x, w);
            Ok((
                T::to_cpu_storage_owned(y),
                (d.n, d.g.c, d.g.h, d.g.w).into(),
            ))
        })
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let want = (x.track_op(), w.track_op());
        if !want.0 && !want.1 {
            return Ok((None, None));
        }
        let both =
            grad.contiguous()?
                .apply_op3_no_bwd(x, w, &ConvTranspose2dBwd { p: self.0, want })?;
        let nx = if want.0 { x.elem_count() } else { 0 };
        let dx = want
            .0
            .then(|| both.narrow(0, 0, nx)?.reshape(x.shape()))
            .transpose()?;
        let dw = want
            .1
            .then(|| both.narrow(0, nx, w.elem_count())?.reshape(w.shape()))
            .transpose()?;
        Ok((dx, dw))
    }
}

/// `(∂y, x, w) ↦ [∂x | ∂w]` (module docs), flattened.
struct ConvTranspose2dBwd {
    p: ConvTranspose2dParams,
    want: (bool, bool),
}

impl CustomOp3 for ConvTranspose2dBwd {
    fn name(&self) -> &'static str {
        "actinf-conv-transpose2d-bwd"
    }

    fn cpu_fwd(
        &self,
        sg: &CpuStorage,
        lg: &Layout,
        sx: &CpuStorage,
        lx: &Layout,
        sw: &CpuStorage,
        lw: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let d = dims(lx.dims(), lw.dims(), &self.p)?;
        dispatch_float!(sg, "conv_transpose2d_bwd", |T| {
            let gy = slice::<T>(sg, lg, "conv_transpose2d_bwd")?;
            let x = slice::<T>(sx, lx, "conv_transpose2d_bwd")?;
            let w = slice::<T>(sw, lw, "conv_transpose2d_bwd")?;
            let out = backward(&d, gy, x, w, self.want);
            let len = out.len();
            Ok((T::to_cpu_storage_owned(out), Shape::from(len)))
        })
    }
}

/// Transposed 2-D convolution of `x` `(N, C_in, H, W)` with `w` `(C_in, C_out/groups, kh, kw)`
/// (PyTorch's layout), no bias, as a differentiable candle op (f32 or f64, CPU).
///
/// Output `(N, C_out, Ho, Wo)` with `Ho = (H − 1)·sh − 2·ph + kh + oph` (likewise `Wo`); it is
/// the adjoint of [`conv2d`](super::conv2d) with the same weight, stride, padding and groups:
/// `⟨conv2d(u, w), x⟩ = ⟨u, conv_transpose2d(x, w)⟩`.
///
/// # Errors
/// Shape or group mismatches, an output padding not below the stride, an empty output,
/// non-CPU devices, other dtypes.
///
/// # Example
/// ```
/// use actinf::generative::neural::ops::{conv_transpose2d, ConvTranspose2dParams};
/// use candle_core::{Device, Tensor};
/// let x = Tensor::ones((1, 1, 2, 2), candle_core::DType::F32, &Device::Cpu)?;
/// let w = Tensor::ones((1, 1, 3, 3), candle_core::DType::F32, &Device::Cpu)?;
/// let p = ConvTranspose2dParams { stride: (2, 2), ..Default::default() };
/// let y = conv_transpose2d(&x, &w, p)?;
/// assert_eq!(y.dims(), &[1, 1, 5, 5]);
/// // The centre receives all four inputs' kernels.
/// assert_eq!(y.get(0)?.get(0)?.get(2)?.get(2)?.to_scalar::<f32>()?, 4.0);
/// # Ok::<(), candle_core::Error>(())
/// ```
pub fn conv_transpose2d(
    x: &Tensor,
    w: &Tensor,
    p: ConvTranspose2dParams,
) -> candle_core::Result<Tensor> {
    let x = x.contiguous()?;
    let w = w.contiguous()?;
    if grad_enabled() {
        x.apply_op2(&w, ConvTranspose2dOp(p))
    } else {
        x.apply_op2_no_bwd(&w, &ConvTranspose2dOp(p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_length_and_bad_geometry() {
        assert_eq!(out_len(8, 4, 2, 1, 0), Some(16));
        assert_eq!(out_len(3, 3, 2, 0, 1), Some(8));
        assert_eq!(out_len(1, 1, 1, 1, 0), None);
        let p = ConvTranspose2dParams {
            stride: (2, 2),
            output_padding: (2, 0),
            ..Default::default()
        };
        assert!(dims(&[1, 2, 3, 3], &[2, 1, 3, 3], &p).is_err());
        assert!(dims(&[1, 3, 3, 3], &[2, 1, 3, 3], &Default::default()).is_err());
        assert!(dims(&[1, 2, 3], &[2, 1, 3, 3], &Default::default()).is_err());
    }
}
