//! Global policies of an exploring agent: every few steps, a long-term goal on the belief
//! map (Active Neural SLAM's global policy, Chaplot et al. 2020, §3.2). The classical ones
//! live here — a uniformly random reachable goal and the nearest frontier (Yamauchi 1997) —
//! beside the expected-free-energy goal of [`super::InformationGainGoal`].

use super::field::{DistanceField, PlanningGrid};
use super::frontier::frontier_clusters;
use crate::Result;
use crate::generative::map::{Intrinsics, RigidTransform, ViewInformation, Viewpoint};
use crate::geometry::Pose2;
use crate::planning::Efe;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How the agent's camera sees from a candidate place: what a view's information gain is
/// computed with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewModel {
    /// The camera's intrinsics.
    pub intrinsics: Intrinsics,
    /// Height of the optical centre above the floor (m).
    pub height: f64,
    /// Every `stride`-th pixel in both directions casts a ray.
    pub stride: usize,
    /// Sensor range (m).
    pub max_range: f64,
    /// Prior probability that an unknown voxel blocks a ray (see
    /// [`Viewpoint::unknown_occupancy`]).
    pub unknown_occupancy: f64,
}

impl ViewModel {
    /// The level camera at `p` facing `heading` (rad).
    pub fn at(&self, p: [f64; 2], heading: f64) -> Viewpoint {
        Viewpoint {
            pose: RigidTransform::level_camera(p[0], p[1], heading, self.height),
            intrinsics: self.intrinsics,
            stride: self.stride,
            max_range: self.max_range,
            unknown_occupancy: self.unknown_occupancy,
        }
    }
}

/// What a global policy sees when it chooses.
pub struct GoalContext<'a> {
    /// The belief grid with its blocked cells.
    pub planning: &'a PlanningGrid,
    /// Geodesic distances from the robot over `planning`.
    pub reach: &'a DistanceField,
    /// The robot's pose estimate.
    pub pose: Pose2,
    /// The map whose information a view gains (the occupancy octree).
    pub map: &'a (dyn ViewInformation<View = Viewpoint> + Sync),
    /// The camera model for candidate views.
    pub view: ViewModel,
}

/// A chosen long-term goal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalChoice {
    /// The goal's cell in the planning grid.
    pub cell: usize,
    /// Its centre (m).
    pub point: [f64; 2],
    /// The heading of the best view there, for policies that score views.
    pub heading: Option<f64>,
    /// The expected free energy ledger of the goal, for policies that score by it.
    pub efe: Option<Efe>,
    /// How many candidates were considered.
    pub candidates: usize,
}

/// A global policy: chooses where to go next; `None` when it sees nowhere to go.
pub trait GlobalPolicy {
    /// A short name for tables.
    fn name(&self) -> &'static str;

    /// The next long-term goal.
    ///
    /// # Errors
    /// An invalid view model or map query.
    fn choose(&mut self, ctx: &GoalContext<'_>) -> Result<Option<GoalChoice>>;
}

/// A goal drawn uniformly from the reachable cells at least `min_distance` away (the random
/// baseline of ANS); seeded.
#[derive(Clone, Debug)]
pub struct RandomGoal {
    rng: ChaCha8Rng,
    /// Nearest goal distance (m).
    pub min_distance: f64,
}

impl RandomGoal {
    /// A random global policy drawing from `seed`'s stream, goals ≥ 1 m away.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            min_distance: 1.0,
        }
    }
}

impl GlobalPolicy for RandomGoal {
    fn name(&self) -> &'static str {
        "random"
    }

    fn choose(&mut self, ctx: &GoalContext<'_>) -> Result<Option<GoalChoice>> {
        let cells: Vec<usize> = (0..ctx.reach.values.len())
            .filter(|&i| ctx.reach.values[i].is_some_and(|d| d >= self.min_distance))
            .collect();
        if cells.is_empty() {
            return Ok(None);
        }
        let cell = cells[self.rng.random_range(0..cells.len())];
        Ok(Some(plain_choice(ctx, cell, cells.len())))
    }
}

fn plain_choice(ctx: &GoalContext<'_>, cell: usize, candidates: usize) -> GoalChoice {
    GoalChoice {
        cell,
        point: ctx.reach.center(cell),
        heading: None,
        efe: None,
        candidates,
    }
}

/// The frontier cell nearest by geodesic distance, among clusters of at least `min_cluster`
/// cells and at least `min_distance` away (Yamauchi's frontier-based exploration).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearestFrontier {
    /// Smallest frontier cluster considered (cells).
    pub min_cluster: usize,
    /// Nearest goal distance (m): a frontier under the robot's feet is being seen already.
    pub min_distance: f64,
}

impl Default for NearestFrontier {
    /// Clusters of ≥ 5 cells, goals ≥ 0.5 m away.
    fn default() -> Self {
        Self {
            min_cluster: 5,
            min_distance: 0.5,
        }
    }
}

/// The reachable frontier cells of clusters of ≥ `min_cluster` cells, at least
/// `min_distance` away, with their distances, in index order.
pub fn reachable_frontiers(
    ctx: &GoalContext<'_>,
    min_cluster: usize,
    min_distance: f64,
) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = frontier_clusters(ctx.planning.grid(), min_cluster)
        .iter()
        .flat_map(|c| c.cells.iter().copied())
        .filter_map(|i| ctx.reach.values[i].map(|d| (i, d)))
        .filter(|&(_, d)| d >= min_distance)
        .collect();
    out.sort_unstable_by_key(|&(i, _)| i);
    out
}

impl GlobalPolicy for NearestFrontier {
    fn name(&self) -> &'static str {
        "frontier"
    }

    fn choose(&mut self, ctx: &GoalContext<'_>) -> Result<Option<GoalChoice>> {
        let frontiers = reachable_frontiers(ctx, self.min_cluster, self.min_distance);
        let best = frontiers
            .iter()
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        Ok(best.map(|&(cell, _)| plain_choice(ctx, cell, frontiers.len())))
    }
}
