//! Two-level planning: the hierarchical active-inference navigator of paper 003
//! (§3.2–3.3, §4.4), a composition of a lower-level generative model with its
//! policy evaluator (`G_low`, eq. 12) and a higher-level
//! [`LocationModel`](crate::generative::location::LocationModel) planned on by
//! `G_high` (eq. 11).
//!
//! * [`WithPose`] — the lower level of eq. 7 as one
//!   [`GenerativeModel`](crate::generative::GenerativeModel): any state model
//!   driven by twists, joined (mean field, eq. 8) with a Gaussian pose belief
//!   propagated by the odometry kinematics of eq. 14.
//! * [`PoseGoalEvaluator`] — eq. 12 in full: the state term of any inner
//!   [`PolicyEvaluator`](crate::planning::PolicyEvaluator) plus the pose term
//!   `KL[Q(p_τ | π) ‖ P̃(p)]` towards the next location's pose.
//! * [`GoalConditioned`] — how a lower level accepts the higher level's
//!   expected evidence `Q(s_{T+1,0}, p_{T+1,0} | l_T, m_T)` as its preference.
//! * [`HierarchicalAgent`] — the navigator: localise `Q(l)`, plan the route with
//!   `G_high`, hand the next location's expected evidence to the lower level,
//!   choose the action by `G_low`, re-plan as the agent moves; a high-level
//!   step ends when the next location is reached. It is generic in the
//!   location model (experience map today; the topological map and TMFT of
//!   paper 000 later) and in the lower level.
//! * [`PathIntegrator`] — the per-frame perception of the experience-map
//!   instantiation: view memory → pose cells (eq. 15) → evidence `(s, p)`.
//!
//! ```
//! use actinf::generative::location::{ExperienceConfig, ExperienceMap, LocationModel, StatePose};
//! use actinf::geometry::Pose2;
//! use actinf::generative::with_pose::{NoState, PoseGaussian, StatePoseBelief, WithPose};
//! use actinf::planning::hierarchical::{HierarchicalAgent, NavigatorConfig, PoseGoalEvaluator, PoseOnly};
//! use actinf::planning::{Planner, policies::ActionPlan};
//! // a straight corridor of three places 2 m apart, states all alike (aliasing)
//! let mut map = ExperienceMap::new(ExperienceConfig { pose_threshold: 1.0, ..Default::default() })?;
//! for i in 0..3 {
//!     let e = StatePose { state: vec![1.0, 0.0], pose: [2.0 * i as f64, 0.0, 0.0] };
//!     map.learn(&e, &Pose2::new(2.0, 0.0, 0.0))?;
//! }
//! // lower level: pose only (no state model), one cell per metre, 36 heading cells
//! let low = WithPose::new(NoState, 0.5, 1.0, 36.0, [0.01, 0.01, 0.01]);
//! let eval = PoseGoalEvaluator::new(PoseOnly, 0.5);
//! let policies: Vec<_> = [[0.5, 0.0], [0.0, 0.5], [0.0, -0.5]]
//!     .iter().map(|a| ActionPlan::repeat(*a, 3)).collect::<Result<_, _>>()?;
//! let mut agent = HierarchicalAgent::new(low, map, Planner::new(eval), policies, NavigatorConfig::default())?;
//! agent.set_goal(2)?;
//! let belief = StatePoseBelief { state: (), pose: PoseGaussian::new([0.0, 0.0, 0.0], [0.01; 3])? };
//! let evidence = StatePose { state: vec![1.0, 0.0], pose: [0.0, 0.0, 0.0] };
//! let step = agent.step(&belief, &evidence)?;
//! assert_eq!(step.location, 0);
//! assert_eq!(step.route.as_ref().unwrap().locations, vec![0, 1, 2]);
//! assert_eq!(step.action, Some([0.5, 0.0])); // drive straight on towards location 1
//! # Ok::<(), actinf::Error>(())
//! ```

mod agent;
mod free_space;
mod navigator_config;
mod obstacles;
mod pose_goal;

#[cfg(test)]
mod tests;

pub use agent::{HierarchicalAgent, NavStep};
pub use free_space::FreeSpace;
pub use navigator_config::NavigatorConfig;
pub use obstacles::ObstacleAware;
pub use pose_goal::{PoseGoalEvaluator, PoseOnly};

use crate::Result;

/// A lower-level policy evaluator whose preference can be set from the higher
/// level's expected evidence of the next location (paper 003 eq. 12: the
/// short-term goal `Q(s_{T+1,0}, p_{T+1,0} | l_T, m_T)` replaces the prior
/// preference `P(s_τ, p_τ)`).
pub trait GoalConditioned<Goal: ?Sized> {
    /// Sets the preferred evidence.
    fn set_goal(&mut self, goal: &Goal) -> Result<()>;
}
