//! The analytic local policy of Active Neural SLAM (Chaplot et al. 2020, §3.4): turn towards
//! the short-term goal until it lies within a threshold of the heading, then step forward.

use crate::geometry::{Pose2, wrap_angle};

/// A discrete motion of the local policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LocalAction {
    /// Step forward.
    Forward,
    /// Turn counter-clockwise.
    TurnLeft,
    /// Turn clockwise.
    TurnRight,
}

/// Turn-then-go towards a target point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TurnThenGo {
    /// Largest bearing error (rad) at which the robot steps forward (ANS: 15°).
    pub turn_threshold: f64,
}

impl Default for TurnThenGo {
    /// ANS's 15°.
    fn default() -> Self {
        Self {
            turn_threshold: 15f64.to_radians(),
        }
    }
}

impl TurnThenGo {
    /// The action at `pose` towards `target`: forward when the bearing error is within the
    /// threshold (or the target is under the robot), else a turn towards it.
    pub fn action(&self, pose: &Pose2, target: [f64; 2]) -> LocalAction {
        let (dx, dy) = (target[0] - pose.x, target[1] - pose.y);
        if dx.hypot(dy) < 1e-9 {
            return LocalAction::Forward;
        }
        let e = wrap_angle(dy.atan2(dx) - pose.theta);
        if e > self.turn_threshold {
            LocalAction::TurnLeft
        } else if e < -self.turn_threshold {
            LocalAction::TurnRight
        } else {
            LocalAction::Forward
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_towards_the_target_then_goes() {
        let p = Pose2::new(0.0, 0.0, 0.0);
        let tg = TurnThenGo::default();
        assert_eq!(tg.action(&p, [1.0, 0.1]), LocalAction::Forward);
        assert_eq!(tg.action(&p, [1.0, 1.0]), LocalAction::TurnLeft);
        assert_eq!(tg.action(&p, [0.0, -1.0]), LocalAction::TurnRight);
        // Across ±π: heading 3.0 rad, target at bearing −3.0 rad is 0.28 rad to the left.
        let back = Pose2::new(0.0, 0.0, 3.0);
        let t = [(-3.0f64).cos(), (-3.0f64).sin()];
        assert_eq!(tg.action(&back, t), LocalAction::TurnLeft);
    }
}
