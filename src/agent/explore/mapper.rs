//! The geometric mapper of an exploring agent (paper `002`'s Active Neural SLAM, the
//! geometric variant): each depth frame back-projected through the camera at the estimated
//! pose and inserted into the occupancy octree (OctoMap's ray update), whose projection to the
//! robot's height band is the 2-D occupancy belief the planners use. Built with true poses it is
//! the reference map that the belief is scored against (map IoU).

use crate::Result;
use crate::agent::metric_map::frame_cloud;
use crate::generative::map::{CellState, OccupancyOctree, ProjectedGrid};
use crate::geometry::Pose2;
use crate::world::{CameraConfig, Frame};

/// Settings of the mapper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapperConfig {
    /// Voxel edge (m).
    pub resolution: f64,
    /// Sensor range (m): longer depths give free space up to here and no hit.
    pub max_range: f64,
    /// Height band of the belief (m above the floor).
    pub band: [f64; 2],
    /// Every `stride`-th pixel in both directions is inserted.
    pub stride: usize,
}

impl Default for MapperConfig {
    /// 5 cm voxels (ANS's map cell), ANS's 3.2 m vision range, band 0.05–0.7 m, every
    /// second pixel.
    fn default() -> Self {
        Self {
            resolution: 0.05,
            max_range: 3.2,
            band: [0.05, 0.7],
            stride: 2,
        }
    }
}

/// Depth frames → occupancy octree → 2-D belief.
#[derive(Clone, Debug)]
pub struct GeometricMapper {
    tree: OccupancyOctree,
    cfg: MapperConfig,
    camera: CameraConfig,
}

/// Depths beyond this are sky or holes; everything nearer becomes a ray.
const FAR: f64 = 50.0;

impl GeometricMapper {
    /// An empty map.
    ///
    /// # Errors
    /// An invalid resolution.
    pub fn new(camera: CameraConfig, cfg: MapperConfig) -> Result<Self> {
        Ok(Self {
            tree: OccupancyOctree::with_resolution(cfg.resolution)?,
            cfg,
            camera,
        })
    }

    /// Inserts `frame` seen from `pose`.
    ///
    /// # Errors
    /// A frame of the wrong size, a non-finite pose.
    pub fn insert(&mut self, frame: &Frame, pose: &Pose2) -> Result<()> {
        let cloud = frame_cloud(frame, &self.camera, pose, FAR, self.cfg.stride)?;
        self.tree
            .insert_point_cloud(&cloud.points, cloud.origin, self.cfg.max_range)?;
        Ok(())
    }

    /// The octree.
    pub fn tree(&self) -> &OccupancyOctree {
        &self.tree
    }

    /// The settings.
    pub fn config(&self) -> &MapperConfig {
        &self.cfg
    }

    /// The 2-D belief over the known extent grown by `margin` metres of unknown cells on
    /// every side; `None` before anything in the band is known.
    ///
    /// # Errors
    /// An invalid band.
    pub fn belief(&self, margin: f64) -> Result<Option<ProjectedGrid>> {
        let [lo, hi] = self.cfg.band;
        Ok(self.tree.try_project(lo, hi, |_| None)?.map(|g| {
            let min = [g.origin[0] - margin, g.origin[1] - margin];
            let max = [
                g.origin[0] + g.width as f64 * g.resolution + margin,
                g.origin[1] + g.height as f64 * g.resolution + margin,
            ];
            g.covering(min, max)
        }))
    }
}

/// Agreement of a belief map with a reference map, cell by cell over the union of their
/// extents: intersection over union of the occupied cells and of the free cells.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapIou {
    /// IoU of the occupied cells.
    pub occupied: f64,
    /// IoU of the free cells.
    pub free: f64,
}

/// [`MapIou`] of `belief` against `reference` (both at the same resolution; cells are
/// compared by the belief's state at the reference lattice's cell centres).
pub fn map_iou(belief: &ProjectedGrid, reference: &ProjectedGrid) -> MapIou {
    let r = reference.resolution;
    let min = [
        belief.origin[0].min(reference.origin[0]),
        belief.origin[1].min(reference.origin[1]),
    ];
    let max = [
        (belief.origin[0] + belief.width as f64 * belief.resolution)
            .max(reference.origin[0] + reference.width as f64 * r),
        (belief.origin[1] + belief.height as f64 * belief.resolution)
            .max(reference.origin[1] + reference.height as f64 * r),
    ];
    let lattice = reference.covering(min, max);
    let state = |g: &ProjectedGrid, p: [f64; 2]| {
        g.cell_of(p[0], p[1])
            .map_or(CellState::Unknown, |(c, rr)| g.at(c, rr))
    };
    let (mut inter, mut union) = ([0usize; 2], [0usize; 2]);
    for row in 0..lattice.height {
        for col in 0..lattice.width {
            let p = lattice.center(col, row);
            let (a, b) = (state(belief, p), state(reference, p));
            for (k, s) in [CellState::Occupied, CellState::Free]
                .into_iter()
                .enumerate()
            {
                inter[k] += usize::from(a == s && b == s);
                union[k] += usize::from(a == s || b == s);
            }
        }
    }
    let iou = |k: usize| {
        if union[k] == 0 {
            1.0
        } else {
            inter[k] as f64 / union[k] as f64
        }
    };
    MapIou {
        occupied: iou(0),
        free: iou(1),
    }
}
