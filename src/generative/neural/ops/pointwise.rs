//! Fused point-wise ops with hand-written backward passes: LeakyReLU.
//!
//! candle_nn's `leaky_relu` is built from `maximum`/`minimum` and costs several passes
//! forward and backward; this op is one pass each way.

use super::util::{dispatch_float, slice};
use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Shape, Tensor, WithDType};
use rayon::prelude::*;

const CHUNK: usize = 1 << 14;

struct LeakyRelu {
    slope: f64,
}

impl CustomOp1 for LeakyRelu {
    fn name(&self) -> &'static str {
        "actinf-leaky-relu"
    }
    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        dispatch_float!(s, "leaky_relu", |T| {
            let x = slice::<T>(s, l, "leaky_relu")?;
            let a = T::from_f64(self.slope);
            let zero = T::from_f64(0.0);
            let mut y = vec![zero; x.len()];
            y.par_chunks_mut(CHUNK)
                .zip(x.par_chunks(CHUNK))
                .for_each(|(yc, xc)| {
                    for (v, &u) in yc.iter_mut().zip(xc) {
                        *v = if u > zero { u } else { u * a };
                    }
                });
            Ok((T::to_cpu_storage_owned(y), l.shape().clone()))
        })
    }
    fn bwd(
        &self,
        arg: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<Option<Tensor>> {
        let grad = grad.contiguous()?;
        Ok(Some(arg.apply_op2_no_bwd(
            &grad,
            &LeakyReluBwd { slope: self.slope },
        )?))
    }
}

struct LeakyReluBwd {
    slope: f64,
}

impl CustomOp2 for LeakyReluBwd {
    fn name(&self) -> &'static str {
        "actinf-leaky-relu-bwd"
    }
    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        dispatch_float!(s1, "leaky_relu_bwd", |T| {
            let x = slice::<T>(s1, l1, "leaky_relu_bwd")?;
            let g = slice::<T>(s2, l2, "leaky_relu_bwd")?;
            let a = T::from_f64(self.slope);
            let zero = T::from_f64(0.0);
            let mut dx = vec![zero; x.len()];
            dx.par_chunks_mut(CHUNK)
                .zip(x.par_chunks(CHUNK).zip(g.par_chunks(CHUNK)))
                .for_each(|(dc, (xc, gc))| {
                    for ((d, &u), &gv) in dc.iter_mut().zip(xc).zip(gc) {
                        *d = if u > zero { gv } else { gv * a };
                    }
                });
            Ok((T::to_cpu_storage_owned(dx), l1.shape().clone()))
        })
    }
}

/// `y = x` for `x > 0`, `y = slope·x` otherwise; derivative 1 or `slope` (the kink at 0
/// takes `slope`).
///
/// # Errors
/// Non-CPU device or a dtype other than f32/f64.
///
/// # Example
/// ```
/// use actinf::generative::neural::ops::leaky_relu;
/// use candle_core::{Device, Tensor};
/// let y = leaky_relu(&Tensor::new(&[-2f32, 3.], &Device::Cpu)?, 0.1)?;
/// assert_eq!(y.to_vec1::<f32>()?, [-0.2, 3.]);
/// # Ok::<(), candle_core::Error>(())
/// ```
pub fn leaky_relu(x: &Tensor, slope: f64) -> candle_core::Result<Tensor> {
    x.contiguous()?.apply_op1(LeakyRelu { slope })
}
