//! pymdp 1.0.4's `control` calls over the generic planning types: the policy posterior
//! (`infer_policies`) and the action choice (`sample_action`), with pymdp's conventions.

use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::stable::ln_stable;
use crate::math::softmax_in_place;
use crate::planning::discrete::{EfeEvaluator, EfeOptions, Policies};
use crate::planning::{ActionSelection, Efe, PolicyPosterior, policy_posterior, select_policy};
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

/// pymdp's `neg_efe` of every policy of a posterior (`= −G`).
pub fn neg_efe(post: &PolicyPosterior) -> Vec<f64> {
    post.efe.iter().map(Efe::neg_efe).collect()
}

/// pymdp's `infer_policies`: every policy's [`Efe`] at `qs`, then
/// `q_π = σ(−γ G + ln max(E, ε))` with the model's `E` ([`ln_policy_prior`]).
///
/// # Errors
/// As [`EfeEvaluator::new`], [`EfeEvaluator::evaluate`] and [`policy_posterior`]
/// (γ must be finite and ≥ 0), [`Error::Shape`] for an `E` of the wrong length.
pub fn infer_policies(
    model: &DiscreteModel,
    qs: &[Vec<f64>],
    policies: &Policies,
    opts: EfeOptions,
    gamma: f64,
) -> Result<PolicyPosterior> {
    infer_policies_with(&EfeEvaluator::new(model, opts)?, qs, policies, gamma)
}

/// [`infer_policies`] with a prebuilt evaluator (build it once per model; rebuild after
/// learning).
///
/// # Errors
/// As [`infer_policies`].
pub fn infer_policies_with(
    evaluator: &EfeEvaluator<'_>,
    qs: &[Vec<f64>],
    policies: &Policies,
    gamma: f64,
) -> Result<PolicyPosterior> {
    let efe = evaluator.evaluate(qs, policies)?;
    let ln_e = ln_policy_prior(evaluator.model().e.as_deref(), efe.len())?;
    let q_pi = policy_posterior(&efe, Some(&ln_e), gamma)?;
    Ok(PolicyPosterior { efe, q_pi, gamma })
}

/// Marginal probability of each first-step action per factor,
/// `P(u_f) = Σ_{π: π[0][f] = u} q_π`.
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

/// `softmax(α · ln max(p, ε))`, the distribution stochastic selection samples from
/// (pymdp's `action_probs` / `policy_probs`).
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

/// pymdp's `sampling_mode`: whether actions come from the policy posterior or from
/// per-factor marginals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SamplingMode {
    /// Select a whole policy, act on its first step (pymdp default).
    #[default]
    Full,
    /// Select each factor's action from its marginal ([`action_marginals`]).
    Marginal,
}

/// pymdp's `Agent.sample_action`: the next multi-action (one entry per factor), chosen by
/// the generic rule [`select_policy`] from `q_π` ([`SamplingMode::Full`]: the first action
/// of the chosen policy) or from each factor's marginal ([`SamplingMode::Marginal`]).
/// Deterministic selection takes the first maximum; stochastic selection samples from
/// [`precision_weighted`] with the given RNG (seeded → reproducible; JAX's PRNG stream
/// itself is not reproduced).
///
/// # Errors
/// [`Error::Shape`] when `q_pi` does not match the policy set; as [`select_policy`].
pub fn sample_action<R: Rng + ?Sized>(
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
    match mode {
        SamplingMode::Full => Ok(policies
            .action(select_policy(q_pi, selection, rng)?, 0)
            .to_vec()),
        SamplingMode::Marginal => action_marginals(q_pi, policies, num_controls)
            .iter()
            .map(|m| select_policy(m, selection, rng))
            .collect(),
    }
}
