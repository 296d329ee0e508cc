//! Parameter learning for [`DiscreteModel`]s: Dirichlet updates of `pA`, `pB`, `pD`
//! (numerically equal to pymdp 1.0.4), habits `E` and the policy precision `γ`
//! (SPM's `spm_MDP_VB_X`, which pymdp lacks).
//!
//! **Dirichlet counts** (pymdp 1.0.4 `learning.py`, `Agent.infer_parameters`; SPM
//! `spm_MDP_VB_X.m`, "Learning" block; Da Costa et al. 2020, §4): with learning rate `η`
//! and a retention factor `ω ∈ (0, 1]` (forgetting rate `1 − ω`, Smith, Friston & Whyte
//! 2022, *A step-by-step tutorial on active inference*, eq. 20 and its `omega` parameter),
//!
//! * `pA[m] ← ω·pA[m] + η · Σ_t o_t[m] ⊗ (⊗_{d ∈ A_deps[m]} q_t[d])`
//! * `pB[f] ← ω·pB[f] + η · Σ_{t ≥ 1} q_t[f] ⊗ (⊗_{d ∈ B_deps[f]} q_{t−1}[d]) ⊗ e(u_{t−1,f})`
//!   (only when the window has at least two time points, as pymdp)
//! * `pD[f] ← ω·pD[f] + η · q_0[f]`
//!
//! followed by the expected values `A = E[pA]`, `B = E[pB]`, `D = E[pD]` computed as pymdp's
//! `dirichlet_expected_value`: every entry clipped to `≥ ε` (`f64::EPSILON`), then
//! normalised over axis 0. pymdp 1.0.4's JAX back end has no forgetting (`ω = 1`) and does
//! not mask structural zeros of `A`/`B`; [`DirichletOptions::keep_structural_zeros`]
//! multiplies the increment by `[p > 0]`, as SPM (`da.*(a > 0)`) and pymdp's legacy numpy
//! back end do, so that impossible outcomes/transitions stay impossible. For `pD` pymdp's
//! legacy `update_state_prior_dirichlet` always masks (`pD > 0`), which is the default of
//! [`LearningOptions::default`].
//!
//! **Habits** (SPM `spm_MDP_VB_X.m`: `MDP.e = MDP.e + u(:,T)`): a Dirichlet over policies,
//! `e ← ω·e + η·q(π)`, with `E = e / Σ e` ([`update_habits`]).
//!
//! **Precision** (SPM `spm_MDP_VB_X.m`, the `beta`/`qb` update; Friston et al. 2017,
//! *Active inference: a process theory*, eq. B.4 / Table 2): `γ = 1/β` with a Gamma prior of
//! rate `β₀`; the prior and posterior policy distributions are
//! `π₀ = σ(ln E − γ G)` and `π = σ(ln E − γ G − F)` (`F(π)` the variational free energy of
//! past observations under each policy), and the rate descends its free-energy gradient
//! `∂F/∂β = β − β₀ − (π − π₀)·G`:
//!
//! `β ← β − κ (β − β₀ − (π − π₀)·G)`, `κ = 1/2` in SPM ([`infer_precision`]).
//!
//! Here `G` is actinf's expected free energy (lower is better); SPM's code carries
//! `Q = −G`, so its `dFdg = qb − β + (qu − pu)'·Q` is the same expression. When the evidence
//! favours policies with low `G` (`(π − π₀)·G < 0`) the rate falls and `γ` rises: the
//! agent becomes more confident of its plans ("dopaminergic" precision).
//!
//! ```
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::inference::discrete::learning::{update_pa, DirichletOptions};
//! let mut m = DiscreteModel::from_json_str(
//!     r#"{"A": [[[0.5, 0.5], [0.5, 0.5]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]],
//!         "pA": [[[1.0, 1.0], [1.0, 1.0]]]}"#).unwrap();
//! // saw outcome 0 while certain of state 1
//! let pa = update_pa(&m, &[vec![vec![0.0, 1.0]]], &[vec![vec![1.0, 0.0]]],
//!                    &DirichletOptions::default()).unwrap();
//! assert_eq!(pa[0].data(), &[1.0, 2.0, 1.0, 1.0]);
//! ```

use crate::error::{Error, Result};
use crate::generative::discrete::{DiscreteModel, Tensor};
use crate::inference::discrete::EPS;

/// How one Dirichlet array is updated: `p ← ω·p + η·counts` (masked if asked).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirichletOptions {
    /// Learning rate `η` (pymdp's `lr_pA` / `lr_pB`, SPM's `eta`), default 1.
    pub learning_rate: f64,
    /// Retention factor `ω ∈ (0, 1]`; `1` (default) = no forgetting, as pymdp.
    pub retention: f64,
    /// Multiply the increment by `[p > 0]` so structural zeros stay zero (SPM).
    /// Default `false` (pymdp 1.0.4's JAX back end).
    pub keep_structural_zeros: bool,
}

impl Default for DirichletOptions {
    fn default() -> Self {
        Self {
            learning_rate: 1.0,
            retention: 1.0,
            keep_structural_zeros: false,
        }
    }
}

impl DirichletOptions {
    /// Options with learning rate `η`, no forgetting, no masking (pymdp).
    pub fn with_rate(learning_rate: f64) -> Self {
        Self {
            learning_rate,
            ..Self::default()
        }
    }

    fn validate(&self, what: &str) -> Result<()> {
        if !self.learning_rate.is_finite() || self.learning_rate < 0.0 {
            return Err(Error::InvalidValue {
                what: format!("{what} learning rate"),
                index: "-".into(),
                value: format!("{}", self.learning_rate),
                reason: "must be finite and ≥ 0".into(),
            });
        }
        if !(self.retention > 0.0 && self.retention <= 1.0) {
            return Err(Error::InvalidValue {
                what: format!("{what} retention"),
                index: "-".into(),
                value: format!("{}", self.retention),
                reason: "must lie in (0, 1]".into(),
            });
        }
        Ok(())
    }

    /// `p ← ω·p + η·[p > 0]?·counts`, element-wise.
    fn apply(&self, p: &mut [f64], counts: &[f64]) {
        for (x, &c) in p.iter_mut().zip(counts) {
            let inc = if self.keep_structural_zeros && *x <= 0.0 {
                0.0
            } else {
                self.learning_rate * c
            };
            *x = self.retention * *x + inc;
        }
    }
}

/// Options for [`learn`]: one [`DirichletOptions`] per array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearningOptions {
    /// Update of `pA` (default: pymdp, η = 1).
    pub a: DirichletOptions,
    /// Update of `pB` (default: pymdp, η = 1).
    pub b: DirichletOptions,
    /// Update of `pD` (default: η = 1, structural zeros kept, as pymdp's legacy back end).
    pub d: DirichletOptions,
}

impl Default for LearningOptions {
    fn default() -> Self {
        Self {
            a: DirichletOptions::default(),
            b: DirichletOptions::default(),
            d: DirichletOptions {
                keep_structural_zeros: true,
                ..DirichletOptions::default()
            },
        }
    }
}

fn check_history(model: &DiscreteModel, qs: &[Vec<Vec<f64>>]) -> Result<()> {
    for (t, q) in qs.iter().enumerate() {
        model.validate_prior(q).map_err(|e| match e {
            Error::Shape {
                what,
                expected,
                found,
            } => Error::Shape {
                what: format!("qs history[{t}] {what}"),
                expected,
                found,
            },
            other => other,
        })?;
    }
    Ok(())
}

/// Row-major outer product `first ⊗ xs[0] ⊗ xs[1] ⊗ …` into `out`.
fn outer_into(first: &[f64], xs: &[&[f64]], out: &mut Vec<f64>, tmp: &mut Vec<f64>) {
    out.clear();
    out.extend_from_slice(first);
    for x in xs {
        tmp.clear();
        for &a in out.iter() {
            tmp.extend(x.iter().map(|&b| a * b));
        }
        std::mem::swap(out, tmp);
    }
}

/// Updated Dirichlet parameters over `A` from a window of posteriors and observations.
///
/// * `qs`: `[t][f][s]` state marginals (pymdp: the filtered marginals of each step);
/// * `obs`: `[t][m][o]` observation distributions (one-hot for indices,
///   [`one_hot`](crate::inference::discrete::one_hot)).
///
/// Returns `ω·pA + η Σ_t o_t ⊗ q_t` per modality (see the module docs).
///
/// # Errors
/// [`Error::Config`] when the model has no `pA`; shape errors for the history.
pub fn update_pa(
    model: &DiscreteModel,
    qs: &[Vec<Vec<f64>>],
    obs: &[Vec<Vec<f64>>],
    opts: &DirichletOptions,
) -> Result<Vec<Tensor>> {
    opts.validate("pA")?;
    let pa = model
        .pa
        .as_ref()
        .ok_or_else(|| Error::Config("A learning needs pA in the model".into()))?;
    if qs.len() != obs.len() {
        return Err(Error::Shape {
            what: "observation history".into(),
            expected: format!("{} steps (as the qs history)", qs.len()),
            found: format!("{}", obs.len()),
        });
    }
    check_history(model, qs)?;
    for o in obs {
        crate::inference::discrete::validate_observation(model, o)?;
    }
    let mut out = Vec::with_capacity(pa.len());
    let (mut buf, mut tmp) = (Vec::new(), Vec::new());
    for (m, p) in pa.iter().enumerate() {
        let mut counts = vec![0.0; p.len()];
        for (q_t, o_t) in qs.iter().zip(obs) {
            let xs: Vec<&[f64]> = model.a_dependencies[m]
                .iter()
                .map(|&d| q_t[d].as_slice())
                .collect();
            outer_into(&o_t[m], &xs, &mut buf, &mut tmp);
            for (c, v) in counts.iter_mut().zip(&buf) {
                *c += v;
            }
        }
        let mut new = p.clone();
        opts.apply(new.data_mut(), &counts);
        out.push(new);
    }
    Ok(out)
}

/// Updated Dirichlet parameters over `B` from a window of posteriors and the actions
/// taken between them (`actions[t]` leads from step `t` to `t + 1`, one entry per factor).
///
/// Returns `ω·pB + η Σ_{t≥1} q_t[f] ⊗ q_{t−1}[deps] ⊗ e(u_{t−1})`; with fewer than two
/// time points the counts are zero (pymdp updates `B` only when `T ≥ 2`).
///
/// # Errors
/// [`Error::Config`] when the model has no `pB`; shape / range errors for the history.
pub fn update_pb(
    model: &DiscreteModel,
    qs: &[Vec<Vec<f64>>],
    actions: &[Vec<usize>],
    opts: &DirichletOptions,
) -> Result<Vec<Tensor>> {
    opts.validate("pB")?;
    let pb = model
        .pb
        .as_ref()
        .ok_or_else(|| Error::Config("B learning needs pB in the model".into()))?;
    check_history(model, qs)?;
    if qs.len() >= 2 && actions.len() < qs.len() - 1 {
        return Err(Error::Shape {
            what: "action history".into(),
            expected: format!("at least {} steps (one fewer than qs)", qs.len() - 1),
            found: format!("{}", actions.len()),
        });
    }
    for (t, u) in actions.iter().take(qs.len().saturating_sub(1)).enumerate() {
        model.check_action(&format!("actions[{t}]"), u)?;
    }
    let mut out = Vec::with_capacity(pb.len());
    let (mut buf, mut tmp) = (Vec::new(), Vec::new());
    for (f, p) in pb.iter().enumerate() {
        let nu = model.num_controls[f];
        let mut counts = vec![0.0; p.len()];
        for t in 1..qs.len() {
            let xs: Vec<&[f64]> = model.b_dependencies[f]
                .iter()
                .map(|&d| qs[t - 1][d].as_slice())
                .collect();
            outer_into(&qs[t][f], &xs, &mut buf, &mut tmp);
            let u = actions[t - 1][f];
            for (k, v) in buf.iter().enumerate() {
                counts[k * nu + u] += v;
            }
        }
        let mut new = p.clone();
        opts.apply(new.data_mut(), &counts);
        out.push(new);
    }
    Ok(out)
}

/// Updated Dirichlet parameters over `D`: `ω·pD + η·q_0` (masked by `pD > 0` when
/// `keep_structural_zeros`, pymdp's legacy `update_state_prior_dirichlet`).
///
/// # Errors
/// [`Error::Config`] without `pD`; shape errors for `qs0`.
pub fn update_pd(
    model: &DiscreteModel,
    qs0: &[Vec<f64>],
    opts: &DirichletOptions,
) -> Result<Vec<Vec<f64>>> {
    opts.validate("pD")?;
    let pd = model
        .pd
        .as_ref()
        .ok_or_else(|| Error::Config("D learning needs pD in the model".into()))?;
    model.validate_prior(qs0)?;
    Ok(pd
        .iter()
        .zip(qs0)
        .map(|(p, q)| {
            let mut new = p.clone();
            opts.apply(&mut new, q);
            new
        })
        .collect())
}

/// pymdp's `dirichlet_expected_value`: `max(p, ε) / Σ_{axis 0} max(p, ε)`.
pub fn dirichlet_expected(p: &Tensor) -> Tensor {
    let mut out = p.map(|x| x.max(EPS));
    let n0 = out.shape().first().copied().unwrap_or(1).max(1);
    let sums = out.sum_axis0();
    let inner = sums.len();
    for o in 0..n0 {
        for (j, s) in sums.iter().enumerate() {
            out.data_mut()[o * inner + j] /= s;
        }
    }
    out
}

fn expected_vec(p: &[f64]) -> Vec<f64> {
    let c: Vec<f64> = p.iter().map(|x| x.max(EPS)).collect();
    let s: f64 = c.iter().sum();
    c.into_iter().map(|x| x / s).collect()
}

/// One window of experience for [`learn`].
#[derive(Debug, Clone, Copy)]
pub struct Experience<'a> {
    /// State marginals `[t][f][s]`.
    pub qs: &'a [Vec<Vec<f64>>],
    /// Observation distributions `[t][m][o]`.
    pub obs: &'a [Vec<Vec<f64>>],
    /// Actions `[t][f]` between consecutive steps (at least `qs.len() − 1`).
    pub actions: &'a [Vec<usize>],
}

/// Learns every array the model carries Dirichlet parameters for, in place: `pA → A`,
/// `pB → B` and (from the first step of the window) `pD → D`, each followed by its
/// expected value. Arrays without Dirichlet parameters are left alone.
///
/// # Errors
/// As [`update_pa`], [`update_pb`], [`update_pd`]; the model is unchanged on error.
pub fn learn(model: &mut DiscreteModel, exp: Experience<'_>, opts: &LearningOptions) -> Result<()> {
    let pa = match model.pa {
        Some(_) => Some(update_pa(model, exp.qs, exp.obs, &opts.a)?),
        None => None,
    };
    let pb = match model.pb {
        Some(_) => Some(update_pb(model, exp.qs, exp.actions, &opts.b)?),
        None => None,
    };
    let pd = match (&model.pd, exp.qs.first()) {
        (Some(_), Some(q0)) => Some(update_pd(model, q0, &opts.d)?),
        _ => None,
    };
    if let Some(pa) = pa {
        model.a = pa.iter().map(dirichlet_expected).collect();
        model.pa = Some(pa);
    }
    if let Some(pb) = pb {
        model.b = pb.iter().map(dirichlet_expected).collect();
        model.pb = Some(pb);
    }
    if let Some(pd) = pd {
        model.d = pd.iter().map(|p| expected_vec(p)).collect();
        model.pd = Some(pd);
    }
    Ok(())
}

/// Habit learning (SPM `spm_MDP_VB_X.m`: `e ← e + q(π)`): `e ← ω·e + η·q(π)`.
///
/// `e` are Dirichlet concentrations over the policies, `q_pi` the policy posterior at the
/// end of a trial. The new habits are `E = e / Σ e` ([`habits_from_counts`]).
///
/// # Errors
/// [`Error::Shape`] when the lengths differ; value errors for negative/NaN input.
pub fn update_habits(e: &[f64], q_pi: &[f64], opts: &DirichletOptions) -> Result<Vec<f64>> {
    opts.validate("habits e")?;
    if e.len() != q_pi.len() {
        return Err(Error::Shape {
            what: "habits e".into(),
            expected: format!("{} entries (one per policy)", q_pi.len()),
            found: format!("{}", e.len()),
        });
    }
    for (name, v) in [("habits e", e), ("q_pi", q_pi)] {
        if let Some(i) = v.iter().position(|x| !x.is_finite() || *x < 0.0) {
            return Err(Error::InvalidValue {
                what: name.into(),
                index: format!("[{i}]"),
                value: format!("{}", v[i]),
                reason: "must be finite and ≥ 0".into(),
            });
        }
    }
    let mut out = e.to_vec();
    opts.apply(&mut out, q_pi);
    Ok(out)
}

/// The habit prior `E = e / Σ e` (pymdp's `E`) from Dirichlet counts.
pub fn habits_from_counts(e: &[f64]) -> Vec<f64> {
    expected_vec(e)
}

/// Options of [`infer_precision`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrecisionOptions {
    /// Prior rate `β₀` of the Gamma prior over `γ` (prior mean `γ = 1/β₀`); SPM default 1.
    pub beta0: f64,
    /// Step size `κ` of the gradient update (SPM: 1/2).
    pub step: f64,
    /// Number of updates (SPM runs one per variational iteration, 16 by default).
    pub iterations: usize,
}

impl Default for PrecisionOptions {
    fn default() -> Self {
        Self {
            beta0: 1.0,
            step: 0.5,
            iterations: 16,
        }
    }
}

/// The result of [`infer_precision`].
#[derive(Debug, Clone, PartialEq)]
pub struct PrecisionPosterior {
    /// Posterior rate `β` (`γ = 1/β`).
    pub beta: f64,
    /// Posterior precision `γ = 1/β`.
    pub gamma: f64,
    /// Posterior over policies `π = σ(ln E − γ G − F)` at the final `γ`.
    pub q_pi: Vec<f64>,
    /// Prior over policies `π₀ = σ(ln E − γ G)` at the final `γ`.
    pub q_pi_prior: Vec<f64>,
    /// `γ` after each update (length = iterations).
    pub gamma_trace: Vec<f64>,
}

/// One step of SPM's precision update, `β − κ (β − β₀ − (π − π₀)·G)` (see module docs).
pub fn beta_step(
    beta: f64,
    beta0: f64,
    q_pi: &[f64],
    q_pi_prior: &[f64],
    efe: &[f64],
    step: f64,
) -> f64 {
    let eg: f64 = q_pi
        .iter()
        .zip(q_pi_prior)
        .zip(efe)
        .map(|((p, p0), g)| (p - p0) * g)
        .sum();
    beta - step * (beta - beta0 - eg)
}

/// Joint inference of the policy posterior and the precision `γ` (SPM `spm_MDP_VB_X`).
///
/// * `efe`: `G(π)` per policy (actinf's sign: lower is better; pymdp's `−neg_efe`);
/// * `vfe`: `F(π)`, the free energy of past outcomes under each policy (`None` = equal for
///   all policies, in which case `π = π₀` and `β` relaxes to `β₀`);
/// * `habits`: `E(π)` (`None` = uniform), used as `ln max(E, ε)`.
///
/// Starting from `β = β₀`, each iteration sets `γ = 1/β`, forms `π₀ = σ(ln E − γG)` and
/// `π = σ(ln E − γG − F)`, and takes one [`beta_step`].
///
/// # Errors
/// Shape errors for mismatched lengths; value errors for non-finite input, `β₀ ≤ 0`, or a
/// step outside `(0, 1]`.
pub fn infer_precision(
    efe: &[f64],
    vfe: Option<&[f64]>,
    habits: Option<&[f64]>,
    opts: &PrecisionOptions,
) -> Result<PrecisionPosterior> {
    let n = efe.len();
    if n == 0 {
        return Err(Error::Config("no policies for precision inference".into()));
    }
    if !(opts.beta0 > 0.0 && opts.beta0.is_finite()) {
        return Err(Error::InvalidValue {
            what: "beta0".into(),
            index: "-".into(),
            value: format!("{}", opts.beta0),
            reason: "the Gamma prior rate must be finite and > 0".into(),
        });
    }
    if !(opts.step > 0.0 && opts.step <= 1.0) {
        return Err(Error::InvalidValue {
            what: "precision step".into(),
            index: "-".into(),
            value: format!("{}", opts.step),
            reason: "must lie in (0, 1]".into(),
        });
    }
    for (name, v) in [("G", Some(efe)), ("F", vfe), ("E", habits)] {
        let Some(v) = v else { continue };
        if v.len() != n {
            return Err(Error::Shape {
                what: name.into(),
                expected: format!("{n} entries (one per policy)"),
                found: format!("{}", v.len()),
            });
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(Error::InvalidValue {
                what: name.into(),
                index: format!("[{i}]"),
                value: format!("{}", v[i]),
                reason: "must be finite".into(),
            });
        }
    }
    let ln_e: Vec<f64> = match habits {
        Some(e) => e.iter().map(|&x| x.max(EPS).ln()).collect(),
        None => vec![0.0; n],
    };
    let posteriors = |gamma: f64| {
        let mut p0: Vec<f64> = (0..n).map(|i| ln_e[i] - gamma * efe[i]).collect();
        let mut p: Vec<f64> = (0..n).map(|i| p0[i] - vfe.map_or(0.0, |f| f[i])).collect();
        crate::math::softmax_in_place(&mut p0);
        crate::math::softmax_in_place(&mut p);
        (p, p0)
    };
    let mut beta = opts.beta0;
    let mut trace = Vec::with_capacity(opts.iterations);
    for _ in 0..opts.iterations {
        let (p, p0) = posteriors(1.0 / beta);
        let next = beta_step(beta, opts.beta0, &p, &p0, efe, opts.step);
        // the Gamma rate must stay positive; SPM relies on small steps, we guard explicitly
        beta = next.max(opts.beta0 * 1e-3);
        trace.push(1.0 / beta);
    }
    let (q_pi, q_pi_prior) = posteriors(1.0 / beta);
    Ok(PrecisionPosterior {
        beta,
        gamma: 1.0 / beta,
        q_pi,
        q_pi_prior,
        gamma_trace: trace,
    })
}

#[cfg(test)]
mod tests;
