//! The Dirichlet distribution: a belief over categorical parameters.

use super::{Entropy, KlDivergence, LogDensity};
use crate::math::{digamma, ln_beta};
use crate::{Error, Result};
use rand::Rng;
use rand::distr::Distribution;
use rand_distr::Gamma;

/// `Dir(θ | α)` with concentration `α_i > 0`.
///
/// Used for the parameters of likelihood (`A`), transition (`B`), initial-state
/// (`D`) and habit (`E`) arrays in discrete models: each column of an array has
/// its own Dirichlet.
#[derive(Debug, Clone, PartialEq)]
pub struct Dirichlet {
    alpha: Vec<f64>,
    alpha0: f64,
}

impl Dirichlet {
    /// Validates that every `α_i` is finite and strictly positive.
    pub fn new(alpha: Vec<f64>) -> Result<Self> {
        if alpha.is_empty() {
            return Err(Error::Shape {
                what: "Dirichlet concentration".into(),
                expected: "at least one entry".into(),
                found: "0 entries".into(),
            });
        }
        for (i, &a) in alpha.iter().enumerate() {
            if !a.is_finite() || a <= 0.0 {
                return Err(Error::InvalidValue {
                    what: "Dirichlet concentration".into(),
                    index: format!("[{i}]"),
                    value: a.to_string(),
                    reason: "concentrations must be finite and > 0".into(),
                });
            }
        }
        let alpha0 = alpha.iter().sum();
        Ok(Self { alpha, alpha0 })
    }

    /// The concentration parameters `α`.
    pub fn concentration(&self) -> &[f64] {
        &self.alpha
    }

    /// `α₀ = Σ α_i`.
    pub fn total_concentration(&self) -> f64 {
        self.alpha0
    }

    /// Posterior mean `E[θ_i] = α_i / α₀`.
    pub fn mean(&self) -> Vec<f64> {
        self.alpha.iter().map(|a| a / self.alpha0).collect()
    }

    /// `E[ln θ_i] = ψ(α_i) − ψ(α₀)`, the quantity mean-field updates use.
    pub fn expected_ln(&self) -> Vec<f64> {
        let d0 = digamma(self.alpha0);
        self.alpha.iter().map(|&a| digamma(a) - d0).collect()
    }

    /// Conjugate update `α ← α + η · counts` (counts must be finite, ≥ 0).
    pub fn update(&self, counts: &[f64], learning_rate: f64) -> Result<Self> {
        if counts.len() != self.alpha.len() {
            return Err(Error::Shape {
                what: "Dirichlet update counts".into(),
                expected: self.alpha.len().to_string(),
                found: counts.len().to_string(),
            });
        }
        Self::new(
            self.alpha
                .iter()
                .zip(counts)
                .map(|(a, c)| a + learning_rate * c)
                .collect(),
        )
    }
}

impl Entropy for Dirichlet {
    /// `H = ln B(α) + (α₀ − K) ψ(α₀) − Σ (α_i − 1) ψ(α_i)`.
    fn entropy(&self) -> f64 {
        let k = self.alpha.len() as f64;
        ln_beta(&self.alpha) + (self.alpha0 - k) * digamma(self.alpha0)
            - self
                .alpha
                .iter()
                .map(|&a| (a - 1.0) * digamma(a))
                .sum::<f64>()
    }
}

impl KlDivergence for Dirichlet {
    /// `KL[Dir(α)‖Dir(β)] = ln B(β) − ln B(α) + Σ (α_i − β_i)(ψ(α_i) − ψ(α₀))`.
    fn kl_divergence(&self, other: &Self) -> Result<f64> {
        if self.alpha.len() != other.alpha.len() {
            return Err(Error::Shape {
                what: "KL divergence of Dirichlets".into(),
                expected: self.alpha.len().to_string(),
                found: other.alpha.len().to_string(),
            });
        }
        let d0 = digamma(self.alpha0);
        Ok(ln_beta(&other.alpha) - ln_beta(&self.alpha)
            + self
                .alpha
                .iter()
                .zip(&other.alpha)
                .map(|(a, b)| (a - b) * (digamma(*a) - d0))
                .sum::<f64>())
    }
}

impl LogDensity<[f64]> for Dirichlet {
    /// `ln Dir(θ|α) = Σ (α_i − 1) ln θ_i − ln B(α)`; `-inf` off the simplex.
    fn ln_density(&self, theta: &[f64]) -> f64 {
        if theta.len() != self.alpha.len()
            || theta.iter().any(|t| t.is_nan() || *t < 0.0)
            || (theta.iter().sum::<f64>() - 1.0).abs() > 1e-9
        {
            return f64::NEG_INFINITY;
        }
        self.alpha
            .iter()
            .zip(theta)
            .map(|(a, t)| (a - 1.0) * t.ln())
            .sum::<f64>()
            - ln_beta(&self.alpha)
    }
}

impl Distribution<Vec<f64>> for Dirichlet {
    /// Normalised independent `Gamma(α_i, 1)` draws.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        let mut g: Vec<f64> = self
            .alpha
            .iter()
            .map(|&a| Gamma::new(a, 1.0).map(|d| d.sample(rng)).unwrap_or(0.0))
            .collect();
        let s: f64 = g.iter().sum();
        if s > 0.0 {
            g.iter_mut().for_each(|v| *v /= s);
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn rejects_nonpositive_concentration() {
        assert!(Dirichlet::new(vec![1.0, 0.0]).is_err());
        assert!(Dirichlet::new(vec![1.0, f64::NAN]).is_err());
    }

    #[test]
    fn beta_entropy_closed_form() {
        // Dir(1,1) is uniform on the 1-simplex: entropy 0 (density 1 on [0,1]).
        let d = Dirichlet::new(vec![1.0, 1.0]).unwrap();
        assert!(d.entropy().abs() < 1e-13);
        // Dir(1,1,1): density 2 on the 2-simplex, entropy −ln 2.
        let d = Dirichlet::new(vec![1.0, 1.0, 1.0]).unwrap();
        assert!((d.entropy() + 2f64.ln()).abs() < 1e-13);
    }

    #[test]
    fn kl_matches_monte_carlo() {
        let q = Dirichlet::new(vec![2.0, 3.0, 1.5]).unwrap();
        let p = Dirichlet::new(vec![1.0, 1.0, 4.0]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 40000;
        let samples: Vec<f64> = (0..n)
            .map(|_| {
                let t = q.sample(&mut rng);
                q.ln_density(&t[..]) - p.ln_density(&t[..])
            })
            .collect();
        let (m, se) = crate::math::mean_and_std_error(&samples);
        let kl = q.kl_divergence(&p).unwrap();
        assert!((m - kl).abs() < 4.0 * se, "mc {m} ± {se}, closed {kl}");
        assert!(q.kl_divergence(&q).unwrap().abs() < 1e-13);
    }

    #[test]
    fn expected_log_matches_monte_carlo() {
        let q = Dirichlet::new(vec![0.7, 2.0]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let xs: Vec<f64> = (0..40000).map(|_| q.sample(&mut rng)[1].ln()).collect();
        let (m, se) = crate::math::mean_and_std_error(&xs);
        assert!((m - q.expected_ln()[1]).abs() < 4.0 * se);
    }
}
