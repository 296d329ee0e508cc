//! Datasets in the TUM RGB-D layout (Sturm et al., IROS 2012), readable from any TUM
//! sequence on disk (the simulated worlds write them with `world::tum_writer::TumWriter`).
//!
//! ```text
//! DIR/rgb/<t>.png        8-bit RGB
//! DIR/depth/<t>.png      16-bit grey, 5000 units = 1 m, 0 = no measurement
//! DIR/rgb.txt            "t rgb/<t>.png" per line, '#' comments
//! DIR/depth.txt          "t depth/<t>.png"
//! DIR/groundtruth.txt    "t tx ty tz qx qy qz qw" (true camera pose in the world)
//! ---- written by actinf in addition (optional when reading) ----
//! DIR/semantic/<t>.png   8-bit semantic labels (SemanticClass values)
//! DIR/semantic.txt       "t semantic/<t>.png"
//! DIR/odometry.txt       "t tx ty tz qx qy qz qw" (integrated noisy wheel odometry)
//! DIR/actions.txt        "t action v omega dt" (action: stop, move_forward,
//!                        turn_left, turn_right or twist; the nominal twist)
//! ```
//!
//! Poses use the body convention (x forward, y left, z up; yaw-only quaternion
//! `(0, 0, sin θ/2, cos θ/2)`, height = camera height). Timestamps of different
//! streams are associated as TUM's `associate.py` does: all pairs closer than
//! `max_difference` (0.02 s by default), greedily from the closest pair.

mod associate;
mod list;
mod reader;

pub use associate::associate;
pub use list::{
    FileList, Trajectory, parse_file_list, parse_trajectory, quat_from_yaw, yaw_from_quat,
};
pub use reader::{TumFrame, TumSequence};

/// TUM depth scale: 16-bit units per metre.
pub const DEPTH_SCALE: f64 = 5000.0;
