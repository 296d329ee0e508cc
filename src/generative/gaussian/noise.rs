//! Observation-noise models `R(x)` of the linear-Gaussian state-space model.

use crate::belief::gaussian::{check_symmetric, cholesky_lower, ln_det_from_cholesky};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// The observation-noise covariance `R(x)` of `o = C x + v`, `v ~ N(0, R(x))`.
///
/// * [`ObservationNoise::Constant`]: the textbook linear-Gaussian model; every
///   closed form (Kalman filter, EFE) is exact.
/// * [`ObservationNoise::BeaconQuadraticDiag`]: a sensor that is sharp near a
///   beacon, `R(x) = diag(b + s ‖x − c‖²)` (the state-dependent sensor of the
///   cpomdp fixtures). The likelihood is then no longer linear-Gaussian in `x`;
///   the closed forms use cpomdp's **first-order plug-in** `R(x) ≈ R(μ)` read at
///   the relevant (predicted) mean. This keeps the ambiguity term
///   `½ ln det(2πe R(μ))` policy-dependent, so the epistemic value differs
///   between policies. The Monte-Carlo evaluators use the exact `R(x)` per sample.
#[derive(Debug, Clone, PartialEq)]
pub enum ObservationNoise {
    /// A constant covariance `R`, with its lower Cholesky factor and `ln det R`.
    Constant {
        /// `R` (m×m, symmetric positive definite).
        r: DMatrix<f64>,
        /// Lower Cholesky factor of `R`.
        chol: DMatrix<f64>,
        /// `ln det R`.
        ln_det: f64,
    },
    /// `R(x) = diag(base + scale · ‖x − beacon‖²)`, `base > 0`, `scale ≥ 0`.
    BeaconQuadraticDiag {
        /// Noise variance at the beacon, per observation dimension (m).
        base: DVector<f64>,
        /// Growth of the variance with squared distance, per dimension (m).
        scale: DVector<f64>,
        /// The beacon position in state space (n).
        beacon: DVector<f64>,
    },
}

impl ObservationNoise {
    /// A validated constant noise covariance of size `m×m`.
    pub fn constant(r: DMatrix<f64>, m: usize) -> Result<Self> {
        let r = check_symmetric(&r, m, "observation noise R")?;
        let chol = cholesky_lower(&r, "observation noise R")?;
        let ln_det = ln_det_from_cholesky(&chol);
        Ok(Self::Constant { r, chol, ln_det })
    }

    /// A validated beacon sensor for `m` observation and `n` state dimensions.
    pub fn beacon_quadratic_diag(
        base: DVector<f64>,
        scale: DVector<f64>,
        beacon: DVector<f64>,
        m: usize,
        n: usize,
    ) -> Result<Self> {
        for (what, v, len) in [
            ("base", &base, m),
            ("scale", &scale, m),
            ("beacon", &beacon, n),
        ] {
            if v.len() != len {
                return Err(Error::Shape {
                    what: format!("beacon sensor {what}"),
                    expected: len.to_string(),
                    found: v.len().to_string(),
                });
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(Error::InvalidValue {
                    what: format!("beacon sensor {what}"),
                    index: format!("[{i}]"),
                    value: v[i].to_string(),
                    reason: "entries must be finite".into(),
                });
            }
        }
        if let Some(i) = base.iter().position(|x| *x <= 0.0) {
            return Err(Error::NotPositiveDefinite {
                what: format!("beacon sensor base variance (entry [{i}] = {})", base[i]),
            });
        }
        if let Some(i) = scale.iter().position(|x| *x < 0.0) {
            return Err(Error::InvalidValue {
                what: "beacon sensor scale".into(),
                index: format!("[{i}]"),
                value: scale[i].to_string(),
                reason: "scale must be ≥ 0".into(),
            });
        }
        Ok(Self::BeaconQuadraticDiag {
            base,
            scale,
            beacon,
        })
    }

    /// Whether `R` does not depend on the state.
    pub fn is_constant(&self) -> bool {
        matches!(self, Self::Constant { .. })
    }

    fn beacon_var(base: &DVector<f64>, scale: &DVector<f64>, d2: f64) -> DVector<f64> {
        base + scale * d2
    }

    /// `R(x)`.
    pub fn at(&self, x: &DVector<f64>) -> DMatrix<f64> {
        match self {
            Self::Constant { r, .. } => r.clone(),
            Self::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => {
                DMatrix::from_diagonal(&Self::beacon_var(base, scale, (x - beacon).norm_squared()))
            }
        }
    }

    /// `ln det R(x)`.
    pub fn ln_det_at(&self, x: &DVector<f64>) -> f64 {
        match self {
            Self::Constant { ln_det, .. } => *ln_det,
            Self::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => Self::beacon_var(base, scale, (x - beacon).norm_squared())
                .iter()
                .map(|v| v.ln())
                .sum(),
        }
    }

    /// A lower factor `L(x)` with `R(x) = L Lᵀ` (for sampling).
    pub fn chol_at(&self, x: &DVector<f64>) -> DMatrix<f64> {
        match self {
            Self::Constant { chol, .. } => chol.clone(),
            Self::BeaconQuadraticDiag { .. } => self.at(x).map(f64::sqrt),
        }
    }

    /// `v ↦ L(x) v` without forming `L` for the diagonal sensor (sampling hot path).
    pub fn scale_noise(&self, x: &DVector<f64>, z: DVector<f64>) -> DVector<f64> {
        match self {
            Self::Constant { chol, .. } => chol * z,
            Self::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => {
                let v = Self::beacon_var(base, scale, (x - beacon).norm_squared());
                z.component_mul(&v.map(f64::sqrt))
            }
        }
    }

    /// `ln N(o; C x, R(x))` given the residual `o − C x`.
    pub fn ln_density_residual(&self, x: &DVector<f64>, residual: &DVector<f64>) -> f64 {
        let m = residual.len() as f64;
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        match self {
            Self::Constant { chol, ln_det, .. } => {
                let y = chol
                    .solve_lower_triangular(residual)
                    .expect("validated Cholesky factor");
                -0.5 * (m * ln2pi + ln_det + y.norm_squared())
            }
            Self::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => {
                let v = Self::beacon_var(base, scale, (x - beacon).norm_squared());
                let mut s = m * ln2pi;
                for i in 0..v.len() {
                    s += v[i].ln() + residual[i] * residual[i] / v[i];
                }
                -0.5 * s
            }
        }
    }
}
