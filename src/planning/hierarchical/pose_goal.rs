//! Eq. 12's lower-level evaluation with the pose term: the state model's EFE plus the
//! pose risk against the next location's pose, for [`WithPose`] models.

use super::GoalConditioned;
use crate::generative::GenerativeModel;
use crate::generative::location::StatePose;
use crate::generative::with_pose::{
    NoState, PoseGaussian, StatePoseBelief, WithPose, check_twist, check_weight,
};
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, PolicyEvaluator};
use crate::{Error, Result};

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
