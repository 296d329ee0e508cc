//! Optional capabilities of generative models used by the generic
//! Monte-Carlo evaluators: log likelihoods and vector embeddings of states and
//! observations (for moment matching), batched sampling of state trajectories.

use super::{GenerativeModel, SampleModel};
use crate::{Error, Result};
use nalgebra::DVector;
use rand::Rng;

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

/// Batched ancestral sampling of state trajectories: the capability the
/// state-marginal Monte-Carlo evaluator
/// ([`crate::planning::monte_carlo::StateMomentMatched`], eq. 12 of paper
/// `003`) draws its samples through.
///
/// For every plan `k`, `samples` trajectories `x_0 ~ q(x)`,
/// `x_τ ~ p(x_τ | x_{τ−1}, u_τ)` (τ = 1…H) are drawn with the generator
/// `rngs[k]`; the result is indexed `[plan][τ][trajectory]` and holds
/// `x_1 … x_H`. A plan's draws must not depend on which other plans share the
/// batch, so batching never changes an estimate. The default samples one
/// trajectory after another through [`SampleModel`]; models whose transition
/// is cheaper on a batch (a neural prior: one network call per step for all
/// plans and samples) override it.
pub trait BatchedStateSampling: SampleModel
where
    Self::State: Clone,
{
    /// Draws `samples` state trajectories per plan (trait docs), validating
    /// every action first.
    ///
    /// # Errors
    /// An invalid action, `rngs.len() != plans.len()`, or a non-finite
    /// sampled state (models that can detect it).
    fn sample_state_batches<R: Rng>(
        &self,
        belief: &Self::Belief,
        plans: &[&[Self::Action]],
        samples: usize,
        rngs: &mut [R],
    ) -> Result<Vec<Vec<Vec<Self::State>>>> {
        check_rngs(plans.len(), rngs.len())?;
        plans
            .iter()
            .zip(rngs.iter_mut())
            .map(|(plan, rng)| {
                for a in plan.iter() {
                    self.check_action(a)?;
                }
                let mut out: Vec<Vec<Self::State>> = (0..plan.len())
                    .map(|_| Vec::with_capacity(samples))
                    .collect();
                for _ in 0..samples {
                    let mut x = self.sample_state(belief, rng);
                    for (t, u) in plan.iter().enumerate() {
                        x = self.sample_transition(&x, u, rng);
                        out[t].push(x.clone());
                    }
                }
                Ok(out)
            })
            .collect()
    }
}

/// Errors unless there is one generator per plan.
pub(crate) fn check_rngs(plans: usize, rngs: usize) -> Result<()> {
    if plans == rngs {
        Ok(())
    } else {
        Err(Error::Shape {
            what: "random generators for batched sampling".into(),
            expected: format!("one per plan ({plans})"),
            found: rngs.to_string(),
        })
    }
}
