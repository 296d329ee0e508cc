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
    /// `R(x) = diag(base + scale · (1 − exp(−‖x − beacon‖² / (2 width²))))`: a
    /// sensor sharp within about `width` of the beacon and uniformly poor far
    /// from it (so, unlike the quadratic sensor, it does not pull a
    /// pragmatic agent toward the beacon once it is far away).
    BeaconSaturatingDiag {
        /// Noise variance at the beacon (m, > 0).
        base: DVector<f64>,
        /// Extra variance far from the beacon (m, ≥ 0).
        scale: DVector<f64>,
        /// The beacon position in state space (n).
        beacon: DVector<f64>,
        /// The sensor's range (> 0).
        width: f64,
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

    /// A validated saturating beacon sensor (see
    /// [`ObservationNoise::BeaconSaturatingDiag`]).
    pub fn beacon_saturating_diag(
        base: DVector<f64>,
        scale: DVector<f64>,
        beacon: DVector<f64>,
        width: f64,
        m: usize,
        n: usize,
    ) -> Result<Self> {
        if !(width.is_finite() && width > 0.0) {
            return Err(Error::InvalidValue {
                what: "beacon sensor width".into(),
                index: String::new(),
                value: width.to_string(),
                reason: "width must be finite and > 0".into(),
            });
        }
        match Self::beacon_quadratic_diag(base, scale, beacon, m, n)? {
            Self::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => Ok(Self::BeaconSaturatingDiag {
                base,
                scale,
                beacon,
                width,
            }),
            _ => unreachable!("beacon_quadratic_diag returns that variant"),
        }
    }

    /// The diagonal of `R(x)` for the diagonal sensors (`None` for a constant `R`).
    pub fn variances_at(&self, x: &DVector<f64>) -> Option<DVector<f64>> {
        match self {
            Self::Constant { .. } => None,
            Self::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => Some(base + scale * (x - beacon).norm_squared()),
            Self::BeaconSaturatingDiag {
                base,
                scale,
                beacon,
                width,
            } => {
                let d2 = (x - beacon).norm_squared();
                Some(base + scale * (1.0 - (-d2 / (2.0 * width * width)).exp()))
            }
        }
    }

    /// The diagonal of `E_q[R(x)]` under a Gaussian belief `q = N(μ, Σ)` over
    /// the state, for the diagonal sensors (`None` for a constant `R`):
    ///
    /// * quadratic: `base + scale · (‖μ − c‖² + tr Σ)`;
    /// * saturating: `base + scale · (1 − E_q[exp(−‖x − c‖²/(2w²))])` with
    ///   `E_q[exp(−‖x − c‖²/(2w²))] = det(I + Σ/w²)^{−½} exp(−½ (μ − c)ᵀ (Σ + w² I)⁻¹ (μ − c))`
    ///   (a Gaussian integral).
    ///
    /// This is the noise of the moment-matched sensor `o ≈ C x + v̄`,
    /// `Cov[o] = C Σ Cᵀ + E_q[R(x)]` exactly; unlike the plug-in `R(μ)` it does
    /// not promise a sharp reading to a belief that is only *probably* near
    /// the beacon. Falls back to the plug-in when `Σ` is not positive definite.
    pub fn expected_variances(
        &self,
        mean: &DVector<f64>,
        cov: &DMatrix<f64>,
    ) -> Option<DVector<f64>> {
        match self {
            Self::Constant { .. } => None,
            Self::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => Some(base + scale * ((mean - beacon).norm_squared() + cov.trace())),
            Self::BeaconSaturatingDiag {
                base,
                scale,
                beacon,
                width,
            } => {
                let w2 = width * width;
                let n = mean.len();
                let sw = cov + DMatrix::identity(n, n) * w2;
                let Some(ch) = nalgebra::Cholesky::new(sw) else {
                    return self.variances_at(mean);
                };
                let d = mean - beacon;
                let quad = d.dot(&ch.solve(&d));
                // det(I + Σ/w²) = det(Σ + w² I) / w^{2n}
                let ln_det = 2.0 * ch.l().diagonal().iter().map(|v| v.ln()).sum::<f64>()
                    - n as f64 * w2.ln();
                let e = (-0.5 * (quad + ln_det)).exp();
                Some(base + scale * (1.0 - e))
            }
        }
    }

    /// `E_q[R(x)]` under `q = N(μ, Σ)` (see [`ObservationNoise::expected_variances`];
    /// the constant `R` itself for a constant sensor).
    pub fn expected_at(&self, mean: &DVector<f64>, cov: &DMatrix<f64>) -> DMatrix<f64> {
        match (self, self.expected_variances(mean, cov)) {
            (Self::Constant { r, .. }, _) => r.clone(),
            (_, v) => DMatrix::from_diagonal(&v.expect("diagonal sensor")),
        }
    }

    /// Whether `R` does not depend on the state.
    pub fn is_constant(&self) -> bool {
        matches!(self, Self::Constant { .. })
    }

    /// `R(x)`.
    pub fn at(&self, x: &DVector<f64>) -> DMatrix<f64> {
        match (self, self.variances_at(x)) {
            (Self::Constant { r, .. }, _) => r.clone(),
            (_, v) => DMatrix::from_diagonal(&v.expect("diagonal sensor")),
        }
    }

    /// `ln det R(x)`.
    pub fn ln_det_at(&self, x: &DVector<f64>) -> f64 {
        match (self, self.variances_at(x)) {
            (Self::Constant { ln_det, .. }, _) => *ln_det,
            (_, v) => v.expect("diagonal sensor").iter().map(|v| v.ln()).sum(),
        }
    }

    /// A lower factor `L(x)` with `R(x) = L Lᵀ` (for sampling).
    pub fn chol_at(&self, x: &DVector<f64>) -> DMatrix<f64> {
        match (self, self.variances_at(x)) {
            (Self::Constant { chol, .. }, _) => chol.clone(),
            (_, v) => DMatrix::from_diagonal(&v.expect("diagonal sensor").map(f64::sqrt)),
        }
    }

    /// `z ↦ L(x) z` without forming `L` for the diagonal sensors (sampling hot path).
    pub fn scale_noise(&self, x: &DVector<f64>, z: DVector<f64>) -> DVector<f64> {
        match (self, self.variances_at(x)) {
            (Self::Constant { chol, .. }, _) => chol * z,
            (_, v) => z.component_mul(&v.expect("diagonal sensor").map(f64::sqrt)),
        }
    }

    /// `ln N(o; C x, R(x))` given the residual `o − C x`.
    pub fn ln_density_residual(&self, x: &DVector<f64>, residual: &DVector<f64>) -> f64 {
        let m = residual.len() as f64;
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        match (self, self.variances_at(x)) {
            (Self::Constant { chol, ln_det, .. }, _) => {
                let y = chol
                    .solve_lower_triangular(residual)
                    .expect("validated Cholesky factor");
                -0.5 * (m * ln2pi + ln_det + y.norm_squared())
            }
            (_, v) => {
                let v = v.expect("diagonal sensor");
                let mut s = m * ln2pi;
                for i in 0..v.len() {
                    s += v[i].ln() + residual[i] * residual[i] / v[i];
                }
                -0.5 * s
            }
        }
    }
}
