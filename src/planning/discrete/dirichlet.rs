//! Dirichlet information-gain weights for parameter novelty.
//!
//! Observing one count of outcome `o` in column `s` turns `Dir(a_{·s})` into
//! `Dir(a_{·s} + e_o)`, and the information gained is exactly
//!
//! `KL[Dir(a + e_o) ‖ Dir(a)] = ln a₀ − ln a_o + ψ(a_o + 1) − ψ(a₀ + 1)`,  `a₀ = Σ_o a_o`
//!
//! (Da Costa et al. 2020, *Active inference on discrete state-spaces: a synthesis*,
//! eq. D.15; it replaces SPM's approximation `½(1/a_o − 1/a₀)`). [`kl_weights`] returns
//! this tensor with pymdp 1.0.4's guards (`a ← max(a, ε)`, `a₀ ← max(Σ_o max(a, ε), ε)`)
//! and masks structural zeros (`a = 0 → 0`), i.e. pymdp's `−spm_wnorm(a) · (a > 0)`.

use crate::generative::discrete::stable::EPS;
use crate::math::digamma;

/// `W[o, s…] = (ln a₀ − ln a + ψ(a + 1) − ψ(a₀ + 1)) · [a > 0]` for a Dirichlet tensor
/// whose event axis is axis 0 (row-major data, `n0 = shape[0]`). Every entry is ≥ 0.
pub fn kl_weights(a: &[f64], n0: usize) -> Vec<f64> {
    let inner = a.len() / n0.max(1);
    let mut sums = vec![0.0; inner];
    for o in 0..n0 {
        for (j, s) in sums.iter_mut().enumerate() {
            *s += a[o * inner + j].max(EPS);
        }
    }
    let mut w = vec![0.0; a.len()];
    for o in 0..n0 {
        for (j, &sum) in sums.iter().enumerate() {
            let k = o * inner + j;
            if a[k] > 0.0 {
                let sa = a[k].max(EPS);
                let s0 = sum.max(EPS);
                w[k] = s0.ln() - sa.ln() + digamma(sa + 1.0) - digamma(s0 + 1.0);
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kl_weight_is_the_dirichlet_kl_of_one_count() {
        // brute-force KL[Dir(a+e_0) || Dir(a)] via log-gamma differences:
        // ln Γ(a0+1) − ln Γ(a0) − ln Γ(a_0+1) + ln Γ(a_0) + (ψ(a_0+1) − ψ(a0+1)) · 1
        let a = [2.0, 3.0, 0.5];
        let a0: f64 = a.iter().sum();
        let w = kl_weights(&a, 3);
        for (o, &ao) in a.iter().enumerate() {
            let kl = a0.ln() - ao.ln() + digamma(ao + 1.0) - digamma(a0 + 1.0);
            assert!((w[o] - kl).abs() < 1e-14);
            assert!(w[o] > 0.0);
        }
        let w = kl_weights(&[0.0, 1.0], 2);
        assert_eq!(w[0], 0.0);
    }
}
