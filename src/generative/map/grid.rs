//! The octree projected to a 2-D occupancy grid for a height band: the map a ground robot
//! plans on (paper `001`, §3.4: A* on the projected map).

use super::key::{OcTreeKey, TREE_DEPTH};
use super::tree::Octree;
use super::voxel::VoxelData;
use crate::{Error, Result};

/// State of one grid cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellState {
    /// No voxel of the column's band is known.
    Unknown,
    /// Known voxels, none occupied.
    Free,
    /// At least one occupied voxel in the band.
    Occupied,
}

/// A 2-D grid at the octree's resolution, row-major, `(col, row) = (x, y)` from the lower
/// corner `origin`.
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectedGrid {
    /// Metric position of the lower corner of cell (0, 0) (m).
    pub origin: [f64; 2],
    /// Cell edge (m).
    pub resolution: f64,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// `width · height` cells, `cells[row * width + col]`.
    pub cells: Vec<CellState>,
    /// MAP label of the top-most occupied voxel per cell, when the tree carries labels.
    pub labels: Vec<Option<u8>>,
}

impl ProjectedGrid {
    /// The cell of a metric point, if inside.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let c = ((x - self.origin[0]) / self.resolution).floor();
        let r = ((y - self.origin[1]) / self.resolution).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.width && (r as usize) < self.height)
            .then_some((c as usize, r as usize))
    }

    /// The centre of a cell (m).
    pub fn center(&self, col: usize, row: usize) -> [f64; 2] {
        [
            self.origin[0] + (col as f64 + 0.5) * self.resolution,
            self.origin[1] + (row as f64 + 0.5) * self.resolution,
        ]
    }

    /// The state of a cell.
    pub fn at(&self, col: usize, row: usize) -> CellState {
        self.cells[row * self.width + col]
    }

    /// The grid grown (with unknown cells) to cover the metric rectangle `[min, max]`, cells
    /// staying aligned with the octree's voxels.
    pub fn covering(&self, min: [f64; 2], max: [f64; 2]) -> ProjectedGrid {
        let r = self.resolution;
        let grow_lo = |a: usize| (((self.origin[a] - min[a]) / r).ceil().max(0.0)) as usize;
        let (left, bottom) = (grow_lo(0), grow_lo(1));
        let far = |a: usize, n: usize| {
            let end = self.origin[a] + n as f64 * r;
            (((max[a] - end) / r).ceil().max(0.0)) as usize
        };
        let (right, top) = (far(0, self.width), far(1, self.height));
        let (w, h) = (self.width + left + right, self.height + bottom + top);
        let mut cells = vec![CellState::Unknown; w * h];
        let mut labels = vec![None; w * h];
        for row in 0..self.height {
            for col in 0..self.width {
                let i = (row + bottom) * w + col + left;
                cells[i] = self.cells[row * self.width + col];
                labels[i] = self.labels[row * self.width + col];
            }
        }
        ProjectedGrid {
            origin: [
                self.origin[0] - left as f64 * r,
                self.origin[1] - bottom as f64 * r,
            ],
            resolution: r,
            width: w,
            height: h,
            cells,
            labels,
        }
    }
}

impl<D: VoxelData> Octree<D> {
    /// Projects the voxels whose centres lie in `[z_min, z_max]` (m) onto the x-y plane over
    /// the extent of the known map; `label` reads a voxel's label (`|_| None` for none).
    ///
    /// # Errors
    /// An empty or non-finite band, or an empty map.
    pub fn project(
        &self,
        z_min: f64,
        z_max: f64,
        label: impl Fn(&D) -> Option<u8>,
    ) -> Result<ProjectedGrid> {
        self.try_project(z_min, z_max, label)?
            .ok_or_else(|| Error::Config("the map has no voxel in the height band".into()))
    }

    /// [`Octree::project`], with `None` for a map that has no voxel in the band yet (a robot
    /// that has just started).
    ///
    /// # Errors
    /// An empty or non-finite band, a projection too large to hold.
    pub fn try_project(
        &self,
        z_min: f64,
        z_max: f64,
        label: impl Fn(&D) -> Option<u8>,
    ) -> Result<Option<ProjectedGrid>> {
        if !(z_min.is_finite() && z_max.is_finite() && z_min <= z_max) {
            return Err(Error::Config(format!(
                "height band [{z_min}, {z_max}] is empty or not finite"
            )));
        }
        let leaves = self.leaves_in_box([-f64::MAX, -f64::MAX, z_min], [f64::MAX, f64::MAX, z_max]);
        let c = self.coder();
        let in_band = |k: u16| {
            let z = c.key_to_coord(k);
            z >= z_min && z <= z_max
        };
        let (mut lo, mut hi) = ([u16::MAX; 2], [0u16; 2]);
        for l in &leaves {
            let span = (1u32 << (TREE_DEPTH - l.depth)) - 1;
            for a in 0..2 {
                lo[a] = lo[a].min(l.key.0[a]);
                hi[a] = hi[a].max((l.key.0[a] as u32 + span) as u16);
            }
        }
        if leaves.is_empty() {
            return Ok(None);
        }
        let (width, height) = ((hi[0] - lo[0]) as usize + 1, (hi[1] - lo[1]) as usize + 1);
        if width * height > 1 << 26 {
            return Err(Error::Config(format!(
                "projected grid of {width} x {height} cells is too large (coarse free leaves span the band)"
            )));
        }
        let mut cells = vec![CellState::Unknown; width * height];
        let mut labels = vec![None; width * height];
        let mut top = vec![i32::MIN; width * height];
        for l in &leaves {
            let span = 1u32 << (TREE_DEPTH - l.depth);
            let d = self.data(l.id);
            let occupied = self.params().is_occupied(d.log_odds());
            // The highest finest voxel of this leaf inside the band.
            let zs = (0..span)
                .map(|i| l.key.0[2] as u32 + i)
                .filter(|&z| in_band(z as u16));
            let Some(z_top) = zs.max() else { continue };
            for dy in 0..span {
                for dx in 0..span {
                    let k = OcTreeKey([l.key.0[0] + dx as u16, l.key.0[1] + dy as u16, 0]);
                    let i = (k.0[1] - lo[1]) as usize * width + (k.0[0] - lo[0]) as usize;
                    if occupied {
                        cells[i] = CellState::Occupied;
                        if z_top as i32 > top[i] {
                            top[i] = z_top as i32;
                            labels[i] = label(d);
                        }
                    } else if cells[i] == CellState::Unknown {
                        cells[i] = CellState::Free;
                    }
                }
            }
        }
        let origin = [0, 1].map(|a| c.key_to_coord(lo[a]) - c.resolution() / 2.0);
        Ok(Some(ProjectedGrid {
            origin,
            resolution: c.resolution(),
            width,
            height,
            cells,
            labels,
        }))
    }
}
