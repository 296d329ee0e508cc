//! A whole LSTM sequence as one custom op with hand-written back-propagation through time
//! (the cuDNN approach): the input projection of all steps is one GEMM, each step adds
//! `h_{t−1}·W_hhᵀ`, and the backward pass accumulates `∂W` in three GEMMs instead of one
//! graph node per step.
//!
//! Packed weight `W = [W_ih | W_hh | b]` `(4H, I + H + 1)`, gate order `i, f, g, o`
//! (equations in [`lstm_pointwise`](super::lstm_pointwise)). Inputs: `xs` `(T, B, I)`,
//! initial state `[h₀ | c₀]` `(B, 2H)`. Output: `[h_t | c_t]` for `t = 1..T`, `(T, B, 2H)`.
//!
//! Backward, for `t = T..1` with `∂h_t`, `∂c_t` from the output plus the recurrence:
//! `∂c̃ = ∂c_t + ∂h_t⊙o⊙(1 − tanh²c_t)`, `∂a = [∂c̃⊙g⊙i(1−i), ∂c̃⊙c_{t−1}⊙f(1−f),
//! ∂c̃⊙i⊙(1−g²), ∂h_t⊙tanh c_t⊙o(1−o)]`, `∂h_{t−1} += ∂a·W_hh`, `∂c_{t−1} += ∂c̃⊙f`;
//! then `∂W_ih = Σ ∂aᵀx`, `∂W_hh = Σ ∂aᵀh_{t−1}`, `∂b = Σ ∂a`, `∂x = ∂a·W_ih`.

use super::kernels::{MatRef, gemm};
use super::util::{dispatch_float, slice};
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor, WithDType};
use std::sync::Mutex;

fn sig(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

#[derive(Clone, Copy)]
struct Dims {
    t: usize,
    b: usize,
    i: usize,
    h: usize,
}

impl Dims {
    fn new(lx: &Layout, ls: &Layout, lw: &Layout) -> candle_core::Result<Self> {
        let (&[t, b, i], &[b2, h2], &[h4, k]) = (lx.dims(), ls.dims(), lw.dims()) else {
            candle_core::bail!(
                "lstm_sequence: expected xs (T,B,I), state (B,2H), weight (4H,I+H+1); got {:?} {:?} {:?}",
                lx.dims(),
                ls.dims(),
                lw.dims()
            )
        };
        let h = h2 / 2;
        if b2 != b || h2 % 2 != 0 || h4 != 4 * h || k != i + h + 1 {
            candle_core::bail!(
                "lstm_sequence: inconsistent shapes xs {:?} state {:?} weight {:?}",
                lx.dims(),
                ls.dims(),
                lw.dims()
            );
        }
        Ok(Self { t, b, i, h })
    }
    fn k(&self) -> usize {
        self.i + self.h + 1
    }
}

/// Forward activations kept for the backward pass (as f64).
struct Saved {
    /// Post-activation gates `(T, B, 4H)`.
    gates: Vec<f64>,
    /// Cell states `c_0..c_T` `(T+1, B, H)`.
    cells: Vec<f64>,
}

struct LstmSeq {
    saved: Mutex<Option<Saved>>,
}

/// The packed weight rows `[W_ih | W_hh | b]` (row stride `k = i + h + 1`) as the two
/// matrix views `W_ih` (4H × I) and `W_hh` (4H × H).
fn weight_views<T>(d: Dims, w: &[T]) -> (MatRef<'_, T>, MatRef<'_, T>) {
    let (i, h, k) = (d.i, d.h, d.k());
    let w_ih = MatRef {
        data: w,
        rows: 4 * h,
        cols: i,
        rs: k,
        cs: 1,
    };
    let w_hh = MatRef {
        data: &w[i..],
        rows: 4 * h,
        cols: h,
        rs: k,
        cs: 1,
    };
    (w_ih, w_hh)
}

fn forward<T: WithDType>(d: Dims, xs: &[T], s0: &[T], w: &[T]) -> (Vec<T>, Saved) {
    let (tn, b, i, h, k) = (d.t, d.b, d.i, d.h, d.k());
    let zero = T::from_f64(0.0);
    // Pre-activations of all steps: A = X·W_ihᵀ  (T·B, 4H), one GEMM.
    let mut a = vec![zero; tn * b * 4 * h];
    let (w_ih, w_hh) = weight_views(d, w);
    if tn * b > 0 {
        gemm(
            &mut a,
            4 * h,
            MatRef::dense(xs, tn * b, i),
            w_ih.t(),
            false,
            true,
        );
    }
    let mut out = vec![zero; tn * b * 2 * h];
    let mut gates = vec![0.0; tn * b * 4 * h];
    let mut cells = vec![0.0; (tn + 1) * b * h];
    let mut hprev: Vec<T> = (0..b)
        .flat_map(|r| s0[r * 2 * h..r * 2 * h + h].to_vec())
        .collect();
    for r in 0..b {
        for j in 0..h {
            cells[r * h + j] = s0[r * 2 * h + h + j].to_f64();
        }
    }
    for t in 0..tn {
        let at = &mut a[t * b * 4 * h..(t + 1) * b * 4 * h];
        gemm(at, 4 * h, MatRef::dense(&hprev, b, h), w_hh.t(), true, true);
        for r in 0..b {
            for j in 0..h {
                let idx = |q: usize| r * 4 * h + q * h + j;
                let bias = |q: usize| w[(q * h + j) * k + i + h].to_f64();
                let ig = sig(at[idx(0)].to_f64() + bias(0));
                let fg = sig(at[idx(1)].to_f64() + bias(1));
                let gg = (at[idx(2)].to_f64() + bias(2)).tanh();
                let og = sig(at[idx(3)].to_f64() + bias(3));
                let cp = cells[t * b * h + r * h + j];
                let cn = fg * cp + ig * gg;
                let hn = og * cn.tanh();
                cells[(t + 1) * b * h + r * h + j] = cn;
                let gt = &mut gates[t * b * 4 * h..];
                gt[idx(0)] = ig;
                gt[idx(1)] = fg;
                gt[idx(2)] = gg;
                gt[idx(3)] = og;
                let o = &mut out[(t * b + r) * 2 * h..(t * b + r + 1) * 2 * h];
                o[j] = T::from_f64(hn);
                o[h + j] = T::from_f64(cn);
                hprev[r * h + j] = T::from_f64(hn);
            }
        }
    }
    (out, Saved { gates, cells })
}

impl CustomOp3 for LstmSeq {
    fn name(&self) -> &'static str {
        "actinf-lstm-sequence"
    }
    fn cpu_fwd(
        &self,
        sx: &CpuStorage,
        lx: &Layout,
        ss: &CpuStorage,
        ls: &Layout,
        sw: &CpuStorage,
        lw: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let d = Dims::new(lx, ls, lw)?;
        dispatch_float!(sx, "lstm_sequence", |T| {
            let xs = slice::<T>(sx, lx, "lstm_sequence")?;
            let s0 = slice::<T>(ss, ls, "lstm_sequence")?;
            let w = slice::<T>(sw, lw, "lstm_sequence")?;
            let (out, saved) = forward(d, xs, s0, w);
            *self.saved.lock().expect("lstm cache poisoned") = Some(saved);
            Ok((
                T::to_cpu_storage_owned(out),
                Shape::from((d.t, d.b, 2 * d.h)),
            ))
        })
    }
    fn bwd(
        &self,
        xs: &Tensor,
        s0: &Tensor,
        w: &Tensor,
        res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let grad = grad.contiguous()?;
        let d = Dims::new(xs.layout(), s0.layout(), w.layout())?;
        let (ni, ns) = (d.t * d.b * d.i, d.b * 2 * d.h);
        // One op computes all three gradients, packed as [∂xs | ∂s0 | ∂W] (flat).
        let all = Tensor::cat(
            &[&xs.flatten_all()?, &s0.flatten_all()?, &res.flatten_all()?],
            0,
        )?
        .apply_op3_no_bwd(
            &grad.flatten_all()?,
            &w.flatten_all()?,
            &LstmSeqBwd { op: self, d },
        )?;
        let dx = all.narrow(0, 0, ni)?.reshape(xs.shape())?;
        let ds = all.narrow(0, ni, ns)?.reshape(s0.shape())?;
        let dw = all
            .narrow(0, ni + ns, 4 * d.h * d.k())?
            .reshape(w.shape())?;
        Ok((Some(dx), Some(ds), Some(dw)))
    }
}

/// `([xs | s0 | out], ∂out, W) ↦ [∂xs | ∂s0 | ∂W]`, all flattened.
struct LstmSeqBwd<'a> {
    op: &'a LstmSeq,
    d: Dims,
}

impl CustomOp3 for LstmSeqBwd<'_> {
    fn name(&self) -> &'static str {
        "actinf-lstm-sequence-bwd"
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
        let d = self.d;
        let guard = self.op.saved.lock().expect("lstm cache poisoned");
        let Some(saved) = guard.as_ref() else {
            candle_core::bail!("lstm_sequence: backward without forward")
        };
        dispatch_float!(s1, "lstm_sequence_bwd", |T| {
            let packed = slice::<T>(s1, l1, "lstm_sequence_bwd")?;
            let g = slice::<T>(s2, l2, "lstm_sequence_bwd")?;
            let w = slice::<T>(s3, l3, "lstm_sequence_bwd")?;
            let res = backward(d, saved, packed, g, w);
            Ok((
                T::to_cpu_storage_owned(res),
                Shape::from(d.t * d.b * d.i + d.b * 2 * d.h + 4 * d.h * d.k()),
            ))
        })
    }
}

/// `h_{t−1}` for `t = 1..T` as a `(T·B, H)` matrix: `h₀` from the initial state, then the
/// hidden half of each output row.
fn previous_hidden<T: WithDType>(d: Dims, s0: &[T], out: &[T]) -> Vec<T> {
    let (tn, b, h) = (d.t, d.b, d.h);
    let mut hprev = vec![T::from_f64(0.0); tn * b * h];
    for t in 0..tn {
        for r in 0..b {
            let src = if t == 0 {
                &s0[r * 2 * h..r * 2 * h + h]
            } else {
                &out[((t - 1) * b + r) * 2 * h..((t - 1) * b + r) * 2 * h + h]
            };
            hprev[(t * b + r) * h..(t * b + r + 1) * h].copy_from_slice(src);
        }
    }
    hprev
}

/// Back-propagation through time (the module docs' backward equations): from the packed
/// inputs `[xs | s0 | out]`, the output gradient `g` `(T, B, 2H)` and the weight, returns
/// `[∂xs | ∂s0 | ∂W]` flattened.
fn backward<T: WithDType>(d: Dims, saved: &Saved, packed: &[T], g: &[T], w: &[T]) -> Vec<T> {
    let (tn, b, i, h, k) = (d.t, d.b, d.i, d.h, d.k());
    let (ni, ns) = (tn * b * i, b * 2 * h);
    let xs = &packed[..ni];
    let s0 = &packed[ni..ni + ns];
    let out = &packed[ni + ns..];
    let zero = T::from_f64(0.0);
    let (w_ih, w_hh) = weight_views(d, w);
    let hprev = previous_hidden(d, s0, out);
    let mut da = vec![zero; tn * b * 4 * h];
    let mut dh = vec![zero; b * h]; // recurrent ∂h_{t} carried backwards
    let mut dc = vec![0.0f64; b * h];
    for t in (0..tn).rev() {
        let gt = &saved.gates[t * b * 4 * h..(t + 1) * b * 4 * h];
        let dat = &mut da[t * b * 4 * h..(t + 1) * b * 4 * h];
        for r in 0..b {
            for j in 0..h {
                let q = |n: usize| r * 4 * h + n * h + j;
                let (ig, fg, gg, og) = (gt[q(0)], gt[q(1)], gt[q(2)], gt[q(3)]);
                let cn = saved.cells[(t + 1) * b * h + r * h + j];
                let cp = saved.cells[t * b * h + r * h + j];
                let tc = cn.tanh();
                let go = &g[(t * b + r) * 2 * h..(t * b + r + 1) * 2 * h];
                let dht = go[j].to_f64() + dh[r * h + j].to_f64();
                let dct = go[h + j].to_f64() + dc[r * h + j] + dht * og * (1.0 - tc * tc);
                dat[q(0)] = T::from_f64(dct * gg * ig * (1.0 - ig));
                dat[q(1)] = T::from_f64(dct * cp * fg * (1.0 - fg));
                dat[q(2)] = T::from_f64(dct * ig * (1.0 - gg * gg));
                dat[q(3)] = T::from_f64(dht * tc * og * (1.0 - og));
                dc[r * h + j] = dct * fg;
            }
        }
        // ∂h_{t-1} = ∂a_t · W_hh
        gemm(&mut dh, h, MatRef::dense(dat, b, 4 * h), w_hh, false, true);
    }
    let mut res = vec![zero; ni + ns + 4 * h * k];
    let (dxs, rest) = res.split_at_mut(ni);
    let (ds0, dw) = rest.split_at_mut(ns);
    let da_m = MatRef::dense(&da, tn * b, 4 * h);
    if tn * b > 0 {
        gemm(dxs, i, da_m, w_ih, false, true);
        gemm(dw, k, da_m.t(), MatRef::dense(xs, tn * b, i), false, true);
        gemm(
            &mut dw[i..],
            k,
            da_m.t(),
            MatRef::dense(&hprev, tn * b, h),
            false,
            true,
        );
    }
    for row in 0..4 * h {
        let mut s = 0.0;
        for n in 0..tn * b {
            s += da[n * 4 * h + row].to_f64();
        }
        dw[row * k + i + h] = T::from_f64(s);
    }
    for r in 0..b {
        for j in 0..h {
            ds0[r * 2 * h + j] = dh[r * h + j];
            ds0[r * 2 * h + h + j] = T::from_f64(dc[r * h + j]);
        }
    }
    res
}

/// Runs an LSTM over a whole sequence: `xs` `(T, B, I)`, `state0 = [h₀ | c₀]` `(B, 2H)`,
/// packed weight `[W_ih | W_hh | b]` `(4H, I + H + 1)`; returns `[h_t | c_t]` `(T, B, 2H)`.
/// Differentiable in all three inputs (BPTT in the module docs).
///
/// # Errors
/// Inconsistent shapes, non-CPU device, dtypes other than f32/f64.
pub fn lstm_sequence(xs: &Tensor, state0: &Tensor, weight: &Tensor) -> candle_core::Result<Tensor> {
    let (xs, s0, w) = (xs.contiguous()?, state0.contiguous()?, weight.contiguous()?);
    let op = LstmSeq {
        saved: Mutex::new(None),
    };
    if super::grad_enabled() {
        xs.apply_op3(&s0, &w, op)
    } else {
        xs.apply_op3_no_bwd(&s0, &w, &op)
    }
}
