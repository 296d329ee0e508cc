//! A bump outcome for the lower level: policies whose imagined path runs into
//! an obstacle seen in the current depth scan are penalised (an outcome
//! preference `ln P̃(bump)` added to `G_low`'s risk, paper 003 eq. 12 extended
//! by one modality).

use super::GoalConditioned;
use crate::Result;
use crate::generative::GenerativeModel;
use crate::generative::with_pose::{StatePoseBelief, WithPose, check_weight};
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, PolicyEvaluator};

/// Wraps a lower-level evaluator `V` with a collision term: the policy's
/// twists are integrated from the robot's current body frame (the unicycle
/// of eq. 14 in metres: `θ += ω Δt`, then `x += v Δt cos θ`, `y += v Δt sin θ`),
/// and every step whose position comes within `radius` of an obstacle point
/// adds `penalty` nats to the risk (the surprise `−ln P̃(bump)` of a
/// predicted bump; obstacles outside the last scan are unknown and cost
/// nothing). The utility falls by the same amount, so both decompositions of
/// the ledger still agree.
#[derive(Debug, Clone)]
pub struct ObstacleAware<V> {
    /// The evaluator without the collision term.
    pub inner: V,
    /// Obstacle points `(x forward, y left)` in the robot's body frame (m).
    pub obstacles: Vec<[f64; 2]>,
    /// Clearance (m): the robot radius plus a margin.
    pub radius: f64,
    /// Nats per predicted bump step.
    pub penalty: f64,
}

impl<V> ObstacleAware<V> {
    /// A wrapper with no obstacles yet.
    pub fn new(inner: V, radius: f64, penalty: f64) -> Self {
        Self {
            inner,
            obstacles: Vec::new(),
            radius,
            penalty,
        }
    }

    /// Obstacle points from one row of a z-depth image (metres along the
    /// optical axis, 0 = no hit) taken by a forward-looking pinhole camera with
    /// focal length `focal_px` pixels and its principal point at the centre.
    pub fn set_scan(&mut self, depth_row: &[f32], focal_px: f64) {
        let c = depth_row.len() as f64 / 2.0;
        self.obstacles = depth_row
            .iter()
            .enumerate()
            .filter(|(_, z)| z.is_finite() && **z > 0.0)
            .map(|(u, &z)| {
                let z = f64::from(z);
                [z, -z * (u as f64 + 0.5 - c) / focal_px]
            })
            .collect();
    }

    /// Steps of `policy` (from the body-frame origin) that come within the
    /// clearance of an obstacle.
    pub fn bump_steps(&self, dt: f64, policy: &ActionPlan<[f64; 2]>) -> usize {
        let r2 = self.radius * self.radius;
        let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
        let mut n = 0;
        for a in policy.actions() {
            th += a[1] * dt;
            x += a[0] * dt * th.cos();
            y += a[0] * dt * th.sin();
            if self
                .obstacles
                .iter()
                .any(|o| (o[0] - x).powi(2) + (o[1] - y).powi(2) < r2)
            {
                n += 1;
            }
        }
        n
    }
}

impl<M, V> PolicyEvaluator<WithPose<M>> for ObstacleAware<V>
where
    M: GenerativeModel<Action = [f64; 2]>,
    V: PolicyEvaluator<WithPose<M>, Policy = ActionPlan<[f64; 2]>>,
{
    type Policy = ActionPlan<[f64; 2]>;

    fn evaluate(
        &self,
        model: &WithPose<M>,
        belief: &StatePoseBelief<M::Belief>,
        policy: &Self::Policy,
        stream: u64,
    ) -> Result<Efe> {
        check_weight("obstacle clearance", self.radius)?;
        check_weight("bump penalty", self.penalty)?;
        let e = self.inner.evaluate(model, belief, policy, stream)?;
        let bump = self.penalty * self.bump_steps(model.dt, policy) as f64;
        let mut out = Efe::from_terms(e.utility - bump, e.state_info_gain, e.novelty, e.ambiguity);
        out.std_error = e.std_error;
        Ok(out)
    }
}

impl<E: ?Sized, V: GoalConditioned<E>> GoalConditioned<E> for ObstacleAware<V> {
    fn set_goal(&mut self, goal: &E) -> Result<()> {
        self.inner.set_goal(goal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::with_pose::{NoState, PoseGaussian};
    use crate::planning::hierarchical::{PoseGoalEvaluator, PoseOnly};

    #[test]
    fn a_wall_ahead_makes_straight_on_costly_and_turning_free() {
        // a wall 0.5 m ahead across the whole field of view
        let row = vec![0.5f32; 32];
        let mut ev = ObstacleAware::new(PoseGoalEvaluator::new(PoseOnly, 1.0), 0.25, 100.0);
        ev.set_scan(&row, 16.0);
        let model = WithPose::new(NoState, 0.2, 1.0, std::f64::consts::TAU, [0.0; 3]);
        let b = StatePoseBelief {
            state: (),
            pose: PoseGaussian::new([0.0; 3], [0.01; 3]).unwrap(),
        };
        let straight = ActionPlan::repeat([0.5, 0.0], 8).unwrap();
        let turn = ActionPlan::repeat([0.0, 1.5], 8).unwrap();
        assert!(ev.bump_steps(0.2, &straight) >= 4);
        assert_eq!(ev.bump_steps(0.2, &turn), 0);
        let gs = ev.evaluate(&model, &b, &straight, 0).unwrap();
        let gt = ev.evaluate(&model, &b, &turn, 0).unwrap();
        assert!(gs.total() > gt.total() + 300.0);
        // the wrapper adds exactly `penalty` nats per bump step to the inner
        // evaluator's risk and G, and leaves the ambiguity alone
        let inner = ev.inner.evaluate(&model, &b, &straight, 0).unwrap();
        let bump = 100.0 * ev.bump_steps(model.dt, &straight) as f64;
        assert!(
            (gs.risk - (inner.risk + bump)).abs() < 1e-9,
            "{gs:?} {inner:?}"
        );
        assert!((gs.total() - (inner.total() + bump)).abs() < 1e-9);
        assert_eq!(gs.ambiguity, inner.ambiguity);
        // no scan, no penalty
        ev.obstacles.clear();
        assert_eq!(ev.bump_steps(0.2, &straight), 0);
    }

    #[test]
    fn scan_points_lie_on_the_seen_wall() {
        let mut ev = ObstacleAware::new(PoseOnly, 0.2, 1.0);
        // a wall perpendicular to the axis at z = 2 m: every point has x = 2
        ev.set_scan(&[2.0, 2.0, 0.0, 2.0], 2.0);
        assert_eq!(ev.obstacles.len(), 3);
        assert!(ev.obstacles.iter().all(|p| (p[0] - 2.0).abs() < 1e-12));
        // leftmost column looks left (y > 0), rightmost right
        assert!(ev.obstacles[0][1] > 0.0 && ev.obstacles[2][1] < 0.0);
    }
}
