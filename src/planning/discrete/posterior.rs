//! Policy posterior and action selection (pymdp 1.0.4 `control.py`, `Agent.sample_action`).
//!
//! * `q_π = softmax(γ · neg_efe + ln max(E, ε))` — with actinf's `G = −neg_efe` this is
//!   the usual `softmax(−γ G + ln E)`; `E` defaults to uniform. The posterior is the
//!   generic [`PolicyPosterior`] over pymdp ledgers ([`EfeLedger`]) and is computed by the
//!   generic [`policy_posterior_g`]; [`ActionSelection`] is the generic planner's.
//! * Action marginals `P(u_f) = Σ_{π: π[0][f] = u} q_π`.
//! * Deterministic selection takes the **first** maximum (`jnp.argmax`): of `q_π` in
//!   [`SamplingMode::Full`] (then the first action of that policy), of each marginal in
//!   [`SamplingMode::Marginal`].
//! * Stochastic selection samples from `softmax(α · ln max(p, ε))` of the same
//!   distributions, with an explicitly passed RNG (seeded → reproducible; JAX's PRNG
//!   stream itself is not reproduced).

use super::efe::{EfeEvaluator, EfeLedger, EfeOptions};
use super::policies::Policies;
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::inference::discrete::{ln_stable, softmax_in_place};
pub use crate::planning::ActionSelection;
use crate::planning::{PolicyPosterior, policy_posterior_g};
use rand::Rng;

/// pymdp's log policy prior `ln max(E, ε)`; `e = None` means uniform, `ln(1/N)` for all
/// `N` policies (pymdp adds it even when flat, so we do too: same rounding as pymdp).
///
/// # Errors
/// [`Error::Shape`] when `E` does not have one entry per policy.
pub fn ln_policy_prior(e: Option<&[f64]>, num_policies: usize) -> Result<Vec<f64>> {
    match e {
        Some(e) if e.len() != num_policies => Err(Error::Shape {
            what: "E".into(),
            expected: format!("{num_policies} entries (one per policy)"),
            found: format!("{}", e.len()),
        }),
        Some(e) => Ok(e.iter().map(|&x| ln_stable(x)).collect()),
        None => Ok(vec![ln_stable(1.0 / num_policies as f64); num_policies]),
    }
}

impl PolicyPosterior<EfeLedger> {
    /// pymdp's `neg_efe` per policy (`= −G`).
    pub fn neg_efe(&self) -> Vec<f64> {
        self.efe.iter().map(|l| l.neg_efe).collect()
    }
}

/// `q_π = softmax(γ · neg_efe + ln max(E, ε)) = σ(−γ G + ln E)` from the ledgers
/// (the generic [`policy_posterior_g`] with `G = −neg_efe` and [`ln_policy_prior`]).
fn posterior_of(
    ledgers: Vec<EfeLedger>,
    gamma: f64,
    e: Option<&[f64]>,
) -> Result<PolicyPosterior<EfeLedger>> {
    let g: Vec<f64> = ledgers.iter().map(EfeLedger::efe).collect();
    let ln_e = ln_policy_prior(e, g.len())?;
    let q_pi = policy_posterior_g(&g, Some(&ln_e), gamma)?;
    Ok(PolicyPosterior {
        efe: ledgers,
        q_pi,
        gamma,
    })
}

/// Evaluates all policies at `qs` and forms the posterior (pymdp's `infer_policies`).
///
/// # Errors
/// As [`EfeEvaluator::new`], [`EfeEvaluator::evaluate`] and [`policy_posterior_g`]
/// (γ must be finite and ≥ 0), [`Error::Shape`] for an `E` of the wrong length.
pub fn infer_policies(
    model: &DiscreteModel,
    qs: &[Vec<f64>],
    policies: &Policies,
    opts: EfeOptions,
    gamma: f64,
) -> Result<PolicyPosterior<EfeLedger>> {
    EfeEvaluator::new(model, opts)?.infer(qs, policies, gamma)
}

impl EfeEvaluator<'_> {
    /// Evaluates all policies at `qs` and forms the posterior, reusing this evaluator's
    /// precomputed tensors (build the evaluator once per model; rebuild after learning).
    ///
    /// # Errors
    /// As [`infer_policies`].
    pub fn infer(
        &self,
        qs: &[Vec<f64>],
        policies: &Policies,
        gamma: f64,
    ) -> Result<PolicyPosterior<EfeLedger>> {
        posterior_of(
            self.evaluate(qs, policies)?,
            gamma,
            self.model().e.as_deref(),
        )
    }
}

/// Marginal probability of each first-step action per factor.
pub fn action_marginals(
    q_pi: &[f64],
    policies: &Policies,
    num_controls: &[usize],
) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = num_controls.iter().map(|&n| vec![0.0; n]).collect();
    for (f, m) in out.iter_mut().enumerate() {
        for (u, slot) in m.iter_mut().enumerate() {
            *slot = (0..policies.len())
                .filter(|&p| policies.action(p, 0)[f] == u)
                .map(|p| q_pi[p])
                .sum();
        }
    }
    out
}

/// `softmax(α · ln max(p, ε))`, the distribution stochastic selection samples from.
pub fn precision_weighted(p: &[f64], alpha: f64) -> Vec<f64> {
    let mut x: Vec<f64> = p.iter().map(|&v| alpha * ln_stable(v)).collect();
    softmax_in_place(&mut x);
    x
}

/// Index of the first maximum (`jnp.argmax`): [`crate::math::argmax_first`], with a typed
/// error for an empty or NaN distribution.
///
/// # Errors
/// [`Error::Numerical`] when `x` is empty or holds a NaN.
pub fn first_argmax(x: &[f64]) -> Result<usize> {
    crate::math::argmax_first(x)
        .ok_or_else(|| Error::Numerical("arg-max of an empty or NaN distribution".into()))
}

/// Whether actions come from the policy posterior or from per-factor marginals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SamplingMode {
    /// Select a whole policy, act on its first step (pymdp default).
    #[default]
    Full,
    /// Select each factor's action from its marginal.
    Marginal,
}

fn sample_index<R: Rng + ?Sized>(p: &[f64], rng: &mut R) -> usize {
    let r: f64 = rng.random::<f64>();
    let mut acc = 0.0;
    for (i, &v) in p.iter().enumerate() {
        acc += v;
        if r < acc {
            return i;
        }
    }
    p.len() - 1
}

/// Selects the next multi-action (one entry per factor).
///
/// # Errors
/// [`Error::Shape`] when `q_pi` does not match the policy set.
pub fn select_action<R: Rng + ?Sized>(
    q_pi: &[f64],
    policies: &Policies,
    num_controls: &[usize],
    mode: SamplingMode,
    selection: ActionSelection,
    rng: &mut R,
) -> Result<Vec<usize>> {
    if q_pi.len() != policies.len() {
        return Err(Error::Shape {
            what: "q_pi".into(),
            expected: format!("{} entries", policies.len()),
            found: format!("{}", q_pi.len()),
        });
    }
    Ok(match (mode, selection) {
        (SamplingMode::Full, ActionSelection::Deterministic) => {
            policies.action(first_argmax(q_pi)?, 0).to_vec()
        }
        (SamplingMode::Full, ActionSelection::Stochastic { alpha }) => {
            let p = precision_weighted(q_pi, alpha);
            policies.action(sample_index(&p, rng), 0).to_vec()
        }
        (SamplingMode::Marginal, ActionSelection::Deterministic) => {
            action_marginals(q_pi, policies, num_controls)
                .iter()
                .map(|m| first_argmax(m))
                .collect::<Result<_>>()?
        }
        (SamplingMode::Marginal, ActionSelection::Stochastic { alpha }) => {
            action_marginals(q_pi, policies, num_controls)
                .iter()
                .map(|m| sample_index(&precision_weighted(m, alpha), rng))
                .collect()
        }
    })
}
