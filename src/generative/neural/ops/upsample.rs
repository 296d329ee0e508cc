//! Nearest-neighbour upsampling with a correct backward pass.
//!
//! Output pixel `(oy, ox)` copies input pixel `(⌊oy·H/Ho⌋, ⌊ox·W/Wo⌋)` (PyTorch's `nearest`
//! mode for integer scale factors). The backward pass sums each output gradient into the input
//! pixel it was copied from.

use super::util::{dispatch_float, slice};
use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor, WithDType};
use rayon::prelude::*;

struct Upsample {
    oh: usize,
    ow: usize,
}

fn index_map(out: usize, inp: usize) -> Vec<usize> {
    (0..out).map(|o| o * inp / out).collect()
}

fn dims4(d: &[usize], op: &str) -> candle_core::Result<(usize, usize, usize, usize)> {
    match d {
        &[n, c, h, w] => Ok((n, c, h, w)),
        _ => candle_core::bail!("{op}: expected (N,C,H,W), got {d:?}"),
    }
}

impl CustomOp1 for Upsample {
    fn name(&self) -> &'static str {
        "actinf-upsample-nearest"
    }
    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (n, c, h, w) = dims4(l.dims(), self.name())?;
        let (oh, ow) = (self.oh, self.ow);
        let (my, mx) = (index_map(oh, h), index_map(ow, w));
        dispatch_float!(s, "upsample", |T| {
            let x = slice::<T>(s, l, "upsample")?;
            let mut y = vec![T::from_f64(0.0); n * c * oh * ow];
            if !y.is_empty() {
                y.par_chunks_mut(oh * ow).enumerate().for_each(|(p, yp)| {
                    let xp = &x[p * h * w..(p + 1) * h * w];
                    for (oy, row) in yp.chunks_mut(ow).enumerate() {
                        let src = &xp[my[oy] * w..(my[oy] + 1) * w];
                        for (v, &ix) in row.iter_mut().zip(&mx) {
                            *v = src[ix];
                        }
                    }
                });
            }
            Ok((T::to_cpu_storage_owned(y), Shape::from((n, c, oh, ow))))
        })
    }
    fn bwd(
        &self,
        arg: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        let grad = grad.contiguous()?;
        Ok(Some(grad.apply_op2_no_bwd(arg, &UpsampleBwd)?))
    }
}

/// `(∂y, x) ↦ ∂x` (x only supplies the input shape).
struct UpsampleBwd;

impl CustomOp2 for UpsampleBwd {
    fn name(&self) -> &'static str {
        "actinf-upsample-nearest-bwd"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        _s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (n, c, oh, ow) = dims4(l1.dims(), self.name())?;
        let (_, _, h, w) = dims4(l2.dims(), self.name())?;
        let (my, mx) = (index_map(oh, h), index_map(ow, w));
        dispatch_float!(s1, "upsample-bwd", |T| {
            let gy = slice::<T>(s1, l1, "upsample-bwd")?;
            let mut dx = vec![T::from_f64(0.0); n * c * h * w];
            if !dx.is_empty() {
                dx.par_chunks_mut(h * w).enumerate().for_each(|(p, dp)| {
                    let gp = &gy[p * oh * ow..(p + 1) * oh * ow];
                    for (oy, row) in gp.chunks(ow).enumerate() {
                        let dst = &mut dp[my[oy] * w..(my[oy] + 1) * w];
                        for (&v, &ix) in row.iter().zip(&mx) {
                            dst[ix] += v;
                        }
                    }
                });
            }
            Ok((T::to_cpu_storage_owned(dx), Shape::from((n, c, h, w))))
        })
    }
}

/// Nearest-neighbour resize of `x` `(N, C, H, W)` to `(N, C, oh, ow)`, differentiable.
///
/// # Errors
/// Non-4-D input, zero output size, non-CPU device or a dtype other than f32/f64.
///
/// # Example
/// ```
/// use actinf::generative::neural::ops::upsample_nearest;
/// use candle_core::{Device, Tensor};
/// let x = Tensor::new(&[[[[1f32, 2.], [3., 4.]]]], &Device::Cpu)?;
/// let y = upsample_nearest(&x, 4, 4)?;
/// assert_eq!(y.flatten_all()?.to_vec1::<f32>()?[..4], [1., 1., 2., 2.]);
/// # Ok::<(), candle_core::Error>(())
/// ```
pub fn upsample_nearest(x: &Tensor, oh: usize, ow: usize) -> candle_core::Result<Tensor> {
    if oh == 0 || ow == 0 {
        candle_core::bail!("upsample_nearest: output size must be positive, got {oh}x{ow}");
    }
    x.contiguous()?.apply_op1(Upsample { oh, ow })
}
