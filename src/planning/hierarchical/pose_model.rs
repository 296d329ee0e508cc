//! The lower level of paper 003's hierarchical model as one generative model:
//! a latent-state model and the pose, with eq. 12's pose-and-state goal.

use super::GoalConditioned;
use crate::generative::GenerativeModel;
use crate::generative::location::StatePose;
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, PolicyEvaluator};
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
pub(super) fn check_weight(what: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        return Err(Error::Config(format!("{what} {v} must be finite and ≥ 0")));
    }
    Ok(())
}

fn check_twist(a: &[f64; 2]) -> Result<()> {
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

/// The evaluator of [`NoState`]: every policy has zero state risk and
/// ambiguity, so only the pose term of [`PoseGoalEvaluator`] decides.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PoseOnly;

impl PolicyEvaluator<NoState> for PoseOnly {
    type Policy = ActionPlan<[f64; 2]>;
    fn evaluate(&self, _: &NoState, _: &(), p: &Self::Policy, _: u64) -> Result<Efe> {
        p.actions().iter().try_for_each(check_twist)?;
        Ok(Efe::from_terms(0.0, 0.0, 0.0, 0.0))
    }
}

impl GoalConditioned<[f64]> for PoseOnly {
    fn set_goal(&mut self, _: &[f64]) -> Result<()> {
        Ok(())
    }
}

/// `G_low` of paper 003 eq. 12 with both goal terms:
/// `Σ_τ KL[Q(s_τ|π) ‖ P̃(s)] + w · KL[Q(p_τ|π) ‖ P̃(p)] + E[H[P(o_τ|s_τ)]]`.
///
/// The state risk and the observation ambiguity come from the inner evaluator
/// `V` (for the deep state-space model, the Monte-Carlo
/// [`GLow`](crate::planning::g_low::GLow)); the pose risk is
/// closed form, since eq. 14 propagates a Gaussian pose through a twist
/// exactly in the mean (the variance grows by the model's process noise). The
/// preferred pose `P̃(p) = N(p_l, goal_var)` is the next location's pose.
/// Without a pose goal, the pose term is 0.
#[derive(Debug, Clone)]
pub struct PoseGoalEvaluator<V> {
    /// The state-level evaluator.
    pub inner: V,
    /// Weight `w` of the pose term.
    pub pose_weight: f64,
    /// Weight of the inner (state) ledger; at 0 the inner evaluator is not
    /// called and only the pose term decides.
    pub state_weight: f64,
    /// Variances of the preferred pose (cells²).
    pub goal_var: [f64; 3],
    /// The preferred pose mean, set by [`GoalConditioned::set_goal`].
    pub goal: Option<[f64; 3]>,
    /// Common random numbers: every policy's inner (Monte-Carlo) evaluation
    /// draws the same noise stream (stream 0) instead of stream `i`. Each
    /// policy's estimate keeps its expectation, but the *differences* between
    /// policies — all that the policy posterior depends on — lose the noise
    /// the policies share, so the choice stops flickering between policies
    /// whose `G` differs by less than the Monte-Carlo error. Off by default.
    pub common_noise: bool,
}

impl<V> PoseGoalEvaluator<V> {
    /// An evaluator with pose weight 1 and the given preferred-pose standard
    /// deviation (cells) on x and y. The heading preference is made
    /// practically flat (σ_θ = 10⁴ cells): a node's heading is the one it was
    /// mapped with, and a route may traverse it the other way round.
    pub fn new(inner: V, pose_sd: f64) -> Self {
        let v = pose_sd * pose_sd;
        Self {
            inner,
            pose_weight: 1.0,
            state_weight: 1.0,
            goal_var: [v, v, 1e8],
            goal: None,
            common_noise: false,
        }
    }

    /// The pose risk `Σ_τ KL[Q(p_τ|π) ‖ P̃(p)]` of `policy` from `start`.
    pub fn pose_risk<M>(
        &self,
        model: &WithPose<M>,
        start: &PoseGaussian,
        policy: &ActionPlan<[f64; 2]>,
    ) -> f64 {
        let Some(g) = self.goal else { return 0.0 };
        let goal = PoseGaussian {
            mean: g,
            var: self.goal_var,
        };
        let mut p = *start;
        let mut risk = 0.0;
        for a in policy.actions() {
            p = model.predict_pose(&p, a);
            risk += p.kl_to(&goal, model.periods());
        }
        risk
    }
}

impl<M, V> PolicyEvaluator<WithPose<M>> for PoseGoalEvaluator<V>
where
    M: GenerativeModel<Action = [f64; 2]>,
    V: PolicyEvaluator<M, Policy = ActionPlan<[f64; 2]>>,
{
    type Policy = ActionPlan<[f64; 2]>;

    /// The inner ledger with the weighted pose risk added to its risk (and
    /// subtracted from its utility), so both decompositions still agree.
    fn evaluate(
        &self,
        model: &WithPose<M>,
        belief: &StatePoseBelief<M::Belief>,
        policy: &Self::Policy,
        stream: u64,
    ) -> Result<Efe> {
        check_weight("pose weight", self.pose_weight)?;
        if let Some(i) = self
            .goal_var
            .iter()
            .position(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(Error::InvalidValue {
                what: "preferred pose variance".into(),
                index: format!("[{i}]"),
                value: self.goal_var[i].to_string(),
                reason: "must be finite and > 0".into(),
            });
        }
        check_weight("state weight", self.state_weight)?;
        let pose = self.pose_weight * self.pose_risk(model, &belief.pose, policy);
        if self.state_weight == 0.0 {
            policy.actions().iter().try_for_each(check_twist)?;
            return Ok(Efe::from_terms(-pose, 0.0, 0.0, 0.0));
        }
        let stream = if self.common_noise { 0 } else { stream };
        let e = self
            .inner
            .evaluate(&model.inner, &belief.state, policy, stream)?;
        let w = self.state_weight;
        let mut out = Efe::from_terms(
            w * e.utility - pose,
            w * e.state_info_gain,
            w * e.novelty,
            w * e.ambiguity,
        );
        out.std_error = e.std_error.map(|mut se| {
            se.total *= w;
            se.utility *= w;
            se.state_info_gain *= w;
            se.risk *= w;
            se.ambiguity *= w;
            se
        });
        Ok(out)
    }
}

impl<V: GoalConditioned<[f64]>> GoalConditioned<StatePose> for PoseGoalEvaluator<V> {
    /// The state goes to the inner evaluator, the pose becomes `P̃(p)`'s mean.
    fn set_goal(&mut self, goal: &StatePose) -> Result<()> {
        if let Some(i) = goal.pose.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidValue {
                what: "goal pose".into(),
                index: format!("[{i}]"),
                value: goal.pose[i].to_string(),
                reason: "must be finite".into(),
            });
        }
        self.inner.set_goal(&goal.state)?;
        self.goal = Some(goal.pose);
        Ok(())
    }
}

#[cfg(feature = "neural")]
impl GoalConditioned<[f64]> for crate::planning::g_low::GLow {
    /// The preferred latent mean becomes `goal`; the variances are kept when
    /// the dimension matches (else set to 1).
    fn set_goal(&mut self, goal: &[f64]) -> Result<()> {
        if let Some(i) = goal.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidValue {
                what: "preferred latent state".into(),
                index: format!("[{i}]"),
                value: goal[i].to_string(),
                reason: "must be finite".into(),
            });
        }
        if self.preference.var.len() != goal.len() {
            self.preference.var = vec![1.0; goal.len()];
        }
        self.preference.mean = goal.to_vec();
        Ok(())
    }
}
