//! Pure pursuit (Coulter 1992): steer towards the path point one look-ahead distance ahead.

use crate::geometry::{Pose2, Twist, wrap_angle};

/// A pure-pursuit path follower for a differential-drive robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PurePursuit {
    /// Look-ahead distance (m).
    pub lookahead: f64,
    /// Cruise speed (m/s).
    pub max_speed: f64,
    /// Largest turn rate (rad/s).
    pub max_turn_rate: f64,
    /// Distance to the last point that counts as arrived (m).
    pub goal_tolerance: f64,
}

impl Default for PurePursuit {
    /// 0.3 m look-ahead, 0.25 m/s, 1 rad/s, 0.1 m tolerance.
    fn default() -> Self {
        Self {
            lookahead: 0.3,
            max_speed: 0.25,
            max_turn_rate: 1.0,
            goal_tolerance: 0.1,
        }
    }
}

impl PurePursuit {
    /// The twist towards the look-ahead point of `path` from `pose`, `None` once within the
    /// tolerance of the path's end. Curvature `κ = 2 sin α / L` (α the bearing of the target);
    /// the robot turns in place first when the target is behind it.
    pub fn command(&self, pose: &Pose2, path: &[[f64; 2]]) -> Option<Twist> {
        let last = *path.last()?;
        let dist = |p: [f64; 2]| ((p[0] - pose.x).powi(2) + (p[1] - pose.y).powi(2)).sqrt();
        if dist(last) <= self.goal_tolerance {
            return None;
        }
        // The nearest path point, then the first point at least one look-ahead beyond it.
        let nearest = (0..path.len())
            .min_by(|&a, &b| dist(path[a]).total_cmp(&dist(path[b])))
            .unwrap_or(0);
        let target = path[nearest..]
            .iter()
            .copied()
            .find(|&p| dist(p) >= self.lookahead)
            .unwrap_or(last);
        let bearing = wrap_angle((target[1] - pose.y).atan2(target[0] - pose.x) - pose.theta);
        if bearing.abs() > std::f64::consts::FRAC_PI_2 {
            return Some(Twist::new(0.0, self.max_turn_rate * bearing.signum()));
        }
        let l = dist(target).max(1e-6);
        let v = self.max_speed * bearing.cos();
        let omega = (v * 2.0 * bearing.sin() / l).clamp(-self.max_turn_rate, self.max_turn_rate);
        Some(Twist::new(v, omega))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_an_l_shaped_path_to_its_end() {
        let path: Vec<[f64; 2]> = (0..=20)
            .map(|i| [i as f64 * 0.1, 0.0])
            .chain((1..=20).map(|i| [2.0, i as f64 * 0.1]))
            .collect();
        let pp = PurePursuit::default();
        let mut pose = Pose2::new(0.0, 0.0, 0.0);
        let mut steps = 0;
        let mut worst: f64 = 0.0;
        while let Some(t) = pp.command(&pose, &path) {
            pose = pose.integrate(&t, 0.1);
            let off = path
                .iter()
                .map(|p| ((p[0] - pose.x).powi(2) + (p[1] - pose.y).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(off);
            steps += 1;
            assert!(steps < 1000, "did not arrive: {pose:?}");
        }
        assert!(((pose.x - 2.0).powi(2) + (pose.y - 2.0).powi(2)).sqrt() <= 0.1);
        assert!(worst < 0.2, "strayed {worst} m from the path");
    }
}
