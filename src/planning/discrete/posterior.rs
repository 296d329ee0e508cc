//! Policy posterior and action selection (pymdp 1.0.4 `control.py`, `Agent.sample_action`).
//!
//! * `q_π = softmax(γ · neg_efe + ln max(E, ε))` — with actinf's `G = −neg_efe` this is
//!   the usual `softmax(−γ G + ln E)`; `E` defaults to uniform.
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
use rand::Rng;

/// The posterior over a policy set with every policy's EFE ledger.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyPosterior {
    /// pymdp's `neg_efe` per policy (= −G).
    pub neg_efe: Vec<f64>,
    /// `q(π)`.
    pub q_pi: Vec<f64>,
    /// Per-policy ledger of every EFE term.
    pub ledgers: Vec<EfeLedger>,
}

/// `softmax(γ · neg_efe + ln max(E, ε))`; `e = None` means uniform `1/N`.
///
/// # Errors
/// [`Error::Shape`] when `E` does not have one entry per policy, [`Error::InvalidValue`]
/// for a non-finite γ.
pub fn policy_posterior(neg_efe: &[f64], gamma: f64, e: Option<&[f64]>) -> Result<Vec<f64>> {
    if !gamma.is_finite() {
        return Err(Error::InvalidValue {
            what: "gamma".into(),
            index: "-".into(),
            value: format!("{gamma}"),
            reason: "must be finite".into(),
        });
    }
    let n = neg_efe.len();
    let uniform = 1.0 / n as f64;
    if let Some(e) = e {
        if e.len() != n {
            return Err(Error::Shape {
                what: "E".into(),
                expected: format!("{n} entries (one per policy)"),
                found: format!("{}", e.len()),
            });
        }
    }
    let mut x: Vec<f64> = (0..n)
        .map(|i| gamma * neg_efe[i] + ln_stable(e.map_or(uniform, |e| e[i])))
        .collect();
    softmax_in_place(&mut x);
    Ok(x)
}

/// Evaluates all policies at `qs` and forms the posterior (pymdp's `infer_policies`).
///
/// # Errors
/// As [`EfeEvaluator::new`], [`EfeEvaluator::evaluate`] and [`policy_posterior`].
pub fn infer_policies(
    model: &DiscreteModel,
    qs: &[Vec<f64>],
    policies: &Policies,
    opts: EfeOptions,
    gamma: f64,
) -> Result<PolicyPosterior> {
    let ev = EfeEvaluator::new(model, opts)?;
    let ledgers = ev.evaluate(qs, policies)?;
    let neg_efe: Vec<f64> = ledgers.iter().map(|l| l.neg_efe).collect();
    let q_pi = policy_posterior(&neg_efe, gamma, model.e.as_deref())?;
    Ok(PolicyPosterior {
        neg_efe,
        q_pi,
        ledgers,
    })
}

impl EfeEvaluator<'_> {
    /// Evaluates all policies at `qs` and forms the posterior, reusing this evaluator's
    /// precomputed tensors (build the evaluator once per model; rebuild after learning).
    ///
    /// # Errors
    /// As [`EfeEvaluator::evaluate`] and [`policy_posterior`].
    pub fn infer(
        &self,
        qs: &[Vec<f64>],
        policies: &Policies,
        gamma: f64,
    ) -> Result<PolicyPosterior> {
        let ledgers = self.evaluate(qs, policies)?;
        let neg_efe: Vec<f64> = ledgers.iter().map(|l| l.neg_efe).collect();
        let q_pi = policy_posterior(&neg_efe, gamma, self.model().e.as_deref())?;
        Ok(PolicyPosterior {
            neg_efe,
            q_pi,
            ledgers,
        })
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

/// Index of the first maximum (`jnp.argmax`).
pub fn first_argmax(x: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in x.iter().enumerate() {
        if v > x[best] {
            best = i;
        }
    }
    best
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

/// Deterministic (arg-max) or stochastic (precision α) selection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActionSelection {
    /// First arg-max (pymdp default).
    Deterministic,
    /// Sample from `softmax(α ln p)`.
    Stochastic {
        /// Action precision α.
        alpha: f64,
    },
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
            policies.action(first_argmax(q_pi), 0).to_vec()
        }
        (SamplingMode::Full, ActionSelection::Stochastic { alpha }) => {
            let p = precision_weighted(q_pi, alpha);
            policies.action(sample_index(&p, rng), 0).to_vec()
        }
        (SamplingMode::Marginal, ActionSelection::Deterministic) => {
            action_marginals(q_pi, policies, num_controls)
                .iter()
                .map(|m| first_argmax(m))
                .collect()
        }
        (SamplingMode::Marginal, ActionSelection::Stochastic { alpha }) => {
            action_marginals(q_pi, policies, num_controls)
                .iter()
                .map(|m| sample_index(&precision_weighted(m, alpha), rng))
                .collect()
        }
    })
}
