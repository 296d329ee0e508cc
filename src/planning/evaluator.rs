//! The policy-evaluator trait.

use super::Efe;
use crate::Result;
use crate::generative::GenerativeModel;
use rayon::prelude::*;

/// A policy: a plan whose first action is executed.
pub trait Policy {
    /// The action type.
    type Action;
    /// The action to execute now.
    fn first_action(&self) -> Self::Action;
    /// Number of steps the policy looks ahead.
    fn horizon(&self) -> usize;
}

/// Scores a policy by its expected free energy under a model `M` at a belief.
///
/// Evaluators that sample derive their random stream from their own seed and
/// the `stream` argument (the policy's index in [`evaluate_all`]), so results do
/// not depend on the number of threads or the order of evaluation.
/// Deterministic (closed-form) evaluators ignore `stream`.
///
/// [`evaluate_all`]: PolicyEvaluator::evaluate_all
pub trait PolicyEvaluator<M: GenerativeModel> {
    /// The policy representation this evaluator understands.
    type Policy: Sync;

    /// The EFE ledger of one policy starting from `belief`.
    fn evaluate(
        &self,
        model: &M,
        belief: &M::Belief,
        policy: &Self::Policy,
        stream: u64,
    ) -> Result<Efe>;

    /// Evaluates every policy, in parallel with rayon; element `i` uses stream
    /// `i`, so the output is identical for any thread count.
    fn evaluate_all(
        &self,
        model: &M,
        belief: &M::Belief,
        policies: &[Self::Policy],
    ) -> Result<Vec<Efe>>
    where
        Self: Sync,
        M: Sync,
        M::Belief: Sync,
    {
        policies
            .par_iter()
            .enumerate()
            .map(|(i, p)| self.evaluate(model, belief, p, i as u64))
            .collect()
    }
}
