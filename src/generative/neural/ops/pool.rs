//! 2-D max pooling whose backward pass routes each output gradient to the (first) arg-max
//! of its window, unscaled.
//!
//! candle 0.11's `max_pool2d` backward scales gradients by `1/k²`; this op does not.

use super::util::{dispatch_float, slice};
use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor, WithDType};
use rayon::prelude::*;

#[derive(Clone, Copy)]
struct MaxPool {
    k: (usize, usize),
    s: (usize, usize),
}

impl MaxPool {
    fn geom(&self, d: &[usize]) -> candle_core::Result<(usize, usize, usize, usize, usize, usize)> {
        let &[n, c, h, w] = d else {
            candle_core::bail!("max_pool2d: expected (N,C,H,W), got {d:?}")
        };
        let (kh, kw) = self.k;
        if kh == 0 || kw == 0 || self.s.0 == 0 || self.s.1 == 0 || h < kh || w < kw {
            candle_core::bail!(
                "max_pool2d: kernel {:?} stride {:?} does not fit {h}x{w}",
                self.k,
                self.s
            )
        }
        Ok((n, c, h, w, (h - kh) / self.s.0 + 1, (w - kw) / self.s.1 + 1))
    }

    /// Flat index (within the plane) of the first maximum of window `(oy, ox)`.
    fn argmax<T: WithDType>(&self, xp: &[T], w: usize, oy: usize, ox: usize) -> usize {
        let (y0, x0) = (oy * self.s.0, ox * self.s.1);
        let mut best = y0 * w + x0;
        for i in 0..self.k.0 {
            for j in 0..self.k.1 {
                let idx = (y0 + i) * w + x0 + j;
                // NaN propagates: a NaN in the window becomes the max.
                if xp[idx] > xp[best] || xp[idx].to_f64().is_nan() && !xp[best].to_f64().is_nan() {
                    best = idx;
                }
            }
        }
        best
    }
}

impl CustomOp1 for MaxPool {
    fn name(&self) -> &'static str {
        "actinf-max-pool2d"
    }
    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (n, c, h, w, oh, ow) = self.geom(l.dims())?;
        dispatch_float!(s, "max_pool2d", |T| {
            let x = slice::<T>(s, l, "max_pool2d")?;
            let mut y = vec![T::from_f64(0.0); n * c * oh * ow];
            if !y.is_empty() {
                y.par_chunks_mut(oh * ow).enumerate().for_each(|(p, yp)| {
                    let xp = &x[p * h * w..(p + 1) * h * w];
                    for oy in 0..oh {
                        for ox in 0..ow {
                            yp[oy * ow + ox] = xp[self.argmax(xp, w, oy, ox)];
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
        Ok(Some(arg.apply_op2_no_bwd(&grad, &MaxPoolBwd(*self))?))
    }
}

struct MaxPoolBwd(MaxPool);

impl CustomOp2 for MaxPoolBwd {
    fn name(&self) -> &'static str {
        "actinf-max-pool2d-bwd"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (n, c, h, w, oh, ow) = self.0.geom(l1.dims())?;
        dispatch_float!(s1, "max_pool2d_bwd", |T| {
            let x = slice::<T>(s1, l1, "max_pool2d_bwd")?;
            let g = slice::<T>(s2, l2, "max_pool2d_bwd")?;
            let mut dx = vec![T::from_f64(0.0); n * c * h * w];
            if !dx.is_empty() {
                dx.par_chunks_mut(h * w).enumerate().for_each(|(p, dp)| {
                    let xp = &x[p * h * w..(p + 1) * h * w];
                    for oy in 0..oh {
                        for ox in 0..ow {
                            dp[self.0.argmax(xp, w, oy, ox)] += g[p * oh * ow + oy * ow + ox];
                        }
                    }
                });
            }
            Ok((T::to_cpu_storage_owned(dx), l1.shape().clone()))
        })
    }
}

/// Max pooling with kernel `k` and stride `s`, no padding; output
/// `⌊(H − kh)/sh⌋ + 1` × `⌊(W − kw)/sw⌋ + 1`. Gradient: `∂x[argmax] += ∂y`.
///
/// # Errors
/// Non-4-D input, a kernel larger than the input, non-CPU device, other dtypes.
///
/// # Example
/// ```
/// use actinf::generative::neural::ops::max_pool2d;
/// use candle_core::{Device, Tensor};
/// let x = Tensor::new(&[[[[1f32, 5.], [3., 2.]]]], &Device::Cpu)?;
/// let y = max_pool2d(&x, (2, 2), (2, 2))?;
/// assert_eq!(y.flatten_all()?.to_vec1::<f32>()?, [5.]);
/// # Ok::<(), candle_core::Error>(())
/// ```
pub fn max_pool2d(x: &Tensor, k: (usize, usize), s: (usize, usize)) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(MaxPool { k, s })
}
