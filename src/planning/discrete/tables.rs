//! The model-dependent half of the closed-form EFE: everything [`EfeEvaluator`] needs that
//! depends on the model and the options but not on the beliefs, built once
//! ([`EfeTables::new`]) and shared (`Arc`) by evaluators and by the caching
//! [`ExactEfe`](super::ExactEfe).
//!
//! **Modality groups.** Modalities with the same `A_dependencies` are stacked into one
//! augmented likelihood per group, so that one leading-axis contraction per prediction gives
//! the outcomes of the whole group and one entropy pass its summed `H[qo]` and utilities.
//! A group's rows are laid out as
//!
//! `[qo blocks | ambiguity per modality | W·q blocks | Σ_o A⊙W per modality]`
//!
//! where each modality's block is `num_obs[m]` rows padded with zero rows to a multiple of 4
//! (zero likelihood rows give `qo = 0` exactly, adding `0 · ln ε = 0` to the entropy and
//! `0` to the utilities), the last two parts exist only with `pA`, and the total is padded
//! to a multiple of 4. The stack is stored with its axes permuted to
//! `[last dependency, other dependencies…, row]` so that every contraction is over the
//! leading axis (register-blocked AVX2 axpys of
//! [`contract_leading`](crate::generative::discrete::tensor::contract_leading)), and as a
//! dense or sparse [`LeadingOp`] by density.
//!
//! [`EfeEvaluator`]: super::EfeEvaluator

use super::dirichlet::kl_weights;
use super::options::EfeOptions;
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::leading::LeadingOp;
use crate::generative::discrete::stable::EPS;
use crate::math::axpy_ln_floor;

/// Modalities sharing one `A_dependencies` list, stacked (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct ModalityGroup {
    /// The shared dependencies (axis order of `A`).
    pub deps: Vec<usize>,
    /// The stacked, permuted likelihood `[last dep, other deps…, row]`.
    pub op: LeadingOp,
    /// Row width (multiple of 4).
    pub rows: usize,
    /// `qo` occupies rows `0..qo_len` (padded blocks); with `pA`, `W·q` occupies
    /// `w_off..w_off + qo_len` in the same layout.
    pub qo_len: usize,
    /// Ambiguities (one per modality) start here.
    pub amb_off: usize,
    /// Start of the `W·q` blocks (with `pA`).
    pub w_off: usize,
    /// Start of `Σ_o A⊙W` (one per modality, with `pA`).
    pub aw_off: usize,
    /// Number of modalities in the group.
    pub len: usize,
    /// Per time index (clamped to the longest time-indexed `C` of the group): the
    /// modalities' raw `C` rows, each padded with zeros like `qo`.
    pub c_raw: Vec<Vec<f64>>,
    /// The same for `ln softmax C`.
    pub c_ls: Vec<Vec<f64>>,
    /// Per time index: `Σ_m logsumexp(C[m][t])`.
    pub c_lse: Vec<f64>,
}

impl ModalityGroup {
    /// Row of `C` used at step `t` (JAX's clamped indexing, per group).
    pub fn c_row(&self, t: usize) -> usize {
        t.min(self.c_raw.len() - 1)
    }
}

/// Everything the evaluator precomputes from a model and options.
#[derive(Debug, Clone)]
pub(crate) struct EfeTables {
    pub opts: EfeOptions,
    pub groups: Vec<ModalityGroup>,
    pub has_pa: bool,
    /// per factor whose transition depends on other factors, per action: rows
    /// `[B (n); W (n); Σ_{s'} B⊙W (1)]` over the dependency axes (contracted from the
    /// trailing axes); empty for own-only factors
    pub aug_b: Vec<Vec<Vec<f64>>>,
    /// per factor whose transition depends on its own state only, per action: the same
    /// rows transposed to `[s, row]` (padded to a multiple of 4), dense or sparse
    pub b_ops: Vec<Vec<LeadingOp>>,
    pub rows_b: Vec<usize>,
    pub has_pb: bool,
}

fn logsumexp(x: &[f64]) -> f64 {
    let mx = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    mx + x.iter().map(|v| (v - mx).exp()).sum::<f64>().ln()
}

/// `H[o | s] = −Σ_o A[o, s] ln max(A[o, s], ε)` per column of a `[o, inner]` row-major
/// likelihood (`0 ln 0 = 0`), with the vectorised log of [`axpy_ln_floor`].
fn column_entropies(a: &[f64], no: usize) -> Vec<f64> {
    let inner = a.len() / no;
    let mut h = vec![0.0; inner];
    let mut ln = vec![0.0; inner];
    for row in a.chunks_exact(inner) {
        ln.fill(0.0);
        axpy_ln_floor(1.0, row, EPS, &mut ln);
        for ((hj, &x), &l) in h.iter_mut().zip(row).zip(&ln) {
            // x = 0 contributes 0 · ln ε = 0 (pymdp's 0 ln 0 = 0)
            *hj -= x * l;
        }
    }
    h
}

impl EfeTables {
    /// Precomputes the stacked likelihoods, preferences and transitions.
    ///
    /// # Errors
    /// [`Error::Config`] when `use_param_info_gain` is set but the model has neither
    /// `pA` nor `pB` (as pymdp).
    pub fn new(model: &DiscreteModel, opts: EfeOptions) -> Result<Self> {
        if opts.use_param_info_gain && model.pa.is_none() && model.pb.is_none() {
            return Err(Error::Config(
                "use_param_info_gain requires pA or pB in the model".into(),
            ));
        }
        let has_pa = model.pa.is_some();
        let has_pb = model.pb.is_some();
        // group modalities by dependency list, in order of first appearance
        let mut members: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
        for (m, deps) in model.a_dependencies.iter().enumerate() {
            match members.iter_mut().find(|(d, _)| d == deps) {
                Some((_, ms)) => ms.push(m),
                None => members.push((deps.clone(), vec![m])),
            }
        }
        let groups = members
            .into_iter()
            .map(|(deps, ms)| build_group(model, deps, &ms, has_pa))
            .collect();
        let mut aug_b = Vec::new();
        let mut b_ops = Vec::new();
        let mut rows_b = Vec::new();
        for (f, b) in model.b.iter().enumerate() {
            let n = model.num_states[f];
            let rows = if has_pb { 2 * n + 1 } else { n };
            let own_only = model.b_dependencies[f] == [f];
            let mut per_u = Vec::new();
            let mut ops = Vec::new();
            let nu = model.num_controls[f];
            let inner = b.len() / (n * nu);
            for u in 0..nu {
                // rows [B (n); W (n); Σ_{s'} B⊙W (1)] of B[f][…, u], read with stride nu
                let mut t = vec![0.0; rows * inner];
                for (k, v) in t[..n * inner].iter_mut().enumerate() {
                    *v = b.data()[k * nu + u];
                }
                if let Some(pb) = &model.pb {
                    let pbu = pb[f].slice_last(u).expect("u in range");
                    let w = kl_weights(pbu.data(), n);
                    t[n * inner..2 * n * inner].copy_from_slice(&w);
                    for j in 0..inner {
                        t[2 * n * inner + j] =
                            (0..n).map(|s| t[s * inner + j] * w[s * inner + j]).sum();
                    }
                }
                if own_only {
                    // [row, s] → [s, row], rows padded to a multiple of 4 (zeros)
                    let width = rows.div_ceil(4) * 4;
                    let mut tr = vec![0.0; width * inner];
                    for r in 0..rows {
                        for j in 0..inner {
                            tr[j * width + r] = t[r * inner + j];
                        }
                    }
                    ops.push(LeadingOp::new(tr, width));
                } else {
                    per_u.push(t);
                }
            }
            aug_b.push(per_u);
            b_ops.push(ops);
            rows_b.push(rows);
        }
        Ok(Self {
            opts,
            groups,
            has_pa,
            aug_b,
            b_ops,
            rows_b,
            has_pb,
        })
    }

    /// Widest row of any contraction (sizes the evaluator's scratch buffer).
    pub fn max_rows(&self) -> usize {
        self.groups
            .iter()
            .map(|g| g.rows)
            .chain(self.rows_b.iter().map(|r| r.div_ceil(4) * 4))
            .max()
            .unwrap_or(0)
    }
}

fn build_group(
    model: &DiscreteModel,
    deps: Vec<usize>,
    ms: &[usize],
    has_pa: bool,
) -> ModalityGroup {
    let pad = |n: usize| n.div_ceil(4) * 4;
    let inner: usize = deps.iter().map(|&d| model.num_states[d]).product();
    let mut qo_off = Vec::with_capacity(ms.len());
    let mut qo_len = 0;
    for &m in ms {
        qo_off.push(qo_len);
        qo_len += pad(model.num_obs[m]);
    }
    let amb_off = qo_len;
    let w_off = amb_off + ms.len();
    let aw_off = w_off + qo_len;
    let rows = pad(if has_pa { aw_off + ms.len() } else { w_off });
    // t[r · inner + j]: the stacked rows over the (row-major) dependency axes
    let mut t = vec![0.0; rows * inner];
    for (k, &m) in ms.iter().enumerate() {
        let a = model.a[m].data();
        let no = model.num_obs[m];
        let base = qo_off[k];
        t[base * inner..(base + no) * inner].copy_from_slice(a);
        let h = column_entropies(a, no);
        t[(amb_off + k) * inner..(amb_off + k + 1) * inner].copy_from_slice(&h);
        if let Some(pa) = &model.pa {
            let w = kl_weights(pa[m].data(), no);
            let wb = w_off + base;
            t[wb * inner..(wb + no) * inner].copy_from_slice(&w);
            for j in 0..inner {
                t[(aw_off + k) * inner + j] =
                    (0..no).map(|o| a[o * inner + j] * w[o * inner + j]).sum();
            }
        }
    }
    // permute [row, d_0, …, d_{k−1}] → [d_{k−1}, d_0, …, d_{k−2}, row]
    let n_last = model.num_states[*deps.last().expect("non-empty deps")];
    let n_other = inner / n_last;
    let mut perm = vec![0.0; t.len()];
    for r in 0..rows {
        for o in 0..n_other {
            for l in 0..n_last {
                perm[(l * n_other + o) * rows + r] = t[r * inner + o * n_last + l];
            }
        }
    }
    // preferences per time index, stacked like qo
    let c_rows: Vec<usize> = ms
        .iter()
        .map(|&m| model.c[m].len() / model.num_obs[m].max(1))
        .collect();
    let horizon = c_rows.iter().copied().max().unwrap_or(1).max(1);
    let mut c_raw = Vec::with_capacity(horizon);
    let mut c_ls = Vec::with_capacity(horizon);
    let mut c_lse = Vec::with_capacity(horizon);
    for t in 0..horizon {
        let mut raw = vec![0.0; qo_len];
        let mut ls = vec![0.0; qo_len];
        let mut lse_sum = 0.0;
        for (k, &m) in ms.iter().enumerate() {
            let no = model.num_obs[m];
            let row_t = t.min(c_rows[k] - 1);
            let c = &model.c[m].data()[row_t * no..(row_t + 1) * no];
            let lse = logsumexp(c);
            lse_sum += lse;
            for (o, &x) in c.iter().enumerate() {
                raw[qo_off[k] + o] = x;
                ls[qo_off[k] + o] = x - lse;
            }
        }
        c_raw.push(raw);
        c_ls.push(ls);
        c_lse.push(lse_sum);
    }
    ModalityGroup {
        deps,
        op: LeadingOp::new(perm, rows * n_other),
        rows,
        qo_len,
        amb_off,
        w_off,
        aw_off,
        len: ms.len(),
        c_raw,
        c_ls,
        c_lse,
    }
}
