//! An inlinable natural logarithm for hot loops over probabilities.
//!
//! [`ln_normal`] is the classic fdlibm / FreeBSD `e_log.c` algorithm (argument reduction
//! to `[√2/2, √2)`, the odd series of `ln((1+s)/(1−s))` in `s = f/(2+f)` with a degree-14
//! minimax polynomial, `ln 2` split in two parts), error below 1 ulp. Unlike a call into
//! libm it is inlined, has no branches and lets the caller keep its accumulators in
//! registers; in the discrete EFE evaluator (an entropy `−Σ q ln q` per modality, time
//! step and policy prefix) that halves the cost of the outcome entropies.
//!
//! ```
//! use actinf::math::ln_normal;
//! for x in [f64::EPSILON, 1e-300, 0.3, 1.0, 2.5, 1e300] {
//!     assert!((ln_normal(x) - x.ln()).abs() <= 2.0 * f64::EPSILON * x.ln().abs().max(1e-300));
//! }
//! ```

// fdlibm's published decimal constants, kept digit for digit (they round to the same doubles)
#[allow(clippy::excessive_precision)]
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
#[allow(clippy::excessive_precision)]
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
#[allow(clippy::excessive_precision)]
const LG1: f64 = 6.666_666_666_666_735_130e-01;
#[allow(clippy::excessive_precision)]
const LG2: f64 = 3.999_999_999_940_941_908e-01;
#[allow(clippy::excessive_precision)]
const LG3: f64 = 2.857_142_874_366_239_149e-01;
#[allow(clippy::excessive_precision)]
const LG4: f64 = 2.222_219_843_214_978_396e-01;
#[allow(clippy::excessive_precision)]
const LG5: f64 = 1.818_357_216_161_805_012e-01;
#[allow(clippy::excessive_precision)]
const LG6: f64 = 1.531_383_769_920_937_332e-01;
#[allow(clippy::excessive_precision)]
const LG7: f64 = 1.479_819_860_511_658_591e-01;

/// `ln x` for a finite, **normal, positive** `x` (`x ≥ f64::MIN_POSITIVE`), within 1 ulp
/// of the exact value (fdlibm's algorithm, see the module docs).
///
/// Callers guarantee the domain (e.g. probabilities floored at `f64::EPSILON`); outside
/// it the result is meaningless (checked by a debug assertion only).
#[inline(always)]
pub fn ln_normal(x: f64) -> f64 {
    debug_assert!(x.is_finite() && x >= f64::MIN_POSITIVE, "ln_normal({x})");
    let bits = x.to_bits();
    let hx = (bits >> 32) as u32;
    let mut k = ((hx >> 20) as i32) - 1023;
    let mant_hi = hx & 0x000f_ffff;
    // i = 0x100000 when the mantissa is ≥ √2: then halve it and bump the exponent
    let i = (mant_hi + 0x95f64) & 0x0010_0000;
    k += (i >> 20) as i32;
    let m = f64::from_bits((u64::from(mant_hi | (i ^ 0x3ff0_0000)) << 32) | (bits & 0xffff_ffff));
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let dk = f64::from(k);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    dk * LN2_HI - ((hfsq - (s * (hfsq + r) + dk * LN2_LO)) - f)
}

/// One pass over a probability vector `q`: `(−Σ q ln max(q, ε), Σ q·a, Σ q·b)` with
/// `0 · ln 0 = 0` (an outcome entropy and two expected utilities). `ε` must be a normal
/// positive number (pymdp's floor is `f64::EPSILON`); `a` and `b` are at least as long as `q`.
///
/// Four lanes at a time with AVX2 (runtime detection) using the same log as
/// [`ln_normal`], otherwise one at a time; the sums are associated per lane, so the result
/// differs from a left-to-right sum by rounding only.
pub fn entropy_and_dots(q: &[f64], a: &[f64], b: &[f64], eps: f64) -> (f64, f64, f64) {
    debug_assert!(a.len() >= q.len() && b.len() >= q.len());
    debug_assert!(eps.is_finite() && eps >= f64::MIN_POSITIVE);
    #[cfg(target_arch = "x86_64")]
    {
        if q.len() >= 4 && std::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 was detected at run time; lengths checked above.
            return unsafe { entropy_and_dots_avx2(q, &a[..q.len()], &b[..q.len()], eps) };
        }
    }
    entropy_and_dots_scalar(q, a, b, eps, (0.0, 0.0, 0.0))
}

#[inline(always)]
fn entropy_and_dots_scalar(
    q: &[f64],
    a: &[f64],
    b: &[f64],
    eps: f64,
    init: (f64, f64, f64),
) -> (f64, f64, f64) {
    let (mut h, mut da, mut db) = init;
    for ((&x, &ya), &yb) in q.iter().zip(a).zip(b) {
        if x != 0.0 {
            h -= x * ln_normal(x.max(eps));
        }
        da += x * ya;
        db += x * yb;
    }
    (h, da, db)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn entropy_and_dots_avx2(q: &[f64], a: &[f64], b: &[f64], eps: f64) -> (f64, f64, f64) {
    use std::arch::x86_64::*;
    let n = q.len();
    let (pq, pa, pb) = (q.as_ptr(), a.as_ptr(), b.as_ptr());
    let veps = _mm256_set1_pd(eps);
    let (mut h, mut da, mut db) = (
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
    );
    let mut k = 0;
    while k + 4 <= n {
        // SAFETY: k + 4 ≤ n = q.len() = a.len() = b.len().
        let (x, ya, yb) = unsafe {
            (
                _mm256_loadu_pd(pq.add(k)),
                _mm256_loadu_pd(pa.add(k)),
                _mm256_loadu_pd(pb.add(k)),
            )
        };
        // SAFETY: AVX2 is enabled in this function.
        let ln = unsafe { ln4(_mm256_max_pd(x, veps)) };
        // x = 0 gives 0 · ln ε = 0, as the scalar guard
        h = _mm256_sub_pd(h, _mm256_mul_pd(x, ln));
        da = _mm256_add_pd(da, _mm256_mul_pd(x, ya));
        db = _mm256_add_pd(db, _mm256_mul_pd(x, yb));
        k += 4;
    }
    let hsum = |v: __m256d| {
        let mut t = [0.0f64; 4];
        // SAFETY: t has room for four doubles.
        unsafe { _mm256_storeu_pd(t.as_mut_ptr(), v) };
        (t[0] + t[1]) + (t[2] + t[3])
    };
    let init = (hsum(h), hsum(da), hsum(db));
    entropy_and_dots_scalar(&q[k..], &a[k..], &b[k..], eps, init)
}

/// [`ln_normal`] on four lanes (same operations, no FMA, so bit-identical lane by lane).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn ln4(xc: std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let one = _mm256_set1_pd(1.0);
    let two = _mm256_set1_pd(2.0);
    let half = _mm256_set1_pd(0.5);
    let mask_mant = _mm256_set1_epi64x(0x000f_ffff);
    let round = _mm256_set1_epi64x(0x95f64);
    let bit20 = _mm256_set1_epi64x(0x0010_0000);
    let one_hi = _mm256_set1_epi64x(0x3ff0_0000);
    let low32 = _mm256_set1_epi64x(0xffff_ffff);
    let magic = _mm256_set1_epi64x(0x4330_0000_0000_0000);
    // 2^52 + 1023: removes the magic and the exponent bias in one exact subtraction
    let unbias = _mm256_set1_pd(4_503_599_627_371_519.0);
    let c = |v: f64| _mm256_set1_pd(v);
    // ln_normal, lane-wise, with the same operations (no FMA) as the scalar version
    let bits = _mm256_castpd_si256(xc);
    let hx = _mm256_srli_epi64(bits, 32);
    let mant_hi = _mm256_and_si256(hx, mask_mant);
    let i = _mm256_and_si256(_mm256_add_epi64(mant_hi, round), bit20);
    let e = _mm256_add_epi64(_mm256_srli_epi64(hx, 20), _mm256_srli_epi64(i, 20));
    let new_hi = _mm256_or_si256(mant_hi, _mm256_xor_si256(i, one_hi));
    let m = _mm256_castsi256_pd(_mm256_or_si256(
        _mm256_slli_epi64(new_hi, 32),
        _mm256_and_si256(bits, low32),
    ));
    let f = _mm256_sub_pd(m, one);
    let s = _mm256_div_pd(f, _mm256_add_pd(two, f));
    let dk = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(e, magic)), unbias);
    let z = _mm256_mul_pd(s, s);
    let w = _mm256_mul_pd(z, z);
    let t1 = _mm256_mul_pd(
        w,
        _mm256_add_pd(
            c(LG2),
            _mm256_mul_pd(w, _mm256_add_pd(c(LG4), _mm256_mul_pd(w, c(LG6)))),
        ),
    );
    let t2 = _mm256_mul_pd(
        z,
        _mm256_add_pd(
            c(LG1),
            _mm256_mul_pd(
                w,
                _mm256_add_pd(
                    c(LG3),
                    _mm256_mul_pd(w, _mm256_add_pd(c(LG5), _mm256_mul_pd(w, c(LG7)))),
                ),
            ),
        ),
    );
    let r = _mm256_add_pd(t2, t1);
    let hfsq = _mm256_mul_pd(_mm256_mul_pd(half, f), f);
    let inner = _mm256_add_pd(
        _mm256_mul_pd(s, _mm256_add_pd(hfsq, r)),
        _mm256_mul_pd(dk, c(LN2_LO)),
    );
    _mm256_sub_pd(
        _mm256_mul_pd(dk, c(LN2_HI)),
        _mm256_sub_pd(_mm256_sub_pd(hfsq, inner), f),
    )
}

/// `out[i] += w · ln max(x[i], ε)` (the log-likelihood of a soft observation, row by
/// row), four lanes at a time with AVX2 when available, with [`ln_normal`]'s log.
/// `ε` must be a normal positive number; `out` at least as long as `x`.
pub fn axpy_ln_floor(w: f64, x: &[f64], eps: f64, out: &mut [f64]) {
    debug_assert!(out.len() >= x.len());
    debug_assert!(eps.is_finite() && eps >= f64::MIN_POSITIVE);
    let mut k = 0;
    #[cfg(target_arch = "x86_64")]
    {
        if x.len() >= 4 && std::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 was detected at run time; out.len() ≥ x.len().
            k = unsafe { axpy_ln_floor_avx2(w, x, eps, out) };
        }
    }
    for (o, &v) in out[k..].iter_mut().zip(&x[k..]) {
        *o += w * ln_normal(v.max(eps));
    }
}

/// The whole blocks of four of [`axpy_ln_floor`]; returns how many entries it did.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn axpy_ln_floor_avx2(w: f64, x: &[f64], eps: f64, out: &mut [f64]) -> usize {
    use std::arch::x86_64::*;
    let n = x.len().min(out.len());
    let (px, po) = (x.as_ptr(), out.as_mut_ptr());
    let (vw, veps) = (_mm256_set1_pd(w), _mm256_set1_pd(eps));
    let mut k = 0;
    while k + 4 <= n {
        // SAFETY: k + 4 ≤ n ≤ both lengths; AVX2 is enabled in this function.
        unsafe {
            let ln = ln4(_mm256_max_pd(_mm256_loadu_pd(px.add(k)), veps));
            let o = _mm256_add_pd(_mm256_loadu_pd(po.add(k)), _mm256_mul_pd(vw, ln));
            _mm256_storeu_pd(po.add(k), o);
        }
        k += 4;
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between two finite doubles of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn within_one_ulp_of_libm() {
        // a deterministic sweep over many binades, plus values near 1 and the ε floor
        let mut x = f64::MIN_POSITIVE;
        let mut worst = 0;
        while x < 1e300 {
            for k in 0..64 {
                let v = x * (1.0 + k as f64 / 64.0);
                let (a, b) = (ln_normal(v), v.ln());
                if b != 0.0 {
                    worst = worst.max(ulps(a, b));
                }
            }
            x *= 1.37;
        }
        for k in 1..2000 {
            let v = 1.0 + (k as f64 - 1000.0) * 1e-6;
            worst = worst.max(ulps(ln_normal(v), v.ln()));
        }
        assert!(worst <= 1, "worst {worst} ulps");
        // the vector path computes the same logs lane by lane
        let q: Vec<f64> = (0..37)
            .map(|i| {
                if i % 5 == 0 {
                    0.0
                } else {
                    (i as f64 * 0.37).sin().abs() * 1e-3f64.powi(i % 4)
                }
            })
            .collect();
        let a: Vec<f64> = (0..37).map(|i| i as f64 * 0.1 - 1.0).collect();
        let b: Vec<f64> = (0..37).map(|i| (i as f64).cos()).collect();
        let (h, da, db) = entropy_and_dots(&q, &a, &b, f64::EPSILON);
        let (h0, da0, db0) = entropy_and_dots_scalar(&q, &a, &b, f64::EPSILON, (0.0, 0.0, 0.0));
        let libm: f64 = -q
            .iter()
            .filter(|x| **x != 0.0)
            .map(|x| x * x.max(f64::EPSILON).ln())
            .sum::<f64>();
        let mut acc = vec![0.5; 37];
        axpy_ln_floor(2.0, &q, f64::EPSILON, &mut acc);
        for (o, x) in acc.iter().zip(&q) {
            assert_eq!(*o, 0.5 + 2.0 * ln_normal(x.max(f64::EPSILON)));
        }
        for (x, y) in [(h, h0), (da, da0), (db, db0), (h, libm)] {
            assert!((x - y).abs() <= 1e-15 * y.abs().max(1.0), "{x} vs {y}");
        }
        assert_eq!(ln_normal(1.0), 0.0);
        assert_eq!(ln_normal(f64::EPSILON), f64::EPSILON.ln());
    }
}
