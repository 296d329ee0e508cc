//! Leading-axis contraction operators, stored dense or sparse by density.
//!
//! A [`LeadingOp`] holds a matrix `T[j, r]` (`j < lead`, `r < width`, row-major) and
//! computes `out[r] = Σ_j x[j] · T[j, r]` — the contraction of a likelihood or transition
//! tensor with a belief over its leading axis. Tabular POMDPs often have very sparse
//! `A` and `B` (a deterministic move has one non-zero per column), so the operator keeps
//! `T` in compressed-row form (non-zeros of each `j`; a plain `(index, value)` per `j`
//! when no row has more than one, as for a deterministic transition) when at most
//! [`SPARSE_MAX_DENSITY`] of its entries are non-zero, and as a dense array
//! (register-blocked AVX2 axpys of [`contract_leading`]) otherwise. Either way rows with `x[j] = 0` are skipped, which
//! matters for the (often one-hot) beliefs of planning rollouts.
//!
//! Both forms add the terms of each `out[r]` in increasing `j`; the sparse form skips exact
//! zeros and multiplies and adds separately where the dense form fuses them (FMA), so the
//! two agree to rounding (a few ulps), never more.
//!
//! ```
//! use actinf::generative::discrete::leading::LeadingOp;
//! // T (lead 2, width 10): a deterministic map, one non-zero per row → sparse
//! let mut t = vec![0.0; 20];
//! t[0] = 1.0; // T[0, 0]
//! t[10 + 9] = 2.0; // T[1, 9]
//! let op = LeadingOp::new(t.clone(), 10);
//! assert!(op.is_sparse());
//! let mut out = [0.0; 10];
//! op.apply(&[0.5, 0.25], &mut out);
//! assert_eq!((out[0], out[9], out[1..9].iter().sum::<f64>()), (0.5, 0.5, 0.0));
//! // the dense form gives the same numbers
//! let mut dense_out = [0.0; 10];
//! LeadingOp::dense(t, 10).apply(&[0.5, 0.25], &mut dense_out);
//! assert_eq!(out, dense_out);
//! ```

use super::tensor::contract_leading;

/// Largest fraction of non-zero entries for which [`LeadingOp::new`] chooses the sparse
/// form. Dense AVX2 does about eight multiply-adds per cycle, a sparse term (index load
/// and scattered update) about one, and planning beliefs are rarely exactly sparse (pymdp's
/// ε floor), so the sparse form pays off below roughly one non-zero in ten (a deterministic
/// transition: one per column).
pub const SPARSE_MAX_DENSITY: f64 = 0.1;

#[derive(Debug, Clone, PartialEq)]
enum Repr {
    Dense(Vec<f64>),
    Sparse {
        /// `ptr[j]..ptr[j + 1]` indexes the non-zeros of row `j`.
        ptr: Vec<u32>,
        idx: Vec<u32>,
        val: Vec<f64>,
    },
    /// At most one non-zero per row (a deterministic map): `T[j, idx[j]] = val[j]`
    /// (`val[j] = 0` for an empty row).
    OnePerRow {
        idx: Vec<u32>,
        val: Vec<f64>,
    },
}

/// `out[r] = Σ_j x[j] · T[j, r]` with `T` dense or sparse (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct LeadingOp {
    lead: usize,
    width: usize,
    repr: Repr,
}

impl LeadingOp {
    /// Chooses the form by density (sparse when at most [`SPARSE_MAX_DENSITY`] of the
    /// entries are non-zero). `data` is `T` row-major with `width` columns; `width > 0`
    /// and `data.len()` a multiple of it are internal invariants.
    pub fn new(data: Vec<f64>, width: usize) -> Self {
        let nnz = data.iter().filter(|v| **v != 0.0).count();
        if (nnz as f64) <= SPARSE_MAX_DENSITY * data.len() as f64 {
            Self::sparse(&data, width)
        } else {
            Self::dense(data, width)
        }
    }

    /// The dense form.
    pub fn dense(data: Vec<f64>, width: usize) -> Self {
        assert!(width > 0 && data.len() % width == 0, "LeadingOp: bad width");
        Self {
            lead: data.len() / width,
            width,
            repr: Repr::Dense(data),
        }
    }

    /// The sparse form: compressed rows, or one `(index, value)` per row when no row has
    /// more than one non-zero (deterministic transitions; no inner loop).
    pub fn sparse(data: &[f64], width: usize) -> Self {
        assert!(width > 0 && data.len() % width == 0, "LeadingOp: bad width");
        let lead = data.len() / width;
        if data
            .chunks_exact(width)
            .all(|row| row.iter().filter(|v| **v != 0.0).count() <= 1)
        {
            let (idx, val) = data
                .chunks_exact(width)
                .map(|row| match row.iter().position(|v| *v != 0.0) {
                    Some(r) => (r as u32, row[r]),
                    None => (0, 0.0),
                })
                .unzip();
            return Self {
                lead,
                width,
                repr: Repr::OnePerRow { idx, val },
            };
        }
        let mut ptr = Vec::with_capacity(lead + 1);
        let mut idx = Vec::new();
        let mut val = Vec::new();
        ptr.push(0);
        for row in data.chunks_exact(width) {
            for (r, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    idx.push(r as u32);
                    val.push(v);
                }
            }
            ptr.push(idx.len() as u32);
        }
        Self {
            lead,
            width,
            repr: Repr::Sparse { ptr, idx, val },
        }
    }

    /// Length of the contracted (leading) axis.
    pub fn lead(&self) -> usize {
        self.lead
    }

    /// Length of the output.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Whether the sparse form is in use.
    pub fn is_sparse(&self) -> bool {
        !matches!(self.repr, Repr::Dense(_))
    }

    /// `out[r] = Σ_j x[j] · T[j, r]`; `out` is overwritten. Rows with `x[j] = 0` are
    /// skipped. Internal invariants: `x.len() == lead()`, `out.len() == width()`.
    ///
    /// Complexity: `O(width + nnz of the rows with x[j] ≠ 0)`.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        debug_assert_eq!(x.len(), self.lead);
        debug_assert_eq!(out.len(), self.width);
        match &self.repr {
            Repr::Dense(t) => contract_leading(t, x, out),
            Repr::Sparse { ptr, idx, val } => {
                // the unchecked accesses below rely on these (and on `sparse`'s construction:
                // ptr non-decreasing, ptr[lead] = idx.len() = val.len(), every idx < width)
                assert!(out.len() >= self.width && ptr.len() == self.lead + 1);
                out.fill(0.0);
                for (j, &w) in x.iter().enumerate().take(self.lead) {
                    if w == 0.0 {
                        continue;
                    }
                    let (a, b) = (ptr[j] as usize, ptr[j + 1] as usize);
                    for k in a..b {
                        // SAFETY: a ≤ k < b ≤ idx.len() = val.len() and idx[k] < width ≤
                        // out.len() (see above).
                        unsafe {
                            let r = *idx.get_unchecked(k) as usize;
                            *out.get_unchecked_mut(r) += w * *val.get_unchecked(k);
                        }
                    }
                }
            }
            Repr::OnePerRow { idx, val } => {
                // every idx < width (construction); lengths checked here
                assert!(
                    out.len() >= self.width && idx.len() == self.lead && val.len() == self.lead
                );
                out.fill(0.0);
                for ((&w, &r), &v) in x.iter().zip(idx).zip(val) {
                    if w != 0.0 {
                        // SAFETY: r < width ≤ out.len() (see above).
                        unsafe { *out.get_unchecked_mut(r as usize) += w * v };
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(t: &[f64], width: usize, x: &[f64]) -> Vec<f64> {
        (0..width)
            .map(|r| {
                x.iter()
                    .enumerate()
                    .map(|(j, w)| w * t[j * width + r])
                    .sum()
            })
            .collect()
    }

    #[test]
    fn dense_and_sparse_agree_with_naive() {
        for width in [1usize, 3, 4, 9, 25, 28] {
            let lead = 7;
            // ~ one entry in five non-zero, some belief entries exactly zero
            let t: Vec<f64> = (0..lead * width)
                .map(|i| {
                    if (i * 7919) % 5 == 0 {
                        0.1 + (i % 13) as f64 * 0.07
                    } else {
                        0.0
                    }
                })
                .collect();
            let x: Vec<f64> = (0..lead)
                .map(|j| {
                    if j % 3 == 1 {
                        0.0
                    } else {
                        0.05 + j as f64 * 0.1
                    }
                })
                .collect();
            let want = naive(&t, width, &x);
            for op in [
                LeadingOp::dense(t.clone(), width),
                LeadingOp::sparse(&t, width),
            ] {
                let mut out = vec![f64::NAN; width];
                op.apply(&x, &mut out);
                for (a, b) in out.iter().zip(&want) {
                    assert!((a - b).abs() <= 1e-15 * b.abs().max(1.0), "width {width}");
                }
                assert_eq!(op.lead(), lead);
                assert_eq!(op.width(), width);
            }
        }
    }

    #[test]
    fn one_per_row_form_agrees_with_naive() {
        // a deterministic map with a merge (rows 0 and 1 → column 2) and an empty row (3)
        let (lead, width) = (5, 8);
        let mut t = vec![0.0; lead * width];
        t[2] = 1.0;
        t[width + 2] = 0.5;
        t[2 * width + 7] = 1.0;
        t[4 * width] = 2.0;
        let op = LeadingOp::sparse(&t, width);
        assert!(op.is_sparse());
        assert!(matches!(op.repr, Repr::OnePerRow { .. }));
        let x = [0.1, 0.2, 0.0, 0.3, 0.4];
        let mut out = vec![f64::NAN; width];
        op.apply(&x, &mut out);
        assert_eq!(out, naive(&t, width, &x));
    }

    #[test]
    fn form_follows_density() {
        let mut t = vec![0.0; 100];
        t[3] = 1.0;
        assert!(LeadingOp::new(t.clone(), 10).is_sparse());
        t.iter_mut().for_each(|v| *v = 0.5);
        assert!(!LeadingOp::new(t, 10).is_sparse());
    }
}
