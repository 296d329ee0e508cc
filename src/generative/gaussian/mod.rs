//! The linear-Gaussian state-space model
//!
//! `x_{t+1} = A x_t + B u_t + w_t`, `w_t ~ N(0, Q)`;
//! `o_t = C x_t + v_t`, `v_t ~ N(0, R(x_t))`,
//!
//! with beliefs as full-covariance [`Gaussian`]s. `R` is constant or a
//! state-dependent sensor ([`ObservationNoise`]); the closed forms read a
//! state-dependent `R` at the relevant mean (first-order plug-in, as cpomdp).
//! Exact inference: [`crate::inference::kalman`]; closed-form EFE:
//! [`crate::planning::gaussian_efe`].
//!
//! ```
//! use actinf::generative::{GenerativeModel, gaussian::LinearGaussian};
//! use actinf::belief::Gaussian;
//! use nalgebra::{DMatrix, DVector, dmatrix, dvector};
//! // A 1-D random walk driven by the control, observed directly.
//! let m = LinearGaussian::new(
//!     dmatrix![1.0], dmatrix![1.0], dmatrix![1.0],
//!     dmatrix![0.1], dmatrix![0.5],
//!     Gaussian::new(dvector![0.0], dmatrix![1.0])?,
//! )?;
//! let next = m.predict(&m.prior(), &dvector![2.0])?;
//! assert_eq!(next.mean()[0], 2.0);
//! assert!((next.cov()[(0, 0)] - 1.1).abs() < 1e-15);
//! # Ok::<(), actinf::Error>(())
//! ```

mod noise;

pub use noise::ObservationNoise;

use super::{
    BatchedStateSampling, GenerativeModel, LikelihoodEntropy, LogLikelihood, ObservationVector,
    SampleModel, StateVector,
};
use crate::belief::Gaussian;
use crate::belief::gaussian::{check_symmetric, cholesky_lower};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand::distr::Distribution;
use rand_distr::StandardNormal;

/// A linear-Gaussian state-space model (module docs for the equations).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearGaussian {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    q: DMatrix<f64>,
    q_chol: DMatrix<f64>,
    noise: ObservationNoise,
    prior: Gaussian,
}

fn finite_matrix(m: &DMatrix<f64>, what: &str) -> Result<()> {
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            if !m[(i, j)].is_finite() {
                return Err(Error::InvalidValue {
                    what: what.into(),
                    index: format!("[{i}, {j}]"),
                    value: m[(i, j)].to_string(),
                    reason: "entries must be finite".into(),
                });
            }
        }
    }
    Ok(())
}

fn shape(what: &str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(Error::Shape {
            what: what.into(),
            expected: format!("{rows}×{cols}"),
            found: format!("{}×{}", m.nrows(), m.ncols()),
        });
    }
    Ok(())
}

/// Checks that `v` has length `n` and finite entries.
pub(crate) fn check_vector(v: &DVector<f64>, n: usize, what: &str) -> Result<()> {
    if v.len() != n {
        return Err(Error::Shape {
            what: what.into(),
            expected: n.to_string(),
            found: v.len().to_string(),
        });
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(Error::InvalidValue {
            what: what.into(),
            index: format!("[{i}]"),
            value: v[i].to_string(),
            reason: "entries must be finite".into(),
        });
    }
    Ok(())
}

impl LinearGaussian {
    /// A model with constant observation noise `R`.
    ///
    /// Shapes: `A` n×n, `B` n×p (p = 0 allowed: no control), `C` m×n, `Q` n×n,
    /// `R` m×m, prior of dimension n. Errors: [`Error::Shape`],
    /// [`Error::InvalidValue`] (non-finite, asymmetric),
    /// [`Error::NotPositiveDefinite`] (`Q`, `R`).
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        q: DMatrix<f64>,
        r: DMatrix<f64>,
        prior: Gaussian,
    ) -> Result<Self> {
        let m = c.nrows();
        let noise = ObservationNoise::constant(r, m)?;
        Self::with_noise(a, b, c, q, noise, prior)
    }

    /// A model with any [`ObservationNoise`] (validated against the shapes).
    pub fn with_noise(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        q: DMatrix<f64>,
        noise: ObservationNoise,
        prior: Gaussian,
    ) -> Result<Self> {
        let n = a.nrows();
        if n == 0 || c.nrows() == 0 {
            return Err(Error::Config(
                "a linear-Gaussian model needs at least one state and one observation dimension"
                    .into(),
            ));
        }
        shape("dynamics matrix A", &a, n, n)?;
        shape("control matrix B", &b, n, b.ncols())?;
        shape("observation matrix C", &c, c.nrows(), n)?;
        finite_matrix(&a, "dynamics matrix A")?;
        finite_matrix(&b, "control matrix B")?;
        finite_matrix(&c, "observation matrix C")?;
        let q = check_symmetric(&q, n, "dynamics noise Q")?;
        let q_chol = cholesky_lower(&q, "dynamics noise Q")?;
        let m = c.nrows();
        // Rebuild through the validating constructors, so that a hand-built
        // variant (public fields) cannot carry an inconsistent factor.
        let noise = match noise {
            ObservationNoise::Constant { r, .. } => ObservationNoise::constant(r, m)?,
            ObservationNoise::BeaconQuadraticDiag {
                base,
                scale,
                beacon,
            } => ObservationNoise::beacon_quadratic_diag(base, scale, beacon, m, n)?,
            ObservationNoise::BeaconSaturatingDiag {
                base,
                scale,
                beacon,
                width,
            } => ObservationNoise::beacon_saturating_diag(base, scale, beacon, width, m, n)?,
        };
        if prior.dim() != n {
            return Err(Error::Shape {
                what: "prior".into(),
                expected: format!("dimension {n}"),
                found: prior.dim().to_string(),
            });
        }
        Ok(Self {
            a,
            b,
            c,
            q,
            q_chol,
            noise,
            prior,
        })
    }

    /// `A`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// `B`.
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// `C`.
    pub fn c(&self) -> &DMatrix<f64> {
        &self.c
    }
    /// `Q`.
    pub fn q(&self) -> &DMatrix<f64> {
        &self.q
    }
    /// The observation-noise model.
    pub fn noise(&self) -> &ObservationNoise {
        &self.noise
    }
    /// State dimension n.
    pub fn state_dim(&self) -> usize {
        self.a.nrows()
    }
    /// Observation dimension m.
    pub fn obs_dim(&self) -> usize {
        self.c.nrows()
    }
    /// Control dimension p.
    pub fn control_dim(&self) -> usize {
        self.b.ncols()
    }

    /// Replaces the prior `p(x_0)` (dimension checked).
    pub fn with_prior(mut self, prior: Gaussian) -> Result<Self> {
        if prior.dim() != self.state_dim() {
            return Err(Error::Shape {
                what: "prior".into(),
                expected: format!("dimension {}", self.state_dim()),
                found: prior.dim().to_string(),
            });
        }
        self.prior = prior;
        Ok(self)
    }

    /// Checks that a belief has the state dimension.
    pub fn check_belief(&self, belief: &Gaussian) -> Result<()> {
        if belief.dim() != self.state_dim() {
            return Err(Error::Shape {
                what: "state belief".into(),
                expected: format!("dimension {}", self.state_dim()),
                found: belief.dim().to_string(),
            });
        }
        Ok(())
    }

    /// `A μ + B u` (dimensions already checked).
    pub(crate) fn mean_step(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        let mut y = &self.a * x;
        if self.control_dim() > 0 {
            y += &self.b * u;
        }
        y
    }
}

impl GenerativeModel for LinearGaussian {
    type State = DVector<f64>;
    type Observation = DVector<f64>;
    type Action = DVector<f64>;
    type Belief = Gaussian;
    type ObservationBelief = Gaussian;

    fn prior(&self) -> Gaussian {
        self.prior.clone()
    }

    /// `N(A μ + B u, A Σ Aᵀ + Q)`.
    fn predict(&self, belief: &Gaussian, action: &DVector<f64>) -> Result<Gaussian> {
        self.check_belief(belief)?;
        self.check_action(action)?;
        let mean = self.mean_step(belief.mean(), action);
        let cov = &self.a * belief.cov() * self.a.transpose() + &self.q;
        Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)
    }

    /// `N(C μ, C Σ Cᵀ + R(μ))` — exact for constant `R`; for a state-dependent
    /// sensor the plug-in `R(μ)` (the exact predictive is a Gaussian scale mixture).
    fn predict_observation(&self, belief: &Gaussian) -> Result<Gaussian> {
        self.check_belief(belief)?;
        let mean = &self.c * belief.mean();
        let s = &self.c * belief.cov() * self.c.transpose() + self.noise.at(belief.mean());
        Gaussian::new(mean, (&s + s.transpose()) * 0.5)
    }
}

impl SampleModel for LinearGaussian {
    fn sample_state<R: Rng + ?Sized>(&self, belief: &Gaussian, rng: &mut R) -> DVector<f64> {
        belief.sample(rng)
    }

    /// `A x + B u + L_Q z`.
    fn sample_transition<R: Rng + ?Sized>(
        &self,
        state: &DVector<f64>,
        action: &DVector<f64>,
        rng: &mut R,
    ) -> DVector<f64> {
        let z = DVector::from_fn(self.state_dim(), |_, _| {
            rng.sample::<f64, _>(StandardNormal)
        });
        self.mean_step(state, action) + &self.q_chol * z
    }

    /// `C x + L_R(x) z`.
    fn sample_observation<R: Rng + ?Sized>(
        &self,
        state: &DVector<f64>,
        rng: &mut R,
    ) -> DVector<f64> {
        let z = DVector::from_fn(self.obs_dim(), |_, _| rng.sample::<f64, _>(StandardNormal));
        &self.c * state + self.noise.scale_noise(state, z)
    }

    fn check_action(&self, action: &DVector<f64>) -> Result<()> {
        check_vector(action, self.control_dim(), "action u")
    }
}

impl LikelihoodEntropy for LinearGaussian {
    /// `H[N(C x, R(x))] = ½ (m ln 2πe + ln det R(x))`.
    fn likelihood_entropy(&self, state: &DVector<f64>) -> f64 {
        let m = self.obs_dim() as f64;
        0.5 * (m * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln()
            + self.noise.ln_det_at(state))
    }
}

impl LogLikelihood for LinearGaussian {
    /// `ln N(o; C x, R(x))`.
    fn ln_likelihood(&self, observation: &DVector<f64>, state: &DVector<f64>) -> f64 {
        let r = observation - &self.c * state;
        self.noise.ln_density_residual(state, &r)
    }
}

/// One trajectory after another (the trait's default): a linear step is cheap.
impl BatchedStateSampling for LinearGaussian {}

impl StateVector for LinearGaussian {
    fn state_vector(&self, state: &DVector<f64>) -> DVector<f64> {
        state.clone()
    }
}

impl ObservationVector for LinearGaussian {
    fn observation_vector(&self, observation: &DVector<f64>) -> DVector<f64> {
        observation.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{dmatrix, dvector};
    use rand::SeedableRng;

    fn model() -> LinearGaussian {
        LinearGaussian::new(
            dmatrix![1.0, 0.1; 0.0, 0.9],
            dmatrix![0.0; 0.1],
            dmatrix![1.0, 0.0],
            dmatrix![0.01, 0.0; 0.0, 0.02],
            dmatrix![0.25],
            Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2)).unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn bad_shapes_and_noise_are_typed_errors() {
        let p = Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2)).unwrap();
        let i2 = DMatrix::<f64>::identity(2, 2);
        let e = LinearGaussian::new(
            i2.clone(),
            dmatrix![1.0; 1.0],
            dmatrix![1.0, 0.0, 0.0],
            i2.clone(),
            dmatrix![1.0],
            p.clone(),
        );
        assert!(matches!(e, Err(Error::Shape { .. })));
        let e = LinearGaussian::new(
            i2.clone(),
            dmatrix![1.0; 1.0],
            dmatrix![1.0, 0.0],
            -i2.clone(),
            dmatrix![1.0],
            p.clone(),
        );
        assert!(matches!(e, Err(Error::NotPositiveDefinite { .. })));
        let e = LinearGaussian::new(
            i2.clone(),
            dmatrix![1.0; 1.0],
            dmatrix![1.0, 0.0],
            i2.clone(),
            dmatrix![0.0],
            p.clone(),
        );
        assert!(matches!(e, Err(Error::NotPositiveDefinite { .. })));
        let m = model();
        assert!(matches!(
            m.predict(&m.prior(), &dvector![1.0, 2.0]),
            Err(Error::Shape { .. })
        ));
        assert!(matches!(
            m.predict(&m.prior(), &dvector![f64::NAN]),
            Err(Error::InvalidValue { .. })
        ));
        let bad = Gaussian::new(dvector![0.0], dmatrix![1.0]).unwrap();
        assert!(matches!(
            m.predict_observation(&bad),
            Err(Error::Shape { .. })
        ));
    }

    #[test]
    fn sampled_transitions_match_predict() {
        let m = model();
        let q = Gaussian::new(dvector![1.0, -1.0], dmatrix![0.5, 0.1; 0.1, 0.3]).unwrap();
        let u = dvector![2.0];
        let pred = m.predict(&q, &u).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 20_000;
        let xs: Vec<DVector<f64>> = (0..n)
            .map(|_| {
                let x = m.sample_state(&q, &mut rng);
                m.sample_transition(&x, &u, &mut rng)
            })
            .collect();
        let mean = xs.iter().fold(DVector::zeros(2), |a, x| a + x) / n as f64;
        let cov = xs.iter().fold(DMatrix::zeros(2, 2), |a, x| {
            a + (x - &mean) * (x - &mean).transpose()
        }) / (n as f64 - 1.0);
        // 5 standard errors: sd ≤ 0.75 ⇒ se(mean) ≤ 0.0053, se(cov) ≤ ~0.006.
        assert!(
            (&mean - pred.mean()).amax() < 0.027,
            "{mean} vs {}",
            pred.mean()
        );
        assert!((&cov - pred.cov()).amax() < 0.03, "{cov} vs {}", pred.cov());
    }

    #[test]
    fn beacon_sensor_entropy_and_density() {
        let noise = ObservationNoise::beacon_quadratic_diag(
            dvector![0.1],
            dvector![2.0],
            dvector![1.0, 0.0],
            1,
            2,
        )
        .unwrap();
        let m = LinearGaussian::with_noise(
            DMatrix::identity(2, 2),
            DMatrix::zeros(2, 0),
            dmatrix![1.0, 0.0],
            DMatrix::identity(2, 2) * 0.01,
            noise,
            Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2)).unwrap(),
        )
        .unwrap();
        let x = dvector![0.0, 1.0]; // ‖x − c‖² = 2 ⇒ R = 4.1
        let h = 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E * 4.1).ln();
        assert!((m.likelihood_entropy(&x) - h).abs() < 1e-14);
        let o = dvector![1.0];
        let want = -0.5 * ((2.0 * std::f64::consts::PI * 4.1).ln() + 1.0 / 4.1);
        assert!((m.ln_likelihood(&o, &x) - want).abs() < 1e-14);
        assert!(
            ObservationNoise::beacon_quadratic_diag(
                dvector![0.0],
                dvector![1.0],
                dvector![0.0, 0.0],
                1,
                2
            )
            .is_err()
        );
    }
}
