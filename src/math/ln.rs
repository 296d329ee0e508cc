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

const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-01;
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
const LG1: f64 = 6.666_666_666_666_735_130e-01;
const LG2: f64 = 3.999_999_999_940_941_908e-01;
const LG3: f64 = 2.857_142_874_366_239_149e-01;
const LG4: f64 = 2.222_219_843_214_978_396e-01;
const LG5: f64 = 1.818_357_216_161_805_012e-01;
const LG6: f64 = 1.531_383_769_920_937_332e-01;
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
        assert_eq!(ln_normal(1.0), 0.0);
        assert_eq!(ln_normal(f64::EPSILON), f64::EPSILON.ln());
    }
}
