//! pymdp's numerical guards, shared by the discrete model, inference and planning.
//!
//! `ln_stable(x) = ln max(x, ε)` with ε = [`EPS`] (`f64::EPSILON`, pymdp's `MINVAL`), and
//! `0 · ln 0 = 0` in entropies and expected log-likelihoods (jax `xlogy` on a clipped
//! argument).

/// pymdp's `MINVAL = jnp.finfo(float).eps`: the crate-wide probability floor
/// [`crate::math::LN_FLOOR`] under the name the discrete engine's formulas use.
pub const EPS: f64 = crate::math::LN_FLOOR;

/// `ln max(x, ε)` (pymdp's `log_stable`): [`crate::math::ln_eps`] at [`EPS`].
#[inline]
pub fn ln_stable(x: f64) -> f64 {
    crate::math::ln_eps(x, EPS)
}

/// `x · ln max(y, ε)` with `0 · (anything) = 0` (jax `xlogy` on a clipped argument).
#[inline]
pub fn xlogy_stable(x: f64, y: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x * ln_stable(y) }
}

/// Entropy `H(p) = −Σ p ln max(p, ε)` (pymdp's `stable_entropy`).
pub fn entropy(p: &[f64]) -> f64 {
    -p.iter().map(|&x| xlogy_stable(x, x)).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guards_follow_pymdp() {
        assert_eq!(xlogy_stable(0.0, 0.0), 0.0);
        assert_eq!(ln_stable(0.0), EPS.ln());
        assert!((entropy(&[0.5, 0.5, 0.0]) - 2f64.ln()).abs() < 1e-15);
    }
}
