//! Navigation episodes: image-goal episodes with Easy / Medium / Hard geodesic
//! start–goal ranges, and exploration episodes.
//!
//! Episode generation draws a start on the robot's free space (inflated grid), marches
//! the geodesic field from it, and draws the goal uniformly among the cells whose
//! geodesic distance lies in the requested range; the goal image is rendered at the
//! goal pose by the environment.

use super::fmm::FmmOrder;
use super::geodesic::GeodesicField;
use super::occupancy::OccupancyGrid;
use super::scene::Scene;
use crate::geometry::Pose2;
use crate::{Error, Result};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Difficulty levels of image-goal navigation (geodesic start–goal distance, m).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Difficulty {
    /// 1.5–3 m.
    Easy,
    /// 3–5 m.
    Medium,
    /// 5–10 m.
    Hard,
}

impl Difficulty {
    /// The geodesic range `[lo, hi)` (m).
    pub fn range(self) -> (f64, f64) {
        match self {
            Difficulty::Easy => (1.5, 3.0),
            Difficulty::Medium => (3.0, 5.0),
            Difficulty::Hard => (5.0, 10.0),
        }
    }
}

/// What kind of episode and its limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TaskConfig {
    /// Image-goal navigation.
    ImageGoal {
        /// Geodesic start–goal range `[lo, hi)` (m).
        range: (f64, f64),
        /// Success radius (m), 1.0 by default.
        success_distance: f64,
        /// Step limit, 500 by default.
        max_steps: usize,
    },
    /// Exploration: no goal, no STOP.
    Exploration {
        /// Step limit, 1000 by default.
        max_steps: usize,
    },
}

impl TaskConfig {
    /// Image-goal with the ranges of `d`, 1.0 m success radius, 500 steps.
    pub fn image_goal(d: Difficulty) -> Self {
        TaskConfig::ImageGoal {
            range: d.range(),
            success_distance: 1.0,
            max_steps: 500,
        }
    }
    /// Exploration with 1000 steps.
    pub fn exploration() -> Self {
        TaskConfig::Exploration { max_steps: 1000 }
    }
    /// The step limit.
    pub fn max_steps(&self) -> usize {
        match *self {
            TaskConfig::ImageGoal { max_steps, .. } | TaskConfig::Exploration { max_steps } => {
                max_steps
            }
        }
    }
}

/// One episode: start, optional goal, and the geodesic start–goal distance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Start pose.
    pub start: Pose2,
    /// Goal pose (image-goal only; the goal image is rendered here).
    pub goal: Option<Pose2>,
    /// Geodesic start–goal distance (m), 0 without a goal.
    pub geodesic: f64,
}

/// Checks a user-given episode: poses valid in the scene, goal reachable from start.
pub fn check_episode(
    scene: &Scene,
    grid: &OccupancyGrid,
    radius: f64,
    start: Pose2,
    goal: Option<Pose2>,
) -> Result<Episode> {
    scene.check_pose(&start, radius)?;
    let Some(g) = goal else {
        return Ok(Episode {
            start,
            goal: None,
            geodesic: 0.0,
        });
    };
    scene.check_pose(&g, radius)?;
    let field = GeodesicField::new(grid, g.position(), FmmOrder::Second)?;
    let d = field
        .at(start.position())
        .ok_or_else(|| Error::InvalidValue {
            what: format!("episode in scene '{}'", scene.name),
            index: "goal".into(),
            value: format!("start ({}, {}) goal ({}, {})", start.x, start.y, g.x, g.y),
            reason: "goal is unreachable from the start".into(),
        })?;
    Ok(Episode {
        start,
        goal: Some(g),
        geodesic: d,
    })
}

fn random_free_pose<R: Rng + ?Sized>(
    scene: &Scene,
    grid: &OccupancyGrid,
    radius: f64,
    rng: &mut R,
) -> Result<Pose2> {
    for _ in 0..10_000 {
        let r = rng.random_range(0..grid.rows);
        let c = rng.random_range(0..grid.cols);
        if grid.occupied[r * grid.cols + c] {
            continue;
        }
        let p = grid.center(r, c);
        let pose = Pose2::unwrapped(
            p.x,
            p.y,
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        );
        if scene.check_pose(&pose, radius).is_ok() {
            return Ok(pose);
        }
    }
    Err(Error::Config(format!(
        "scene '{}' has no free space for the robot",
        scene.name
    )))
}

/// Samples an episode for `task` in `scene` over the robot's inflated `grid`.
///
/// Errors if no start–goal pair in the range exists after 50 starts.
pub fn sample_episode<R: Rng + ?Sized>(
    scene: &Scene,
    grid: &OccupancyGrid,
    radius: f64,
    task: &TaskConfig,
    rng: &mut R,
) -> Result<Episode> {
    match *task {
        TaskConfig::Exploration { .. } => Ok(Episode {
            start: random_free_pose(scene, grid, radius, rng)?,
            goal: None,
            geodesic: 0.0,
        }),
        TaskConfig::ImageGoal {
            range: (lo, hi), ..
        } => {
            if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi) {
                return Err(Error::InvalidValue {
                    what: "image-goal range".into(),
                    index: "(lo, hi)".into(),
                    value: format!("({lo}, {hi})"),
                    reason: "need 0 <= lo < hi".into(),
                });
            }
            for _ in 0..50 {
                let start = random_free_pose(scene, grid, radius, rng)?;
                if let Some(ep) = try_goal_from(scene, grid, radius, start, (lo, hi), rng)? {
                    return Ok(ep);
                }
            }
            Err(Error::Config(format!(
                "no start-goal pair with geodesic distance in [{lo}, {hi}) m found in scene '{}'",
                scene.name
            )))
        }
    }
}

/// Draws a goal whose geodesic distance from `start` lies in `range`; `Ok(None)` if
/// there is none (or the draw landed on a pose in collision).
fn try_goal_from<R: Rng + ?Sized>(
    scene: &Scene,
    grid: &OccupancyGrid,
    radius: f64,
    start: Pose2,
    (lo, hi): (f64, f64),
    rng: &mut R,
) -> Result<Option<Episode>> {
    let field = GeodesicField::new(grid, start.position(), FmmOrder::Second)?;
    let cands: Vec<usize> = (0..grid.occupied.len())
        .filter(|&i| {
            field
                .cell(i / grid.cols, i % grid.cols)
                .is_some_and(|d| d >= lo && d < hi)
        })
        .collect();
    if cands.is_empty() {
        return Ok(None);
    }
    let i = cands[rng.random_range(0..cands.len())];
    let p = grid.center(i / grid.cols, i % grid.cols);
    let goal = Pose2::unwrapped(
        p.x,
        p.y,
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    );
    if scene.check_pose(&goal, radius).is_err() {
        return Ok(None);
    }
    // Geodesic measured from the goal, as the metrics will.
    let ep = check_episode(scene, grid, radius, start, Some(goal))?;
    Ok((ep.geodesic >= lo && ep.geodesic < hi).then_some(ep))
}

/// Samples a goal for an episode starting at `start` (e.g. to chain episodes in one
/// continuous recording); errors if none is found in 20 draws.
pub fn sample_goal_from<R: Rng + ?Sized>(
    scene: &Scene,
    grid: &OccupancyGrid,
    radius: f64,
    start: Pose2,
    range: (f64, f64),
    rng: &mut R,
) -> Result<Episode> {
    for _ in 0..20 {
        if let Some(ep) = try_goal_from(scene, grid, radius, start, range, rng)? {
            return Ok(ep);
        }
    }
    Err(Error::Config(format!(
        "no goal with geodesic distance in [{}, {}) m reachable from ({:.2}, {:.2}) in scene '{}'",
        range.0, range.1, start.x, start.y, scene.name
    )))
}

/// A uniformly drawn collision-free pose on the grid's free cells.
pub fn sample_free_pose<R: Rng + ?Sized>(
    scene: &Scene,
    grid: &OccupancyGrid,
    radius: f64,
    rng: &mut R,
) -> Result<Pose2> {
    random_free_pose(scene, grid, radius, rng)
}
