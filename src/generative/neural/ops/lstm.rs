//! Fused point-wise part of an LSTM cell (Hochreiter & Schmidhuber 1997, with forget gate;
//! PyTorch's gate order `i, f, g, o`):
//!
//! `i = σ(a_i)`, `f = σ(a_f)`, `g = tanh(a_g)`, `o = σ(a_o)`,
//! `c' = f⊙c + i⊙g`, `h' = o⊙tanh(c')`.
//!
//! Input: pre-activations `a` `(B, 4H)` and cell `c` `(B, H)`; output `[h' | c']` `(B, 2H)`.
//! Backward, with `∂c'_tot = ∂c' + ∂h'⊙o⊙(1 − tanh²c')`:
//! `∂a_i = ∂c'_tot⊙g⊙i(1−i)`, `∂a_f = ∂c'_tot⊙c⊙f(1−f)`, `∂a_g = ∂c'_tot⊙i⊙(1−g²)`,
//! `∂a_o = ∂h'⊙tanh(c')⊙o(1−o)`, `∂c = ∂c'_tot⊙f`.

use super::util::{dispatch_float, slice};
use candle_core::{CpuStorage, CustomOp2, CustomOp3, Layout, Shape, Tensor, WithDType};

fn sig(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

fn dims(la: &Layout, lc: &Layout) -> candle_core::Result<(usize, usize)> {
    let (&[b, h4], &[b2, h]) = (la.dims(), lc.dims()) else {
        candle_core::bail!(
            "lstm_cell: expected gates (B,4H) and cell (B,H), got {:?} {:?}",
            la.dims(),
            lc.dims()
        )
    };
    if b != b2 || h4 != 4 * h {
        candle_core::bail!(
            "lstm_cell: gates {:?} do not match cell {:?}",
            la.dims(),
            lc.dims()
        );
    }
    Ok((b, h))
}

struct LstmPointwise;

impl CustomOp2 for LstmPointwise {
    fn name(&self) -> &'static str {
        "actinf-lstm-pointwise"
    }
    fn cpu_fwd(
        &self,
        sa: &CpuStorage,
        la: &Layout,
        sc: &CpuStorage,
        lc: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (b, h) = dims(la, lc)?;
        dispatch_float!(sa, "lstm_cell", |T| {
            let a = slice::<T>(sa, la, "lstm_cell")?;
            let c = slice::<T>(sc, lc, "lstm_cell")?;
            let mut out = vec![T::from_f64(0.0); b * 2 * h];
            for r in 0..b {
                let (ar, cr) = (&a[r * 4 * h..(r + 1) * 4 * h], &c[r * h..(r + 1) * h]);
                let (ho, co) = out[r * 2 * h..(r + 1) * 2 * h].split_at_mut(h);
                for j in 0..h {
                    let i = sig(ar[j].to_f64());
                    let f = sig(ar[h + j].to_f64());
                    let g = ar[2 * h + j].to_f64().tanh();
                    let o = sig(ar[3 * h + j].to_f64());
                    let cn = f * cr[j].to_f64() + i * g;
                    co[j] = T::from_f64(cn);
                    ho[j] = T::from_f64(o * cn.tanh());
                }
            }
            Ok((T::to_cpu_storage_owned(out), Shape::from((b, 2 * h))))
        })
    }
    fn bwd(
        &self,
        a: &Tensor,
        c: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let grad = grad.contiguous()?;
        let both = a.apply_op3_no_bwd(c, &grad, &LstmPointwiseBwd)?;
        let h = c.dim(1)?;
        Ok((
            Some(both.narrow(1, 0, 4 * h)?),
            Some(both.narrow(1, 4 * h, h)?),
        ))
    }
}

/// `(a, c, [∂h'|∂c']) ↦ [∂a | ∂c]` `(B, 5H)`.
struct LstmPointwiseBwd;

impl CustomOp3 for LstmPointwiseBwd {
    fn name(&self) -> &'static str {
        "actinf-lstm-pointwise-bwd"
    }
    fn cpu_fwd(
        &self,
        sa: &CpuStorage,
        la: &Layout,
        sc: &CpuStorage,
        lc: &Layout,
        sg: &CpuStorage,
        lg: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (b, h) = dims(la, lc)?;
        dispatch_float!(sa, "lstm_cell_bwd", |T| {
            let a = slice::<T>(sa, la, "lstm_cell_bwd")?;
            let c = slice::<T>(sc, lc, "lstm_cell_bwd")?;
            let gr = slice::<T>(sg, lg, "lstm_cell_bwd")?;
            let mut out = vec![T::from_f64(0.0); b * 5 * h];
            for r in 0..b {
                let (ar, cr, gq) = (
                    &a[r * 4 * h..(r + 1) * 4 * h],
                    &c[r * h..(r + 1) * h],
                    &gr[r * 2 * h..(r + 1) * 2 * h],
                );
                let orow = &mut out[r * 5 * h..(r + 1) * 5 * h];
                for j in 0..h {
                    let i = sig(ar[j].to_f64());
                    let f = sig(ar[h + j].to_f64());
                    let g = ar[2 * h + j].to_f64().tanh();
                    let o = sig(ar[3 * h + j].to_f64());
                    let cp = cr[j].to_f64();
                    let tc = (f * cp + i * g).tanh();
                    let (dh, dc) = (gq[j].to_f64(), gq[h + j].to_f64());
                    let dct = dc + dh * o * (1.0 - tc * tc);
                    orow[j] = T::from_f64(dct * g * i * (1.0 - i));
                    orow[h + j] = T::from_f64(dct * cp * f * (1.0 - f));
                    orow[2 * h + j] = T::from_f64(dct * i * (1.0 - g * g));
                    orow[3 * h + j] = T::from_f64(dh * tc * o * (1.0 - o));
                    orow[4 * h + j] = T::from_f64(dct * f);
                }
            }
            Ok((T::to_cpu_storage_owned(out), Shape::from((b, 5 * h))))
        })
    }
}

/// The fused LSTM point-wise update: `(a (B,4H), c (B,H)) ↦ [h' | c'] (B, 2H)`, differentiable
/// in both inputs (equations in the module docs).
///
/// # Errors
/// Mismatched shapes, non-CPU device, dtypes other than f32/f64.
pub fn lstm_pointwise(a: &Tensor, c: &Tensor) -> candle_core::Result<Tensor> {
    a.contiguous()?.apply_op2(&c.contiguous()?, LstmPointwise)
}
