//! A shortest-path expert on the FMM geodesic field, producing Habitat discrete
//! actions or twists for imitation learning.
//!
//! At pose `x` the expert looks at the points `x + s·(cos φ, sin φ)` for headings `φ`
//! on a 5° grid (`s` = forward step) whose straight segment stays in free space, and
//! takes the heading `φ*` with the smallest geodesic distance to the goal. Discrete:
//! turn towards `φ*` while the heading error exceeds half a turn step, otherwise move
//! forward; STOP once the geodesic distance is below `stop_distance`. Twist:
//! `ω = clamp(k_ω e, ±ω_max)`, `v = v_max · max(0, cos e)` for `|e| < 60°` (else 0).

use super::geodesic::GeodesicField;
use super::robot::{DiscreteAction, RobotConfig, Twist};
use super::scene::Scene;
use crate::geometry::{Pose2, Vec2, wrap_angle};

/// The expert.
#[derive(Clone, Debug)]
pub struct ShortestPathExpert {
    scene: Scene,
    field: GeodesicField,
    robot: RobotConfig,
    /// STOP when the geodesic distance to the goal is below this (m).
    pub stop_distance: f64,
    /// Maximum linear velocity for twists (m/s).
    pub v_max: f64,
    /// Maximum angular velocity for twists (rad/s).
    pub omega_max: f64,
}

impl ShortestPathExpert {
    /// An expert in `scene` for `field` (a field from the goal over the robot's
    /// inflated grid).
    pub fn new(
        scene: &Scene,
        field: GeodesicField,
        robot: RobotConfig,
        stop_distance: f64,
    ) -> Self {
        Self {
            scene: scene.clone(),
            field,
            robot,
            stop_distance,
            v_max: 0.25,
            omega_max: 1.0,
        }
    }

    /// The field.
    pub fn field(&self) -> &GeodesicField {
        &self.field
    }

    /// Straight segment feasible for the robot body: the same exact clearance test the
    /// robot's motion uses, at the robot's collision sub-step.
    fn segment_free(&self, a: Vec2, b: Vec2) -> bool {
        let n = ((a.dist(b) / self.robot.collision_step).ceil() as usize).max(1);
        (1..=n).all(|k| {
            let q = a + (b - a).scale(k as f64 / n as f64);
            self.scene.clearance(q).0 >= self.robot.radius
        })
    }

    /// Best heading to move in, or `None` if at/near the goal or stuck.
    pub fn best_heading(&self, pose: &Pose2) -> Option<f64> {
        let p = pose.position();
        let s = self.robot.forward_step;
        let mut best: Option<(f64, f64)> = None;
        for k in 0..72 {
            let phi = k as f64 * 5f64.to_radians();
            let q = p + Vec2::new(phi.cos(), phi.sin()).scale(s);
            if !self.segment_free(p, q) {
                continue;
            }
            if let Some(d) = self.field.at(q) {
                // Prefer headings close to the current one among near-ties.
                let key = d + 1e-3 * wrap_angle(phi - pose.theta).abs();
                if best.is_none_or(|(bk, _)| key < bk) {
                    best = Some((key, phi));
                }
            }
        }
        best.map(|(_, phi)| phi)
    }

    /// Geodesic distance at `pose` (`None` if unreachable).
    pub fn distance(&self, pose: &Pose2) -> Option<f64> {
        self.field.at(pose.position())
    }

    /// The next discrete action: among the headings reachable by whole turns,
    /// `θ + k·Δ` (`|k| ≤ 180°/Δ`), whose forward step is drivable, pick the one whose end
    /// point is geodesically closest to the goal (ties to smaller `|k|`); turn towards
    /// it, or move forward when it is the current heading.
    /// A pose without a distance (unreachable, or in a cell the inflated grid calls
    /// occupied) gets STOP.
    pub fn action(&self, pose: &Pose2) -> DiscreteAction {
        match self.distance(pose) {
            None => DiscreteAction::Stop,
            Some(_) => self.action_anywhere(pose),
        }
    }

    /// [`Self::action`], except that a pose without a distance of its own (after a bump into
    /// the inflated margin, say) still gets the best drivable heading: STOP only near the
    /// goal. For teaching from perturbed states.
    pub fn action_anywhere(&self, pose: &Pose2) -> DiscreteAction {
        if self.distance(pose).is_some_and(|d| d < self.stop_distance) {
            return DiscreteAction::Stop;
        }
        let turn = self.robot.turn_deg.to_radians();
        let kmax = (std::f64::consts::PI / turn).round() as i32;
        let p = pose.position();
        let mut best: Option<(f64, i32)> = None;
        for k in -kmax..=kmax {
            let phi = pose.theta + k as f64 * turn;
            let q = p + Vec2::new(phi.cos(), phi.sin()).scale(self.robot.forward_step);
            if !self.segment_free(p, q) {
                continue;
            }
            if let Some(d) = self.field.at(q) {
                let key = d + 1e-6 * k.abs() as f64;
                if best.is_none_or(|(bk, _)| key < bk) {
                    best = Some((key, k));
                }
            }
        }
        match best {
            Some((_, 0)) => DiscreteAction::MoveForward,
            Some((_, k)) if k > 0 => DiscreteAction::TurnLeft,
            Some(_) => DiscreteAction::TurnRight,
            None => DiscreteAction::TurnLeft,
        }
    }

    /// The next twist for a control period `dt`; `None` means STOP.
    pub fn twist(&self, pose: &Pose2, dt: f64) -> Option<Twist> {
        let d = self.distance(pose)?;
        if d < self.stop_distance {
            return None;
        }
        let Some(phi) = self.best_heading(pose) else {
            return Some(Twist {
                v: 0.0,
                omega: self.omega_max,
                dt,
            });
        };
        let e = wrap_angle(phi - pose.theta);
        let omega = (2.0 * e).clamp(-self.omega_max, self.omega_max);
        let v = if e.abs() < 60f64.to_radians() {
            self.v_max * e.cos()
        } else {
            0.0
        };
        Some(Twist { v, omega, dt })
    }
}
