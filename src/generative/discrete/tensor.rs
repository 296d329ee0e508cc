//! A small dense N-dimensional `f64` tensor in row-major (C, numpy) order.
//!
//! pymdp stores every array as a numpy/JAX array in C order: the *last* axis varies
//! fastest. [`Tensor`] uses exactly the same layout, so a pymdp array written as nested
//! JSON lists flattens to [`Tensor::data`] in reading order, and the element
//! `A[o, s1, s2]` lives at `o * strides[0] + s1 * strides[1] + s2 * strides[2]`.
//!
//! ```
//! use actinf::generative::discrete::Tensor;
//! let t = Tensor::new(vec![2, 3], (0..6).map(f64::from).collect()).unwrap();
//! assert_eq!(t.get(&[1, 2]), 5.0);
//! assert_eq!(t.strides(), &[3, 1]);
//! ```

use crate::error::{Error, Result};

/// Dense row-major N-d array of `f64` (numpy C order, last axis fastest).
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    shape: Vec<usize>,
    strides: Vec<usize>,
    data: Vec<f64>,
}

/// Row-major strides of `shape` (`strides[last] == 1`).
pub fn row_major_strides(shape: &[usize]) -> Vec<usize> {
    let mut strides = vec![1usize; shape.len()];
    for i in (0..shape.len().saturating_sub(1)).rev() {
        strides[i] = strides[i + 1] * shape[i + 1];
    }
    strides
}

impl Tensor {
    /// Builds a tensor from a shape and row-major data.
    ///
    /// # Errors
    /// [`Error::Shape`] when `data.len()` differs from the product of `shape`.
    pub fn new(shape: Vec<usize>, data: Vec<f64>) -> Result<Self> {
        let n: usize = shape.iter().product();
        if n != data.len() {
            return Err(Error::Shape {
                what: "tensor data".into(),
                expected: format!("{n} elements for shape {shape:?}"),
                found: format!("{} elements", data.len()),
            });
        }
        let strides = row_major_strides(&shape);
        Ok(Self {
            shape,
            strides,
            data,
        })
    }

    /// A tensor of zeros.
    pub fn zeros(shape: Vec<usize>) -> Self {
        let n = shape.iter().product();
        let strides = row_major_strides(&shape);
        Self {
            shape,
            strides,
            data: vec![0.0; n],
        }
    }

    /// A tensor filled with `value`.
    pub fn filled(shape: Vec<usize>, value: f64) -> Self {
        let mut t = Self::zeros(shape);
        t.data.iter_mut().for_each(|x| *x = value);
        t
    }

    /// The shape (one entry per axis).
    pub fn shape(&self) -> &[usize] {
        &self.shape
    }

    /// Row-major strides.
    pub fn strides(&self) -> &[usize] {
        &self.strides
    }

    /// Number of axes.
    pub fn ndim(&self) -> usize {
        self.shape.len()
    }

    /// Total number of elements.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True when the tensor holds no element.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The flat row-major data.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// Mutable flat row-major data (the shape cannot change).
    pub fn data_mut(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// Consumes the tensor and returns its data.
    pub fn into_data(self) -> Vec<f64> {
        self.data
    }

    /// Flat offset of a multi-index (internal invariant: `idx` in range).
    pub fn offset(&self, idx: &[usize]) -> usize {
        debug_assert_eq!(idx.len(), self.shape.len());
        idx.iter().zip(&self.strides).map(|(i, s)| i * s).sum()
    }

    /// Element at a multi-index. Panics (internal invariant) if out of range.
    pub fn get(&self, idx: &[usize]) -> f64 {
        self.data[self.offset(idx)]
    }

    /// Sets the element at a multi-index.
    pub fn set(&mut self, idx: &[usize], value: f64) {
        let o = self.offset(idx);
        self.data[o] = value;
    }

    /// Applies `f` element-wise, returning a new tensor of the same shape.
    pub fn map(&self, f: impl Fn(f64) -> f64) -> Self {
        Self {
            shape: self.shape.clone(),
            strides: self.strides.clone(),
            data: self.data.iter().map(|&x| f(x)).collect(),
        }
    }

    /// The slice `T[..., k]` along the last axis (e.g. `B[f][..., u]`), as a new tensor
    /// with the last axis removed.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] when `k` exceeds the last axis, [`Error::Shape`] on a 0-d tensor.
    pub fn slice_last(&self, k: usize) -> Result<Self> {
        let Some(&n_last) = self.shape.last() else {
            return Err(Error::Shape {
                what: "slice_last".into(),
                expected: "at least one axis".into(),
                found: "0-d tensor".into(),
            });
        };
        if k >= n_last {
            return Err(Error::OutOfRange {
                what: "last-axis index".into(),
                index: k,
                bound: n_last,
            });
        }
        let shape = self.shape[..self.shape.len() - 1].to_vec();
        let data = self.data.iter().skip(k).step_by(n_last).copied().collect();
        Self::new(shape, data)
    }

    /// Sums over axis 0 for every trailing index: returns a vector of length
    /// `len() / shape[0]` (the column sums of a pymdp `A` / `B` tensor).
    pub fn sum_axis0(&self) -> Vec<f64> {
        let n0 = self.shape.first().copied().unwrap_or(1).max(1);
        let inner = self.data.len() / n0;
        let mut out = vec![0.0; inner];
        for o in 0..n0 {
            for (j, acc) in out.iter_mut().enumerate() {
                *acc += self.data[o * inner + j];
            }
        }
        out
    }

    /// Converts a flat offset back into a multi-index.
    pub fn unravel(&self, mut offset: usize) -> Vec<usize> {
        let mut idx = vec![0; self.shape.len()];
        for (i, s) in self.strides.iter().enumerate() {
            idx[i] = offset / s;
            offset %= s;
        }
        idx
    }

    /// Nested JSON list representation (numpy `tolist()`).
    pub fn to_json(&self) -> serde_json::Value {
        fn rec(shape: &[usize], data: &[f64]) -> serde_json::Value {
            if shape.is_empty() {
                return serde_json::json!(data[0]);
            }
            let inner: usize = shape[1..].iter().product();
            serde_json::Value::Array(
                (0..shape[0])
                    .map(|i| rec(&shape[1..], &data[i * inner..(i + 1) * inner]))
                    .collect(),
            )
        }
        rec(&self.shape, &self.data)
    }
}

/// Contracts `t` (shape `[lead, d_1, …, d_k]`) with one vector per trailing axis:
/// `out[i] = Σ_{j_1..j_k} t[i, j_1, …, j_k] · x_1[j_1] ⋯ x_k[j_k]`.
///
/// This is pymdp's `factor_dot(t, xs, keep_dims=(0,))`. Contraction is done axis by
/// axis from the last one, writing into `scratch` (resized as needed), so the cost is
/// `O(len(t))`.
pub fn contract_trailing(
    t: &[f64],
    shape: &[usize],
    xs: &[&[f64]],
    out: &mut [f64],
    scratch: &mut Vec<f64>,
) {
    debug_assert_eq!(shape.len(), xs.len() + 1);
    if xs.is_empty() {
        out.copy_from_slice(&t[..shape[0]]);
        return;
    }
    // First contraction reads from `t`; subsequent ones ping-pong inside `scratch`.
    let total: usize = shape.iter().product();
    let k = xs.len();
    let last = shape[k];
    let mut cur_len = total / last;
    scratch.clear();
    scratch.resize(cur_len * 2, 0.0);
    let (a, b) = scratch.split_at_mut(cur_len);
    matvec(t, xs[k - 1], a);
    let mut src_is_a = true;
    for ax in (1..k).rev() {
        let n = shape[ax];
        let x = xs[ax - 1];
        let next_len = cur_len / n;
        let (src, dst): (&[f64], &mut [f64]) = if src_is_a {
            (&a[..cur_len], &mut b[..next_len])
        } else {
            (&b[..cur_len], &mut a[..next_len])
        };
        matvec(src, x, dst);
        cur_len = next_len;
        src_is_a = !src_is_a;
    }
    let res = if src_is_a {
        &a[..cur_len]
    } else {
        &b[..cur_len]
    };
    out.copy_from_slice(res);
}

/// Dot product `Σ a_i b_i` (over the common length).
///
/// Uses AVX2+FMA when the CPU has them (runtime detection), otherwise four interleaved
/// scalar accumulators; either way the result differs from a left-to-right sum only by
/// rounding (a few ulps).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    #[cfg(target_arch = "x86_64")]
    {
        if n >= 8 && std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the required CPU features were detected at run time.
            return unsafe { dot_avx2(&a[..n], &b[..n]) };
        }
    }
    dot_scalar(&a[..n], &b[..n])
}

/// Matrix–vector product `out[r] = Σ_k m[r·n + k] x[k]` for a row-major matrix with
/// `n = x.len()` columns and `out.len()` rows (CPU-feature dispatch done once per call).
pub fn matvec(m: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    debug_assert!(m.len() >= out.len() * n);
    #[cfg(target_arch = "x86_64")]
    {
        if n >= 8 && std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the required CPU features were detected at run time.
            unsafe { matvec_avx2(m, x, out) };
            return;
        }
    }
    for (o, row) in out.iter_mut().zip(m.chunks_exact(n)) {
        *o = dot_scalar(row, x);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn matvec_avx2(m: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (o, row) in out.iter_mut().zip(m.chunks_exact(n)) {
        // SAFETY: this function is only called when avx2 and fma are available.
        *o = unsafe { dot_avx2(row, x) };
    }
}

/// Contraction over a leading axis: `out[r] = Σ_j x[j] · t[j · R + r]` with
/// `R = out.len()` and `j < x.len()` (a sequence of vectorisable `axpy`s; sums run over
/// `j` in order). `out` is overwritten. Terms with `x[j] = 0` are skipped (exactly what
/// adding them would give for finite `t`), so sparse beliefs cost less.
pub fn contract_leading(t: &[f64], x: &[f64], out: &mut [f64]) {
    debug_assert!(t.len() >= x.len() * out.len());
    #[cfg(target_arch = "x86_64")]
    {
        if out.len() >= 4
            && std::is_x86_feature_detected!("avx2")
            && std::is_x86_feature_detected!("fma")
        {
            // SAFETY: the required CPU features were detected at run time.
            unsafe { contract_leading_avx2(t, x, out) };
            return;
        }
    }
    contract_leading_generic(t, x, out);
}

#[inline(always)]
fn contract_leading_generic(t: &[f64], x: &[f64], out: &mut [f64]) {
    let r = out.len();
    out.iter_mut().for_each(|o| *o = 0.0);
    for (row, &w) in t.chunks_exact(r).zip(x) {
        if w == 0.0 {
            continue;
        }
        for (o, &v) in out.iter_mut().zip(row) {
            *o += w * v;
        }
    }
}

/// One register block of [`contract_leading_avx2`]: outputs `k..k + 4N` accumulated in `N`
/// registers over the whole `j` loop (one broadcast of `x[j]` feeds `N` independent FMAs,
/// so the loop is throughput- rather than latency-bound once `N ≥ 4`).
///
/// # Safety
/// AVX2 and FMA available; `k + 4N ≤ r`, `x.len() · r ≤` the length behind `pt` and
/// `k + 4N ≤` the length behind `po`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn leading_block<const N: usize>(
    pt: *const f64,
    x: &[f64],
    r: usize,
    k: usize,
    po: *mut f64,
) {
    use std::arch::x86_64::*;
    let mut acc = [_mm256_setzero_pd(); N];
    for (j, &xj) in x.iter().enumerate() {
        if xj == 0.0 {
            continue;
        }
        let w = _mm256_set1_pd(xj);
        // SAFETY: j < x.len() and k + 4N ≤ r, so j·r + k + 4N ≤ x.len()·r (caller).
        let row = unsafe { pt.add(j * r + k) };
        for (i, a) in acc.iter_mut().enumerate() {
            // SAFETY: 4i + 4 ≤ 4N, inside the row block (see above).
            *a = _mm256_fmadd_pd(w, unsafe { _mm256_loadu_pd(row.add(4 * i)) }, *a);
        }
    }
    for (i, a) in acc.iter().enumerate() {
        // SAFETY: k + 4N ≤ out.len() (caller).
        unsafe { _mm256_storeu_pd(po.add(k + 4 * i), *a) };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn contract_leading_avx2(t: &[f64], x: &[f64], out: &mut [f64]) {
    let r = out.len();
    let nj = x.len().min(t.len() / r.max(1));
    let x = &x[..nj];
    let pt = t.as_ptr();
    let po = out.as_mut_ptr();
    // Register blocks of up to 12 vectors (48 outputs): with 16 ymm registers that leaves
    // room for the broadcast and a load. Each output is still the FMA chain over j in
    // order, so the result does not depend on the blocking.
    const MAX: usize = 12;
    let nv = r / 4;
    let mut k = 0;
    // SAFETY (all calls): AVX2+FMA are enabled here; every block ends at k + 4N ≤ 4·nv ≤ r,
    // x.len() = nj ≤ t.len() / r and out.len() = r.
    unsafe {
        while nv - k / 4 >= MAX {
            leading_block::<MAX>(pt, x, r, k, po);
            k += 4 * MAX;
        }
        match nv - k / 4 {
            0 => {}
            1 => leading_block::<1>(pt, x, r, k, po),
            2 => leading_block::<2>(pt, x, r, k, po),
            3 => leading_block::<3>(pt, x, r, k, po),
            4 => leading_block::<4>(pt, x, r, k, po),
            5 => leading_block::<5>(pt, x, r, k, po),
            6 => leading_block::<6>(pt, x, r, k, po),
            7 => leading_block::<7>(pt, x, r, k, po),
            8 => leading_block::<8>(pt, x, r, k, po),
            9 => leading_block::<9>(pt, x, r, k, po),
            10 => leading_block::<10>(pt, x, r, k, po),
            _ => leading_block::<11>(pt, x, r, k, po),
        }
    }
    for kk in 4 * nv..r {
        let mut acc = 0.0;
        for (j, &xj) in x.iter().enumerate() {
            if xj == 0.0 {
                continue;
            }
            acc += xj * t[j * r + kk];
        }
        out[kk] = acc;
    }
}

fn dot_scalar(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    let mut acc = [0.0f64; 4];
    let chunks = n / 4;
    for i in 0..chunks {
        let k = 4 * i;
        acc[0] += a[k] * b[k];
        acc[1] += a[k + 1] * b[k + 1];
        acc[2] += a[k + 2] * b[k + 2];
        acc[3] += a[k + 3] * b[k + 3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for k in 4 * chunks..n {
        s += a[k] * b[k];
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn dot_avx2(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len();
    let (pa, pb) = (a.as_ptr(), b.as_ptr());
    let mut acc0 = _mm256_setzero_pd();
    let mut acc1 = _mm256_setzero_pd();
    let mut k = 0;
    while k + 8 <= n {
        // SAFETY: k + 8 <= n = a.len() = b.len(), so the unaligned loads are in bounds.
        unsafe {
            acc0 = _mm256_fmadd_pd(_mm256_loadu_pd(pa.add(k)), _mm256_loadu_pd(pb.add(k)), acc0);
            acc1 = _mm256_fmadd_pd(
                _mm256_loadu_pd(pa.add(k + 4)),
                _mm256_loadu_pd(pb.add(k + 4)),
                acc1,
            );
        }
        k += 8;
    }
    if k + 4 <= n {
        // SAFETY: as above, k + 4 <= n.
        unsafe {
            acc0 = _mm256_fmadd_pd(_mm256_loadu_pd(pa.add(k)), _mm256_loadu_pd(pb.add(k)), acc0);
        }
        k += 4;
    }
    let acc = _mm256_add_pd(acc0, acc1);
    let hi = _mm256_extractf128_pd(acc, 1);
    let lo = _mm256_castpd256_pd128(acc);
    let pair = _mm_add_pd(lo, hi);
    let mut s = _mm_cvtsd_f64(_mm_add_sd(pair, _mm_unpackhi_pd(pair, pair)));
    while k < n {
        s += a[k] * b[k];
        k += 1;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contract_matches_brute_force() {
        let shape = [3usize, 2, 4];
        let t: Vec<f64> = (0..24).map(|i| (i as f64) * 0.37 - 2.0).collect();
        let x1 = [0.3, 0.7];
        let x2 = [0.1, 0.2, 0.3, 0.4];
        let mut out = [0.0; 3];
        let mut scratch = Vec::new();
        contract_trailing(&t, &shape, &[&x1, &x2], &mut out, &mut scratch);
        for i in 0..3 {
            let mut s = 0.0;
            for j in 0..2 {
                for k in 0..4 {
                    s += t[i * 8 + j * 4 + k] * x1[j] * x2[k];
                }
            }
            assert!((s - out[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn dot_matches_naive_sum() {
        for n in [0usize, 1, 3, 4, 7, 8, 9, 20, 33] {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 1.3).cos()).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - naive).abs() < 1e-14, "n={n}");
            assert!((dot_scalar(&a, &b) - naive).abs() < 1e-14, "n={n}");
        }
    }

    #[test]
    fn contract_leading_matches_naive() {
        for r in [1usize, 3, 4, 5, 8, 11, 13, 28, 40, 47, 48, 52, 220] {
            let x: Vec<f64> = (0..7).map(|j| 0.1 + j as f64 * 0.05).collect();
            let t: Vec<f64> = (0..7 * r).map(|i| ((i * 37 % 101) as f64) * 0.01).collect();
            let mut out = vec![0.0; r];
            contract_leading(&t, &x, &mut out);
            for k in 0..r {
                let naive: f64 = (0..7).map(|j| x[j] * t[j * r + k]).sum();
                assert!((out[k] - naive).abs() < 1e-13, "r={r} k={k}");
            }
        }
    }

    #[test]
    fn slice_last_and_sums() {
        let t = Tensor::new(vec![2, 2, 2], vec![0.1, 0.2, 0.3, 0.4, 0.9, 0.8, 0.7, 0.6]).unwrap();
        let s = t.slice_last(1).unwrap();
        assert_eq!(s.shape(), &[2, 2]);
        assert_eq!(s.data(), &[0.2, 0.4, 0.8, 0.6]);
        let sums = t.sum_axis0();
        assert!((sums[0] - 1.0).abs() < 1e-12 && (sums[3] - 1.0).abs() < 1e-12);
        assert!(t.slice_last(2).is_err());
        assert!(Tensor::new(vec![2, 2], vec![0.0; 3]).is_err());
    }
}
