//! The categorical distribution over `{0, …, n−1}`.

use super::{Entropy, KlDivergence, LogDensity, NORMALISATION_TOL};
use crate::{Error, Result};
use rand::Rng;
use rand::distr::Distribution;

/// A categorical distribution `q(s = i) = p_i`, with `ln p` cached.
///
/// Zero probabilities are allowed; their cached log is `-inf` and they
/// contribute `0 · ln 0 = 0` to entropies and KL divergences.
#[derive(Debug, Clone, PartialEq)]
pub struct Categorical {
    p: Vec<f64>,
    ln_p: Vec<f64>,
}

impl Categorical {
    /// Builds a categorical from probabilities that must be finite, non-negative
    /// and sum to 1 within [`NORMALISATION_TOL`]. The vector is renormalised
    /// exactly after the check.
    pub fn new(p: Vec<f64>) -> Result<Self> {
        Self::validate(&p, "categorical probabilities")?;
        let s: f64 = p.iter().sum();
        let p: Vec<f64> = p.into_iter().map(|v| v / s).collect();
        Ok(Self::from_normalised_unchecked(p))
    }

    /// Builds a categorical from probabilities the caller guarantees to be valid
    /// and normalised (hot paths; checked only in debug builds).
    pub fn from_normalised_unchecked(p: Vec<f64>) -> Self {
        debug_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-6);
        let ln_p = p.iter().map(|v| v.ln()).collect();
        Self { p, ln_p }
    }

    /// The uniform distribution over `n ≥ 1` outcomes.
    pub fn uniform(n: usize) -> Result<Self> {
        if n == 0 {
            return Err(Error::Config(
                "a categorical needs at least one outcome".into(),
            ));
        }
        Ok(Self::from_normalised_unchecked(vec![1.0 / n as f64; n]))
    }

    /// A point mass at `i` among `n` outcomes.
    pub fn one_hot(i: usize, n: usize) -> Result<Self> {
        if i >= n {
            return Err(Error::OutOfRange {
                what: "one-hot index".into(),
                index: i,
                bound: n,
            });
        }
        let mut p = vec![0.0; n];
        p[i] = 1.0;
        Ok(Self::from_normalised_unchecked(p))
    }

    /// `softmax(logits)`; logits must be finite or `-inf` (not all `-inf`).
    pub fn from_logits(logits: &[f64]) -> Result<Self> {
        for (i, &v) in logits.iter().enumerate() {
            if v.is_nan() || v == f64::INFINITY {
                return Err(Error::InvalidValue {
                    what: "categorical logits".into(),
                    index: format!("[{i}]"),
                    value: v.to_string(),
                    reason: "logits must be finite or -inf".into(),
                });
            }
        }
        if logits.is_empty() || logits.iter().all(|v| *v == f64::NEG_INFINITY) {
            return Err(Error::Config("softmax of empty or all -inf logits".into()));
        }
        Ok(Self::from_normalised_unchecked(crate::math::softmax(
            logits,
        )))
    }

    /// Checks a probability vector: non-empty, finite, non-negative, sums to 1.
    pub fn validate(p: &[f64], what: &str) -> Result<()> {
        if p.is_empty() {
            return Err(Error::Shape {
                what: what.into(),
                expected: "at least one entry".into(),
                found: "0 entries".into(),
            });
        }
        for (i, &v) in p.iter().enumerate() {
            if !v.is_finite() || v < 0.0 {
                return Err(Error::InvalidValue {
                    what: what.into(),
                    index: format!("[{i}]"),
                    value: v.to_string(),
                    reason: "probabilities must be finite and non-negative".into(),
                });
            }
        }
        let s: f64 = p.iter().sum();
        if (s - 1.0).abs() > NORMALISATION_TOL {
            return Err(Error::NotNormalised {
                what: what.into(),
                index: "[..]".into(),
                sum: s,
                tol: NORMALISATION_TOL,
            });
        }
        Ok(())
    }

    /// The probabilities.
    pub fn probs(&self) -> &[f64] {
        &self.p
    }

    /// The cached natural logs of the probabilities (`-inf` where `p = 0`).
    pub fn ln_probs(&self) -> &[f64] {
        &self.ln_p
    }

    /// Number of outcomes.
    pub fn len(&self) -> usize {
        self.p.len()
    }

    /// Always false: a categorical has at least one outcome.
    pub fn is_empty(&self) -> bool {
        self.p.is_empty()
    }

    /// Consumes the belief and returns its probabilities.
    pub fn into_probs(self) -> Vec<f64> {
        self.p
    }
}

impl Entropy for Categorical {
    /// `H = −Σ p_i ln p_i` with `0 ln 0 = 0`.
    fn entropy(&self) -> f64 {
        -self
            .p
            .iter()
            .zip(&self.ln_p)
            .filter(|(p, _)| **p > 0.0)
            .map(|(p, l)| p * l)
            .sum::<f64>()
    }
}

impl KlDivergence for Categorical {
    /// `KL[q‖p] = Σ q_i (ln q_i − ln p_i)`; `+inf` if `q` puts mass where `p` has none.
    fn kl_divergence(&self, other: &Self) -> Result<f64> {
        if self.len() != other.len() {
            return Err(Error::Shape {
                what: "KL divergence of categoricals".into(),
                expected: format!("{} outcomes", self.len()),
                found: format!("{} outcomes", other.len()),
            });
        }
        Ok(self
            .p
            .iter()
            .zip(self.ln_p.iter().zip(&other.ln_p))
            .filter(|(q, _)| **q > 0.0)
            .map(|(q, (lq, lp))| q * (lq - lp))
            .sum())
    }
}

impl LogDensity<usize> for Categorical {
    /// `ln p_i`, or `-inf` for an index outside the support.
    fn ln_density(&self, x: &usize) -> f64 {
        self.ln_p.get(*x).copied().unwrap_or(f64::NEG_INFINITY)
    }
}

impl Distribution<usize> for Categorical {
    /// Inverse-CDF sampling with one uniform draw.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> usize {
        let u: f64 = rng.random();
        let mut acc = 0.0;
        for (i, &p) in self.p.iter().enumerate() {
            acc += p;
            if u < acc {
                return i;
            }
        }
        // Rounding: return the last outcome with positive mass.
        self.p.iter().rposition(|&p| p > 0.0).unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;

    #[test]
    fn rejects_bad_vectors() {
        assert!(matches!(
            Categorical::new(vec![0.5, 0.6]),
            Err(Error::NotNormalised { .. })
        ));
        assert!(matches!(
            Categorical::new(vec![1.5, -0.5]),
            Err(Error::InvalidValue { .. })
        ));
        assert!(matches!(
            Categorical::new(vec![f64::NAN, 1.0]),
            Err(Error::InvalidValue { .. })
        ));
        assert!(Categorical::new(vec![]).is_err());
        assert!(Categorical::uniform(0).is_err());
    }

    #[test]
    fn sampling_frequencies_match() {
        let q = Categorical::new(vec![0.2, 0.0, 0.8]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let n = 20000;
        let mut counts = [0usize; 3];
        for _ in 0..n {
            counts[q.sample(&mut rng)] += 1;
        }
        assert_eq!(counts[1], 0);
        // 5 standard deviations of a binomial(20000, 0.2)
        let sd = (n as f64 * 0.2 * 0.8).sqrt();
        assert!((counts[0] as f64 - 0.2 * n as f64).abs() < 5.0 * sd);
    }

    proptest! {
        #[test]
        fn kl_is_nonnegative_and_zero_on_self(
            a in proptest::collection::vec(0.01f64..1.0, 1..8),
            b_seed in 0u64..1000,
        ) {
            let s: f64 = a.iter().sum();
            let q = Categorical::new(a.iter().map(|v| v / s).collect()).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(b_seed);
            let raw: Vec<f64> = (0..a.len()).map(|_| rng.random::<f64>() + 0.01).collect();
            let t: f64 = raw.iter().sum();
            let p = Categorical::new(raw.iter().map(|v| v / t).collect()).unwrap();
            prop_assert!(q.kl_divergence(&p).unwrap() >= -1e-12);
            prop_assert!(q.kl_divergence(&q).unwrap().abs() < 1e-12);
            prop_assert!(q.entropy() <= (a.len() as f64).ln() + 1e-12);
        }
    }
}
