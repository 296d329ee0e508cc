//! Generative models: the agent's probabilistic picture of how hidden states
//! evolve under actions and produce observations,
//! `p(o_{1:T}, s_{0:T} | π) = p(s_0) Π_t p(s_t | s_{t−1}, u_{t−1}) p(o_t | s_t)`.
//!
//! Two traits split the capabilities:
//!
//! * [`GenerativeModel`] — belief propagation: the prior `p(s_0)`, the
//!   predictive prior `q(s_{t+1}) = E_{q(s_t)}[p(s_{t+1} | s_t, u_t)]` and the
//!   predicted observations `q(o_t) = E_{q(s_t)}[p(o_t | s_t)]`. Exact
//!   (closed-form) planners need only this.
//! * [`SampleModel`] — ancestral sampling of states, transitions and
//!   observations, which is all the generic Monte-Carlo evaluator needs, so any
//!   model that can be simulated (a neural state-space model, a physics
//!   simulator) can be planned with.
//!
//! Nothing here assumes categorical, Gaussian or neural structure.
//!
//! ```
//! use actinf::generative::GenerativeModel;
//! use actinf::belief::Categorical;
//! use actinf::Result;
//!
//! /// A two-state switch: action 1 flips the state, action 0 keeps it;
//! /// the observation reports the state with 90% accuracy.
//! struct Switch;
//! impl GenerativeModel for Switch {
//!     type State = usize;
//!     type Observation = usize;
//!     type Action = usize;
//!     type Belief = Categorical;
//!     type ObservationBelief = Categorical;
//!     fn prior(&self) -> Categorical { Categorical::uniform(2).unwrap() }
//!     fn predict(&self, q: &Categorical, u: &usize) -> Result<Categorical> {
//!         let p = q.probs();
//!         Categorical::new(if *u == 1 { vec![p[1], p[0]] } else { p.to_vec() })
//!     }
//!     fn predict_observation(&self, q: &Categorical) -> Result<Categorical> {
//!         let p = q.probs();
//!         Categorical::new(vec![0.9 * p[0] + 0.1 * p[1], 0.1 * p[0] + 0.9 * p[1]])
//!     }
//! }
//! let q = Categorical::new(vec![0.8, 0.2])?;
//! assert_eq!(Switch.predict(&q, &1)?.probs(), &[0.2, 0.8]);
//! # Ok::<(), actinf::Error>(())
//! ```

pub mod discrete;

use crate::Result;
use rand::Rng;

mod capabilities;
pub mod gaussian;
#[cfg(feature = "neural")]
pub(crate) use capabilities::check_rngs;
pub use capabilities::{BatchedStateSampling, LogLikelihood, ObservationVector, StateVector};
pub mod location;
pub mod map;
#[cfg(feature = "neural")]
pub mod neural;
pub mod pose;
pub mod with_pose;

/// A generative model: prior, dynamics and likelihood, expressed as operations
/// on beliefs.
///
/// Associated types are fixed by the implementor (a categorical POMDP has
/// `State = Vec<usize>` and `Belief = MeanField<Categorical>`; a linear-Gaussian
/// model has vectors and Gaussians).
pub trait GenerativeModel {
    /// A hidden state value.
    type State;
    /// An observation value (possibly multi-modal).
    type Observation;
    /// An action (control) value.
    type Action;
    /// The belief over hidden states that inference produces.
    type Belief;
    /// The predictive distribution over observations.
    type ObservationBelief;

    /// The prior over the initial state, `p(s_0)`.
    fn prior(&self) -> Self::Belief;

    /// The predictive prior for the next step,
    /// `q(s_{t+1}) = E_{q(s_t)}[p(s_{t+1} | s_t, u)]`.
    fn predict(&self, belief: &Self::Belief, action: &Self::Action) -> Result<Self::Belief>;

    /// Predicted observations under a state belief, `q(o) = E_{q(s)}[p(o | s)]`.
    fn predict_observation(&self, belief: &Self::Belief) -> Result<Self::ObservationBelief>;
}

/// Ancestral sampling from a generative model: the capability the generic
/// Monte-Carlo policy evaluator relies on.
///
/// All randomness comes from the RNG passed in, so a fixed seed reproduces
/// every trajectory.
pub trait SampleModel: GenerativeModel {
    /// Draws a state from a belief, `s ~ q(s)`.
    fn sample_state<R: Rng + ?Sized>(&self, belief: &Self::Belief, rng: &mut R) -> Self::State;

    /// Draws a successor state, `s' ~ p(s' | s, u)`.
    fn sample_transition<R: Rng + ?Sized>(
        &self,
        state: &Self::State,
        action: &Self::Action,
        rng: &mut R,
    ) -> Self::State;

    /// Draws an observation, `o ~ p(o | s)`.
    fn sample_observation<R: Rng + ?Sized>(
        &self,
        state: &Self::State,
        rng: &mut R,
    ) -> Self::Observation;

    /// Validates an action before it is used for sampling (the sampling
    /// methods are infallible, so evaluators call this first). Default: accept.
    fn check_action(&self, action: &Self::Action) -> Result<()> {
        let _ = action;
        Ok(())
    }
}

/// Models whose likelihood entropy `H[p(o | s)]` is available in closed form
/// for a given state: this lets Monte-Carlo evaluators estimate ambiguity
/// `E_{q(s)}[H[p(o|s)]]` by averaging over sampled states, with no Gaussian
/// assumption.
pub trait LikelihoodEntropy: GenerativeModel {
    /// `H[p(o | s)]` in nats.
    fn likelihood_entropy(&self, state: &Self::State) -> f64;
}
