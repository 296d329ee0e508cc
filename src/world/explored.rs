//! The explored-area map used for exploration coverage: free cells that have been
//! inside the camera's view frustum, within a vision range, before the first
//! obstacle (as the ANS ground-truth coverage is computed from depth).

use super::camera::{CameraConfig, Frame};
use super::material::SemanticClass;
use super::occupancy::OccupancyGrid;
use crate::geometry::{Pose2, Vec2};

/// Accumulates which cells of a grid have been seen.
#[derive(Clone, Debug)]
pub struct ExploredMap {
    /// Cells seen so far (same layout as the grid).
    pub seen: Vec<bool>,
    grid: OccupancyGrid,
    /// Vision range (m), 3.2 m by default as in ANS.
    pub range: f64,
}

impl ExploredMap {
    /// An empty map over `grid` (use a non-inflated grid) with vision range `range`.
    pub fn new(grid: &OccupancyGrid, range: f64) -> Self {
        Self {
            seen: vec![false; grid.occupied.len()],
            grid: grid.clone(),
            range,
        }
    }

    /// The grid.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// Marks the floor seen in `frame` taken at `pose`: along each column's ray up to
    /// the nearest non-floor surface (or the vision range).
    pub fn observe(&mut self, pose: &Pose2, cam: &CameraConfig, frame: &Frame) {
        let f = cam.focal_px();
        let fwd = pose.forward();
        let right = Vec2::new(fwd.y, -fwd.x);
        let (w, h) = (frame.width, frame.height);
        let floor = SemanticClass::Floor.label();
        let ceil = SemanticClass::Ceiling.label();
        let void = SemanticClass::Void.label();
        for c in 0..w {
            let mut t_max = self.range;
            for r in 0..h {
                let l = frame.semantic[r * w + c];
                if l != floor && l != ceil && l != void {
                    t_max = t_max.min(frame.depth[r * w + c] as f64);
                }
            }
            let x = (c as f64 + 0.5 - w as f64 / 2.0) / f;
            let d = fwd + right.scale(x);
            let step = self.grid.resolution / 2.0 / d.norm();
            let n = (t_max / step).ceil() as usize;
            for k in 0..=n {
                let t = (k as f64 * step).min(t_max);
                if let Some((r, cc)) = self.grid.cell_of(pose.position() + d.scale(t)) {
                    self.seen[r * self.grid.cols + cc] = true;
                }
            }
        }
    }
}
