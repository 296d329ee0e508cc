//! Planar poses `(x, y, θ)` in SE(2), twists and their integration (paper 003, eq. 14).

use super::Vec2;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Wraps an angle to `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut r = a.rem_euclid(TAU);
    if r > PI {
        r -= TAU;
    }
    r
}

/// A twist command: linear velocity `v_l` (m/s, along the heading) and angular
/// velocity `v_a` (rad/s, counter-clockwise), the robot's action in paper 003 §4.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity `v_l` in m/s.
    pub linear: f64,
    /// Angular velocity `v_a` in rad/s.
    pub angular: f64,
}

impl Twist {
    /// A twist from linear and angular velocity.
    pub fn new(linear: f64, angular: f64) -> Self {
        Self { linear, angular }
    }

    /// Checks that both velocities are finite.
    pub fn validate(&self, what: &str) -> Result<()> {
        for (name, v) in [("linear", self.linear), ("angular", self.angular)] {
            if !v.is_finite() {
                return Err(Error::InvalidValue {
                    what: what.into(),
                    index: name.into(),
                    value: v.to_string(),
                    reason: "velocities must be finite".into(),
                });
            }
        }
        Ok(())
    }
}

/// A planar pose `(x, y, θ)`: position in metres and heading in radians.
///
/// Also used for relative transforms: the pose of frame B expressed in frame A.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x position (m).
    pub x: f64,
    /// y position (m).
    pub y: f64,
    /// Heading θ (rad), kept in `(−π, π]` by the operations of this type.
    pub theta: f64,
}

impl Pose2 {
    /// A pose from its components (the heading is wrapped to `(−π, π]`).
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }

    /// A pose whose heading is kept exactly as given (not wrapped), for kinematics that
    /// track the heading themselves (the simulated robot of `world`).
    pub const fn unwrapped(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// The position part.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// Unit heading vector `(cos θ, sin θ)`.
    pub fn forward(&self) -> Vec2 {
        Vec2::new(self.theta.cos(), self.theta.sin())
    }

    /// Integrates a twist over `dt` seconds, paper 003 eq. 14:
    /// `θ_t = θ_{t−1} + v_a Δt`, `x_t = x_{t−1} + v_l Δt cos θ_t`,
    /// `y_t = y_{t−1} + v_l Δt sin θ_t` (the heading is updated first).
    pub fn integrate(&self, twist: &Twist, dt: f64) -> Self {
        let theta = self.theta + twist.angular * dt;
        let d = twist.linear * dt;
        Self::new(self.x + d * theta.cos(), self.y + d * theta.sin(), theta)
    }

    /// The relative motion of one eq. 14 step from the identity pose: the
    /// displacement, in the robot's frame at the start of the step, produced by
    /// `twist` over `dt`.
    pub fn from_twist(twist: &Twist, dt: f64) -> Self {
        Pose2::default().integrate(twist, dt)
    }

    /// Composition `self ⊕ delta`: applies a transform expressed in this pose's frame.
    pub fn compose(&self, delta: &Pose2) -> Self {
        let (s, c) = self.theta.sin_cos();
        Self::new(
            self.x + c * delta.x - s * delta.y,
            self.y + s * delta.x + c * delta.y,
            self.theta + delta.theta,
        )
    }

    /// The transform from `origin` to `self`, expressed in `origin`'s frame,
    /// so that `origin.compose(&self.relative_to(origin)) == self`.
    pub fn relative_to(&self, origin: &Pose2) -> Self {
        let (s, c) = origin.theta.sin_cos();
        let (dx, dy) = (self.x - origin.x, self.y - origin.y);
        Self::new(c * dx + s * dy, -s * dx + c * dy, self.theta - origin.theta)
    }

    /// Euclidean distance of the positions.
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// Length of the translation part, `√(x² + y²)`.
    pub fn norm(&self) -> f64 {
        self.x.hypot(self.y)
    }

    /// True when all components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integration_follows_eq14() {
        let p = Pose2::new(1.0, 2.0, 0.5);
        let q = p.integrate(&Twist::new(2.0, 0.3), 0.5);
        let th = 0.5 + 0.15;
        assert!((q.theta - th).abs() < 1e-15);
        assert!((q.x - (1.0 + th.cos())).abs() < 1e-15);
        assert!((q.y - (2.0 + th.sin())).abs() < 1e-15);
        // integrating from the identity and composing is the same step
        let r = p.compose(&Pose2::from_twist(&Twist::new(2.0, 0.3), 0.5));
        assert!((r.x - q.x).abs() < 1e-14 && (r.y - q.y).abs() < 1e-14);
    }

    #[test]
    fn compose_and_relative_are_inverse() {
        let a = Pose2::new(-3.0, 0.5, 2.9);
        let b = Pose2::new(4.0, -1.0, -2.8);
        let d = b.relative_to(&a);
        let c = a.compose(&d);
        assert!((c.x - b.x).abs() < 1e-12 && (c.y - b.y).abs() < 1e-12);
        assert!(wrap_angle(c.theta - b.theta).abs() < 1e-12);
        assert!((d.norm() - a.distance(&b)).abs() < 1e-12);
    }

    #[test]
    fn wrap_angle_range() {
        for k in -20..20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -PI - 1e-15 && w <= PI);
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-12);
        }
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
    }
}
