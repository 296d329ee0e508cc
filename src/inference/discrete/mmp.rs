//! Marginal message passing over a window (pymdp 1.0.4 `algos.run_mmp`).
//!
//! For a window of `T` observations `o_0..o_{T−1}` and the actions `u_0..u_{T−2}` between
//! them, start from uniform `q_τ,f` and run exactly `num_iter` parallel sweeps
//!
//! `q_τ,f ← softmax(ln A_τ,f + m⁺_τ,f + m⁻_τ,f)`
//!
//! * `ln A_τ,f = Σ_{m ∋ f} E_{q_τ, others}[ll_m(o_τ)]`;
//! * forward `m⁺_0 = ln max(prior_f, ε)`, `m⁺_τ = ln max(B_{τ−1}[f] · Π_{deps} q_{τ−1}, ε)`,
//!   each multiplied by ½ for `τ < T−1` (full weight on the last slot);
//! * backward `m⁻_τ = ½ Σ_{g: f ∈ B_deps[g]} ln max(q_{τ+1,g} · B̃_τ[g], ε)` for `τ < T−1`
//!   (0 on the last slot), with `B̃_τ[g]` the transition of `g` under `u_τ`, contracted
//!   with the τ-marginals of `g`'s other dependencies, normalised over the `s_τ,f` axis.
//!
//! The update is written as pymdp's mirror-descent step with `τ_step = 1`
//! (`ln q + (ln A − ln q + m⁻ + m⁺)`, mean-centred before the softmax), so the arithmetic
//! follows pymdp's order. Free energy per slot follows `calc_vfe` ([`sequence_vfe`]).
//!
//! Reference: Parr et al. (2019) "Neuronal message passing using mean-field, Bethe, and
//! marginal approximations"; pymdp 1.0.4 `algos.get_mmp_messages`.

use super::likelihood::{
    accuracy, all_marginal_ll, cross_entropy, expect_all, ln_stable, log_likelihoods, neg_entropy,
    softmax_in_place, validate_observation,
};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::tensor::contract_trailing;
use crate::inference::FreeEnergy;

/// Posterior over a window of time slots.
#[derive(Debug, Clone, PartialEq)]
pub struct SequencePosterior {
    /// `qs[τ][f]`: marginal of factor `f` at slot `τ`.
    pub qs: Vec<Vec<Vec<f64>>>,
    /// Free-energy ledger per slot.
    pub free_energy_t: Vec<FreeEnergy>,
    /// Sweeps performed.
    pub iterations: usize,
}

impl SequencePosterior {
    /// Total free energy `Σ_τ F_τ` (pymdp's `vfe`).
    pub fn free_energy(&self) -> f64 {
        self.free_energy_t.iter().map(FreeEnergy::total).sum()
    }

    /// Summed ledger over slots.
    pub fn free_energy_ledger(&self) -> FreeEnergy {
        self.free_energy_t
            .iter()
            .fold(FreeEnergy::default(), |a, b| a + *b)
    }
}

/// `B[f][..., u]` contracted with `Π_{d ∈ B_deps[f], d ≠ keep_factor} q[d]`, keeping
/// `(s_next, s_keep)`; returns a row-major `[num_states[f], num_states[keep]]` matrix.
fn transition_marginal(
    model: &DiscreteModel,
    g: usize,
    u: usize,
    q: &[Vec<f64>],
    keep_factor: usize,
) -> Vec<f64> {
    let bu = model.b[g].slice_last(u).expect("action checked");
    let deps = &model.b_dependencies[g];
    let dims: Vec<usize> = bu.shape().to_vec();
    let pos = deps
        .iter()
        .position(|&d| d == keep_factor)
        .expect("dependency present");
    let ns = dims[0];
    let nk = dims[1 + pos];
    let mut out = vec![0.0; ns * nk];
    // iterate every element of B[g][..., u]
    let k = dims.len();
    let mut idx = vec![0usize; k];
    for &v in bu.data() {
        let mut w = v;
        for (j, &d) in deps.iter().enumerate() {
            if j != pos {
                w *= q[d][idx[1 + j]];
            }
        }
        out[idx[0] * nk + idx[1 + pos]] += w;
        for a in (0..k).rev() {
            idx[a] += 1;
            if idx[a] < dims[a] {
                break;
            }
            idx[a] = 0;
        }
    }
    out
}

/// Forward message `ln max(B[f][…, u_f] · Π_{d ∈ B_deps[f]} q_prev[d], ε)` into a slot
/// (unweighted; the caller halves it on every slot but the last).
fn forward_message(
    model: &DiscreteModel,
    f: usize,
    u: &[usize],
    q_prev: &[Vec<f64>],
    scratch: &mut Vec<f64>,
) -> Vec<f64> {
    let bu = model.b[f].slice_last(u[f]).expect("checked");
    let xs: Vec<&[f64]> = model.b_dependencies[f]
        .iter()
        .map(|&d| q_prev[d].as_slice())
        .collect();
    let mut pred = vec![0.0; model.num_states[f]];
    contract_trailing(bu.data(), bu.shape(), &xs, &mut pred, scratch);
    pred.iter().map(|&x| ln_stable(x)).collect()
}

/// Backward message to factor `f` of a slot τ < T−1:
/// `½ Σ_{g: f ∈ B_deps[g]} ln max(q_{τ+1,g} · B̃_τ[g], ε)`, with `B̃_τ[g]` the transition of
/// `g` under `u_g` contracted with the τ-marginals of `g`'s other dependencies and
/// normalised over the `s_τ,f` axis.
fn backward_message(
    model: &DiscreteModel,
    f: usize,
    children: &[usize],
    u: &[usize],
    q_now: &[Vec<f64>],
    q_next: &[Vec<f64>],
) -> Vec<f64> {
    let n = model.num_states[f];
    let mut bwd = vec![0.0; n];
    for &g in children {
        let bm = transition_marginal(model, g, u[g], q_now, f);
        let ng = model.num_states[g];
        let mut msg = vec![0.0; n];
        for sp in 0..ng {
            let row = &bm[sp * n..(sp + 1) * n];
            let rs: f64 = row.iter().sum::<f64>().max(super::EPS);
            let w = q_next[g][sp];
            for (m, &r) in msg.iter_mut().zip(row) {
                *m += w * (r / rs);
            }
        }
        for (b, m) in bwd.iter_mut().zip(&msg) {
            *b += ln_stable(*m) * 0.5;
        }
    }
    bwd
}

/// [`mmp()`]'s input checks: a non-empty window, one fewer action than observations, and
/// observations, actions and prior that fit the model.
fn check_inputs(
    model: &DiscreteModel,
    obs: &[Vec<Vec<f64>>],
    actions: &[Vec<usize>],
    prior: &[Vec<f64>],
) -> Result<()> {
    let t_len = obs.len();
    if t_len == 0 {
        return Err(Error::Config("mmp needs at least one observation".into()));
    }
    if actions.len() + 1 != t_len {
        return Err(Error::Shape {
            what: "mmp actions".into(),
            expected: format!("{} (one fewer than observations)", t_len - 1),
            found: format!("{}", actions.len()),
        });
    }
    for o in obs {
        validate_observation(model, o)?;
    }
    for (t, u) in actions.iter().enumerate() {
        model.check_action(&format!("actions[{t}]"), u)?;
    }
    model.validate_prior(prior)
}

/// Marginal message passing over a window; see the module docs.
///
/// * `obs[τ]`: distributional observation at slot τ (one vector per modality);
/// * `actions[τ]`: the action (one per factor) taken between slots τ and τ+1
///   (`actions.len() == obs.len() − 1`);
/// * `prior`: prior of the first slot (pymdp always uses `D` here).
///
/// # Errors
/// Shape / range errors for malformed observations, actions or prior.
pub fn mmp(
    model: &DiscreteModel,
    obs: &[Vec<Vec<f64>>],
    actions: &[Vec<usize>],
    prior: &[Vec<f64>],
    num_iter: usize,
) -> Result<SequencePosterior> {
    check_inputs(model, obs, actions, prior)?;
    let t_len = obs.len();
    let nf = model.num_factors();
    let lls: Vec<Vec<Vec<f64>>> = obs.iter().map(|o| log_likelihoods(model, o)).collect();
    let ln_prior: Vec<Vec<f64>> = prior
        .iter()
        .map(|p| p.iter().map(|&x| ln_stable(x)).collect())
        .collect();
    let inv_deps: Vec<Vec<usize>> = (0..nf)
        .map(|f| {
            (0..nf)
                .filter(|&g| model.b_dependencies[g].contains(&f))
                .collect()
        })
        .collect();
    let mut qs: Vec<Vec<Vec<f64>>> = (0..t_len)
        .map(|_| {
            model
                .num_states
                .iter()
                .map(|&n| vec![1.0 / n as f64; n])
                .collect()
        })
        .collect();
    // softmax of zeros is exactly uniform only up to rounding; mimic jax: softmax(0) = exp(0)/n
    for q_t in qs.iter_mut() {
        for q in q_t.iter_mut() {
            let mut z = vec![0.0; q.len()];
            softmax_in_place(&mut z);
            *q = z;
        }
    }
    let mut scratch = Vec::new();
    for _ in 0..num_iter {
        let mut new_qs = qs.clone();
        for tau in 0..t_len {
            let ln_a = all_marginal_ll(model, &lls[tau], &qs[tau]);
            for f in 0..nf {
                let n = model.num_states[f];
                let last = tau + 1 == t_len;
                let mut fwd = if tau == 0 {
                    ln_prior[f].clone()
                } else {
                    forward_message(model, f, &actions[tau - 1], &qs[tau - 1], &mut scratch)
                };
                if !last {
                    fwd.iter_mut().for_each(|x| *x *= 0.5);
                }
                let bwd = if last {
                    vec![0.0; n]
                } else {
                    backward_message(
                        model,
                        f,
                        &inv_deps[f],
                        &actions[tau],
                        &qs[tau],
                        &qs[tau + 1],
                    )
                };
                // mirror-descent step with unit step size
                let lnq: Vec<f64> = qs[tau][f].iter().map(|&x| ln_stable(x)).collect();
                let mut x: Vec<f64> = (0..n)
                    .map(|s| lnq[s] + (((ln_a[f][s] - lnq[s]) + bwd[s]) + fwd[s]))
                    .collect();
                let mean = x.iter().sum::<f64>() / n as f64;
                x.iter_mut().for_each(|v| *v -= mean);
                softmax_in_place(&mut x);
                new_qs[tau][f] = x;
            }
        }
        qs = new_qs;
    }
    let free_energy_t = sequence_vfe(model, &lls, &qs, actions, prior);
    Ok(SequencePosterior {
        qs,
        free_energy_t,
        iterations: num_iter,
    })
}

/// Per-slot free energy of a sequence of marginals (pymdp's `calc_vfe` for sequences
/// without pairwise joints): `complexity_τ = Σ q ln q` plus, on slot 0, the prior
/// cross-entropy `−Σ_f q_0,f · ln max(prior_f, ε)` and, on slot τ ≥ 1, the
/// [`transition_cross_entropy`]; `accuracy_τ = Σ_m E_{q_τ}[ll_m(o_τ)]`.
///
/// Internal invariants: `lls`, `qs` and `actions` fit the model (as [`mmp()`] checks).
pub fn sequence_vfe(
    model: &DiscreteModel,
    lls: &[Vec<Vec<f64>>],
    qs: &[Vec<Vec<f64>>],
    actions: &[Vec<usize>],
    prior: &[Vec<f64>],
) -> Vec<FreeEnergy> {
    (0..qs.len())
        .map(|tau| {
            let cross = if tau == 0 {
                cross_entropy(&qs[0], prior)
            } else {
                transition_cross_entropy(model, &qs[tau], &qs[tau - 1], &actions[tau - 1])
            };
            FreeEnergy {
                complexity: neg_entropy(&qs[tau]) + cross,
                accuracy: accuracy(model, &lls[tau], &qs[tau]),
            }
        })
        .collect()
}

/// Transition cross-entropy of one sequence slot,
/// `−Σ_f E_{q_τ,f Π_{d ∈ B_deps[f]} q_{τ−1,d}}[ln max(B[f][s', s…, u_f], ε)]`, for the
/// marginals `q_next = q_τ`, `q_prev = q_{τ−1}` and the action `u` taken between them.
///
/// Internal invariants: the marginals fit the model and `u` is in range.
pub fn transition_cross_entropy(
    model: &DiscreteModel,
    q_next: &[Vec<f64>],
    q_prev: &[Vec<f64>],
    u: &[usize],
) -> f64 {
    let mut tce = 0.0;
    for f in 0..model.num_factors() {
        let bu = model.b[f].slice_last(u[f]).expect("checked");
        let ln_b: Vec<f64> = bu.data().iter().map(|&x| ln_stable(x)).collect();
        let mut xs: Vec<&[f64]> = vec![q_next[f].as_slice()];
        xs.extend(
            model.b_dependencies[f]
                .iter()
                .map(|&d| q_prev[d].as_slice()),
        );
        tce += -expect_all(&ln_b, bu.shape(), &xs);
    }
    tce
}
