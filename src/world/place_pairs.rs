//! View-pair sampling for training and testing a place-recognition embedding (paper 000
//! §III-D): two poses in one scene, labelled *same place* by the paper's geometric rule
//! (headings less than 45° apart and positions less than 1.5 m apart).
//!
//! Uniform pose pairs would almost never be same-place, so the sampler mixes three kinds,
//! each labelled by the rule alone (the kind only decides where the second pose is drawn):
//!
//! * *near*: the second pose within the rule's disk and heading window (nearly all `+1`);
//! * *hard*: within twice the rule's distance, any heading (mostly `−1`, turned or moved
//!   just past the limits: the cases that decide the map's `s_th` test);
//! * *random*: anywhere in the scene (almost all `−1`).
//!
//! The rule is purely geometric, as in the paper: two poses either side of a thin wall can be
//! labelled `+1`.

use super::episode::sample_free_pose;
use super::occupancy::OccupancyGrid;
use super::scene::Scene;
use crate::geometry::{Pose2, wrap_angle};
use crate::{Error, Result};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The geometric same-place rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SamePlaceRule {
    /// Positions closer than this (m) — paper: 1.5.
    pub max_distance: f64,
    /// Headings closer than this (rad) — paper: 45°.
    pub max_heading: f64,
}

impl Default for SamePlaceRule {
    /// Paper 000: 1.5 m, 45°.
    fn default() -> Self {
        Self {
            max_distance: 1.5,
            max_heading: 45f64.to_radians(),
        }
    }
}

impl SamePlaceRule {
    /// True when `a` and `b` show the same place under the rule.
    pub fn same_place(&self, a: &Pose2, b: &Pose2) -> bool {
        (a.x - b.x).hypot(a.y - b.y) < self.max_distance
            && wrap_angle(a.theta - b.theta).abs() < self.max_heading
    }
}

/// How pairs are drawn (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PairSampling {
    /// The labelling rule.
    pub rule: SamePlaceRule,
    /// Fraction of *near* pairs.
    pub near_fraction: f64,
    /// Fraction of *hard* pairs (the rest are *random*).
    pub hard_fraction: f64,
    /// Robot radius for the collision check of both poses (m).
    pub robot_radius: f64,
}

impl Default for PairSampling {
    /// The paper's rule; half near, a quarter hard, a quarter random; radius 0.18 m.
    fn default() -> Self {
        Self {
            rule: SamePlaceRule::default(),
            near_fraction: 0.5,
            hard_fraction: 0.25,
            robot_radius: 0.18,
        }
    }
}

/// Two poses and their label.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PosePair {
    /// First pose.
    pub a: Pose2,
    /// Second pose.
    pub b: Pose2,
    /// Same place under the rule.
    pub same: bool,
}

/// A free pose within `radius` of `a`'s position and `dtheta` of its heading, or `None`
/// after 50 draws.
fn near_pose<R: Rng + ?Sized>(
    scene: &Scene,
    grid: &OccupancyGrid,
    robot_radius: f64,
    a: &Pose2,
    radius: f64,
    dtheta: f64,
    rng: &mut R,
) -> Option<Pose2> {
    for _ in 0..50 {
        let r = radius * rng.random::<f64>().sqrt();
        let phi = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let th = a.theta + rng.random_range(-dtheta..dtheta);
        let p = Pose2::new(a.x + r * phi.cos(), a.y + r * phi.sin(), th);
        if grid.is_free(crate::geometry::Vec2::new(p.x, p.y))
            && scene.check_pose(&p, robot_radius).is_ok()
        {
            return Some(p);
        }
    }
    None
}

/// `n` labelled pose pairs in `scene` over the robot's inflated `grid`.
///
/// # Errors
/// [`Error::Config`] for fractions outside `[0, 1]` or summing above 1, a non-positive rule;
/// errors of [`sample_free_pose`] for a scene without free space.
pub fn sample_pose_pairs<R: Rng + ?Sized>(
    scene: &Scene,
    grid: &OccupancyGrid,
    cfg: &PairSampling,
    n: usize,
    rng: &mut R,
) -> Result<Vec<PosePair>> {
    let (fn_, fh) = (cfg.near_fraction, cfg.hard_fraction);
    if !(0.0..=1.0).contains(&fn_) || !(0.0..=1.0).contains(&fh) || fn_ + fh > 1.0 {
        return Err(Error::Config(format!(
            "pair fractions near {fn_} + hard {fh} must lie in [0, 1]"
        )));
    }
    let rule = cfg.rule;
    if !(rule.max_distance > 0.0 && rule.max_heading > 0.0) {
        return Err(Error::Config(format!(
            "same-place rule {rule:?} must be positive"
        )));
    }
    let mut out = Vec::with_capacity(n);
    let rr = cfg.robot_radius;
    while out.len() < n {
        let a = sample_free_pose(scene, grid, rr, rng)?;
        let u: f64 = rng.random();
        let b = if u < fn_ {
            near_pose(
                scene,
                grid,
                rr,
                &a,
                rule.max_distance,
                rule.max_heading,
                rng,
            )
        } else if u < fn_ + fh {
            let pi = std::f64::consts::PI;
            near_pose(scene, grid, rr, &a, 2.0 * rule.max_distance, pi, rng)
        } else {
            Some(sample_free_pose(scene, grid, rr, rng)?)
        };
        if let Some(b) = b {
            out.push(PosePair {
                a,
                b,
                same: rule.same_place(&a, &b),
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::scenes::{Split, apartment};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn labels_follow_the_rule_and_both_classes_appear() {
        let rule = SamePlaceRule::default();
        let p = Pose2::new(0.0, 0.0, 0.0);
        assert!(rule.same_place(&p, &Pose2::new(1.0, 1.0, 0.7)));
        assert!(!rule.same_place(&p, &Pose2::new(1.2, 1.0, 0.0)));
        assert!(!rule.same_place(&p, &Pose2::new(0.0, 0.0, 0.8)));
        assert!(rule.same_place(&Pose2::new(0.0, 0.0, 3.1), &Pose2::new(0.0, 0.0, -3.1)));

        let scene = apartment(Split::Train, 3).unwrap();
        let grid = OccupancyGrid::from_scene(&scene, 0.05, 0.18).unwrap();
        let cfg = PairSampling::default();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let pairs = sample_pose_pairs(&scene, &grid, &cfg, 400, &mut rng).unwrap();
        assert_eq!(pairs.len(), 400);
        let pos = pairs.iter().filter(|p| p.same).count();
        assert!((120..=280).contains(&pos), "{pos} positives of 400");
        for q in &pairs {
            assert_eq!(q.same, rule.same_place(&q.a, &q.b));
            assert!(scene.check_pose(&q.a, 0.18).is_ok() && scene.check_pose(&q.b, 0.18).is_ok());
        }
        let again = sample_pose_pairs(&scene, &grid, &cfg, 400, &mut ChaCha8Rng::seed_from_u64(5));
        assert_eq!(again.unwrap(), pairs);
        let bad = PairSampling {
            near_fraction: 0.8,
            hard_fraction: 0.3,
            ..cfg
        };
        assert!(sample_pose_pairs(&scene, &grid, &bad, 1, &mut rng).is_err());
    }
}
