//! Fixed-point iteration (pymdp 1.0.4 `algos.run_factorized_fpi`).
//!
//! One factor: exact one-pass Bayes, `q = softmax(Σ_m ll_m + ln max(prior, ε))`
//! (`num_iter` is not used). Several factors: start from `ln q_f = 0` (uniform), then
//! exactly `num_iter` **parallel** mean-field sweeps
//! `ln q_f ← Σ_{m ∋ f} E_{q_{deps[m] \ f}}[ll_m] + ln max(prior_f, ε)` (all factors from
//! the same old `q`), and finally `q_f = softmax(ln q_f)`. The optional `df_tol` stops
//! early when `|ΔF| < df_tol` between sweeps (an actinf extension; pymdp 1.0.4's JAX back
//! end has none, so the default is `None`).
//!
//! Modalities with the same `A_dependencies` are summed into one log-likelihood before the
//! sweeps (the expectations are linear in it), so a sweep costs one marginal per group
//! and factor, not per modality.
//!
//! [`Fpi`] is the same update behind the generic [`Inference`] trait: the prior and the
//! posterior are [`MeanField`] beliefs, the observation one outcome index per modality.
//!
//! Reference: Parr & Friston's mean-field updates; pymdp 1.0.4 `algos.py`.
//!
//! ```
//! use actinf::generative::GenerativeModel;
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::inference::Inference;
//! use actinf::inference::discrete::Fpi;
//! let m = DiscreteModel::from_json_str(
//!     r#"{"A": [[[0.9, 0.2], [0.1, 0.8]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]]}"#).unwrap();
//! let post = Fpi::default().infer(&m, &m.prior(), &vec![0]).unwrap();
//! assert!((post.belief.factors()[0].probs()[0] - 0.9 / 1.1).abs() < 1e-12);
//! // F = −ln p(o) at the exact posterior
//! assert!((post.free_energy.total() + (0.55f64).ln()).abs() < 1e-12);
//! ```

use super::likelihood::{
    accuracy, add_marginal_messages, cross_entropy, ln_stable, log_likelihoods, neg_entropy,
    one_hot, softmax_in_place, validate_observation,
};
use crate::belief::{Categorical, MeanField};
use crate::error::Result;
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::{belief_to_vecs, vecs_to_belief};
use crate::inference::{FreeEnergy, Inference, Posterior};

/// Options of [`fpi()`] and [`Fpi`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FpiOptions {
    /// Number of parallel sweeps (pymdp default 16).
    pub num_iter: usize,
    /// Optional early stop on `|F_k − F_{k−1}| < df_tol` (not in pymdp 1.0.4).
    pub df_tol: Option<f64>,
}

impl Default for FpiOptions {
    fn default() -> Self {
        Self {
            num_iter: 16,
            df_tol: None,
        }
    }
}

/// One-step free energy of `qs` (pymdp's `calc_vfe` for one-step methods):
/// `complexity = Σ_f Σ q ln q − Σ_f q · ln max(prior_f, ε)`, `accuracy = Σ_m E_q[ll_m]`.
pub fn one_step_vfe(
    model: &DiscreteModel,
    lls: &[Vec<f64>],
    qs: &[Vec<f64>],
    prior: &[Vec<f64>],
) -> FreeEnergy {
    FreeEnergy {
        complexity: neg_entropy(qs) + cross_entropy(qs, prior),
        accuracy: accuracy(model, lls, qs),
    }
}

/// Fixed-point iteration posterior `q(s) ≈ p(s | o)` for one time step; the belief is
/// the marginals `[f][s]`.
///
/// * `obs`: one distribution over outcomes per modality ([`super::one_hot`] for indices);
/// * `prior`: one (empirical) prior per factor, e.g. `model.d` or `B·q_{t−1}`.
///
/// Complexity: `O(num_iter · Σ_m |A_m| · |deps_m|)`.
///
/// # Errors
/// Shape / value errors for malformed `obs` or `prior`.
pub fn fpi(
    model: &DiscreteModel,
    obs: &[Vec<f64>],
    prior: &[Vec<f64>],
    opts: &FpiOptions,
) -> Result<Posterior<Vec<Vec<f64>>>> {
    validate_observation(model, obs)?;
    model.validate_prior(prior)?;
    let lls = log_likelihoods(model, obs);
    let ln_prior: Vec<Vec<f64>> = prior
        .iter()
        .map(|p| p.iter().map(|&x| ln_stable(x)).collect())
        .collect();
    if model.num_factors() == 1 {
        // exact: sum the modality log-likelihoods (all over factor 0), add the log prior
        let mut lq = vec![0.0; model.num_states[0]];
        for ll in &lls {
            for (l, v) in lq.iter_mut().zip(ll) {
                *l += v;
            }
        }
        for (l, p) in lq.iter_mut().zip(&ln_prior[0]) {
            *l += p;
        }
        softmax_in_place(&mut lq);
        let qs = vec![lq];
        let free_energy = one_step_vfe(model, &lls, &qs, prior);
        return Ok(Posterior {
            belief: qs,
            free_energy,
            iterations: 1,
        });
    }
    // all buffers allocated once; each sweep only reads `ln_q` into `q` and writes `ln_q`
    let mut ln_q: Vec<Vec<f64>> = model.num_states.iter().map(|&n| vec![0.0; n]).collect();
    let mut q = ln_q.clone();
    let mut mll = ln_q.clone();
    let mut buf = Vec::new();
    // modalities with the same dependencies enter every sweep only through the sum of
    // their log-likelihoods (the expectation is linear), so add them once up front
    let mut groups: Vec<(Vec<usize>, Vec<f64>)> = Vec::new();
    for (m, ll) in lls.iter().enumerate() {
        let deps = &model.a_dependencies[m];
        match groups.iter_mut().find(|(d, _)| d == deps) {
            Some((_, sum)) => sum.iter_mut().zip(ll).for_each(|(s, l)| *s += l),
            None => groups.push((deps.clone(), ll.clone())),
        }
    }
    let mut prev_f: Option<f64> = None;
    let mut iterations = 0;
    for _ in 0..opts.num_iter {
        for (qf, lf) in q.iter_mut().zip(&ln_q) {
            qf.copy_from_slice(lf);
            softmax_in_place(qf);
        }
        grouped_marginal_ll_into(&model.num_states, &groups, &q, &mut mll, &mut buf);
        for (f, lq) in ln_q.iter_mut().enumerate() {
            for ((l, m), p) in lq.iter_mut().zip(&mll[f]).zip(&ln_prior[f]) {
                *l = m + p;
            }
        }
        iterations += 1;
        if let Some(tol) = opts.df_tol {
            let qn = softmax_all(&ln_q);
            let fnow = one_step_vfe(model, &lls, &qn, prior).total();
            if prev_f.is_some_and(|fp| (fp - fnow).abs() < tol) {
                break;
            }
            prev_f = Some(fnow);
        }
    }
    let qs = softmax_all(&ln_q);
    let free_energy = one_step_vfe(model, &lls, &qs, prior);
    Ok(Posterior {
        belief: qs,
        free_energy,
        iterations,
    })
}

/// `out[f] = Σ_groups E_{q_{deps∖f}}[ll_group]` for every factor `f` a group depends on
/// (the mean-field message of each summed group log-likelihood to each of its factors).
fn grouped_marginal_ll_into(
    num_states: &[usize],
    groups: &[(Vec<usize>, Vec<f64>)],
    qs: &[Vec<f64>],
    out: &mut [Vec<f64>],
    buf: &mut Vec<f64>,
) {
    out.iter_mut().for_each(|o| o.fill(0.0));
    for (deps, ll) in groups {
        let dims: Vec<usize> = deps.iter().map(|&f| num_states[f]).collect();
        let q: Vec<&[f64]> = deps.iter().map(|&f| qs[f].as_slice()).collect();
        add_marginal_messages(ll, &dims, &q, deps, out, buf);
    }
}

pub(crate) fn softmax_all(ln_q: &[Vec<f64>]) -> Vec<Vec<f64>> {
    ln_q.iter()
        .map(|l| {
            let mut v = l.clone();
            softmax_in_place(&mut v);
            v
        })
        .collect()
}

/// pymdp's `fpi` (exact Bayes for one factor) as an [`Inference`] scheme: [`fpi()`] on the
/// one-hot observation, from the marginals of the prior.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Fpi {
    /// Sweeps and optional tolerance.
    pub options: FpiOptions,
}

impl Inference<DiscreteModel> for Fpi {
    /// One filtering step with the ledger of [`one_step_vfe`].
    fn infer(
        &self,
        model: &DiscreteModel,
        prior: &MeanField<Categorical>,
        observation: &Vec<usize>,
    ) -> Result<Posterior<MeanField<Categorical>>> {
        let obs = one_hot(model, observation)?;
        let post = fpi(model, &obs, &belief_to_vecs(prior), &self.options)?;
        Ok(Posterior {
            belief: vecs_to_belief(&post.belief)?,
            free_energy: post.free_energy,
            iterations: post.iterations,
        })
    }
}
