//! Numerical helpers shared by every model: stable log-sum-exp and softmax,
//! special functions (log-gamma, digamma) needed by Dirichlet beliefs, and the Fast
//! Marching Method ([`fmm`]) for distance fields on grids (geodesics, planners).
//!
//! ```
//! use actinf::math::{softmax, ln_sum_exp};
//! let p = softmax(&[0.0, 0.0_f64.ln().max(-1e300), 1.0]);
//! assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
//! assert!((ln_sum_exp(&[0.0, 0.0]) - 2f64.ln()).abs() < 1e-15);
//! ```

pub mod fmm;
mod ln;
mod special;

pub use ln::{axpy_ln_floor, entropy_and_dots, ln_normal};

pub use special::{digamma, ln_beta, ln_gamma};

/// `ln Σ exp(x_i)`, computed stably by shifting by the maximum.
///
/// Returns `-inf` for an empty slice or when every entry is `-inf`.
pub fn ln_sum_exp(x: &[f64]) -> f64 {
    let m = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    m + x.iter().map(|v| (v - m).exp()).sum::<f64>().ln()
}

/// Softmax `σ(x)_i = exp(x_i − max x) / Σ_j exp(x_j − max x)`.
pub fn softmax(x: &[f64]) -> Vec<f64> {
    let mut out = x.to_vec();
    softmax_in_place(&mut out);
    out
}

/// In-place softmax of `x` (see [`softmax`]).
pub fn softmax_in_place(x: &mut [f64]) {
    let m = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut s = 0.0;
    for v in x.iter_mut() {
        *v = (*v - m).exp();
        s += *v;
    }
    for v in x.iter_mut() {
        *v /= s;
    }
}

/// The floor of every logarithm of a probability that may be zero: pymdp 1.x's
/// `MINVAL = jnp.finfo(float64).eps` (= `f64::EPSILON`, ≈ 2.2e-16), used by its
/// `log_stable`.
///
/// One floor for the whole crate — the discrete engine's `ln_stable`, the habits `ln E`
/// and the stochastic action selection of the generic [`Planner`](crate::planning::Planner)
/// — so that the generic planner and the pymdp-conformant discrete engine give the same
/// `q(π)` and the same action probabilities. (pymdp 0.x's numpy `spm_log_single` added
/// `1e-16` instead; pymdp 1.x, which the conformance fixtures come from, clamps at ε.)
pub const LN_FLOOR: f64 = f64::EPSILON;

/// Natural log clamped from below at `ln(eps)`: `ln(max(x, eps))`.
///
/// This is how zero probabilities enter log-space without producing `-inf`; with
/// `eps = `[`LN_FLOOR`] it is pymdp 1.0.4's `log_stable`
/// (`inference::discrete::ln_stable`).
pub fn ln_eps(x: f64, eps: f64) -> f64 {
    x.max(eps).ln()
}

/// Index of the first maximum of `x` (ties broken toward the lowest index,
/// like NumPy's and JAX's `argmax`). Returns `None` for an empty slice or if
/// any element is NaN.
pub fn argmax_first(x: &[f64]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, &v) in x.iter().enumerate() {
        if v.is_nan() {
            return None;
        }
        match best {
            Some((_, b)) if v <= b => {}
            _ => best = Some((i, v)),
        }
    }
    best.map(|(i, _)| i)
}

/// Mean and standard error of the mean (`s/√n`, with the unbiased sample
/// standard deviation `s`). The standard error is `NaN` for fewer than two
/// samples.
pub fn mean_and_std_error(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_normalises_and_is_shift_invariant() {
        let a = softmax(&[1.0, 2.0, 3.0]);
        let b = softmax(&[1001.0, 1002.0, 1003.0]);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-15);
        }
        assert!((a.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((a[2] / a[1] - 1f64.exp()).abs() < 1e-12);
    }

    #[test]
    fn argmax_takes_first_of_ties() {
        assert_eq!(argmax_first(&[1.0, 3.0, 3.0]), Some(1));
        assert_eq!(argmax_first(&[]), None);
        assert_eq!(argmax_first(&[1.0, f64::NAN]), None);
    }

    #[test]
    fn standard_error_of_known_sample() {
        let (m, se) = mean_and_std_error(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // s² = 5/3, se = sqrt(5/12)
        assert!((se - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
    }
}
