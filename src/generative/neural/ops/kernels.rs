//! Low-level CPU kernels shared by the custom ops: a strided GEMM wrapper over the
//! `gemm` crate, `im2col` / `col2im`, and the thread count used by the ops.
//!
//! All buffers are dense row-major; the convolution column matrix of one image has shape
//! `(C·kh·kw, Ho·Wo)` with row index `(c·kh + i)·kw + j` and column index `oy·Wo + ox`, so that
//! `y = W · col` with `W` of shape `(O, C·kh·kw)` (Chellapilla et al. 2006, "High performance
//! convolutional neural networks for document processing").

use candle_core::WithDType;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

static NUM_THREADS: AtomicUsize = AtomicUsize::new(0);

/// Number of threads the custom ops use: the value given to
/// [`set_num_threads`](crate::generative::neural::set_num_threads), else `RAYON_NUM_THREADS`,
/// else the number of physical cores (candle's rule).
pub fn num_threads() -> usize {
    match NUM_THREADS.load(Ordering::Relaxed) {
        0 => candle_core::utils::get_num_threads().max(1),
        n => n,
    }
}

pub(crate) fn store_num_threads(n: usize) {
    NUM_THREADS.store(n, Ordering::Relaxed);
}

/// A strided read-only matrix view: element `(r, c)` is at `ptr[r·rs + c·cs]`.
#[derive(Clone, Copy)]
pub(crate) struct MatRef<'a, T> {
    pub data: &'a [T],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a, T> MatRef<'a, T> {
    /// Row-major dense view.
    pub fn dense(data: &'a [T], rows: usize, cols: usize) -> Self {
        Self {
            data,
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }
    /// The transposed view (no copy).
    pub fn t(self) -> Self {
        Self {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
        }
    }
    fn check(&self) {
        if self.rows > 0 && self.cols > 0 {
            let last = (self.rows - 1) * self.rs + (self.cols - 1) * self.cs;
            assert!(last < self.data.len(), "MatRef out of bounds");
        }
    }
}

/// `dst (m×n, row-major, row stride dst_rs) (+)= a (m×k) · b (k×n)`.
///
/// `accumulate = false` overwrites `dst`; `true` adds to it. `parallel` lets the GEMM
/// split the work over [`num_threads`] rayon tasks.
pub(crate) fn gemm<T: WithDType>(
    dst: &mut [T],
    dst_rs: usize,
    a: MatRef<'_, T>,
    b: MatRef<'_, T>,
    accumulate: bool,
    parallel: bool,
) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(b.rows, k, "gemm inner dimensions");
    if m == 0 || n == 0 {
        return;
    }
    assert!((m - 1) * dst_rs + n <= dst.len(), "gemm dst out of bounds");
    if k == 0 {
        if !accumulate {
            for r in 0..m {
                dst[r * dst_rs..r * dst_rs + n].fill(T::from_f64(0.0));
            }
        }
        return;
    }
    a.check();
    b.check();
    let threads = num_threads();
    let par = if parallel && threads > 1 {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    };
    // SAFETY: all three views were bounds-checked above; dst does not alias a or b because
    // it is borrowed mutably while they are borrowed shared.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            dst_rs as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            T::from_f64(1.0),
            T::from_f64(1.0),
            false,
            false,
            false,
            par,
        )
    }
}

/// Geometry of a 2-D convolution on one image (dilation 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ConvGeom {
    pub c: usize,
    pub h: usize,
    pub w: usize,
    pub kh: usize,
    pub kw: usize,
    pub sh: usize,
    pub sw: usize,
    pub ph: usize,
    pub pw: usize,
    pub ho: usize,
    pub wo: usize,
}

impl ConvGeom {
    /// Output size `floor((H + 2p − k)/s) + 1`; `None` when the kernel does not fit.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        c: usize,
        h: usize,
        w: usize,
        kh: usize,
        kw: usize,
        sh: usize,
        sw: usize,
        ph: usize,
        pw: usize,
    ) -> Option<Self> {
        if sh == 0 || sw == 0 || kh == 0 || kw == 0 || h + 2 * ph < kh || w + 2 * pw < kw {
            return None;
        }
        let ho = (h + 2 * ph - kh) / sh + 1;
        let wo = (w + 2 * pw - kw) / sw + 1;
        Some(Self {
            c,
            h,
            w,
            kh,
            kw,
            sh,
            sw,
            ph,
            pw,
            ho,
            wo,
        })
    }
    pub fn col_rows(&self) -> usize {
        self.c * self.kh * self.kw
    }
    pub fn col_cols(&self) -> usize {
        self.ho * self.wo
    }
    /// Range of output columns `ox` whose input column `ox·s − p + j` lies in `[0, w)`.
    pub(crate) fn valid_range(
        out: usize,
        inp: usize,
        s: usize,
        p: usize,
        j: usize,
    ) -> (usize, usize) {
        // ox·s + j ≥ p  ⇔ ox ≥ ceil((p − j)/s);  ox·s + j − p ≤ inp − 1.
        let lo = if j >= p { 0 } else { (p - j).div_ceil(s) };
        let hi = if inp + p < j + 1 {
            0
        } else {
            ((inp + p - j - 1) / s + 1).min(out)
        };
        (lo.min(hi), hi)
    }
}

/// Fills one row segment: `dst[oy·Wo + ox] = x_c[oy·sh − ph + i, ox·sw − pw + j]` (0 outside).
fn im2col_row<T: WithDType>(xc: &[T], g: &ConvGeom, i: usize, j: usize, dst: &mut [T]) {
    let zero = T::from_f64(0.0);
    let (lo, hi) = ConvGeom::valid_range(g.wo, g.w, g.sw, g.pw, j);
    for oy in 0..g.ho {
        let d = &mut dst[oy * g.wo..(oy + 1) * g.wo];
        let iy = (oy * g.sh + i) as isize - g.ph as isize;
        if iy < 0 || iy >= g.h as isize {
            d.fill(zero);
            continue;
        }
        let src = &xc[iy as usize * g.w..(iy as usize + 1) * g.w];
        d[..lo].fill(zero);
        d[hi..].fill(zero);
        if g.sw == 1 {
            let ix0 = lo + j - g.pw;
            d[lo..hi].copy_from_slice(&src[ix0..ix0 + hi - lo]);
        } else {
            for (ox, v) in d[lo..hi].iter_mut().enumerate() {
                *v = src[(ox + lo) * g.sw + j - g.pw];
            }
        }
    }
}

/// The adjoint of [`im2col_row`]: adds `src` into channel plane `dc`.
fn col2im_row<T: WithDType>(src: &[T], g: &ConvGeom, i: usize, j: usize, dc: &mut [T]) {
    let (lo, hi) = ConvGeom::valid_range(g.wo, g.w, g.sw, g.pw, j);
    for oy in 0..g.ho {
        let iy = (oy * g.sh + i) as isize - g.ph as isize;
        if iy < 0 || iy >= g.h as isize {
            continue;
        }
        let s = &src[oy * g.wo..(oy + 1) * g.wo];
        let d = &mut dc[iy as usize * g.w..(iy as usize + 1) * g.w];
        if g.sw == 1 {
            let ix0 = lo + j - g.pw;
            for (dv, sv) in d[ix0..ix0 + hi - lo].iter_mut().zip(&s[lo..hi]) {
                *dv += *sv;
            }
        } else {
            for ox in lo..hi {
                d[ox * g.sw + j - g.pw] += s[ox];
            }
        }
    }
}

/// Batched im2col: fills `col` of shape `(C·kh·kw, N·Ho·Wo)` from `x` `(N, C, H, W)`;
/// column `n·Ho·Wo + oy·Wo + ox` belongs to image `n`. Parallel over rows.
pub(crate) fn im2col<T: WithDType>(x: &[T], n: usize, g: &ConvGeom, col: &mut [T]) {
    let (hw_in, hw) = (g.h * g.w, g.col_cols());
    let ld = n * hw;
    if ld == 0 {
        return;
    }
    let kk = g.kh * g.kw;
    col.par_chunks_mut(ld).enumerate().for_each(|(r, row)| {
        let (c, i, j) = (r / kk, (r % kk) / g.kw, r % g.kw);
        for b in 0..n {
            let xc = &x[(b * g.c + c) * hw_in..(b * g.c + c + 1) * hw_in];
            im2col_row(xc, g, i, j, &mut row[b * hw..(b + 1) * hw]);
        }
    });
}

/// Batched col2im, the adjoint of [`im2col`]: accumulates `col` `(C·kh·kw, N·Ho·Wo)` into
/// `dx` `(N, C, H, W)` (zero it first). Parallel over `(n, c)` planes, so no write conflicts.
pub(crate) fn col2im<T: WithDType>(col: &[T], n: usize, g: &ConvGeom, dx: &mut [T]) {
    let (hw_in, hw) = (g.h * g.w, g.col_cols());
    let ld = n * hw;
    if hw_in == 0 || ld == 0 {
        return;
    }
    dx.par_chunks_mut(hw_in).enumerate().for_each(|(q, plane)| {
        let (b, c) = (q / g.c, q % g.c);
        for i in 0..g.kh {
            for j in 0..g.kw {
                let r = (c * g.kh + i) * g.kw + j;
                col2im_row(&col[r * ld + b * hw..r * ld + (b + 1) * hw], g, i, j, plane);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct (naive) convolution of one image for reference.
    fn im2col_naive(x: &[f64], g: &ConvGeom) -> Vec<f64> {
        let mut col = vec![0.0; g.col_rows() * g.col_cols()];
        for c in 0..g.c {
            for i in 0..g.kh {
                for j in 0..g.kw {
                    let row = (c * g.kh + i) * g.kw + j;
                    for oy in 0..g.ho {
                        for ox in 0..g.wo {
                            let iy = (oy * g.sh + i) as isize - g.ph as isize;
                            let ix = (ox * g.sw + j) as isize - g.pw as isize;
                            if iy >= 0 && ix >= 0 && (iy as usize) < g.h && (ix as usize) < g.w {
                                col[row * g.col_cols() + oy * g.wo + ox] =
                                    x[(c * g.h + iy as usize) * g.w + ix as usize];
                            }
                        }
                    }
                }
            }
        }
        col
    }

    #[test]
    fn im2col_matches_naive_and_col2im_is_adjoint() {
        for &(h, w, k, s, p) in &[
            (5, 7, 3, 1, 1),
            (15, 20, 3, 2, 1),
            (6, 5, 3, 2, 0),
            (4, 4, 1, 1, 0),
            (7, 9, 5, 3, 2),
            (3, 3, 3, 1, 2),
        ] {
            let g = ConvGeom::new(2, h, w, k, k, s, s, p, p).unwrap();
            let x: Vec<f64> = (0..2 * h * w).map(|i| (i as f64 * 0.37).sin()).collect();
            let mut col = vec![f64::NAN; g.col_rows() * g.col_cols()];
            im2col(&x, 1, &g, &mut col);
            assert_eq!(col, im2col_naive(&x, &g), "im2col {h}x{w} k{k} s{s} p{p}");
            // Batch of two (the same image twice then its negative): columns interleave per row.
            let x2: Vec<f64> = x.iter().copied().chain(x.iter().map(|v| -v)).collect();
            let mut col2 = vec![f64::NAN; 2 * col.len()];
            im2col(&x2, 2, &g, &mut col2);
            let hw = g.col_cols();
            for r in 0..g.col_rows() {
                for q in 0..hw {
                    assert_eq!(col2[r * 2 * hw + q], col[r * hw + q]);
                    assert_eq!(col2[r * 2 * hw + hw + q], -col[r * hw + q]);
                }
            }
            // <im2col x, y> == <x, col2im y>
            let y: Vec<f64> = (0..col.len()).map(|i| (i as f64 * 0.11).cos()).collect();
            let mut dx = vec![0.0; x.len()];
            col2im(&y, 1, &g, &mut dx);
            let lhs: f64 = col.iter().zip(&y).map(|(a, b)| a * b).sum();
            let rhs: f64 = x.iter().zip(&dx).map(|(a, b)| a * b).sum();
            assert!(
                (lhs - rhs).abs() < 1e-9 * lhs.abs().max(1.0),
                "adjoint {lhs} {rhs}"
            );
        }
    }

    #[test]
    fn gemm_matches_naive_with_transposes() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f64> = (0..m * k).map(|i| i as f64 * 0.5 - 3.0).collect();
        let b: Vec<f64> = (0..k * n).map(|i| (i as f64).sqrt()).collect();
        let mut c = vec![1.0; m * n];
        gemm(
            &mut c,
            n,
            MatRef::dense(&a, m, k),
            MatRef::dense(&b, k, n),
            true,
            true,
        );
        // b^T stored as n×k, use its transpose view.
        let bt: Vec<f64> = (0..n * k).map(|i| b[(i % k) * n + i / k]).collect();
        let mut c2 = vec![0.0; m * n];
        gemm(
            &mut c2,
            n,
            MatRef::dense(&a, m, k),
            MatRef::dense(&bt, n, k).t(),
            false,
            false,
        );
        for r in 0..m {
            for cc in 0..n {
                let want: f64 = (0..k).map(|t| a[r * k + t] * b[t * n + cc]).sum();
                assert!((c[r * n + cc] - 1.0 - want).abs() < 1e-9);
                assert!((c2[r * n + cc] - want).abs() < 1e-9);
            }
        }
    }
}
