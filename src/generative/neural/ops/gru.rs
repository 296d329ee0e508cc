//! Fused point-wise part of a GRU cell (Cho et al. 2014; PyTorch's `GRUCell`, gate order
//! `r, z, n`):
//!
//! `r = σ(a_r + b_r)`, `z = σ(a_z + b_z)`, `n = tanh(a_n + r ⊙ b_n)`,
//! `h' = (1 − z) ⊙ n + z ⊙ h`,
//!
//! with input pre-activations `a = x·W_ihᵀ + b_ih` `(B, 3H)` and hidden pre-activations
//! `b = h·W_hhᵀ + b_hh` `(B, 3H)`. Backward, with `∂n = ∂h'⊙(1 − z)` and
//! `∂ñ = ∂n⊙(1 − n²)` (the gradient at `n`'s pre-activation):
//! `∂a_n = ∂ñ`, `∂b_n = ∂ñ⊙r`, `∂a_r = ∂b_r = ∂ñ⊙b_n⊙r(1 − r)`,
//! `∂a_z = ∂b_z = ∂h'⊙(h − n)⊙z(1 − z)`, `∂h = ∂h'⊙z`.

use super::util::{dispatch_float, slice};
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor, WithDType};

fn sig(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// `(B, H)` from input and hidden pre-activations `(B, 3H)` and a state `(B, H)`.
fn dims(la: &Layout, lb: &Layout, lh: &Layout) -> candle_core::Result<(usize, usize)> {
    let (&[b, h3], &[b2, h3b], &[b3, h]) = (la.dims(), lb.dims(), lh.dims()) else {
        candle_core::bail!(
            "gru_cell: expected pre-activations (B,3H), (B,3H) and state (B,H), got {:?} {:?} {:?}",
            la.dims(),
            lb.dims(),
            lh.dims()
        )
    };
    if b != b2 || b != b3 || h3 != 3 * h || h3b != 3 * h {
        candle_core::bail!(
            "gru_cell: pre-activations {:?} {:?} do not match state {:?}",
            la.dims(),
            lb.dims(),
            lh.dims()
        );
    }
    Ok((b, h))
}

/// The gates `(r, z, n)` of unit `j` from rows `a`, `b` of the pre-activations.
fn gates<T: WithDType>(a: &[T], b: &[T], h: usize, j: usize) -> (f64, f64, f64) {
    let r = sig(a[j].to_f64() + b[j].to_f64());
    let z = sig(a[h + j].to_f64() + b[h + j].to_f64());
    let n = (a[2 * h + j].to_f64() + r * b[2 * h + j].to_f64()).tanh();
    (r, z, n)
}

struct GruPointwise;

impl CustomOp3 for GruPointwise {
    fn name(&self) -> &'static str {
        "actinf-gru-pointwise"
    }
    fn cpu_fwd(
        &self,
        sa: &CpuStorage,
        la: &Layout,
        sb: &CpuStorage,
        lb: &Layout,
        sh: &CpuStorage,
        lh: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (bs, h) = dims(la, lb, lh)?;
        dispatch_float!(sa, "gru_cell", |T| {
            let a = slice::<T>(sa, la, "gru_cell")?;
            let b = slice::<T>(sb, lb, "gru_cell")?;
            let hp = slice::<T>(sh, lh, "gru_cell")?;
            let mut out = vec![T::from_f64(0.0); bs * h];
            for r in 0..bs {
                let (ar, br) = (
                    &a[r * 3 * h..(r + 1) * 3 * h],
                    &b[r * 3 * h..(r + 1) * 3 * h],
                );
                for j in 0..h {
                    let (_, z, n) = gates(ar, br, h, j);
                    out[r * h + j] = T::from_f64((1.0 - z) * n + z * hp[r * h + j].to_f64());
                }
            }
            Ok((T::to_cpu_storage_owned(out), Shape::from((bs, h))))
        })
    }
    fn bwd(
        &self,
        a: &Tensor,
        b: &Tensor,
        h: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let hg = Tensor::cat(&[h, &grad.contiguous()?], 1)?;
        let all = a.apply_op3_no_bwd(b, &hg, &GruPointwiseBwd)?;
        let hd = h.dim(1)?;
        Ok((
            Some(all.narrow(1, 0, 3 * hd)?),
            Some(all.narrow(1, 3 * hd, 3 * hd)?),
            Some(all.narrow(1, 6 * hd, hd)?),
        ))
    }
}

/// `(a, b, [h | ∂h']) ↦ [∂a | ∂b | ∂h]` `(B, 7H)`.
struct GruPointwiseBwd;

impl CustomOp3 for GruPointwiseBwd {
    fn name(&self) -> &'static str {
        "actinf-gru-pointwise-bwd"
    }
    fn cpu_fwd(
        &self,
        sa: &CpuStorage,
        la: &Layout,
        sb: &CpuStorage,
        lb: &Layout,
        sg: &CpuStorage,
        lg: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let &[bs, h2] = lg.dims() else {
            candle_core::bail!("gru_cell_bwd: expected (B, 2H), got {:?}", lg.dims())
        };
        let hl = Layout::contiguous((bs, h2 / 2));
        let (bs, h) = dims(la, lb, &hl)?;
        dispatch_float!(sa, "gru_cell_bwd", |T| {
            let a = slice::<T>(sa, la, "gru_cell_bwd")?;
            let b = slice::<T>(sb, lb, "gru_cell_bwd")?;
            let hg = slice::<T>(sg, lg, "gru_cell_bwd")?;
            let mut out = vec![T::from_f64(0.0); bs * 7 * h];
            for r in 0..bs {
                let (ar, br) = (
                    &a[r * 3 * h..(r + 1) * 3 * h],
                    &b[r * 3 * h..(r + 1) * 3 * h],
                );
                let (hr, gr) = hg[r * 2 * h..(r + 1) * 2 * h].split_at(h);
                let o = &mut out[r * 7 * h..(r + 1) * 7 * h];
                for j in 0..h {
                    let (rg, z, n) = gates(ar, br, h, j);
                    let dh = gr[j].to_f64();
                    let dn = dh * (1.0 - z) * (1.0 - n * n);
                    let dr = dn * br[2 * h + j].to_f64() * rg * (1.0 - rg);
                    let dz = dh * (hr[j].to_f64() - n) * z * (1.0 - z);
                    o[j] = T::from_f64(dr);
                    o[h + j] = T::from_f64(dz);
                    o[2 * h + j] = T::from_f64(dn);
                    o[3 * h + j] = T::from_f64(dr);
                    o[4 * h + j] = T::from_f64(dz);
                    o[5 * h + j] = T::from_f64(dn * rg);
                    o[6 * h + j] = T::from_f64(dh * z);
                }
            }
            Ok((T::to_cpu_storage_owned(out), Shape::from((bs, 7 * h))))
        })
    }
}

/// The fused GRU point-wise update: `(a (B,3H), b (B,3H), h (B,H)) ↦ h' (B,H)` with
/// `a = x·W_ihᵀ + b_ih` and `b = h·W_hhᵀ + b_hh`, differentiable in all three inputs
/// (equations in the module docs).
///
/// # Errors
/// Mismatched shapes, non-CPU device, dtypes other than f32/f64.
pub fn gru_pointwise(a: &Tensor, b: &Tensor, h: &Tensor) -> candle_core::Result<Tensor> {
    a.contiguous()?
        .apply_op3(&b.contiguous()?, &h.contiguous()?, GruPointwise)
}
