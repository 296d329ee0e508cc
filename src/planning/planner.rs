//! Policy posterior and action selection.

use super::{Efe, Policy, PolicyEvaluator};
use crate::generative::GenerativeModel;
use crate::{Error, Result};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The policy posterior `q(π) = σ(−γ G + ln E)` together with what produced it: the
/// [`Efe`] ledger of every policy (from [`Planner::plan`], or pymdp's `infer_policies` in
/// [`crate::pymdp`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyPosterior {
    /// The EFE ledger of each policy (same order as the policies given).
    pub efe: Vec<Efe>,
    /// The posterior probability of each policy.
    pub q_pi: Vec<f64>,
    /// The precision `γ` that was used.
    pub gamma: f64,
}

/// `q(π) = σ(−γ G(π) + ln E(π))` where `G = Efe::total()` (the EFE itself).
///
/// `ln_habits` is `ln E`; `None` means a flat policy prior. Errors if the
/// lengths differ, `γ` is negative or not finite, or a `G` is NaN.
pub fn policy_posterior(efe: &[Efe], ln_habits: Option<&[f64]>, gamma: f64) -> Result<Vec<f64>> {
    let g: Vec<f64> = efe.iter().map(Efe::total).collect();
    policy_posterior_g(&g, ln_habits, gamma)
}

/// [`policy_posterior`] from the EFE values `G(π)` themselves:
/// `q(π) = σ(−γ G(π) + ln E(π))` (softmax over policies).
///
/// # Errors
/// [`Error::InvalidValue`] for a negative or non-finite `γ` or a NaN `G`,
/// [`Error::Config`] for no policies, [`Error::Shape`] when `ln_habits` has another length.
pub fn policy_posterior_g(g: &[f64], ln_habits: Option<&[f64]>, gamma: f64) -> Result<Vec<f64>> {
    if !gamma.is_finite() || gamma < 0.0 {
        return Err(Error::InvalidValue {
            what: "policy precision gamma".into(),
            index: "".into(),
            value: gamma.to_string(),
            reason: "gamma must be finite and ≥ 0".into(),
        });
    }
    if g.is_empty() {
        return Err(Error::Config("no policies to evaluate".into()));
    }
    if let Some(e) = ln_habits
        && e.len() != g.len()
    {
        return Err(Error::Shape {
            what: "habits E".into(),
            expected: format!("{} policies", g.len()),
            found: e.len().to_string(),
        });
    }
    let mut logits = Vec::with_capacity(g.len());
    for (i, &t) in g.iter().enumerate() {
        if t.is_nan() {
            return Err(Error::InvalidValue {
                what: "expected free energy".into(),
                index: format!("policy {i}"),
                value: t.to_string(),
                reason: "EFE is NaN".into(),
            });
        }
        logits.push(-gamma * t + ln_habits.map_or(0.0, |e| e[i]));
    }
    crate::math::softmax_in_place(&mut logits);
    Ok(logits)
}

/// How an action is chosen from the policy posterior.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ActionSelection {
    /// The first action of the most probable policy (first arg-max on ties,
    /// as pymdp's JAX engine).
    Deterministic,
    /// Sample a policy from `σ(α ln max(q(π), ε))` ([`LN_FLOOR`](crate::math::LN_FLOOR))
    /// and take its first action
    /// (pymdp's "full" sampling mode; `α` is the action precision).
    Stochastic {
        /// Action precision `α`.
        alpha: f64,
    },
}

/// Chooses a policy index from `q_pi` by the given rule.
pub fn select_policy<R: Rng + ?Sized>(
    q_pi: &[f64],
    selection: ActionSelection,
    rng: &mut R,
) -> Result<usize> {
    match selection {
        ActionSelection::Deterministic => crate::math::argmax_first(q_pi)
            .ok_or_else(|| Error::Numerical("policy posterior is empty or NaN".into())),
        ActionSelection::Stochastic { alpha } => {
            let logits: Vec<f64> = q_pi
                .iter()
                .map(|p| alpha * crate::math::ln_eps(*p, crate::math::LN_FLOOR))
                .collect();
            let p = crate::belief::Categorical::from_logits(&logits)?;
            Ok(rand::distr::Distribution::sample(&p, rng))
        }
    }
}

/// A planner: an evaluator, the policy precision `γ`, optional habits `E` and an
/// action-selection rule.
#[derive(Debug, Clone)]
pub struct Planner<V> {
    /// The policy evaluator.
    pub evaluator: V,
    /// Policy precision `γ` (inverse temperature of `q(π)`).
    pub gamma: f64,
    /// `ln E(π)`, the log policy prior (habits); `None` = flat.
    pub ln_habits: Option<Vec<f64>>,
    /// The action-selection rule.
    pub selection: ActionSelection,
}

impl<V> Planner<V> {
    /// A planner with `γ = 16` (SPM's and pymdp's default), flat habits and
    /// deterministic action selection.
    pub fn new(evaluator: V) -> Self {
        Self {
            evaluator,
            gamma: 16.0,
            ln_habits: None,
            selection: ActionSelection::Deterministic,
        }
    }

    /// Sets the policy precision `γ`.
    pub fn with_gamma(mut self, gamma: f64) -> Self {
        self.gamma = gamma;
        self
    }

    /// Sets the action-selection rule.
    pub fn with_selection(mut self, selection: ActionSelection) -> Self {
        self.selection = selection;
        self
    }

    /// Sets the habits `E(π)` (probabilities, stored as `ln max(E, ε)` with the crate-wide
    /// floor [`LN_FLOOR`](crate::math::LN_FLOOR), pymdp 1.x's).
    pub fn with_habits(mut self, habits: &[f64]) -> Self {
        self.ln_habits = Some(
            habits
                .iter()
                .map(|e| crate::math::ln_eps(*e, crate::math::LN_FLOOR))
                .collect(),
        );
        self
    }

    /// Evaluates all policies at `belief` and returns the policy posterior.
    pub fn plan<M>(
        &self,
        model: &M,
        belief: &M::Belief,
        policies: &[V::Policy],
    ) -> Result<PolicyPosterior>
    where
        M: GenerativeModel + Sync,
        M::Belief: Sync,
        V: PolicyEvaluator<M> + Sync,
    {
        let efe = self.evaluator.evaluate_all(model, belief, policies)?;
        let q_pi = policy_posterior(&efe, self.ln_habits.as_deref(), self.gamma)?;
        Ok(PolicyPosterior {
            efe,
            q_pi,
            gamma: self.gamma,
        })
    }

    /// Plans and returns `(posterior, chosen policy index, action to execute)`.
    pub fn act<M, R>(
        &self,
        model: &M,
        belief: &M::Belief,
        policies: &[V::Policy],
        rng: &mut R,
    ) -> Result<(PolicyPosterior, usize, <V::Policy as Policy>::Action)>
    where
        M: GenerativeModel + Sync,
        M::Belief: Sync,
        V: PolicyEvaluator<M> + Sync,
        V::Policy: Policy,
        R: Rng + ?Sized,
    {
        let post = self.plan(model, belief, policies)?;
        let i = select_policy(&post.q_pi, self.selection, rng)?;
        let action = policies[i].first_action();
        Ok((post, i, action))
    }
}
