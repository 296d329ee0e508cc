//! Inference: turning a prior belief and an observation into a posterior by
//! minimising variational free energy
//!
//! `F[q] = KL[q(s) ‖ p(s)] − E_q[ln p(o | s)] = complexity − accuracy ≥ −ln p(o)`,
//!
//! with equality at the exact posterior. Every inference scheme returns the
//! [`FreeEnergy`] ledger alongside the belief, never a bare number.
//!
//! ```
//! use actinf::inference::FreeEnergy;
//! let f = FreeEnergy { complexity: 0.4, accuracy: -1.1 };
//! assert!((f.total() - 1.5).abs() < 1e-15);
//! ```

pub mod discrete;

use crate::Result;
use crate::generative::GenerativeModel;
use serde::{Deserialize, Serialize};

pub mod kalman;
pub mod particles;
pub mod path_integration;
pub mod pose_particles;
#[cfg(feature = "neural")]
pub mod ssm;

/// The variational free-energy ledger of one inference step.
///
/// `F = complexity − accuracy`, where complexity `= KL[q(s) ‖ p(s)]` (how far
/// the posterior moved from the prior) and accuracy `= E_q[ln p(o | s)]` (how
/// well the posterior explains the observation).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FreeEnergy {
    /// `KL[q(s) ‖ p(s)]`, in nats (≥ 0).
    pub complexity: f64,
    /// `E_{q(s)}[ln p(o | s)]`, in nats (≤ 0 for discrete likelihoods).
    pub accuracy: f64,
}

impl FreeEnergy {
    /// `F = complexity − accuracy`.
    pub fn total(&self) -> f64 {
        self.complexity - self.accuracy
    }
}

impl std::ops::Add for FreeEnergy {
    type Output = FreeEnergy;
    fn add(self, rhs: FreeEnergy) -> FreeEnergy {
        FreeEnergy {
            complexity: self.complexity + rhs.complexity,
            accuracy: self.accuracy + rhs.accuracy,
        }
    }
}

/// The result of one inference step.
#[derive(Debug, Clone, PartialEq)]
pub struct Posterior<B> {
    /// The approximate posterior `q(s_t)`.
    pub belief: B,
    /// The free-energy ledger at that posterior.
    pub free_energy: FreeEnergy,
    /// Iterations (sweeps) used; 1 for exact one-shot schemes.
    pub iterations: usize,
}

/// A belief-update scheme for a model `M`: given the predictive prior for this
/// step and the observation, produce the posterior and its free energy.
pub trait Inference<M: GenerativeModel> {
    /// One filtering step, `q(s_t) ≈ p(s_t | o_t, prior)`.
    fn infer(
        &self,
        model: &M,
        prior: &M::Belief,
        observation: &M::Observation,
    ) -> Result<Posterior<M::Belief>>;
}
