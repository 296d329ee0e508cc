//! Paper `002` in the worlds: exploring unknown apartments with Active Neural SLAM's modular
//! structure — a mapper, a global policy choosing long-term goals, a Fast-Marching planner and
//! a local policy — with the global policy exchangeable between a random goal, the nearest
//! frontier, and the active-inference goal of least expected free energy (information gain
//! minus path cost). The generic parts (frontiers, planning grid, global and local policies)
//! are [`crate::planning::exploration`]; this module connects them to frames, odometry and
//! the world's coverage metric.
//!
//! * [`GeometricMapper`] — depth → occupancy octree → 2-D belief; [`map_iou`].
//! * [`Explorer`] — the agent: dead reckoning, mapping, goals, short-term goals, actions.
//! * [`explore_episode`] — one episode with coverage curve, map IoU and timing.
//! * [`run_explore_suite`], [`summarise`], [`paired_difference`] — the benchmark table.

mod episode;
mod explorer;
mod mapper;
mod suite;

pub use episode::{ExplorationOutcome, ExploreSettings, explore_episode};
pub use explorer::{Explorer, ExplorerConfig, GoalRecord, OdometryKind};
pub use mapper::{GeometricMapper, MapIou, MapperConfig, map_iou};
pub use suite::{
    ExploreMethod, ExploreRow, ExploreSummary, METHOD_NAMES, episode_seed, large_scenes,
    paired_difference, run_explore_suite, summarise,
};
