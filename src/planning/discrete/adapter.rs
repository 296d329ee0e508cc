//! Discrete policy evaluators behind the generic [`PolicyEvaluator`] trait, for the
//! [`Agent`](crate::agent::Agent) loop and [`Planner`](crate::planning::Planner).
//!
//! * [`ExactEfe`]: pymdp's closed-form EFE of whole action sequences
//!   ([`EfeEvaluator`]); `evaluate_all` evaluates the whole set in one shared pass.
//! * [`SophisticatedEvaluator`]: the tree search of [`super::sophisticated`]; policies are
//!   one-step ([`DiscretePolicy::single`]) and `evaluate_all` runs one tree.
//!
//! The `G` of both is actinf's (lower is better), `= −neg_efe` of pymdp.
//!
//! ```
//! use actinf::generative::GenerativeModel;
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::planning::PolicyEvaluator;
//! use actinf::planning::discrete::adapter::{DiscretePolicy, ExactEfe};
//! let m = DiscreteModel::from_json_str(r#"{
//!   "A": [[[1.0, 0.0], [0.0, 1.0]]],
//!   "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]],
//!   "C": [[0.0, 2.0]]}"#).unwrap();
//! let pols = DiscretePolicy::enumerate(&m, 1).unwrap();
//! let g = ExactEfe::default().evaluate_all(&m, &m.prior(), &pols).unwrap();
//! assert!(g[1].total() < g[0].total());
//! ```

use super::efe::{EfeEvaluator, EfeOptions};
use super::policies::Policies;
use super::sophisticated::{SophisticatedOptions, ledger_to_efe, sophisticated_search};
use crate::belief::{Categorical, MeanField};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::belief_to_vecs;
use crate::planning::{Efe, Policy, PolicyEvaluator};

/// A discrete policy: `[t][factor]` actions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DiscretePolicy(pub Vec<Vec<usize>>);

impl DiscretePolicy {
    /// A one-step policy.
    pub fn single(action: Vec<usize>) -> Self {
        Self(vec![action])
    }

    /// Every policy of length `len` in pymdp's enumeration order.
    ///
    /// # Errors
    /// As [`Policies::enumerate`].
    pub fn enumerate(model: &DiscreteModel, len: usize) -> Result<Vec<Self>> {
        Ok(Policies::enumerate(&model.num_controls, len)?
            .to_nested()
            .into_iter()
            .map(Self)
            .collect())
    }
}

impl Policy for DiscretePolicy {
    type Action = Vec<usize>;
    fn first_action(&self) -> Vec<usize> {
        self.0[0].clone()
    }
    fn horizon(&self) -> usize {
        self.0.len()
    }
}

fn policy_set(model: &DiscreteModel, policies: &[DiscretePolicy]) -> Result<Policies> {
    let nested: Vec<Vec<Vec<usize>>> = policies.iter().map(|p| p.0.clone()).collect();
    Policies::from_list(&nested, &model.num_controls)
}

/// pymdp's expected free energy of whole policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ExactEfe {
    /// Terms and forms (pymdp defaults).
    pub options: EfeOptions,
}

impl PolicyEvaluator<DiscreteModel> for ExactEfe {
    type Policy = DiscretePolicy;

    fn evaluate(
        &self,
        model: &DiscreteModel,
        belief: &MeanField<Categorical>,
        policy: &DiscretePolicy,
        _stream: u64,
    ) -> Result<Efe> {
        let mut v = self.evaluate_all(model, belief, std::slice::from_ref(policy))?;
        Ok(v.remove(0))
    }

    /// One shared pass over the whole set (prefix and belief caching).
    fn evaluate_all(
        &self,
        model: &DiscreteModel,
        belief: &MeanField<Categorical>,
        policies: &[DiscretePolicy],
    ) -> Result<Vec<Efe>> {
        let set = policy_set(model, policies)?;
        let ledgers =
            EfeEvaluator::new(model, self.options)?.evaluate(&belief_to_vecs(belief), &set)?;
        Ok(ledgers
            .iter()
            .map(|l| ledger_to_efe(l, &self.options))
            .collect())
    }
}

/// Sophisticated inference as a policy evaluator over one-step policies.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SophisticatedEvaluator {
    /// Depth, pruning, aggregation, EFE and FPI options.
    pub options: SophisticatedOptions,
}

impl PolicyEvaluator<DiscreteModel> for SophisticatedEvaluator {
    type Policy = DiscretePolicy;

    fn evaluate(
        &self,
        model: &DiscreteModel,
        belief: &MeanField<Categorical>,
        policy: &DiscretePolicy,
        _stream: u64,
    ) -> Result<Efe> {
        let mut v = self.evaluate_all(model, belief, std::slice::from_ref(policy))?;
        Ok(v.remove(0))
    }

    /// One tree from `belief`; each policy's value is the root branch of its first
    /// action (policies must be one step long: the tree chooses later actions itself).
    fn evaluate_all(
        &self,
        model: &DiscreteModel,
        belief: &MeanField<Categorical>,
        policies: &[DiscretePolicy],
    ) -> Result<Vec<Efe>> {
        if let Some((i, p)) = policies.iter().enumerate().find(|(_, p)| p.0.len() != 1) {
            return Err(Error::Config(format!(
                "sophisticated inference scores one-step policies; policy {i} has {} steps",
                p.0.len()
            )));
        }
        let tree = sophisticated_search(model, &belief_to_vecs(belief), &self.options)?;
        policies
            .iter()
            .enumerate()
            .map(|(i, p)| {
                model.check_action(&format!("policy {i}"), &p.0[0])?;
                tree.root
                    .branches
                    .iter()
                    .find(|b| b.action == p.0[0])
                    .map(|b| b.efe)
                    .ok_or_else(|| Error::Config(format!("policy {i}: action not in the tree")))
            })
            .collect()
    }
}
