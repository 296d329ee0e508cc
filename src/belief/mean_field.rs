//! Mean-field (fully factorised) beliefs `q(s) = Π_f q_f(s_f)`.

use super::{Entropy, KlDivergence};
use crate::{Error, Result};

/// A product of independent factor beliefs, e.g. one [`super::Categorical`]
/// per hidden-state factor of a multi-factor POMDP.
///
/// Entropy and KL divergence decompose additively over factors:
/// `H[Πq_f] = Σ H[q_f]`, `KL[Πq_f ‖ Πp_f] = Σ KL[q_f ‖ p_f]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MeanField<B> {
    factors: Vec<B>,
}

impl<B> MeanField<B> {
    /// A product over at least one factor.
    pub fn new(factors: Vec<B>) -> Result<Self> {
        if factors.is_empty() {
            return Err(Error::Config(
                "a mean-field belief needs at least one factor".into(),
            ));
        }
        Ok(Self { factors })
    }

    /// The factor beliefs.
    pub fn factors(&self) -> &[B] {
        &self.factors
    }

    /// Mutable access to the factor beliefs.
    pub fn factors_mut(&mut self) -> &mut [B] {
        &mut self.factors
    }

    /// Number of factors.
    pub fn len(&self) -> usize {
        self.factors.len()
    }

    /// Always false (at least one factor).
    pub fn is_empty(&self) -> bool {
        self.factors.is_empty()
    }

    /// Consumes the product and returns its factors.
    pub fn into_factors(self) -> Vec<B> {
        self.factors
    }
}

impl<B: Entropy> Entropy for MeanField<B> {
    fn entropy(&self) -> f64 {
        self.factors.iter().map(Entropy::entropy).sum()
    }
}

impl<B: KlDivergence> KlDivergence for MeanField<B> {
    fn kl_divergence(&self, other: &Self) -> Result<f64> {
        if self.len() != other.len() {
            return Err(Error::Shape {
                what: "KL divergence of mean-field beliefs".into(),
                expected: format!("{} factors", self.len()),
                found: format!("{} factors", other.len()),
            });
        }
        let mut total = 0.0;
        for (q, p) in self.factors.iter().zip(&other.factors) {
            total += q.kl_divergence(p)?;
        }
        Ok(total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::Categorical;

    #[test]
    fn entropy_and_kl_add_over_factors() {
        let a = Categorical::new(vec![0.3, 0.7]).unwrap();
        let b = Categorical::new(vec![0.2, 0.5, 0.3]).unwrap();
        let u2 = Categorical::uniform(2).unwrap();
        let u3 = Categorical::uniform(3).unwrap();
        let q = MeanField::new(vec![a.clone(), b.clone()]).unwrap();
        let p = MeanField::new(vec![u2.clone(), u3.clone()]).unwrap();
        assert!((q.entropy() - a.entropy() - b.entropy()).abs() < 1e-15);
        let kl = q.kl_divergence(&p).unwrap();
        assert!((kl - a.kl_divergence(&u2).unwrap() - b.kl_divergence(&u3).unwrap()).abs() < 1e-15);
        assert!(MeanField::<Categorical>::new(vec![]).is_err());
    }
}
