//! State inference for [`DiscreteModel`](crate::generative::discrete::DiscreteModel)s, numerically equal to pymdp 1.0.4.
//!
//! - [`fpi()`]: fixed-point iteration (parallel mean-field sweeps), pymdp's `fpi`/`exact`;
//! - [`mmp()`]: marginal message passing over a window of observations;
//! - [`hmm`]: the exact single-factor HMM filter and smoother (forward–backward);
//! - [`Vfe`]: the variational free-energy ledger reported by every update.
//!
//! Numerical guards follow pymdp: `ln_stable(x) = ln max(x, ε)` with ε = `f64::EPSILON`,
//! `0 · ln 0 = 0` in entropies and expected log-likelihoods.
//! Observations are distributions over outcomes per modality ([`one_hot`] builds them from
//! indices); the log-likelihood of a soft observation is the expectation
//! `Σ_o o[o] ln A[o, s…]` (E[ln A], as pymdp).
//!
//! ```
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::inference::discrete::{fpi, one_hot, FpiOptions};
//! let m = DiscreteModel::from_json_str(
//!     r#"{"A": [[[0.9, 0.2], [0.1, 0.8]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]]}"#).unwrap();
//! let o = one_hot(&m, &[0]).unwrap();
//! let post = fpi(&m, &o, &m.d, &FpiOptions::default()).unwrap();
//! // exact Bayes: p(s=0 | o=0) = 0.9 / (0.9 + 0.2)
//! assert!((post.qs[0][0] - 0.9 / 1.1).abs() < 1e-12);
//! // F = -ln p(o) at the exact posterior
//! assert!((post.free_energy.total() + (0.5f64 * 1.1).ln()).abs() < 1e-12);
//! ```

pub mod adapter;
pub mod fpi;
pub mod hmm;
pub mod learning;
pub mod likelihood;
pub mod mmp;

pub use fpi::{FpiOptions, fpi};
pub use hmm::{HmmFilter, HmmSmoother, hmm_filter, hmm_smoother, smooth_filtered};
pub use likelihood::{
    EPS, entropy, ln_stable, log_likelihoods, one_hot, softmax_in_place, validate_observation,
};
pub use mmp::{SequencePosterior, mmp};

/// Variational free-energy ledger `F = complexity − accuracy` (pymdp's `calc_vfe`).
///
/// For one step, `complexity = Σ_f Σ q ln q − Σ_f q · ln max(prior, ε) = KL[q ‖ prior]`
/// (up to the ε guard) and `accuracy = Σ_m E_q[ln A_m(o_m)]`. For a sequence slot τ ≥ 1
/// the prior term is replaced by the transition cross-entropy
/// `−Σ_f E_{q_τ,f Π q_{τ−1}}[ln max(B_{τ−1}[f], ε)]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vfe {
    /// `Σ_f Σ_s q ln q` (negative entropy of the posterior).
    pub neg_entropy: f64,
    /// `−Σ_f q · ln max(prior_f, ε)` (0 on sequence slots τ ≥ 1).
    pub prior_cross_entropy: f64,
    /// `−Σ_f E[ln max(B, ε)]` on sequence slots τ ≥ 1 (0 otherwise).
    pub transition_cross_entropy: f64,
    /// `Σ_m E_q[ll_m]`, the expected log-likelihood of the observations.
    pub accuracy: f64,
}

impl Vfe {
    /// `neg_entropy + prior_cross_entropy + transition_cross_entropy`.
    pub fn complexity(&self) -> f64 {
        self.neg_entropy + self.prior_cross_entropy + self.transition_cross_entropy
    }

    /// `F = complexity − accuracy`, summed in pymdp's order
    /// (`neg_entropy + (prior or transition term) − accuracy`).
    pub fn total(&self) -> f64 {
        self.neg_entropy + (self.prior_cross_entropy + self.transition_cross_entropy)
            - self.accuracy
    }

    /// Element-wise sum of two ledgers.
    pub fn add(&self, o: &Vfe) -> Vfe {
        Vfe {
            neg_entropy: self.neg_entropy + o.neg_entropy,
            prior_cross_entropy: self.prior_cross_entropy + o.prior_cross_entropy,
            transition_cross_entropy: self.transition_cross_entropy + o.transition_cross_entropy,
            accuracy: self.accuracy + o.accuracy,
        }
    }
}

/// A one-step posterior over hidden-state factors with its free-energy ledger.
#[derive(Debug, Clone, PartialEq)]
pub struct StatePosterior {
    /// Marginals `q(s_f)`, one vector per factor.
    pub qs: Vec<Vec<f64>>,
    /// Free energy of `qs` under the prior and observation.
    pub free_energy: Vfe,
    /// Sweeps performed.
    pub iterations: usize,
}
