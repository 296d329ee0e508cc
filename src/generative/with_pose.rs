//! The lower level of paper 003's hierarchical model as one generative model: a
//! latent-state model and the robot's pose, `p(s, p) = p(s) · N(p)` with the pose
//! propagated by eq. 14 (planned against eq. 12's pose-and-state goal by
//! `planning::hierarchical::PoseGoalEvaluator`).

use crate::generative::GenerativeModel;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// A diagonal Gaussian pose belief `N(mean, diag(var))` over `(x, y, θ)` in
/// pose-cell units (the coordinates of [`PoseCells`](crate::generative::pose::PoseCells)
/// and of the experience map's node poses); `θ` is periodic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseGaussian {
    /// Mean `(x, y, θ)`.
    pub mean: [f64; 3],
    /// Variances (> 0).
    pub var: [f64; 3],
}

impl PoseGaussian {
    /// Validates: finite mean, finite positive variances.
    pub fn new(mean: [f64; 3], var: [f64; 3]) -> Result<Self> {
        if let Some(i) = mean.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidValue {
                what: "pose mean".into(),
                index: format!("[{i}]"),
                value: mean[i].to_string(),
                reason: "must be finite".into(),
            });
        }
        if let Some(i) = var.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::InvalidValue {
                what: "pose variance".into(),
                index: format!("[{i}]"),
                value: var[i].to_string(),
                reason: "must be finite and > 0".into(),
            });
        }
        Ok(Self { mean, var })
    }

    /// `KL[self ‖ goal]` for diagonal Gaussians, differences on periodic axes
    /// (`periods[k] = Some(P)`, e.g. the wrapping pose-cell cube) taken the
    /// shortest way round.
    pub fn kl_to(&self, goal: &PoseGaussian, periods: [Option<f64>; 3]) -> f64 {
        (0..3)
            .map(|k| {
                let mut d = self.mean[k] - goal.mean[k];
                if let Some(p) = periods[k] {
                    d = d.rem_euclid(p);
                    if d > p / 2.0 {
                        d -= p;
                    }
                }
                let (v, gv) = (self.var[k], goal.var[k]);
                0.5 * ((gv / v).ln() + (v + d * d) / gv - 1.0)
            })
            .sum()
    }
}

/// A belief of the mean-field lower level, `Q(s) Q(p)` (paper 003 eq. 8).
#[derive(Debug, Clone, PartialEq)]
pub struct StatePoseBelief<B> {
    /// `Q(s_t)` of the state model.
    pub state: B,
    /// `Q(p_t)` as a Gaussian in pose-cell units.
    pub pose: PoseGaussian,
}

/// The lower level of eq. 7: a state model `M` driven by twists `(v, ω)`,
/// `P(s_t | s_{t−1}, a_{t−1})`, joined with the pose dynamics
/// `P(p_t | p_{t−1}, a_{t−1})` of eq. 14 in pose-cell units:
/// `θ_t = θ_{t−1} + ω Δt · n_θ/2π`, `x_t = x_{t−1} + v Δt cos(2π θ_t/n_θ) / c`,
/// `y_t = y_{t−1} + v Δt sin(2π θ_t/n_θ) / c` (`c` the cell size), with the
/// pose variance growing by `process_var` every step.
#[derive(Debug, Clone)]
pub struct WithPose<M> {
    /// The state model.
    pub inner: M,
    /// Control period `Δt` (s).
    pub dt: f64,
    /// Cell size `c` (m per x–y cell).
    pub cell_size: f64,
    /// Heading cells `n_θ` (the period of `θ`).
    pub theta_cells: f64,
    /// Variance added per step on `(x, y, θ)` (cells²).
    pub process_var: [f64; 3],
    /// Periods of the x and y axes (`Some(n)` for a wrapping pose-cell cube of
    /// `n` cells; `None` by default); θ always wraps at `theta_cells`.
    pub xy_periods: [Option<f64>; 2],
}

impl<M> WithPose<M> {
    /// Joins `inner` with the eq. 14 pose dynamics.
    pub fn new(inner: M, dt: f64, cell_size: f64, theta_cells: f64, process_var: [f64; 3]) -> Self {
        Self {
            inner,
            dt,
            cell_size,
            theta_cells,
            process_var,
            xy_periods: [None, None],
        }
    }

    /// The periods of `(x, y, θ)`.
    pub fn periods(&self) -> [Option<f64>; 3] {
        [
            self.xy_periods[0],
            self.xy_periods[1],
            Some(self.theta_cells),
        ]
    }

    /// One eq. 14 step of the pose belief under the twist `a = (v, ω)`.
    pub fn predict_pose(&self, p: &PoseGaussian, a: &[f64; 2]) -> PoseGaussian {
        let th = (p.mean[2] + a[1] * self.dt * self.theta_cells / TAU).rem_euclid(self.theta_cells);
        let phi = th * TAU / self.theta_cells;
        let d = a[0] * self.dt / self.cell_size;
        PoseGaussian {
            mean: [p.mean[0] + d * phi.cos(), p.mean[1] + d * phi.sin(), th],
            var: [0, 1, 2].map(|k| p.var[k] + self.process_var[k]),
        }
    }

    /// Checks the constants.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("dt", self.dt),
            ("cell_size", self.cell_size),
            ("theta_cells", self.theta_cells),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidValue {
                    what: format!("lower-level pose model {name}"),
                    index: String::new(),
                    value: v.to_string(),
                    reason: "must be finite and > 0".into(),
                });
            }
        }
        if let Some(i) = self
            .process_var
            .iter()
            .position(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(Error::InvalidValue {
                what: "lower-level pose process variance".into(),
                index: format!("[{i}]"),
                value: self.process_var[i].to_string(),
                reason: "must be finite and ≥ 0".into(),
            });
        }
        Ok(())
    }
}

/// A configuration error unless `v` is finite and ≥ 0 (`what` names it).
pub(crate) fn check_weight(what: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(Error::Config(format!("{what} {v} must be finite and ≥ 0")));
    }
    Ok(())
}

pub(crate) fn check_twist(a: &[f64; 2]) -> Result<()> {
    if let Some(i) = a.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidValue {
            what: "twist (v, ω)".into(),
            index: format!("[{i}]"),
            value: a[i].to_string(),
            reason: "must be finite".into(),
        });
    }
    Ok(())
}

impl<M> GenerativeModel for WithPose<M>
where
    M: GenerativeModel<Action = [f64; 2]>,
{
    type State = (M::State, [f64; 3]);
    type Observation = M::Observation;
    type Action = [f64; 2];
    type Belief = StatePoseBelief<M::Belief>;
    type ObservationBelief = M::ObservationBelief;

    /// The state model's prior and a unit-variance pose at the origin.
    fn prior(&self) -> Self::Belief {
        StatePoseBelief {
            state: self.inner.prior(),
            pose: PoseGaussian {
                mean: [0.0; 3],
                var: [1.0; 3],
            },
        }
    }

    fn predict(&self, belief: &Self::Belief, action: &[f64; 2]) -> Result<Self::Belief> {
        check_twist(action)?;
        Ok(StatePoseBelief {
            state: self.inner.predict(&belief.state, action)?,
            pose: self.predict_pose(&belief.pose, action),
        })
    }

    /// Observations depend on the state only (eq. 7: `P(o_t | s_t)`).
    fn predict_observation(&self, belief: &Self::Belief) -> Result<M::ObservationBelief> {
        self.inner.predict_observation(&belief.state)
    }
}

/// A state model with no state: the lower level of a pose-only navigator
/// (odometry and path integration alone).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NoState;

impl GenerativeModel for NoState {
    type State = ();
    type Observation = ();
    type Action = [f64; 2];
    type Belief = ();
    type ObservationBelief = ();
    fn prior(&self) {}
    fn predict(&self, _: &(), a: &[f64; 2]) -> Result<()> {
        check_twist(a)
    }
    fn predict_observation(&self, _: &()) -> Result<()> {
        Ok(())
    }
}
