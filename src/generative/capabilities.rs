//! Optional capabilities of generative models used by the generic
//! Monte-Carlo evaluators: log likelihoods and vector embeddings of states and
//! observations (for moment matching).

use super::GenerativeModel;
use nalgebra::DVector;

/// Models whose likelihood `ln p(o | s)` can be evaluated pointwise.
///
/// The sample-based Monte-Carlo evaluator uses it to estimate the predictive
/// density `q(o) ≈ (1/N) Σ_j p(o | s_j)` (and hence `H[q(o)]` and the state
/// information gain) without assuming any parametric form.
pub trait LogLikelihood: GenerativeModel {
    /// `ln p(o | s)` (density for continuous observations, mass for discrete ones).
    fn ln_likelihood(&self, observation: &Self::Observation, state: &Self::State) -> f64;
}

/// Models whose states can be read as real vectors, so that sampled states can
/// be summarised by a moment-matched Gaussian (estimator (a) of the
/// Monte-Carlo evaluator, after Çatal et al. 2020 and paper `003`, eq. 12).
pub trait StateVector: GenerativeModel {
    /// The state as a vector of fixed dimension.
    fn state_vector(&self, state: &Self::State) -> DVector<f64>;
}

/// Models whose observations can be read as real vectors (see [`StateVector`]).
pub trait ObservationVector: GenerativeModel {
    /// The observation as a vector of fixed dimension.
    fn observation_vector(&self, observation: &Self::Observation) -> DVector<f64>;
}
