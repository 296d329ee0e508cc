//! Exact single-factor HMM filtering and smoothing (forward–backward).
//!
//! For one hidden factor with `B_dependencies = [[0]]` and every modality depending on it,
//! the posterior is available in closed form:
//!
//! * filter: `p(s_t | o_{≤t}) ∝ p(o_t | s_t) · p(s_t | o_{<t})`, with the prediction
//!   `p(s_{t+1} | o_{≤t}) = B(u_t) · p(s_t | o_{≤t})` and `p(s_0) = prior`; the normalisers
//!   `c_t = p(o_t | o_{<t})` give the log evidence `ln p(o_{0..T−1}) = Σ_t ln c_t`;
//! * smoother (Rauch–Tung–Striebel form, column-stochastic `B`):
//!   `p(s_t = i | s_{t+1} = j, o) = B_t[j, i] q_t(i) / (B_t q_t)(j)`,
//!   `p(s_t | o) = Σ_j p(s_t | s_{t+1} = j) p(s_{t+1} = j | o)`, and pairwise joints
//!   `joint[t][j, i] = p(s_{t+1} = j, s_t = i | o)`.
//!
//! The likelihood of a soft observation is `exp(Σ_o o[o] ln A[o, s])`, consistent with the
//! variational updates. [`smooth_filtered`] reproduces pymdp 1.0.4's
//! `inference.smoothing_exact` (`algos.hmm_smoother_from_filtered_colstoch`), including its
//! `max(·, ε)` guard on the predicted denominator and the final renormalisation.

use super::likelihood::{EPS, validate_observation};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;

/// Output of [`hmm_filter`].
#[derive(Debug, Clone, PartialEq)]
pub struct HmmFilter {
    /// `filtered[t] = p(s_t | o_{≤t})`.
    pub filtered: Vec<Vec<f64>>,
    /// `predicted[t] = p(s_t | o_{<t})` (`predicted[0]` is the prior).
    pub predicted: Vec<Vec<f64>>,
    /// `ln p(o_0, …, o_{T−1})`.
    pub log_evidence: f64,
}

/// Output of [`hmm_smoother`] / [`smooth_filtered`].
#[derive(Debug, Clone, PartialEq)]
pub struct HmmSmoother {
    /// `marginals[t] = p(s_t | o_{0..T−1})`.
    pub marginals: Vec<Vec<f64>>,
    /// `joints[t][j][i] = p(s_{t+1} = j, s_t = i | o)`, `t < T−1`.
    pub joints: Vec<Vec<Vec<f64>>>,
}

fn check_single_factor(model: &DiscreteModel) -> Result<()> {
    if model.num_factors() != 1
        || model.b_dependencies != vec![vec![0]]
        || model.a_dependencies.iter().any(|d| d != &vec![0])
    {
        return Err(Error::Config("exact HMM inference needs one hidden factor with B_dependencies [[0]] and A_dependencies [[0], …]".into()));
    }
    Ok(())
}

fn check_actions(model: &DiscreteModel, t_len: usize, actions: &[Vec<usize>]) -> Result<()> {
    if actions.len() + 1 != t_len {
        return Err(Error::Shape {
            what: "HMM actions".into(),
            expected: format!("{}", t_len.saturating_sub(1)),
            found: format!("{}", actions.len()),
        });
    }
    for (t, u) in actions.iter().enumerate() {
        model.check_action(&format!("actions[{t}]"), u)?;
    }
    Ok(())
}

/// `(B(u) · q)[j] = Σ_i B[j, i, u] q[i]` for the single factor.
fn propagate(model: &DiscreteModel, u: usize, q: &[f64]) -> Vec<f64> {
    let n = model.num_states[0];
    let nu = model.num_controls[0];
    let b = model.b[0].data();
    (0..n)
        .map(|j| (0..n).map(|i| b[(j * n + i) * nu + u] * q[i]).sum())
        .collect()
}

/// Exact forward filter; see the module docs.
///
/// # Errors
/// [`Error::Config`] for a model that is not single-factor, shape/range errors for bad
/// inputs, [`Error::Numerical`] when an observation has zero probability.
pub fn hmm_filter(
    model: &DiscreteModel,
    obs: &[Vec<Vec<f64>>],
    actions: &[Vec<usize>],
    prior: &[f64],
) -> Result<HmmFilter> {
    check_single_factor(model)?;
    if obs.is_empty() {
        return Err(Error::Config(
            "HMM filter needs at least one observation".into(),
        ));
    }
    check_actions(model, obs.len(), actions)?;
    model.validate_prior(&[prior.to_vec()])?;
    let n = model.num_states[0];
    let mut filtered = Vec::with_capacity(obs.len());
    let mut predicted = Vec::with_capacity(obs.len());
    let mut pred = prior.to_vec();
    let mut log_evidence = 0.0;
    for (t, o) in obs.iter().enumerate() {
        validate_observation(model, o)?;
        let mut post = pred.clone();
        for (m, om) in o.iter().enumerate() {
            let a = model.a[m].data();
            for (s, p) in post.iter_mut().enumerate() {
                let mut ll = 0.0;
                for (k, &w) in om.iter().enumerate() {
                    if w != 0.0 {
                        ll += w * a[k * n + s].ln();
                    }
                }
                *p *= ll.exp();
            }
        }
        let c: f64 = post.iter().sum();
        if !(c > 0.0 && c.is_finite()) {
            return Err(Error::Numerical(format!(
                "HMM filter: observation at t={t} has probability {c} under the model"
            )));
        }
        post.iter_mut().for_each(|x| *x /= c);
        log_evidence += c.ln();
        predicted.push(pred);
        pred = if t + 1 < obs.len() {
            propagate(model, actions[t][0], &post)
        } else {
            Vec::new()
        };
        filtered.push(post);
    }
    Ok(HmmFilter {
        filtered,
        predicted,
        log_evidence,
    })
}

/// Backward smoothing of given filtering marginals (pymdp's `smoothing_exact`).
///
/// # Errors
/// As [`hmm_filter`], plus shape errors for `filtered`.
pub fn smooth_filtered(
    model: &DiscreteModel,
    filtered: &[Vec<f64>],
    actions: &[Vec<usize>],
) -> Result<HmmSmoother> {
    check_single_factor(model)?;
    if filtered.is_empty() {
        return Err(Error::Config(
            "smoother needs at least one time step".into(),
        ));
    }
    check_actions(model, filtered.len(), actions)?;
    let n = model.num_states[0];
    if let Some(t) = filtered.iter().position(|q| q.len() != n) {
        return Err(Error::Shape {
            what: format!("filtered[{t}]"),
            expected: format!("[{n}]"),
            found: format!("[{}]", filtered[t].len()),
        });
    }
    let t_len = filtered.len();
    let nu = model.num_controls[0];
    let b = model.b[0].data();
    // conditionals cond[t][j][i] = B_t[j,i] q_t[i] / max((B_t q_t)[j], eps)
    let mut conds = Vec::with_capacity(t_len - 1);
    for t in 0..t_len - 1 {
        let u = actions[t][0];
        let pred = propagate(model, u, &filtered[t]);
        let cond: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                (0..n)
                    .map(|i| b[(j * n + i) * nu + u] * filtered[t][i] / pred[j].max(EPS))
                    .collect()
            })
            .collect();
        conds.push(cond);
    }
    let mut smoothed = vec![Vec::new(); t_len];
    smoothed[t_len - 1] = filtered[t_len - 1].clone();
    for t in (0..t_len - 1).rev() {
        let next = &smoothed[t + 1];
        smoothed[t] = (0..n)
            .map(|i| (0..n).map(|j| conds[t][j][i] * next[j]).sum())
            .collect();
    }
    for s in smoothed.iter_mut() {
        let z = s.iter().sum::<f64>().max(EPS);
        s.iter_mut().for_each(|x| *x /= z);
    }
    let joints = (0..t_len - 1)
        .map(|t| {
            (0..n)
                .map(|j| {
                    (0..n)
                        .map(|i| conds[t][j][i] * smoothed[t + 1][j])
                        .collect()
                })
                .collect()
        })
        .collect();
    Ok(HmmSmoother {
        marginals: smoothed,
        joints,
    })
}

/// Exact forward–backward smoother: [`hmm_filter`] then [`smooth_filtered`].
///
/// # Errors
/// As [`hmm_filter`].
pub fn hmm_smoother(
    model: &DiscreteModel,
    obs: &[Vec<Vec<f64>>],
    actions: &[Vec<usize>],
    prior: &[f64],
) -> Result<(HmmFilter, HmmSmoother)> {
    let filt = hmm_filter(model, obs, actions, prior)?;
    let sm = smooth_filtered(model, &filt.filtered, actions)?;
    Ok((filt, sm))
}
