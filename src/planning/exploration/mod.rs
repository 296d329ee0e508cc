//! Exploration of unknown space on an occupancy belief (paper `002`, Active Neural SLAM's
//! structure): a global policy picks a long-term goal every few steps; the planner descends
//! the goal's geodesic distance field on the belief (unknown space free) to a short-term goal;
//! a local policy steps towards it.
//!
//! * [`frontier`] — frontier cells and their clusters.
//! * [`PlanningGrid`], [`DistanceField`] — blocked cells (occupied, inflated, bump marks) and
//!   Fast-Marching distance fields with downhill descent to the short-term goal.
//! * [`GlobalPolicy`] — [`RandomGoal`], [`NearestFrontier`] and the active-inference
//!   [`InformationGainGoal`] (`G = −IG + λ d`, on the [`Efe`](crate::planning::Efe) ledger).
//! * [`TurnThenGo`] — ANS's analytic local policy.

mod field;
pub mod frontier;
mod goal;
mod information;
mod local;

pub use field::{DistanceField, PlanningGrid};
pub use frontier::{FrontierCluster, frontier_cells, frontier_clusters, is_frontier};
pub use goal::{
    GlobalPolicy, GoalChoice, GoalContext, NearestFrontier, RandomGoal, ViewModel,
    reachable_frontiers,
};
pub use information::InformationGainGoal;
pub use local::{LocalAction, TurnThenGo};
