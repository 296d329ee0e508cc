//! AdamW (Loshchilov & Hutter 2019) with a fused CPU update and global-norm gradient
//! clipping.
//!
//! For each parameter `θ` with gradient `g` (after clipping `g ← g·min(1, c/‖g‖₂)` where
//! `‖g‖₂` is the norm over *all* parameters), at step `t`:
//! `m ← β₁m + (1−β₁)g`, `v ← β₂v + (1−β₂)g²`, `m̂ = m/(1−β₁ᵗ)`, `v̂ = v/(1−β₂ᵗ)`,
//! `θ ← θ − η(m̂/(√v̂ + ε) + λθ)`.
//! The update is one pass over `θ, g, m, v` in place (no intermediate tensors).

use crate::generative::neural::ops::util::slice;
use candle_core::backprop::GradStore;
use candle_core::{CpuStorage, InplaceOp2, Layout, Tensor, Var, WithDType};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

/// AdamW hyper-parameters (defaults: PyTorch's `AdamW`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamWConfig {
    /// `β₁`.
    pub beta1: f64,
    /// `β₂`.
    pub beta2: f64,
    /// `ε`.
    pub eps: f64,
    /// Decoupled weight decay `λ`.
    pub weight_decay: f64,
}

impl Default for AdamWConfig {
    fn default() -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.01,
        }
    }
}

/// First and second moments of one parameter.
#[derive(Clone, Debug)]
pub(crate) struct Moments {
    pub m: Vec<f64>,
    pub v: Vec<f64>,
}

/// The optimiser: parameters in a fixed (name-sorted) order, their moments and the step.
#[derive(Debug)]
pub struct AdamW {
    pub(crate) vars: Vec<(String, Var)>,
    pub(crate) moments: Vec<Moments>,
    pub(crate) t: u64,
    /// Hyper-parameters.
    pub cfg: AdamWConfig,
}

/// Statistics of one optimiser step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Global gradient norm before clipping.
    pub grad_norm: f64,
    /// Factor the gradients were scaled by (1 when not clipped).
    pub clip_scale: f64,
}

struct Update<'a> {
    mom: Mutex<&'a mut Moments>,
    lr: f64,
    scale: f64,
    b1: f64,
    b2: f64,
    bc1: f64,
    bc2: f64,
    eps: f64,
    wd: f64,
}

impl Update<'_> {
    fn apply<T: WithDType>(&self, theta: &mut [T], g: &[T]) {
        const CHUNK: usize = 1 << 14;
        let mut mom = self.mom.lock().expect("moments poisoned");
        let Moments { m, v } = &mut **mom;
        theta
            .par_chunks_mut(CHUNK)
            .zip(g.par_chunks(CHUNK))
            .zip(m.par_chunks_mut(CHUNK).zip(v.par_chunks_mut(CHUNK)))
            .for_each(|((tc, gc), (mc, vc))| {
                for (((th, &gi), mi), vi) in
                    tc.iter_mut().zip(gc).zip(mc.iter_mut()).zip(vc.iter_mut())
                {
                    let gi = gi.to_f64() * self.scale;
                    *mi = self.b1 * *mi + (1.0 - self.b1) * gi;
                    *vi = self.b2 * *vi + (1.0 - self.b2) * gi * gi;
                    let mh = *mi / self.bc1;
                    let vh = *vi / self.bc2;
                    let x = th.to_f64();
                    *th = T::from_f64(x - self.lr * (mh / (vh.sqrt() + self.eps) + self.wd * x));
                }
            });
    }
}

impl InplaceOp2 for Update<'_> {
    fn name(&self) -> &'static str {
        "actinf-adamw"
    }
    fn cpu_fwd(
        &self,
        s1: &mut CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<()> {
        let (a, b) = l1
            .contiguous_offsets()
            .ok_or(candle_core::Error::RequiresContiguous { op: "adamw" })?;
        match (s1, s2) {
            (CpuStorage::F32(th), g @ CpuStorage::F32(_)) => {
                self.apply(&mut th[a..b], slice::<f32>(g, l2, "adamw")?)
            }
            (CpuStorage::F64(th), g @ CpuStorage::F64(_)) => {
                self.apply(&mut th[a..b], slice::<f64>(g, l2, "adamw")?)
            }
            _ => candle_core::bail!("adamw: parameter and gradient must both be f32 or both f64"),
        }
        Ok(())
    }
}

fn sq_norm(t: &Tensor) -> candle_core::Result<f64> {
    let t = t.contiguous()?;
    let (s, l) = t.storage_and_layout();
    let candle_core::Storage::Cpu(cpu) = &*s else {
        candle_core::bail!("adamw: CPU tensors only")
    };
    Ok(match cpu {
        CpuStorage::F32(_) => slice::<f32>(cpu, l, "adamw")?
            .iter()
            .map(|&x| (x as f64) * (x as f64))
            .sum(),
        CpuStorage::F64(_) => slice::<f64>(cpu, l, "adamw")?.iter().map(|&x| x * x).sum(),
        _ => candle_core::bail!("adamw: f32/f64 only"),
    })
}

impl AdamW {
    /// An optimiser over `vars` (kept in the given order; use a name-sorted list such as
    /// [`ParamStore::named_vars`](crate::generative::neural::params::ParamStore::named_vars)).
    pub fn new(vars: Vec<(String, Var)>, cfg: AdamWConfig) -> Self {
        let moments = vars
            .iter()
            .map(|(_, v)| Moments {
                m: vec![0.0; v.elem_count()],
                v: vec![0.0; v.elem_count()],
            })
            .collect();
        Self {
            vars,
            moments,
            t: 0,
            cfg,
        }
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// Global L2 norm of the gradients in `grads` over this optimiser's variables.
    ///
    /// # Errors
    /// Non-CPU or non-float gradients.
    pub fn grad_norm(&self, grads: &GradStore) -> candle_core::Result<f64> {
        let mut s = 0.0;
        for (_, v) in &self.vars {
            if let Some(g) = grads.get(v) {
                s += sq_norm(g)?;
            }
        }
        Ok(s.sqrt())
    }

    /// One AdamW step with learning rate `lr`, clipping the global gradient norm to `clip`
    /// when given. Variables without a gradient are left unchanged (their moments too).
    ///
    /// # Errors
    /// A non-finite gradient norm (the parameters are then left untouched), or backend errors.
    pub fn step(
        &mut self,
        grads: &GradStore,
        lr: f64,
        clip: Option<f64>,
    ) -> candle_core::Result<StepStats> {
        let norm = self.grad_norm(grads)?;
        if !norm.is_finite() {
            candle_core::bail!("adamw: gradient norm is {norm}");
        }
        let scale = match clip {
            Some(c) if norm > c && norm > 0.0 => c / norm,
            _ => 1.0,
        };
        self.t += 1;
        let t = self.t as i32;
        let (b1, b2) = (self.cfg.beta1, self.cfg.beta2);
        for ((_, var), mom) in self.vars.iter().zip(self.moments.iter_mut()) {
            let Some(g) = grads.get(var) else { continue };
            let g = g.contiguous()?;
            let up = Update {
                mom: Mutex::new(mom),
                lr,
                scale,
                b1,
                b2,
                bc1: 1.0 - b1.powi(t),
                bc2: 1.0 - b2.powi(t),
                eps: self.cfg.eps,
                wd: self.cfg.weight_decay,
            };
            var.as_tensor().inplace_op2(&g, &up)?;
        }
        Ok(StepStats {
            grad_norm: norm,
            clip_scale: scale,
        })
    }
}
