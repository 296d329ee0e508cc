//! The expected-free-energy ledger.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Every term of the expected free energy of one policy, in nats, summed over
/// the policy's horizon.
///
/// Two decompositions of the same quantity are kept side by side:
///
/// * **epistemic / pragmatic**: `G = −utility − state_info_gain − novelty`,
///   with utility `E_{q(o|π)}[ln p̃(o)]` (or the raw `q(o)·C` of unnormalised log
///   preferences `C`), state information gain
///   `I(s; o | π) = H[q(o|π)] − E_{q(s|π)} H[p(o|s)]` and parameter information gain
///   (novelty) `E[KL[q(θ|o) ‖ q(θ)]]`;
/// * **risk + ambiguity**: `G = risk + ambiguity − log_partition − novelty`, with
///   ambiguity `E_{q(s|π)} H[p(o|s)]` and risk `KL[q(o|π) ‖ p̃(o)]`, `p̃ = softmax C`.
///
/// They are linked by the **preference identity**
/// `risk + ambiguity = −utility − state_info_gain + log_partition`, where
/// `log_partition = Σ ln Σ_o exp C(o)` is the (policy-independent) log normaliser of the
/// preferences when the utility is the raw `q(o)·C`, and 0 when it is computed from
/// normalised log preferences `ln p̃(o)`.
///
/// [`Efe::terms`] says which terms `G` counts (pymdp's `use_utility`,
/// `use_states_info_gain`, `use_param_info_gain`; all by default). Every term is kept
/// whether counted or not, so the preference identity holds in either case; a term that
/// is not counted is left out of both decompositions ([`Efe::total`],
/// [`Efe::total_risk_ambiguity`]).
///
/// [`Efe::from_terms`] builds a consistent ledger from utility, information gain, novelty
/// and ambiguity (risk from the identity, `log_partition = 0`);
/// [`Efe::check_consistency`] verifies the identity for ledgers filled in otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Efe {
    /// Expected utility (extrinsic value), `E_{q(o|π)}[ln p̃(o)]` or `q(o|π)·C`. Higher is
    /// better.
    pub utility: f64,
    /// State information gain (epistemic value, salience). Higher is better.
    pub state_info_gain: f64,
    /// Parameter information gain (novelty), summed over learnable arrays.
    pub novelty: f64,
    /// Risk: `KL[q(o|π) ‖ p̃(o)]` (`= −utility − H[q(o|π)] + log_partition`).
    pub risk: f64,
    /// Ambiguity: expected entropy of the likelihood, `E_{q(s|π)} H[p(o|s)]`.
    pub ambiguity: f64,
    /// Log normaliser of the preferences, `Σ ln Σ_o exp C(o)` over steps and modalities,
    /// when the utility is the raw `q(o)·C` (0 for normalised log preferences).
    #[serde(default)]
    pub log_partition: f64,
    /// Which terms `G` counts (all by default).
    #[serde(default)]
    pub terms: EfeTerms,
    /// Monte-Carlo standard errors, when the ledger is an estimate.
    pub std_error: Option<EfeStdError>,
}

/// Which terms of an [`Efe`] ledger the expected free energy `G` counts (pymdp's
/// `use_utility`, `use_states_info_gain`, `use_param_info_gain`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct EfeTerms {
    /// Count the expected utility.
    pub utility: bool,
    /// Count the state information gain.
    pub state_info_gain: bool,
    /// Count the parameter information gain (novelty).
    pub novelty: bool,
}

impl EfeTerms {
    /// Every term counted.
    pub const ALL: Self = Self {
        utility: true,
        state_info_gain: true,
        novelty: true,
    };
}

impl Default for EfeTerms {
    /// [`EfeTerms::ALL`].
    fn default() -> Self {
        Self::ALL
    }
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

impl Default for Efe {
    /// The zero ledger with every term counted.
    fn default() -> Self {
        Self {
            utility: 0.0,
            state_info_gain: 0.0,
            novelty: 0.0,
            risk: 0.0,
            ambiguity: 0.0,
            log_partition: 0.0,
            terms: EfeTerms::ALL,
            std_error: None,
        }
    }
}

/// `x` when `on`, else 0 (a term [`EfeTerms`] leaves out).
fn counted(on: bool, x: f64) -> f64 {
    if on { x } else { 0.0 }
}

impl Efe {
    /// Builds a ledger from utility, state information gain, novelty and the
    /// ambiguity, every term counted; the risk follows from the preference identity with
    /// `log_partition = 0`, `risk = −utility − state_info_gain − ambiguity` (since
    /// `H[q(o)] = state_info_gain + ambiguity`), so both decompositions agree.
    pub fn from_terms(utility: f64, state_info_gain: f64, novelty: f64, ambiguity: f64) -> Self {
        Self {
            utility,
            state_info_gain,
            novelty,
            risk: -utility - state_info_gain - ambiguity,
            ambiguity,
            ..Self::default()
        }
    }

    /// `G = −utility − state_info_gain − novelty` over the counted terms (lower is better).
    pub fn total(&self) -> f64 {
        let t = &self.terms;
        -counted(t.utility, self.utility)
            - counted(t.state_info_gain, self.state_info_gain)
            - counted(t.novelty, self.novelty)
    }

    /// The same `G` through the other decomposition. With utility and information gain
    /// counted it is `risk + ambiguity − log_partition − novelty`; in general, substituting
    /// the preference identity for the utility,
    /// `[U] (risk + ambiguity − log_partition) + ([U] − [I]) state_info_gain − [N] novelty`
    /// with `[·] ∈ {0, 1}` the counted terms.
    pub fn total_risk_ambiguity(&self) -> f64 {
        let t = &self.terms;
        let sig = counted(t.utility, self.state_info_gain)
            - counted(t.state_info_gain, self.state_info_gain);
        counted(t.utility, self.risk + self.ambiguity - self.log_partition) + sig
            - counted(t.novelty, self.novelty)
    }

    /// pymdp's convention: the negative expected free energy `−G`.
    pub fn neg_efe(&self) -> f64 {
        -self.total()
    }

    /// Checks the preference identity
    /// `risk + ambiguity = −utility − state_info_gain + log_partition` and that both
    /// decompositions give the same `G`, within `tol`.
    ///
    /// # Errors
    /// [`Error::Numerical`] naming the two sides that disagree, or a non-finite `G`.
    pub fn check_consistency(&self, tol: f64) -> Result<()> {
        let lhs = self.risk + self.ambiguity;
        let rhs = -self.utility - self.state_info_gain + self.log_partition;
        if (lhs - rhs).abs() > tol || !lhs.is_finite() {
            return Err(Error::Numerical(format!(
                "EFE preference identity fails: risk+ambiguity = {lhs}, −utility−info gain+log partition = {rhs}"
            )));
        }
        let (a, b) = (self.total(), self.total_risk_ambiguity());
        if (a - b).abs() > tol || !a.is_finite() {
            return Err(Error::Numerical(format!(
                "EFE decompositions disagree: −utility−info gain−novelty = {a}, risk+ambiguity−log partition−novelty = {b}"
            )));
        }
        Ok(())
    }

    /// Term-wise sum (used to accumulate per-timestep ledgers over a horizon). The counted
    /// terms stay `self`'s; standard errors are dropped (accumulate them separately).
    pub fn accumulate(&mut self, other: &Efe) {
        self.utility += other.utility;
        self.state_info_gain += other.state_info_gain;
        self.novelty += other.novelty;
        self.risk += other.risk;
        self.ambiguity += other.ambiguity;
        self.log_partition += other.log_partition;
        self.std_error = None;
    }

    /// Every term multiplied by `w` (an expectation weight; the preference identity is
    /// linear, so it survives weighting and summing). Standard errors are dropped.
    pub fn scaled(&self, w: f64) -> Efe {
        Efe {
            utility: self.utility * w,
            state_info_gain: self.state_info_gain * w,
            novelty: self.novelty * w,
            risk: self.risk * w,
            ambiguity: self.ambiguity * w,
            log_partition: self.log_partition * w,
            terms: self.terms,
            std_error: None,
        }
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

    /// Raw utility `q(o)·C` with unnormalised `C`: the KL risk and the log partition keep
    /// the identity, and every choice of counted terms gives the same `G` both ways.
    #[test]
    fn raw_preferences_and_counted_terms_keep_both_views() {
        let qo = [0.35, 0.65];
        let c: [f64; 2] = [1.5, -0.5];
        let lse = (c[0].exp() + c[1].exp()).ln();
        let p = Categorical::new(c.iter().map(|x| (x - lse).exp()).collect()).unwrap();
        let qo_c = Categorical::new(qo.to_vec()).unwrap();
        let ambiguity = 0.2;
        let info_gain = qo_c.entropy() - ambiguity;
        let mut efe = Efe {
            utility: qo[0] * c[0] + qo[1] * c[1],
            state_info_gain: info_gain,
            novelty: 0.4,
            risk: qo_c.kl_divergence(&p).unwrap(),
            ambiguity,
            log_partition: lse,
            ..Efe::default()
        };
        for bits in 0..8u8 {
            efe.terms = EfeTerms {
                utility: bits & 1 != 0,
                state_info_gain: bits & 2 != 0,
                novelty: bits & 4 != 0,
            };
            efe.check_consistency(1e-14).unwrap();
            let mut want = 0.0;
            if bits & 1 != 0 {
                want -= efe.utility;
            }
            if bits & 2 != 0 {
                want -= info_gain;
            }
            if bits & 4 != 0 {
                want -= 0.4;
            }
            assert!((efe.total() - want).abs() < 1e-15, "{bits}");
        }
        // weighting and summing keep the identity
        let mut sum = efe.scaled(0.3);
        sum.accumulate(&efe.scaled(0.7));
        sum.check_consistency(1e-14).unwrap();
        assert!((sum.risk - efe.risk).abs() < 1e-15);
    }

    #[test]
    fn inconsistent_ledger_is_reported() {
        let mut e = Efe::from_terms(1.0, 0.2, 0.0, 0.3);
        e.risk += 0.5;
        assert!(e.check_consistency(1e-9).is_err());
        // a term left out of G does not hide a broken identity
        e.terms.utility = false;
        assert!(e.check_consistency(1e-9).is_err());
    }
}
