//! Observation log-likelihoods, guarded logs, softmax, entropy and the mean-field
//! marginalisation used by every discrete update.

use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;

pub use crate::generative::discrete::stable::{EPS, entropy, ln_stable, xlogy_stable};
pub use crate::math::softmax_in_place;

/// One-hot observation vectors from outcome indices (one per modality).
///
/// # Errors
/// [`Error::Shape`] for a wrong number of modalities, [`Error::OutOfRange`] for an
/// outcome index `≥ num_obs[m]`.
pub fn one_hot(model: &DiscreteModel, obs: &[usize]) -> Result<Vec<Vec<f64>>> {
    if obs.len() != model.num_modalities() {
        return Err(Error::Shape {
            what: "observation".into(),
            expected: format!("{} outcomes (one per modality)", model.num_modalities()),
            found: format!("{}", obs.len()),
        });
    }
    obs.iter()
        .enumerate()
        .map(|(m, &o)| {
            if o >= model.num_obs[m] {
                return Err(Error::OutOfRange {
                    what: format!("observation of modality {m} (num_obs[{m}])"),
                    index: o,
                    bound: model.num_obs[m],
                });
            }
            let mut v = vec![0.0; model.num_obs[m]];
            v[o] = 1.0;
            Ok(v)
        })
        .collect()
}

/// Checks a distributional observation: one finite, non-negative vector of length
/// `num_obs[m]` per modality.
///
/// # Errors
/// [`Error::Shape`] / [`Error::InvalidValue`] naming modality and entry.
pub fn validate_observation(model: &DiscreteModel, obs: &[Vec<f64>]) -> Result<()> {
    if obs.len() != model.num_modalities() {
        return Err(Error::Shape {
            what: "observation".into(),
            expected: format!("{} modalities", model.num_modalities()),
            found: format!("{}", obs.len()),
        });
    }
    for (m, o) in obs.iter().enumerate() {
        if o.len() != model.num_obs[m] {
            return Err(Error::Shape {
                what: format!("observation[{m}]"),
                expected: format!("[{}]", model.num_obs[m]),
                found: format!("[{}]", o.len()),
            });
        }
        if let Some(i) = o.iter().position(|x| !x.is_finite() || *x < 0.0) {
            return Err(Error::InvalidValue {
                what: format!("observation[{m}]"),
                index: format!("[{i}]"),
                value: format!("{}", o[i]),
                reason: "must be finite and non-negative".into(),
            });
        }
    }
    Ok(())
}

/// Log-likelihood tensors `ll_m[s…] = Σ_o o_m[o] · ln max(A_m[o, s…], ε)`, one flat
/// row-major vector per modality over the axes of `A_dependencies[m]`.
///
/// Internal invariant: `obs` passed [`validate_observation`].
pub fn log_likelihoods(model: &DiscreteModel, obs: &[Vec<f64>]) -> Vec<Vec<f64>> {
    model
        .a
        .iter()
        .zip(obs)
        .map(|(a, o)| {
            let inner = a.len() / a.shape()[0];
            let mut ll = vec![0.0; inner];
            for (k, &w) in o.iter().enumerate() {
                if w == 0.0 {
                    continue;
                }
                let row = &a.data()[k * inner..(k + 1) * inner];
                // ll += w · ln max(row, ε), vectorised (fdlibm log, ≤ 1 ulp from libm's)
                crate::math::axpy_ln_floor(w, row, EPS, &mut ll);
            }
            ll
        })
        .collect()
}

/// Adds to `out[deps[k]]` the mean-field message `E_{q_{deps∖k}}[ll]` of the
/// log-likelihood table `ll` (axes `dims`, beliefs `q` over `deps`) to each of
/// its factors; `buf` is scratch space.
pub(crate) fn add_marginal_messages(
    ll: &[f64],
    dims: &[usize],
    q: &[&[f64]],
    deps: &[usize],
    out: &mut [Vec<f64>],
    buf: &mut Vec<f64>,
) {
    for (pos, &f) in deps.iter().enumerate() {
        buf.clear();
        buf.resize(dims[pos], 0.0);
        marginal_keep(ll, dims, q, pos, buf);
        for (o, b) in out[f].iter_mut().zip(buf.iter()) {
            *o += b;
        }
    }
}

/// Mean-field marginal of a tensor over all axes but `keep`:
/// `out[j] = Σ_{idx: idx_keep = j} t[idx] Π_{a ≠ keep} q_a[idx_a]` (pymdp's
/// `factor_dot(t, qs_others, keep_dims=(keep,))`). `out` is overwritten.
pub fn marginal_keep(t: &[f64], dims: &[usize], qs: &[&[f64]], keep: usize, out: &mut [f64]) {
    if dims.len() == 1 {
        out.copy_from_slice(t);
        return;
    }
    if dims.len() == 2 {
        // out = t · q1 (keep 0) or q0ᵀ · t (keep 1)
        if keep == 0 {
            crate::generative::discrete::tensor::matvec(t, qs[1], out);
        } else {
            out.iter_mut().for_each(|x| *x = 0.0);
            for (row, &w) in t.chunks_exact(dims[1]).zip(qs[0]) {
                for (o, &v) in out.iter_mut().zip(row) {
                    *o += w * v;
                }
            }
        }
        return;
    }
    out.iter_mut().for_each(|x| *x = 0.0);
    let k = dims.len();
    let mut idx = vec![0usize; k];
    for &v in t {
        let mut w = v;
        for a in 0..k {
            if a != keep {
                w *= qs[a][idx[a]];
            }
        }
        out[idx[keep]] += w;
        for a in (0..k).rev() {
            idx[a] += 1;
            if idx[a] < dims[a] {
                break;
            }
            idx[a] = 0;
        }
    }
}

/// Full mean-field expectation `Σ_idx t[idx] Π_a q_a[idx_a]`.
pub fn expect_all(t: &[f64], dims: &[usize], qs: &[&[f64]]) -> f64 {
    let k = dims.len();
    let mut idx = vec![0usize; k];
    let mut s = 0.0;
    for &v in t {
        let mut w = v;
        for a in 0..k {
            w *= qs[a][idx[a]];
        }
        s += w;
        for a in (0..k).rev() {
            idx[a] += 1;
            if idx[a] < dims[a] {
                break;
            }
            idx[a] = 0;
        }
    }
    s
}

/// Dimensions of `ll_m` (the state axes of `A[m]`).
pub fn ll_dims(model: &DiscreteModel, m: usize) -> Vec<usize> {
    model.a_dependencies[m]
        .iter()
        .map(|&f| model.num_states[f])
        .collect()
}

/// `Σ_{m: f ∈ deps[m]} E_{q_{deps[m] \ f}}[ll_m]` for every factor `f` (pymdp's
/// `all_marginal_log_likelihood`); factors in no modality get zeros.
pub fn all_marginal_ll(model: &DiscreteModel, lls: &[Vec<f64>], qs: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = model.num_states.iter().map(|&n| vec![0.0; n]).collect();
    all_marginal_ll_into(model, lls, qs, &mut out, &mut Vec::new());
    out
}

/// [`all_marginal_ll`] into preallocated `out` (one vector of length `num_states[f]` per
/// factor, overwritten), with `buf` as scratch: no allocation for modalities with one or
/// two dependencies (the FPI hot loop). Same arithmetic, hence the same numbers.
pub fn all_marginal_ll_into(
    model: &DiscreteModel,
    lls: &[Vec<f64>],
    qs: &[Vec<f64>],
    out: &mut [Vec<f64>],
    buf: &mut Vec<f64>,
) {
    out.iter_mut()
        .for_each(|o| o.iter_mut().for_each(|x| *x = 0.0));
    for (m, ll) in lls.iter().enumerate() {
        let deps = &model.a_dependencies[m];
        match deps.len() {
            1 => {
                for (o, l) in out[deps[0]].iter_mut().zip(ll) {
                    *o += l;
                }
            }
            2 => {
                let (d0, d1) = (deps[0], deps[1]);
                let dims = [model.num_states[d0], model.num_states[d1]];
                let q: [&[f64]; 2] = [&qs[d0], &qs[d1]];
                add_marginal_messages(ll, &dims, &q, deps, out, buf);
            }
            _ => {
                let dims = ll_dims(model, m);
                let q: Vec<&[f64]> = deps.iter().map(|&f| qs[f].as_slice()).collect();
                add_marginal_messages(ll, &dims, &q, deps, out, buf);
            }
        }
    }
}

/// Accuracy `Σ_m E_q[ll_m]`.
pub fn accuracy(model: &DiscreteModel, lls: &[Vec<f64>], qs: &[Vec<f64>]) -> f64 {
    let mut acc = 0.0;
    for (m, ll) in lls.iter().enumerate() {
        let deps = &model.a_dependencies[m];
        if deps.len() == 2 {
            // Σ_i q0[i] (ll[i, :] · q1), allocation-free
            let (q0, q1) = (&qs[deps[0]], &qs[deps[1]]);
            acc += ll
                .chunks_exact(q1.len())
                .zip(q0)
                .map(|(row, &w)| w * crate::generative::discrete::tensor::dot(row, q1))
                .sum::<f64>();
            continue;
        }
        let dims = ll_dims(model, m);
        let q: Vec<&[f64]> = model.a_dependencies[m]
            .iter()
            .map(|&f| qs[f].as_slice())
            .collect();
        acc += expect_all(ll, &dims, &q);
    }
    acc
}

/// `Σ_f Σ q ln q` (with the ε guard).
pub fn neg_entropy(qs: &[Vec<f64>]) -> f64 {
    qs.iter().map(|q| -entropy(q)).sum()
}

/// `−Σ_f q_f · ln max(p_f, ε)`.
pub fn cross_entropy(qs: &[Vec<f64>], prior: &[Vec<f64>]) -> f64 {
    qs.iter()
        .zip(prior)
        .map(|(q, p)| {
            -q.iter()
                .zip(p)
                .map(|(&x, &y)| xlogy_stable(x, y))
                .sum::<f64>()
        })
        .sum()
}
