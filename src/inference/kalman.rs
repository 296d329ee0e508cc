//! Exact inference for the linear-Gaussian model: the Kalman filter (one
//! [`Inference`] step) and the Rauch–Tung–Striebel smoother over a window.
//!
//! Update, from the predictive prior `N(μ⁻, Σ⁻)` and observation `o`:
//! `S = C Σ⁻ Cᵀ + R`, `K = Σ⁻ Cᵀ S⁻¹`, `μ = μ⁻ + K (o − C μ⁻)`,
//! `Σ = (I − K C) Σ⁻ (I − K C)ᵀ + K R Kᵀ` (Joseph form; equal to `(I − K C) Σ⁻`
//! in exact arithmetic, and symmetric positive definite by construction).
//!
//! Free-energy ledger at the posterior `q = N(μ, Σ)`:
//! complexity `= KL[q ‖ N(μ⁻, Σ⁻)]`, accuracy
//! `= E_q[ln N(o; C x, R)] = −½ (m ln 2π + ln det R + tr(R⁻¹ C Σ Cᵀ) + rᵀ R⁻¹ r)`
//! with `r = o − C μ`. At the exact posterior `F = −ln N(o; C μ⁻, S) = −ln p(o_t | o_{<t})`.
//!
//! **Missing data.** Entries of `o` that are NaN are treated as *missing*: the
//! update uses only the observed rows of `C` and `R` (exact marginalisation of
//! the missing components). An all-NaN observation leaves the prior unchanged
//! with `F = 0`. Infinite entries are rejected with [`Error::InvalidValue`]; a
//! wrong length with [`Error::Shape`]. A NaN never reaches the belief.
//!
//! **State-dependent sensors** read `R` at the predicted mean `μ⁻`
//! (first-order plug-in, as cpomdp); the ledger is then that of the plug-in model.
//!
//! ```
//! use actinf::generative::{GenerativeModel, gaussian::LinearGaussian};
//! use actinf::inference::{Inference, kalman::Kalman};
//! use actinf::belief::Gaussian;
//! use nalgebra::{dmatrix, dvector};
//! let m = LinearGaussian::new(dmatrix![1.0], dmatrix![0.0], dmatrix![1.0],
//!     dmatrix![0.1], dmatrix![1.0], Gaussian::new(dvector![0.0], dmatrix![1.0])?)?;
//! let post = Kalman.infer(&m, &m.prior(), &dvector![2.0])?;
//! assert!((post.belief.mean()[0] - 1.0).abs() < 1e-15); // equal weights
//! // F = −ln N(2; 0, 2)
//! let nle = 0.5 * ((2.0 * std::f64::consts::PI * 2.0).ln() + 4.0 / 2.0);
//! assert!((post.free_energy.total() - nle).abs() < 1e-12);
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{FreeEnergy, Inference, Posterior};
use crate::belief::gaussian::cholesky_lower;
use crate::belief::{Gaussian, KlDivergence};
use crate::generative::GenerativeModel;
use crate::generative::gaussian::LinearGaussian;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// The Kalman filter as an [`Inference`] scheme for [`LinearGaussian`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Kalman;

/// The Kalman update with a state-dependent sensor replaced by its
/// moment-matched counterpart: `R = E_{q⁻}[R(x)]` under the predictive prior
/// `q⁻ = N(μ⁻, Σ⁻)` ([`ObservationNoise::expected_at`]) instead of the
/// plug-in `R(μ⁻)`. Then `S = C Σ⁻ Cᵀ + E[R(x)]` is the exact covariance of
/// the predicted observation, so a belief that is only *probably* near a sharp
/// sensor is not made over-confident by it. Identical to [`Kalman`] for a
/// constant `R`; the ledger is that of the moment-matched model.
///
/// [`ObservationNoise::expected_at`]: crate::generative::gaussian::ObservationNoise::expected_at
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExpectedNoiseKalman;

/// The observed rows of `o` (finite entries); errors on ±∞ or a wrong length.
fn observed_rows(o: &DVector<f64>, m: usize) -> Result<Vec<usize>> {
    if o.len() != m {
        return Err(Error::Shape {
            what: "observation o".into(),
            expected: m.to_string(),
            found: o.len().to_string(),
        });
    }
    let mut rows = Vec::with_capacity(m);
    for (i, v) in o.iter().enumerate() {
        if v.is_infinite() {
            return Err(Error::InvalidValue {
                what: "observation o".into(),
                index: format!("[{i}]"),
                value: v.to_string(),
                reason: "infinite observation (NaN marks a missing entry)".into(),
            });
        }
        if v.is_finite() {
            rows.push(i);
        }
    }
    Ok(rows)
}

/// The pieces of one update restricted to the observed rows.
struct Update {
    posterior: Gaussian,
    free_energy: FreeEnergy,
    neg_log_evidence: f64,
}

fn update(
    model: &LinearGaussian,
    prior: &Gaussian,
    o: &DVector<f64>,
    expected_noise: bool,
) -> Result<Option<Update>> {
    model.check_belief(prior)?;
    let rows = observed_rows(o, model.obs_dim())?;
    if rows.is_empty() {
        return Ok(None);
    }
    let k = rows.len();
    let c_full = model.c();
    let r_full = if expected_noise {
        model.noise().expected_at(prior.mean(), prior.cov())
    } else {
        model.noise().at(prior.mean())
    };
    let c = DMatrix::from_fn(k, model.state_dim(), |i, j| c_full[(rows[i], j)]);
    let r = DMatrix::from_fn(k, k, |i, j| r_full[(rows[i], rows[j])]);
    let y = DVector::from_fn(k, |i, _| o[rows[i]]);
    let sp = prior.cov();
    let s = &c * sp * c.transpose() + &r;
    let s = (&s + s.transpose()) * 0.5;
    let s_l = cholesky_lower(&s, "innovation covariance S")?;
    let s_chol = nalgebra::Cholesky::pack_dirty(s_l.clone());
    // K = Σ⁻ Cᵀ S⁻¹  ⇔  Kᵀ = S⁻¹ C Σ⁻
    let kt = s_chol.solve(&(&c * sp));
    let gain = kt.transpose();
    let innov = &y - &c * prior.mean();
    let mean = prior.mean() + &gain * &innov;
    let ikc = DMatrix::identity(model.state_dim(), model.state_dim()) - &gain * &c;
    let cov = &ikc * sp * ikc.transpose() + &gain * &r * gain.transpose();
    let posterior = Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)?;
    // Ledger.
    let complexity = posterior.kl_divergence(prior)?;
    let r_l = cholesky_lower(&r, "observation noise R (observed rows)")?;
    let ln_det_r = 2.0 * r_l.diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let resid = &y - &c * posterior.mean();
    let w = r_l
        .solve_lower_triangular(&resid)
        .expect("positive diagonal");
    let lc = r_l
        .solve_lower_triangular(&(&c * posterior.cholesky_l()))
        .expect("positive diagonal");
    let kf = k as f64;
    let accuracy = -0.5 * (kf * (2.0 * PI).ln() + ln_det_r + lc.norm_squared() + w.norm_squared());
    let wi = s_l
        .solve_lower_triangular(&innov)
        .expect("positive diagonal");
    let ln_det_s = 2.0 * s_l.diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let neg_log_evidence = 0.5 * (kf * (2.0 * PI).ln() + ln_det_s + wi.norm_squared());
    Ok(Some(Update {
        posterior,
        free_energy: FreeEnergy {
            complexity,
            accuracy,
        },
        neg_log_evidence,
    }))
}

impl Kalman {
    /// The Kalman gain `K = Σ⁻ Cᵀ S⁻¹` for a fully observed step from the
    /// predictive prior (state-dependent `R` read at `μ⁻`).
    pub fn gain(&self, model: &LinearGaussian, prior: &Gaussian) -> Result<DMatrix<f64>> {
        model.check_belief(prior)?;
        let c = model.c();
        let s = c * prior.cov() * c.transpose() + model.noise().at(prior.mean());
        let s_l = cholesky_lower(&((&s + s.transpose()) * 0.5), "innovation covariance S")?;
        Ok(nalgebra::Cholesky::pack_dirty(s_l)
            .solve(&(c * prior.cov()))
            .transpose())
    }

    /// Steady-state gain and posterior covariance: iterate
    /// `Σ⁻ = A Σ Aᵀ + Q`, `K = Σ⁻ Cᵀ S⁻¹`, `Σ ← (I − K C) Σ⁻` from `cov0` until
    /// an iteration's output agrees entrywise within `tol` with its input, and
    /// return that iteration's gain and *input* covariance (cpomdp's
    /// `steady_state=True` rule, `R` read at `mean`); errors with
    /// [`Error::Numerical`] if that takes more than `max_iter` iterations.
    pub fn steady_state(
        &self,
        model: &LinearGaussian,
        mean: &DVector<f64>,
        cov0: &DMatrix<f64>,
        tol: f64,
        max_iter: usize,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        let n = model.state_dim();
        let mut cov = crate::belief::gaussian::check_symmetric(cov0, n, "initial covariance")?;
        for _ in 0..max_iter {
            let pred = model.a() * &cov * model.a().transpose() + model.q();
            let pred = Gaussian::new(mean.clone(), (&pred + pred.transpose()) * 0.5)?;
            let k = self.gain(model, &pred)?;
            let next = (DMatrix::identity(n, n) - &k * model.c()) * pred.cov();
            if (&next - &cov).amax() <= tol {
                return Ok((k, cov));
            }
            cov = next;
        }
        Err(Error::Numerical(format!(
            "steady-state Kalman covariance did not converge to {tol} in {max_iter} iterations"
        )))
    }

    /// `−ln p(o | prior) = −ln N(o_obs; C μ⁻, S)` over the observed entries
    /// (0 for an all-missing observation).
    pub fn neg_log_evidence(
        &self,
        model: &LinearGaussian,
        prior: &Gaussian,
        observation: &DVector<f64>,
    ) -> Result<f64> {
        Ok(update(model, prior, observation, false)?.map_or(0.0, |u| u.neg_log_evidence))
    }

    /// Predict-then-update: the posterior at `t` from the posterior at `t − 1`,
    /// the action applied in between and `o_t` (cpomdp's `infer_states` timing).
    pub fn step(
        &self,
        model: &LinearGaussian,
        previous: &Gaussian,
        action: &DVector<f64>,
        observation: &DVector<f64>,
    ) -> Result<Posterior<Gaussian>> {
        let prior = model.predict(previous, action)?;
        self.infer(model, &prior, observation)
    }

    /// Filters a sequence: `prior0` is the predictive prior for `o_0`;
    /// `actions[t]` is applied between `o_t` and `o_{t+1}` (`len = T − 1`).
    /// Returns the filtered posteriors.
    pub fn filter(
        &self,
        model: &LinearGaussian,
        prior0: &Gaussian,
        observations: &[DVector<f64>],
        actions: &[DVector<f64>],
    ) -> Result<Vec<Posterior<Gaussian>>> {
        if !observations.is_empty() && actions.len() + 1 != observations.len() {
            return Err(Error::Shape {
                what: "actions for filtering".into(),
                expected: format!("{} (one fewer than observations)", observations.len() - 1),
                found: actions.len().to_string(),
            });
        }
        let mut out: Vec<Posterior<Gaussian>> = Vec::with_capacity(observations.len());
        let mut prior = prior0.clone();
        for (t, o) in observations.iter().enumerate() {
            let post = self.infer(model, &prior, o)?;
            if t + 1 < observations.len() {
                prior = model.predict(&post.belief, &actions[t])?;
            }
            out.push(post);
        }
        Ok(out)
    }
}

fn posterior(u: Option<Update>, prior: &Gaussian) -> Posterior<Gaussian> {
    match u {
        Some(u) => Posterior {
            belief: u.posterior,
            free_energy: u.free_energy,
            iterations: 1,
        },
        None => Posterior {
            belief: prior.clone(),
            free_energy: FreeEnergy::default(),
            iterations: 1,
        },
    }
}

impl Inference<LinearGaussian> for Kalman {
    fn infer(
        &self,
        model: &LinearGaussian,
        prior: &Gaussian,
        observation: &DVector<f64>,
    ) -> Result<Posterior<Gaussian>> {
        Ok(posterior(update(model, prior, observation, false)?, prior))
    }
}

impl Inference<LinearGaussian> for ExpectedNoiseKalman {
    fn infer(
        &self,
        model: &LinearGaussian,
        prior: &Gaussian,
        observation: &DVector<f64>,
    ) -> Result<Posterior<Gaussian>> {
        Ok(posterior(update(model, prior, observation, true)?, prior))
    }
}

/// Rauch–Tung–Striebel smoother over a window of filtered posteriors.
///
/// `filtered[t] = q(x_t | o_{≤t})`; `actions[t]` is the control applied between
/// `t` and `t + 1` (`len = T − 1`). Backward pass:
/// `G_t = Σ_t Aᵀ (Σ⁻_{t+1})⁻¹`, `μ^s_t = μ_t + G_t (μ^s_{t+1} − μ⁻_{t+1})`,
/// `Σ^s_t = Σ_t + G_t (Σ^s_{t+1} − Σ⁻_{t+1}) G_tᵀ`. Returns `q(x_t | o_{≤T−1})`
/// for every `t`. Cost `O(T n³)`.
pub fn rts_smooth(
    model: &LinearGaussian,
    filtered: &[Gaussian],
    actions: &[DVector<f64>],
) -> Result<Vec<Gaussian>> {
    if filtered.is_empty() {
        return Ok(Vec::new());
    }
    if actions.len() + 1 != filtered.len() {
        return Err(Error::Shape {
            what: "actions for smoothing".into(),
            expected: format!("{} (one fewer than beliefs)", filtered.len() - 1),
            found: actions.len().to_string(),
        });
    }
    let t_len = filtered.len();
    let mut out = vec![filtered[t_len - 1].clone()];
    for t in (0..t_len - 1).rev() {
        let f = &filtered[t];
        let pred = model.predict(f, &actions[t])?;
        let next = out.last().expect("non-empty");
        // Gᵀ = (Σ⁻)⁻¹ A Σ_t
        let chol = nalgebra::Cholesky::pack_dirty(pred.cholesky_l().clone());
        let gt = chol.solve(&(model.a() * f.cov()));
        let g = gt.transpose();
        let mean = f.mean() + &g * (next.mean() - pred.mean());
        let cov = f.cov() + &g * (next.cov() - pred.cov()) * &gt;
        out.push(Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)?);
    }
    out.reverse();
    Ok(out)
}

#[cfg(test)]
mod tests;
