//! Per-voxel semantic label fusion on the occupancy octree (paper `001`, §3.2: segmentation
//! fused into the back-projected cloud, then into the OctoMap).
//!
//! Each voxel keeps a histogram of the labels its endpoints carried. Under a symmetric
//! confusion model (a label is right with probability `p`, otherwise any of the other `K − 1`
//! classes) the label posterior after counts `n_l` is `p(l | z) ∝ ρ^{n_l}` with
//! `ρ = p (K − 1) / (1 − p)`, so the histogram is the sufficient statistic of this Bayesian
//! fusion and its mode is the MAP label. Counts saturate at 255 by halving all of them, which
//! keeps the mode and the ratios. Pruning merges siblings only when occupancy and histogram
//! are equal, as OctoMap's `ColorOcTree` merges only equal colours.

use super::backproject::PointCloud;
use super::insert::{compute_update, in_range};
use super::key::OcTreeKey;
use super::tree::Octree;
use super::voxel::{VoxelData, max_child};
use crate::{Error, Result};

/// Number of label slots per voxel.
pub const LABEL_SLOTS: usize = 16;

/// Occupancy and a label histogram.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SemanticVoxel {
    /// Occupancy (log-odds).
    pub log_odds: f32,
    /// Label counts.
    pub votes: [u8; LABEL_SLOTS],
}

impl SemanticVoxel {
    /// Adds one observation of `label` (`< LABEL_SLOTS`).
    pub fn vote(&mut self, label: u8) {
        let i = label as usize;
        if self.votes[i] == u8::MAX {
            for v in &mut self.votes {
                *v /= 2;
            }
        }
        self.votes[i] += 1;
    }

    /// The MAP label (lowest on ties), `None` without votes.
    pub fn label(&self) -> Option<u8> {
        let (i, n) = self
            .votes
            .iter()
            .enumerate()
            .fold((0, 0), |b, (i, &n)| if n > b.1 { (i, n) } else { b });
        (n > 0).then_some(i as u8)
    }

    /// `p(l | z)` under the symmetric confusion model of accuracy `accuracy` over `classes`
    /// labels (module docs).
    pub fn posterior(&self, accuracy: f64, classes: usize) -> Vec<f64> {
        let k = classes.clamp(2, LABEL_SLOTS);
        let ln_rho = (accuracy * (k as f64 - 1.0) / (1.0 - accuracy)).ln();
        let logs: Vec<f64> = (0..k).map(|l| self.votes[l] as f64 * ln_rho).collect();
        let m = logs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = logs.iter().map(|v| (v - m).exp()).collect();
        let s: f64 = e.iter().sum();
        e.into_iter().map(|v| v / s).collect()
    }
}

impl VoxelData for SemanticVoxel {
    #[inline]
    fn log_odds(&self) -> f32 {
        self.log_odds
    }
    #[inline]
    fn set_log_odds(&mut self, log_odds: f32) {
        self.log_odds = log_odds;
    }
    fn summarise(children: [Option<&Self>; 8]) -> Self {
        max_child(children).copied().unwrap_or_default()
    }
}

/// An octree of occupancy and fused labels.
pub type SemanticOctree = Octree<SemanticVoxel>;

impl SemanticOctree {
    /// Integrates a labelled scan: occupancy exactly as [`Octree::insert_point_cloud`], then
    /// one vote per in-range point for its label in its endpoint voxel.
    ///
    /// # Errors
    /// A cloud without labels or with labels `≥ LABEL_SLOTS`, NaN points; nothing changes.
    pub fn insert_labelled_cloud(&mut self, cloud: &PointCloud, max_range: f64) -> Result<()> {
        if cloud.labels.is_none() {
            return Err(Error::Config(
                "a labelled insertion needs a cloud with one label per point".into(),
            ));
        }
        self.insert_cloud(cloud, max_range)
    }

    /// Integrates a scan with or without labels (without, only occupancy changes).
    ///
    /// # Errors
    /// Labels of the wrong count or `≥ LABEL_SLOTS`, NaN points; nothing changes.
    pub fn insert_cloud(&mut self, cloud: &PointCloud, max_range: f64) -> Result<()> {
        let Some(labels) = cloud.labels.as_deref() else {
            return self
                .insert_point_cloud(&cloud.points, cloud.origin, max_range)
                .map(|_| ());
        };
        if labels.len() != cloud.points.len() {
            return Err(Error::Shape {
                what: "point labels".into(),
                expected: format!("{}", cloud.points.len()),
                found: format!("{}", labels.len()),
            });
        }
        if let Some(i) = labels.iter().position(|&l| l as usize >= LABEL_SLOTS) {
            return Err(Error::OutOfRange {
                what: format!("label of point {i}"),
                index: labels[i] as usize,
                bound: LABEL_SLOTS,
            });
        }
        let update = compute_update(self.coder(), &cloud.points, cloud.origin, max_range)?;
        self.apply_update(&update);
        // The votes grouped by voxel (in point order within a voxel, which the saturation
        // depends on), so that each labelled voxel is descended to once.
        let mut votes: Vec<(u64, u8)> = cloud
            .points
            .iter()
            .zip(labels)
            .filter(|(p, _)| in_range(**p, cloud.origin, max_range))
            .filter_map(|(p, &l)| Some((self.coder().point_to_key(*p)?.morton(), l)))
            .collect();
        votes.sort_by_key(|v| v.0);
        for group in votes.chunk_by(|a, b| a.0 == b.0) {
            self.update_with(OcTreeKey::from_morton(group[0].0), |d, _| {
                for &(_, l) in group {
                    d.vote(l);
                }
            });
        }
        Ok(())
    }

    /// The occupancy-only tree (labels dropped, then pruned as OctoMap's `OcTree` would be).
    pub fn to_occupancy(&self) -> super::OccupancyOctree {
        let mut t = self.map_data(|d| super::Occupancy(d.log_odds));
        t.prune_all();
        t
    }

    /// The MAP label of the voxel at `key`, if known and labelled.
    pub fn label_at(&self, key: OcTreeKey) -> Option<u8> {
        self.search(key).and_then(|(id, _)| self.data(id).label())
    }
}
