//! Wrapping 3-D grid helpers for the pose cells: circular index intervals
//! (the bounding box of the active cells), separable Gaussian kernels and
//! 1-D convolutions along one axis of a local buffer.
//!
//! The pose-cell activity is zero outside a small packet, so every operation
//! works on a local box around the active cells; an axis whose box covers the
//! whole grid is convolved circularly (wrap-around), otherwise linearly with
//! zeros outside, which is exact because the box carries a margin as wide as
//! the kernels' reach.

/// A circular interval `{start, start+1, …, start+len−1} mod dim` of indices on one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Arc {
    pub start: usize,
    pub len: usize,
}

impl Arc {
    /// The empty interval.
    pub const EMPTY: Arc = Arc { start: 0, len: 0 };

    /// The interval widened by `r` on both sides (capped at the whole axis).
    pub fn dilate(self, r: usize, dim: usize) -> Arc {
        if self.len == 0 {
            return self;
        }
        let len = (self.len + 2 * r).min(dim);
        if len == dim {
            return Arc { start: 0, len };
        }
        let start = (self.start + dim - (r % dim)) % dim;
        Arc { start, len }
    }

    /// Global index of local position `i`.
    #[inline]
    pub fn global(self, i: usize, dim: usize) -> usize {
        let g = self.start + i;
        if g >= dim { g - dim } else { g }
    }

    /// Local position of global index `g` (any integer), or `None` outside the interval.
    #[inline]
    pub fn local(self, g: isize, dim: usize) -> Option<usize> {
        let l = (g - self.start as isize).rem_euclid(dim as isize) as usize;
        (l < self.len).then_some(l)
    }

    /// The smallest circular interval containing every `true` index of `occ`
    /// (the complement of the longest circular run of `false`).
    pub fn covering(occ: &[bool]) -> Arc {
        let n = occ.len();
        let Some(t0) = occ.iter().position(|&b| b) else {
            return Arc::EMPTY;
        };
        let (mut best_gap, mut best_start, mut gap) = (0usize, t0, 0usize);
        for k in 1..=n {
            let i = (t0 + k) % n;
            if occ[i] {
                if gap > best_gap {
                    best_gap = gap;
                    best_start = i;
                }
                gap = 0;
            } else {
                gap += 1;
            }
        }
        if best_gap == 0 {
            return Arc { start: 0, len: n };
        }
        Arc {
            start: best_start,
            len: n - best_gap,
        }
    }

    /// Marks the interval's indices in `occ`.
    pub fn mark(self, occ: &mut [bool]) {
        let dim = occ.len();
        for i in 0..self.len {
            occ[self.global(i, dim)] = true;
        }
    }
}

/// A normalised 1-D Gaussian kernel of `size` taps (odd) and standard deviation
/// `sigma`: `w_d ∝ exp(−d²/(2σ²))`, `d = −r…r`. The product of three such
/// kernels is RatSLAM's normalised 3-D pose-cell weight cube.
pub(crate) fn gaussian_kernel(size: usize, sigma: f64) -> Vec<f64> {
    let r = (size / 2) as f64;
    let mut w: Vec<f64> = (0..size)
        .map(|i| {
            let d = i as f64 - r;
            (-d * d / (2.0 * sigma * sigma)).exp()
        })
        .collect();
    let s: f64 = w.iter().sum();
    w.iter_mut().for_each(|v| *v /= s);
    w
}

/// `dst = w ⋆ src` along `axis` of a local buffer with dimensions `dims`
/// (x fastest). `circular` wraps indices on that axis; otherwise entries
/// outside the buffer count as zero. `dst` is overwritten.
pub(crate) fn convolve_axis(
    src: &[f64],
    dst: &mut [f64],
    dims: [usize; 3],
    axis: usize,
    w: &[f64],
    circular: bool,
) {
    let [bx, by, bz] = dims;
    let n = bx * by * bz;
    debug_assert!(src.len() >= n && dst.len() >= n);
    let r = (w.len() / 2) as isize;
    let len = dims[axis] as isize;
    let dst = &mut dst[..n];
    dst.fill(0.0);
    // Source position along the axis for output position i and tap t, or None.
    let source = |i: isize, t: usize| -> Option<usize> {
        let j = i + t as isize - r;
        if circular {
            Some(j.rem_euclid(len) as usize)
        } else if (0..len).contains(&j) {
            Some(j as usize)
        } else {
            None
        }
    };
    match axis {
        0 => {
            for row in 0..by * bz {
                let s = &src[row * bx..(row + 1) * bx];
                let d = &mut dst[row * bx..(row + 1) * bx];
                for (i, out) in d.iter_mut().enumerate() {
                    let mut acc = 0.0;
                    for (t, wt) in w.iter().enumerate() {
                        if let Some(j) = source(i as isize, t) {
                            acc += wt * s[j];
                        }
                    }
                    *out = acc;
                }
            }
        }
        1 => {
            for z in 0..bz {
                for y in 0..by {
                    let o = (z * by + y) * bx;
                    for (t, wt) in w.iter().enumerate() {
                        if let Some(j) = source(y as isize, t) {
                            let so = (z * by + j) * bx;
                            let (d, s) = (&mut dst[o..o + bx], &src[so..so + bx]);
                            d.iter_mut().zip(s).for_each(|(a, b)| *a += wt * b);
                        }
                    }
                }
            }
        }
        _ => {
            let plane = bx * by;
            for z in 0..bz {
                let o = z * plane;
                for (t, wt) in w.iter().enumerate() {
                    if let Some(j) = source(z as isize, t) {
                        let so = j * plane;
                        let (d, s) = (&mut dst[o..o + plane], &src[so..so + plane]);
                        d.iter_mut().zip(s).for_each(|(a, b)| *a += wt * b);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covering_arc_handles_wrap() {
        let mut occ = vec![false; 10];
        occ[9] = true;
        occ[0] = true;
        occ[1] = true;
        assert_eq!(Arc::covering(&occ), Arc { start: 9, len: 3 });
        occ[5] = true; // gaps 2..5 (3) and 6..9 (3): either cover of length 7
        assert_eq!(Arc::covering(&occ).len, 7);
        assert_eq!(Arc::covering(&[false; 4]), Arc::EMPTY);
        assert_eq!(Arc::covering(&[true; 4]), Arc { start: 0, len: 4 });
        let a = Arc { start: 8, len: 3 }.dilate(1, 10);
        assert_eq!(a, Arc { start: 7, len: 5 });
        assert_eq!(a.global(4, 10), 1);
        assert_eq!(a.local(1, 10), Some(4));
        assert_eq!(a.local(-3, 10), Some(0));
        assert_eq!(a.local(3, 10), None);
    }

    #[test]
    fn kernel_is_normalised_and_symmetric() {
        let w = gaussian_kernel(7, 1.0);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        for i in 0..3 {
            assert_eq!(w[i], w[6 - i]);
        }
        assert!((w[2] / w[3] - (-0.5f64).exp()).abs() < 1e-15);
    }

    #[test]
    fn circular_convolution_conserves_mass_and_wraps() {
        let dims = [5, 4, 3];
        let mut src = vec![0.0; 60];
        src[0] = 1.0; // corner cell
        let w = gaussian_kernel(3, 1.0);
        let mut dst = vec![0.0; 60];
        for axis in 0..3 {
            convolve_axis(&src, &mut dst, dims, axis, &w, true);
            assert!((dst.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
        convolve_axis(&src, &mut dst, dims, 0, &w, true);
        assert_eq!(dst[4], w[0]); // wrapped to x = 4
        convolve_axis(&src, &mut dst, dims, 0, &w, false);
        assert_eq!(dst[4], 0.0);
        assert!((dst.iter().sum::<f64>() - (1.0 - w[0])).abs() < 1e-15);
    }
}
