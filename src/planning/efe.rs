//! The expected-free-energy ledger.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Every term of the expected free energy of one policy, in nats, summed over
/// the policy's horizon.
///
/// Two decompositions of the same quantity are kept side by side:
///
/// * **epistemic / pragmatic**: `G = −utility − state_info_gain − novelty`,
///   with utility `E_{q(o|π)}[ln p̃(o)]` (or pymdp's raw `q(o)·C`), state
///   information gain `I(s; o | π) = H[q(o|π)] − E_{q(s|π)} H[p(o|s)]` and
///   parameter information gain (novelty) `E[KL[q(θ|o) ‖ q(θ)]]`;
/// * **risk + ambiguity**: `G = risk + ambiguity − novelty`, with ambiguity
///   `E_{q(s|π)} H[p(o|s)]` and risk `= −utility − H[q(o|π)]`, which equals
///   `KL[q(o|π) ‖ p̃(o)]` when utility is computed from normalised log
///   preferences `ln p̃(o)`.
///
/// The two views agree by construction whenever the ledger is built with
/// [`Efe::from_terms`] and `risk`/`ambiguity` are consistent;
/// [`Efe::check_consistency`] verifies it for ledgers filled in by hand.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Efe {
    /// Expected utility (extrinsic value), `E_{q(o|π)}[ln p̃(o)]`. Higher is better.
    pub utility: f64,
    /// State information gain (epistemic value, salience). Higher is better.
    pub state_info_gain: f64,
    /// Parameter information gain (novelty), summed over learnable arrays.
    pub novelty: f64,
    /// Risk: `−utility − H[q(o|π)]` (= KL to preferred outcomes for normalised preferences).
    pub risk: f64,
    /// Ambiguity: expected entropy of the likelihood, `E_{q(s|π)} H[p(o|s)]`.
    pub ambiguity: f64,
    /// Monte-Carlo standard errors, when the ledger is an estimate.
    pub std_error: Option<EfeStdError>,
}

/// Standard errors of the terms of a Monte-Carlo [`Efe`] estimate.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EfeStdError {
    /// Standard error of `G` itself.
    pub total: f64,
    /// Standard error of the utility estimate.
    pub utility: f64,
    /// Standard error of the state-information-gain estimate.
    pub state_info_gain: f64,
    /// Standard error of the risk estimate.
    pub risk: f64,
    /// Standard error of the ambiguity estimate.
    pub ambiguity: f64,
}

impl Efe {
    /// Builds a ledger from utility, state information gain, novelty and the
    /// ambiguity; the risk follows as `risk = −utility − state_info_gain − ambiguity`
    /// (since `H[q(o)] = state_info_gain + ambiguity`), so both decompositions agree.
    pub fn from_terms(utility: f64, state_info_gain: f64, novelty: f64, ambiguity: f64) -> Self {
        Self {
            utility,
            state_info_gain,
            novelty,
            risk: -utility - state_info_gain - ambiguity,
            ambiguity,
            std_error: None,
        }
    }

    /// `G = −utility − state_info_gain − novelty` (lower is better).
    pub fn total(&self) -> f64 {
        -self.utility - self.state_info_gain - self.novelty
    }

    /// The same `G` through the other decomposition: `risk + ambiguity − novelty`.
    pub fn total_risk_ambiguity(&self) -> f64 {
        self.risk + self.ambiguity - self.novelty
    }

    /// pymdp's convention: the negative expected free energy `−G`.
    pub fn neg_efe(&self) -> f64 {
        -self.total()
    }

    /// Checks that both decompositions give the same `G` within `tol`.
    pub fn check_consistency(&self, tol: f64) -> Result<()> {
        let (a, b) = (self.total(), self.total_risk_ambiguity());
        if (a - b).abs() > tol || !a.is_finite() {
            return Err(Error::Numerical(format!(
                "EFE decompositions disagree: −utility−info gain−novelty = {a}, risk+ambiguity−novelty = {b}"
            )));
        }
        Ok(())
    }

    /// Term-wise sum (used to accumulate per-timestep ledgers over a horizon).
    /// Standard errors are dropped; accumulate them separately.
    pub fn accumulate(&mut self, other: &Efe) {
        self.utility += other.utility;
        self.state_info_gain += other.state_info_gain;
        self.novelty += other.novelty;
        self.risk += other.risk;
        self.ambiguity += other.ambiguity;
        self.std_error = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{Categorical, Entropy, KlDivergence};

    #[test]
    fn decompositions_agree_for_normalised_preferences() {
        // One modality, two states, two outcomes; q(s) = (0.3, 0.7).
        let a = [[0.9, 0.2], [0.1, 0.8]]; // a[o][s]
        let qs = [0.3, 0.7];
        let qo: Vec<f64> = (0..2).map(|o| a[o][0] * qs[0] + a[o][1] * qs[1]).collect();
        let pref = Categorical::new(vec![0.25, 0.75]).unwrap();
        let qo_c = Categorical::new(qo.clone()).unwrap();
        let utility: f64 = qo.iter().zip(pref.ln_probs()).map(|(q, l)| q * l).sum();
        let ambiguity: f64 = (0..2)
            .map(|s| qs[s] * Categorical::new(vec![a[0][s], a[1][s]]).unwrap().entropy())
            .sum();
        let info_gain = qo_c.entropy() - ambiguity;
        let efe = Efe::from_terms(utility, info_gain, 0.0, ambiguity);
        efe.check_consistency(1e-14).unwrap();
        // Risk equals KL[q(o) ‖ p̃(o)] for normalised preferences.
        assert!((efe.risk - qo_c.kl_divergence(&pref).unwrap()).abs() < 1e-14);
        assert!((efe.neg_efe() + efe.total()).abs() == 0.0);
    }

    #[test]
    fn inconsistent_ledger_is_reported() {
        let mut e = Efe::from_terms(1.0, 0.2, 0.0, 0.3);
        e.risk += 0.5;
        assert!(e.check_consistency(1e-9).is_err());
    }
}
