//! Multivariate Gaussian beliefs: full covariance ([`Gaussian`], Cholesky
//! factor cached) and diagonal covariance ([`DiagGaussian`]).
//!
//! Closed forms used (n = dimension):
//!
//! * entropy `H = ½ (n ln 2πe + ln det Σ)`,
//! * `KL[q ‖ p] = ½ (tr(Σ_p⁻¹ Σ_q) + (μ_p − μ_q)ᵀ Σ_p⁻¹ (μ_p − μ_q) − n + ln det Σ_p − ln det Σ_q)`,
//! * `ln N(x; μ, Σ) = −½ (n ln 2π + ln det Σ + (x − μ)ᵀ Σ⁻¹ (x − μ))`,
//! * sampling `x = μ + L z`, `z ~ N(0, I)`, `Σ = L Lᵀ`.
//!
//! ```
//! use actinf::belief::{Entropy, Gaussian, KlDivergence};
//! use nalgebra::{dmatrix, dvector};
//! let q = Gaussian::new(dvector![0.0, 1.0], dmatrix![2.0, 0.5; 0.5, 1.0])?;
//! let p = Gaussian::isotropic(dvector![0.0, 0.0], 1.0)?;
//! assert!(q.kl_divergence(&p)? > 0.0);
//! // H[N(0, I₂)] = ln 2πe
//! assert!((p.entropy() - (2.0 * std::f64::consts::PI * std::f64::consts::E).ln()).abs() < 1e-14);
//! // A non-positive-definite covariance is a typed error.
//! assert!(Gaussian::new(dvector![0.0, 0.0], dmatrix![1.0, 2.0; 2.0, 1.0]).is_err());
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{Entropy, KlDivergence, LogDensity};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand::distr::Distribution;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

/// Relative tolerance for the symmetry check of a covariance matrix.
pub const SYMMETRY_TOL: f64 = 1e-9;

fn check_finite_vec(v: &DVector<f64>, what: &str) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(Error::InvalidValue {
                what: what.into(),
                index: format!("[{i}]"),
                value: x.to_string(),
                reason: "entries must be finite".into(),
            });
        }
    }
    Ok(())
}

/// Checks that `m` is a finite, square, symmetric matrix (within
/// [`SYMMETRY_TOL`] relative) of size `n`; returns its exact symmetrisation.
pub(crate) fn check_symmetric(m: &DMatrix<f64>, n: usize, what: &str) -> Result<DMatrix<f64>> {
    if m.nrows() != n || m.ncols() != n {
        return Err(Error::Shape {
            what: what.into(),
            expected: format!("{n}×{n}"),
            found: format!("{}×{}", m.nrows(), m.ncols()),
        });
    }
    for i in 0..n {
        for j in 0..n {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(Error::InvalidValue {
                    what: what.into(),
                    index: format!("[{i}, {j}]"),
                    value: v.to_string(),
                    reason: "entries must be finite".into(),
                });
            }
            let w = m[(j, i)];
            if (v - w).abs() > SYMMETRY_TOL * v.abs().max(w.abs()).max(1.0) {
                return Err(Error::InvalidValue {
                    what: what.into(),
                    index: format!("[{i}, {j}]"),
                    value: format!("{v} vs [{j}, {i}] = {w}"),
                    reason: "a covariance must be symmetric".into(),
                });
            }
        }
    }
    Ok((m + m.transpose()) * 0.5)
}

/// Lower Cholesky factor of a symmetric matrix, or
/// [`Error::NotPositiveDefinite`].
pub(crate) fn cholesky_lower(m: &DMatrix<f64>, what: &str) -> Result<DMatrix<f64>> {
    let l = nalgebra::Cholesky::new(m.clone())
        .ok_or_else(|| Error::NotPositiveDefinite { what: what.into() })?
        .unpack();
    if l.diagonal().iter().any(|d| !(d.is_finite() && *d > 0.0)) {
        return Err(Error::NotPositiveDefinite { what: what.into() });
    }
    Ok(l)
}

/// `ln det Σ = 2 Σ_i ln L_ii` from a lower Cholesky factor.
pub(crate) fn ln_det_from_cholesky(l: &DMatrix<f64>) -> f64 {
    2.0 * l.diagonal().iter().map(|d| d.ln()).sum::<f64>()
}

/// `KL[N(μ, L Lᵀ) ‖ p]` from a mean and a lower Cholesky factor (hot paths that
/// already hold the factor; dimensions must agree).
pub(crate) fn kl_from_cholesky(mean: &DVector<f64>, chol: &DMatrix<f64>, p: &Gaussian) -> f64 {
    let n = mean.len() as f64;
    let m = p
        .chol
        .solve_lower_triangular(chol)
        .expect("Cholesky factor has a positive diagonal");
    let kl = 0.5
        * (m.norm_squared() + p.mahalanobis_sq(mean) - n + p.ln_det - ln_det_from_cholesky(chol));
    kl.max(0.0)
}

/// A full-covariance Gaussian `N(μ, Σ)` with its lower Cholesky factor `L`
/// (`Σ = L Lᵀ`) and `ln det Σ` cached.
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian {
    mean: DVector<f64>,
    cov: DMatrix<f64>,
    chol: DMatrix<f64>,
    ln_det: f64,
}

impl Gaussian {
    /// Builds `N(mean, cov)`.
    ///
    /// Errors: [`Error::Shape`] if `cov` is not `n×n` for `n = mean.len() ≥ 1`;
    /// [`Error::InvalidValue`] for a non-finite entry or an asymmetric `cov`;
    /// [`Error::NotPositiveDefinite`] if the Cholesky factorisation fails.
    pub fn new(mean: DVector<f64>, cov: DMatrix<f64>) -> Result<Self> {
        let n = mean.len();
        if n == 0 {
            return Err(Error::Shape {
                what: "Gaussian mean".into(),
                expected: "at least one dimension".into(),
                found: "0".into(),
            });
        }
        check_finite_vec(&mean, "Gaussian mean")?;
        let cov = check_symmetric(&cov, n, "Gaussian covariance")?;
        let chol = cholesky_lower(&cov, "Gaussian covariance")?;
        let ln_det = ln_det_from_cholesky(&chol);
        Ok(Self {
            mean,
            cov,
            chol,
            ln_det,
        })
    }

    /// `N(mean, σ² I)`; `variance` must be finite and positive.
    pub fn isotropic(mean: DVector<f64>, variance: f64) -> Result<Self> {
        let n = mean.len();
        Self::new(mean, DMatrix::identity(n, n) * variance)
    }

    /// Builds from a mean and a precision matrix `Λ = Σ⁻¹` (validated as a covariance).
    pub fn from_precision(mean: DVector<f64>, precision: DMatrix<f64>) -> Result<Self> {
        let n = mean.len();
        let p = check_symmetric(&precision, n, "Gaussian precision")?;
        let l = cholesky_lower(&p, "Gaussian precision")?;
        let cov = nalgebra::Cholesky::pack_dirty(l).inverse();
        Self::new(mean, (&cov + cov.transpose()) * 0.5)
    }

    /// The mean `μ`.
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }

    /// The covariance `Σ`.
    pub fn cov(&self) -> &DMatrix<f64> {
        &self.cov
    }

    /// The cached lower Cholesky factor `L`, `Σ = L Lᵀ`.
    pub fn cholesky_l(&self) -> &DMatrix<f64> {
        &self.chol
    }

    /// `ln det Σ`.
    pub fn ln_det_cov(&self) -> f64 {
        self.ln_det
    }

    /// The dimension `n`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// `Σ⁻¹ v` by two triangular solves with the cached factor.
    pub fn solve(&self, v: &DVector<f64>) -> DVector<f64> {
        let y = self
            .chol
            .solve_lower_triangular(v)
            .expect("Cholesky factor has a positive diagonal");
        self.chol
            .tr_solve_lower_triangular(&y)
            .expect("Cholesky factor has a positive diagonal")
    }

    /// The precision matrix `Σ⁻¹`.
    pub fn precision(&self) -> DMatrix<f64> {
        nalgebra::Cholesky::pack_dirty(self.chol.clone()).inverse()
    }

    /// Squared Mahalanobis distance `(x − μ)ᵀ Σ⁻¹ (x − μ)` (dimensions must agree).
    pub fn mahalanobis_sq(&self, x: &DVector<f64>) -> f64 {
        let d = x - &self.mean;
        let y = self
            .chol
            .solve_lower_triangular(&d)
            .expect("Cholesky factor has a positive diagonal");
        y.norm_squared()
    }

    /// `ln N(x; μ, Σ)` with a typed error for a dimension mismatch.
    pub fn try_ln_density(&self, x: &DVector<f64>) -> Result<f64> {
        if x.len() != self.dim() {
            return Err(Error::Shape {
                what: "point for Gaussian log density".into(),
                expected: self.dim().to_string(),
                found: x.len().to_string(),
            });
        }
        Ok(-0.5 * (self.dim() as f64 * (2.0 * PI).ln() + self.ln_det + self.mahalanobis_sq(x)))
    }

    /// Cross-entropy `−E_self[ln N(x; other)] = ½ (n ln 2π + ln det Σ_p + tr(Σ_p⁻¹Σ_q) + Δᵀ Σ_p⁻¹ Δ)`.
    pub fn cross_entropy(&self, other: &Gaussian) -> Result<f64> {
        let n = self.dim();
        if other.dim() != n {
            return Err(Error::Shape {
                what: "cross-entropy of Gaussians".into(),
                expected: format!("dimension {n}"),
                found: other.dim().to_string(),
            });
        }
        let m = other
            .chol
            .solve_lower_triangular(&self.chol)
            .expect("Cholesky factor has a positive diagonal");
        let tr = m.norm_squared();
        Ok(0.5
            * (n as f64 * (2.0 * PI).ln() + other.ln_det + tr + other.mahalanobis_sq(&self.mean)))
    }
}

impl Entropy for Gaussian {
    /// `H = ½ (n ln 2πe + ln det Σ)`.
    fn entropy(&self) -> f64 {
        0.5 * (self.dim() as f64 * (2.0 * PI * std::f64::consts::E).ln() + self.ln_det)
    }
}

impl KlDivergence for Gaussian {
    /// Closed form `KL[q ‖ p]` (module docs); errors on a dimension mismatch.
    fn kl_divergence(&self, other: &Self) -> Result<f64> {
        // KL = cross-entropy − entropy, computed as one expression to avoid
        // cancelling the 2π constants.
        let n = self.dim();
        if other.dim() != n {
            return Err(Error::Shape {
                what: "KL divergence of Gaussians".into(),
                expected: format!("dimension {n}"),
                found: other.dim().to_string(),
            });
        }
        let m = other
            .chol
            .solve_lower_triangular(&self.chol)
            .expect("Cholesky factor has a positive diagonal");
        let tr = m.norm_squared();
        let kl =
            0.5 * (tr + other.mahalanobis_sq(&self.mean) - n as f64 + other.ln_det - self.ln_det);
        Ok(kl.max(0.0))
    }
}

impl LogDensity<DVector<f64>> for Gaussian {
    /// `ln N(x; μ, Σ)`; `−∞` for a point of the wrong dimension (see
    /// [`Gaussian::try_ln_density`] for a typed error).
    fn ln_density(&self, x: &DVector<f64>) -> f64 {
        self.try_ln_density(x).unwrap_or(f64::NEG_INFINITY)
    }
}

impl Distribution<DVector<f64>> for Gaussian {
    /// `x = μ + L z`, `z ~ N(0, I)` (n standard-normal draws).
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> DVector<f64> {
        let z = DVector::from_fn(self.dim(), |_, _| rng.sample::<f64, _>(StandardNormal));
        &self.mean + &self.chol * z
    }
}

/// A Gaussian with diagonal covariance `N(μ, diag(σ²))`, `ln σ²` cached.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagGaussian {
    mean: DVector<f64>,
    var: DVector<f64>,
    ln_var: DVector<f64>,
}

impl DiagGaussian {
    /// Builds `N(mean, diag(var))`.
    ///
    /// Errors: [`Error::Shape`] on a length mismatch or empty mean,
    /// [`Error::InvalidValue`] for a NaN/infinite entry,
    /// [`Error::NotPositiveDefinite`] for a variance `≤ 0`.
    pub fn new(mean: DVector<f64>, var: DVector<f64>) -> Result<Self> {
        if mean.is_empty() || var.len() != mean.len() {
            return Err(Error::Shape {
                what: "DiagGaussian variances".into(),
                expected: format!("{} entries (≥ 1)", mean.len()),
                found: var.len().to_string(),
            });
        }
        check_finite_vec(&mean, "DiagGaussian mean")?;
        check_finite_vec(&var, "DiagGaussian variances")?;
        if let Some(i) = var.iter().position(|v| *v <= 0.0) {
            return Err(Error::NotPositiveDefinite {
                what: format!("DiagGaussian variances (entry [{i}] = {})", var[i]),
            });
        }
        let ln_var = var.map(f64::ln);
        Ok(Self { mean, var, ln_var })
    }

    /// The mean `μ`.
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }

    /// The variances `σ²`.
    pub fn var(&self) -> &DVector<f64> {
        &self.var
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The same distribution as a full-covariance [`Gaussian`].
    pub fn to_full(&self) -> Gaussian {
        let cov = DMatrix::from_diagonal(&self.var);
        let chol = DMatrix::from_diagonal(&self.var.map(f64::sqrt));
        Gaussian {
            mean: self.mean.clone(),
            cov,
            chol,
            ln_det: self.ln_var.sum(),
        }
    }

    fn check_dim(&self, n: usize, what: &str) -> Result<()> {
        if n != self.dim() {
            return Err(Error::Shape {
                what: what.into(),
                expected: format!("dimension {}", self.dim()),
                found: n.to_string(),
            });
        }
        Ok(())
    }
}

impl Entropy for DiagGaussian {
    /// `H = ½ Σ_i ln(2πe σ_i²)`.
    fn entropy(&self) -> f64 {
        0.5 * (self.dim() as f64 * (2.0 * PI * std::f64::consts::E).ln() + self.ln_var.sum())
    }
}

impl KlDivergence for DiagGaussian {
    /// `KL = ½ Σ_i (σ_qi²/σ_pi² + (μ_pi − μ_qi)²/σ_pi² − 1 + ln σ_pi² − ln σ_qi²)`.
    fn kl_divergence(&self, other: &Self) -> Result<f64> {
        self.check_dim(other.dim(), "KL divergence of DiagGaussians")?;
        let mut s = 0.0;
        for i in 0..self.dim() {
            let d = other.mean[i] - self.mean[i];
            s += (self.var[i] + d * d) / other.var[i] - 1.0 + other.ln_var[i] - self.ln_var[i];
        }
        Ok((0.5 * s).max(0.0))
    }
}

impl LogDensity<DVector<f64>> for DiagGaussian {
    /// `Σ_i ln N(x_i; μ_i, σ_i²)`; `−∞` for a point of the wrong dimension.
    fn ln_density(&self, x: &DVector<f64>) -> f64 {
        if self.check_dim(x.len(), "point").is_err() {
            return f64::NEG_INFINITY;
        }
        let mut s = 0.0;
        for i in 0..self.dim() {
            let d = x[i] - self.mean[i];
            s += (2.0 * PI).ln() + self.ln_var[i] + d * d / self.var[i];
        }
        -0.5 * s
    }
}

impl Distribution<DVector<f64>> for DiagGaussian {
    /// `x_i = μ_i + σ_i z_i`.
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> DVector<f64> {
        DVector::from_fn(self.dim(), |i, _| {
            self.mean[i] + self.var[i].sqrt() * rng.sample::<f64, _>(StandardNormal)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::SeedableRng;

    fn g2() -> Gaussian {
        Gaussian::new(
            DVector::from_vec(vec![1.0, -2.0]),
            DMatrix::from_row_slice(2, 2, &[2.0, 0.6, 0.6, 1.0]),
        )
        .unwrap()
    }

    #[test]
    fn rejects_bad_input() {
        let m = DVector::from_vec(vec![0.0, 0.0]);
        assert!(matches!(
            Gaussian::new(
                m.clone(),
                DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0])
            ),
            Err(Error::NotPositiveDefinite { .. })
        ));
        assert!(matches!(
            Gaussian::new(
                m.clone(),
                DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0])
            ),
            Err(Error::InvalidValue { .. })
        ));
        assert!(matches!(
            Gaussian::new(
                m.clone(),
                DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0])
            ),
            Err(Error::InvalidValue { .. })
        ));
        assert!(matches!(
            Gaussian::new(m.clone(), DMatrix::identity(3, 3)),
            Err(Error::Shape { .. })
        ));
        assert!(matches!(
            Gaussian::new(
                DVector::from_vec(vec![f64::NAN, 0.0]),
                DMatrix::identity(2, 2)
            ),
            Err(Error::InvalidValue { .. })
        ));
        assert!(matches!(
            DiagGaussian::new(m.clone(), DVector::from_vec(vec![1.0, 0.0])),
            Err(Error::NotPositiveDefinite { .. })
        ));
        assert!(matches!(
            DiagGaussian::new(m.clone(), DVector::from_vec(vec![1.0, f64::NAN])),
            Err(Error::InvalidValue { .. })
        ));
        assert!(g2().try_ln_density(&DVector::zeros(3)).is_err());
    }

    #[test]
    fn density_entropy_match_hand_computation() {
        let g = g2();
        let det: f64 = 2.0 * 1.0 - 0.36;
        assert!((g.ln_det_cov() - det.ln()).abs() < 1e-14);
        // x − μ = (1, 1); Σ⁻¹ = [1, −0.6; −0.6, 2] / det
        let x = DVector::from_vec(vec![2.0, -1.0]);
        let maha = (1.0 - 1.2 + 2.0) / det;
        let want = -0.5 * (2.0 * (2.0 * PI).ln() + det.ln() + maha);
        assert!((g.ln_density(&x) - want).abs() < 1e-14);
        assert!(
            (g.entropy() - (1.0 + (2.0 * PI).ln() + 0.5 * det.ln())).abs() < 1e-14,
            "entropy"
        );
    }

    #[test]
    fn diag_agrees_with_full() {
        let d = DiagGaussian::new(
            DVector::from_vec(vec![0.5, 1.0, -1.0]),
            DVector::from_vec(vec![0.3, 2.0, 1.1]),
        )
        .unwrap();
        let e = DiagGaussian::new(
            DVector::from_vec(vec![0.0, 2.0, -1.5]),
            DVector::from_vec(vec![1.3, 0.4, 0.9]),
        )
        .unwrap();
        let (df, ef) = (d.to_full(), e.to_full());
        let x = DVector::from_vec(vec![0.1, 0.2, 0.3]);
        assert!((d.entropy() - df.entropy()).abs() < 1e-13);
        assert!((d.ln_density(&x) - df.ln_density(&x)).abs() < 1e-13);
        let kl = d.kl_divergence(&e).unwrap();
        assert!((kl - df.kl_divergence(&ef).unwrap()).abs() < 1e-13);
        // Gaussian built the validated way gives the same cached factor.
        let dv = Gaussian::new(d.mean().clone(), df.cov().clone()).unwrap();
        assert!((dv.cholesky_l() - df.cholesky_l()).norm() < 1e-14);
    }

    #[test]
    fn kl_matches_cross_entropy_minus_entropy_and_precision_roundtrip() {
        let q = g2();
        let p = Gaussian::new(
            DVector::from_vec(vec![0.0, 0.5]),
            DMatrix::from_row_slice(2, 2, &[1.0, -0.2, -0.2, 3.0]),
        )
        .unwrap();
        let kl = q.kl_divergence(&p).unwrap();
        assert!((kl - (q.cross_entropy(&p).unwrap() - q.entropy())).abs() < 1e-13);
        let back = Gaussian::from_precision(p.mean().clone(), p.precision()).unwrap();
        assert!((back.cov() - p.cov()).norm() < 1e-12);
    }

    #[test]
    fn sample_moments_match() {
        let g = g2();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 40_000;
        let xs: Vec<DVector<f64>> = (0..n).map(|_| g.sample(&mut rng)).collect();
        let mean = xs.iter().fold(DVector::zeros(2), |a, x| a + x) / n as f64;
        let cov = xs.iter().fold(DMatrix::zeros(2, 2), |a, x| {
            a + (x - &mean) * (x - &mean).transpose()
        }) / (n as f64 - 1.0);
        // Standard error of a mean entry is ≤ sqrt(2/n) ≈ 0.007; use 5 SE.
        assert!((&mean - g.mean()).amax() < 0.036, "{mean}");
        assert!((&cov - g.cov()).amax() < 0.08, "{cov}");
    }

    proptest! {
        #[test]
        fn kl_nonnegative_zero_on_self(
            a in proptest::collection::vec(-2.0f64..2.0, 4),
            b in proptest::collection::vec(-2.0f64..2.0, 4),
            mu in proptest::collection::vec(-3.0f64..3.0, 4),
        ) {
            let ma = DMatrix::from_row_slice(2, 2, &a);
            let mb = DMatrix::from_row_slice(2, 2, &b);
            let sa = &ma * ma.transpose() + DMatrix::identity(2, 2) * 0.1;
            let sb = &mb * mb.transpose() + DMatrix::identity(2, 2) * 0.1;
            let q = Gaussian::new(DVector::from_vec(mu[..2].to_vec()), sa).unwrap();
            let p = Gaussian::new(DVector::from_vec(mu[2..].to_vec()), sb).unwrap();
            prop_assert!(q.kl_divergence(&p).unwrap() >= 0.0);
            prop_assert!(q.kl_divergence(&q).unwrap().abs() < 1e-10);
        }
    }
}
