//! Planning on metric maps (paper `001`, §3.4): 8-connected A* on the octree's projected
//! occupancy grid with the robot's radius inflated, and a pure-pursuit controller that turns
//! the path into twists.

mod astar;
mod pursuit;

pub use astar::{GridPath, GridPlanner, NEIGHBOURS};
pub use pursuit::PurePursuit;
