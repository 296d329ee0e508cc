//! Metric 3-D maps: an occupancy octree with OctoMap's semantics and file formats, semantic
//! label fusion, back-projection of depth images, and the map's information measures
//! (paper `001`, §3.2; Hornung et al., "OctoMap", Auton. Robots 2013).
//!
//! The octree is a generative model of occupancy: independent Bernoulli voxels whose log-odds
//! are updated by an inverse sensor model along each ray. Trees built here equal OctoMap's
//! (1.9.7) leaf for leaf for the same scans, and read and write its `.bt` and `.ot` files
//! (`tests/octomap_conformance.rs`, fixtures from `scripts/octomap/`).

pub mod backproject;
pub mod batch;
pub mod bt;
pub mod grid;
pub mod header;
pub mod information;
pub mod insert;
pub mod key;
mod key_marks;
pub mod leaves;
pub mod ot;
pub mod params;
pub mod query;
pub mod ray;
pub mod scan_file;
pub mod semantic;
pub mod semantic_ot;
pub mod tree;
pub mod voxel;

pub use backproject::{DepthKind, Intrinsics, PointCloud, RigidTransform, back_project};
pub use grid::{CellState, ProjectedGrid};
pub use information::{ViewInformation, Viewpoint, voxel_entropy};
pub use insert::{ScanUpdate, compute_update};
pub use key::{KeyCoder, OcTreeKey, TREE_DEPTH};
pub use leaves::Leaf;
pub use params::{OccupancyParams, logodds, probability};
pub use query::RayHit;
pub use scan_file::ScanFile;
pub use semantic::{LABEL_SLOTS, SemanticOctree, SemanticVoxel};
pub use semantic_ot::LabelPalette;
pub use tree::{NodeId, Octree};
pub use voxel::{Occupancy, VoxelData};

/// An occupancy-only octree (OctoMap's `OcTree`).
pub type OccupancyOctree = Octree<Occupancy>;

impl OccupancyOctree {
    /// An empty tree at `resolution` metres with OctoMap's default sensor model.
    ///
    /// # Errors
    /// A resolution that is not finite and positive.
    pub fn with_resolution(resolution: f64) -> crate::Result<Self> {
        Ok(Octree::new(
            KeyCoder::new(resolution)?,
            OccupancyParams::default(),
        ))
    }
}
