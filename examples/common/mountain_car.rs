//! The mountain-car generative model shared by the example and the benchmark.
//!
//! Physics as in RxInfer's active-inference mountain-car example: engine force
//! `0.04·tanh(a)`, friction `−0.1·v`, and the published gravity profile.
#![allow(dead_code)]

use actinf::belief::{Gaussian, KlDivergence};
use actinf::generative::{GenerativeModel, ObservationVector, SampleModel, StateVector};
use actinf::inference::{FreeEnergy, Inference, Posterior};
use actinf::planning::policies::ActionPlan;
use actinf::{Error, Result};
use nalgebra::{DMatrix, DVector, dvector};
use rand::Rng;
use rand_distr::StandardNormal;

pub const ENGINE_FORCE_LIMIT: f64 = 0.04;
pub const FRICTION: f64 = 0.1;
pub const GOAL: [f64; 2] = [0.5, 0.0];

/// Horizontal gravity component (RxInfer's `Fg`).
pub fn gravity(y: f64) -> f64 {
    if y < 0.0 {
        0.05 * (-2.0 * y - 1.0)
    } else {
        let q = 1.0 + 5.0 * y * y;
        0.05 * (-q.powf(-0.5) - y * y * q.powf(-1.5) - y.powi(4) / 16.0)
    }
}

/// One step: `v' = v + Fg(y) − 0.1 v + 0.04 tanh(a)`, `y' = y + v'`.
pub fn physics(y: f64, v: f64, a: f64) -> (f64, f64) {
    let v2 = v + gravity(y) - FRICTION * v + ENGINE_FORCE_LIMIT * a.tanh();
    (y + v2, v2)
}

/// The agent's model: the physics plus small Gaussian process noise, and a
/// noisy sensor `o = x + v`.
pub struct MountainCar {
    /// Process-noise covariance (diagonal).
    pub q: DMatrix<f64>,
    /// Sensor-noise covariance (diagonal).
    pub r: DMatrix<f64>,
    /// Belief over the initial state.
    pub prior: Gaussian,
}

impl GenerativeModel for MountainCar {
    type State = DVector<f64>;
    type Observation = DVector<f64>;
    type Action = DVector<f64>;
    type Belief = Gaussian;
    type ObservationBelief = Gaussian;

    fn prior(&self) -> Gaussian {
        self.prior.clone()
    }

    /// Extended-Kalman prediction: the mean through the physics, the
    /// covariance through its Jacobian (gravity slope by central difference).
    fn predict(&self, b: &Gaussian, u: &DVector<f64>) -> Result<Gaussian> {
        self.check_action(u)?;
        let (y, v) = (b.mean()[0], b.mean()[1]);
        let (y2, v2) = physics(y, v, u[0]);
        let h = 1e-6;
        let dg = (gravity(y + h) - gravity(y - h)) / (2.0 * h);
        let dv_dy = dg;
        let dv_dv = 1.0 - FRICTION;
        let j = DMatrix::from_row_slice(2, 2, &[1.0 + dv_dy, dv_dv, dv_dy, dv_dv]);
        let cov = &j * b.cov() * j.transpose() + &self.q;
        Gaussian::new(dvector![y2, v2], (&cov + cov.transpose()) * 0.5)
    }

    fn predict_observation(&self, b: &Gaussian) -> Result<Gaussian> {
        Gaussian::new(b.mean().clone(), b.cov() + &self.r)
    }
}

impl SampleModel for MountainCar {
    fn sample_state<R: Rng + ?Sized>(&self, b: &Gaussian, rng: &mut R) -> DVector<f64> {
        use rand::distr::Distribution;
        b.sample(rng)
    }
    fn sample_transition<R: Rng + ?Sized>(
        &self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        rng: &mut R,
    ) -> DVector<f64> {
        let (y, v) = physics(x[0], x[1], u[0]);
        let (z0, z1): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        dvector![
            y + self.q[(0, 0)].sqrt() * z0,
            v + self.q[(1, 1)].sqrt() * z1
        ]
    }
    fn sample_observation<R: Rng + ?Sized>(&self, x: &DVector<f64>, rng: &mut R) -> DVector<f64> {
        let (z0, z1): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        dvector![
            x[0] + self.r[(0, 0)].sqrt() * z0,
            x[1] + self.r[(1, 1)].sqrt() * z1
        ]
    }
    fn check_action(&self, u: &DVector<f64>) -> Result<()> {
        if u.len() != 1 || !u[0].is_finite() {
            return Err(Error::InvalidValue {
                what: "mountain-car action".into(),
                index: "[0]".into(),
                value: format!("{u:?}"),
                reason: "one finite engine command".into(),
            });
        }
        Ok(())
    }
}

impl StateVector for MountainCar {
    fn state_vector(&self, s: &DVector<f64>) -> DVector<f64> {
        s.clone()
    }
}
impl ObservationVector for MountainCar {
    fn observation_vector(&self, o: &DVector<f64>) -> DVector<f64> {
        o.clone()
    }
}

/// Kalman update for the identity sensor `o = x + v`, with its free-energy ledger.
pub struct Ekf;

impl Inference<MountainCar> for Ekf {
    fn infer(
        &self,
        m: &MountainCar,
        prior: &Gaussian,
        o: &DVector<f64>,
    ) -> Result<Posterior<Gaussian>> {
        let s = prior.cov() + &m.r;
        let k = prior.cov()
            * s.clone()
                .try_inverse()
                .ok_or(Error::Numerical("S".into()))?;
        let mean = prior.mean() + &k * (o - prior.mean());
        let cov = (DMatrix::identity(2, 2) - &k) * prior.cov();
        let post = Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)?;
        let noise = Gaussian::new(o.clone(), m.r.clone())?;
        let complexity = post.kl_divergence(prior)?;
        // E_q ln N(o; x, R) = −cross-entropy of q against N(o, R).
        let accuracy = -post.cross_entropy(&noise)?;
        Ok(Posterior {
            belief: post,
            free_energy: FreeEnergy {
                complexity,
                accuracy,
            },
            iterations: 1,
        })
    }
}

/// The agent model used by the example and the bench: small process noise,
/// a precise sensor, starting at rest at the valley floor.
pub fn standard_model() -> MountainCar {
    MountainCar {
        q: DMatrix::from_diagonal(&dvector![1e-6, 1e-7]),
        r: DMatrix::from_diagonal(&dvector![1e-4, 1e-6]),
        prior: Gaussian::new(
            dvector![-0.5, 0.0],
            DMatrix::from_diagonal(&dvector![1e-4, 1e-6]),
        )
        .expect("valid prior"),
    }
}

/// The engine level `tanh(a)` that balances gravity at the goal:
/// `0.04·tanh(a*) = −Fg(0.5)`, i.e. tanh(a*) ≈ 0.931.
pub fn hold_level() -> f64 {
    -gravity(GOAL[0]) / ENGINE_FORCE_LIMIT
}

/// The engine command for level `l = tanh(a)` (clamped to |l| ≤ 0.995).
pub fn level(l: f64) -> DVector<f64> {
    dvector![l.clamp(-0.995, 0.995).atanh()]
}

/// The plan library of the example, the test and the bench: every plan is
/// "level l₁ for k₁ steps", followed by one of
///
/// * full throttle (±1) for the rest of the horizon (swings), or
/// * the holding level [`hold_level`] for the rest, or
/// * a braking level l₂ ∈ {0, 0.5, 0.9} for k₂ ∈ {1, 2, 4, 8} steps and then
///   the holding level.
///
/// The braking phase is what lets a plan *stop* at the goal. On the right-hand
/// slope every position is an unstable equilibrium of its balancing level
/// (gravity weakens uphill), so a car that reaches 0.5 with any speed left
/// runs away under the holding level alone. Without a "push, brake, hold"
/// plan, every open-loop plan that pushes now overshoots within the horizon,
/// and the plans that *delay* pushing (a sub-balancing level first) score
/// best; executing their first action bleeds the car's momentum each step
/// until it stalls where full throttle just balances gravity (x ≈ 0.42).
pub fn policies(horizon: usize) -> Vec<ActionPlan<DVector<f64>>> {
    let hold = hold_level();
    let mut out = Vec::new();
    for l1 in [-1.0, -0.5, 0.0, 0.5, 0.9, hold, 0.95, 1.0] {
        for k1 in [1usize, 2, 4, 8, 16] {
            let head = vec![level(l1); k1.min(horizon)];
            for rest in [-1.0, 1.0, hold] {
                let mut seq = head.clone();
                seq.resize(horizon, level(rest));
                out.push(ActionPlan::sequence(seq).expect("non-empty"));
            }
            for l2 in [0.0, 0.5, 0.9] {
                for k2 in [1usize, 2, 4, 8] {
                    let mut seq = head.clone();
                    seq.extend(std::iter::repeat_n(level(l2), k2));
                    seq.resize(horizon, level(hold));
                    seq.truncate(horizon);
                    out.push(ActionPlan::sequence(seq).expect("non-empty"));
                }
            }
        }
    }
    out
}
