//! The octree as a generative model of occupancy: independent Bernoulli voxels, their
//! entropy, and the expected information gain of a viewpoint, the epistemic term an
//! expected-free-energy planner scores candidate views by.
//!
//! A view's expected information gain follows the occlusion-aware volumetric information of
//! Isler et al. (ICRA 2016): `IG = Σ_rays Σ_v P(ray reaches v) · r(v)` with
//! `P(reach v) = Π_{u before v} (1 − p_u)`; an unknown voxel blocks with the view's
//! `unknown_occupancy` (Isler et al.: ½; indoors most unseen space is free, and
//! [`Octree::empirical_occupancy`] estimates the rate from the map). Isler et al. take
//! `r(v) = H(v)`, the voxel's whole entropy. Under OctoMap's clamped updates a voxel never
//! gets more certain than its clamp (`p = 0.1192` free, `0.971` occupied), so observing a
//! clamped voxel again teaches the map nothing, although `H(0.1192) = 0.365` nats. We count
//! the entropy a voxel can still lose, `r(v) = H(p_v) − H(p_clamp)` with the clamp its
//! evidence leans to (`L ≥ 0`: occupied), and for unknown voxels
//! `r = ln 2 − ½ (H(p_min) + H(p_max))`. A view of well-observed space is then worth nothing,
//! as it should be for a planner that explores.

use super::backproject::{Intrinsics, RigidTransform};
use super::key::TREE_DEPTH;
use super::params::probability;
use super::tree::Octree;
use super::voxel::VoxelData;
use crate::belief::Entropy;
use crate::{Error, Result};

/// Binary entropy (nats) of a voxel with occupancy probability `p`.
pub fn voxel_entropy(p: f64) -> f64 {
    if p <= 0.0 || p >= 1.0 {
        0.0
    } else {
        -p * p.ln() - (1.0 - p) * (1.0 - p).ln()
    }
}

/// A candidate view: a camera pose, its intrinsics, which pixels cast rays, and its range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Viewpoint {
    /// Optical frame to world.
    pub pose: RigidTransform,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Every `stride`-th pixel in both directions casts a ray.
    pub stride: usize,
    /// Sensor range (m).
    pub max_range: f64,
    /// The prior probability that an unknown voxel blocks the ray (Isler et al. take ½). It
    /// sets how far a ray is expected to see into unknown space; what observing an unknown
    /// voxel teaches stays the entropy an unknown voxel can lose (module docs).
    /// [`Octree::empirical_occupancy`] estimates it from the map.
    pub unknown_occupancy: f64,
}

/// Models that can score how much a view would teach them about their hidden state.
pub trait ViewInformation {
    /// A candidate observation site.
    type View;
    /// The expected information gain (nats) of observing from `view`.
    ///
    /// # Errors
    /// An invalid view.
    fn expected_information_gain(&self, view: &Self::View) -> Result<f64>;
}

impl<D: VoxelData> Octree<D> {
    /// The entropy a voxel of log-odds `l` (`None`: unknown) can still lose under clamped
    /// updates (module docs), and its occupancy probability.
    pub fn reducible_entropy(&self, l: Option<f32>) -> (f64, f64) {
        let p = self.params();
        let (h_min, h_max) = (
            voxel_entropy(probability(p.clamp_min as f64)),
            voxel_entropy(probability(p.clamp_max as f64)),
        );
        match l {
            None => (std::f64::consts::LN_2 - 0.5 * (h_min + h_max), 0.5),
            Some(l) => {
                let q = probability(l as f64);
                let floor = if p.is_occupied(l) { h_max } else { h_min };
                ((voxel_entropy(q) - floor).max(0.0), q)
            }
        }
    }

    /// The share of occupied voxels among the known ones, Laplace-smoothed,
    /// `(n_occ + 1) / (n_known + 2)` (a pruned leaf counts for every voxel it covers): the
    /// empirical prior that an unseen voxel is occupied.
    pub fn empirical_occupancy(&self) -> f64 {
        let (mut occ, mut known) = (0.0, 0.0);
        for l in self.leaves() {
            let n = (1u64 << (3 * (TREE_DEPTH - l.depth))) as f64;
            known += n;
            if self.params().is_occupied(self.data(l.id).log_odds()) {
                occ += n;
            }
        }
        (occ + 1.0) / (known + 2.0)
    }

    /// The expected information gain of one ray (module docs); unknown voxels block it with
    /// probability `unknown_occupancy`.
    fn ray_gain(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        range: f64,
        unknown_occupancy: f64,
    ) -> Result<f64> {
        let mut reach = 1.0;
        let mut gain = 0.0;
        for k in self.ray_voxels(origin, dir, range)? {
            let l = self.search(k).map(|(id, _)| self.data(id).log_odds());
            let (r, mut p) = self.reducible_entropy(l);
            if l.is_none() {
                p = unknown_occupancy;
            }
            gain += reach * r;
            reach *= 1.0 - p;
            if reach < 1e-4 {
                break;
            }
        }
        Ok(gain)
    }

    /// The entropy (nats) of the voxels inside the metric box `[min, max]`, unknown voxels
    /// at `ln 2` each.
    pub fn entropy_in_box(&self, min: [f64; 3], max: [f64; 3]) -> f64 {
        let c = self.coder();
        let lo: [i64; 3] = std::array::from_fn(|a| (min[a] / c.resolution()).floor() as i64);
        let hi: [i64; 3] = std::array::from_fn(|a| (max[a] / c.resolution()).floor() as i64);
        let total: f64 = (0..3).map(|a| (hi[a] - lo[a] + 1).max(0) as f64).product();
        let (mut known, mut h) = (0.0, 0.0);
        for l in self.leaves_in_box(min, max) {
            let span = 1i64 << (TREE_DEPTH - l.depth);
            // Voxels of this leaf inside the box.
            let inside: f64 = (0..3)
                .map(|a| {
                    let k0 = l.key.0[a] as i64 - super::key::TREE_MAX_VAL as i64;
                    ((k0 + span - 1).min(hi[a]) - k0.max(lo[a]) + 1).max(0) as f64
                })
                .product();
            known += inside;
            h += inside * voxel_entropy(probability(self.data(l.id).log_odds() as f64));
        }
        h + (total - known).max(0.0) * std::f64::consts::LN_2
    }
}

impl<D: VoxelData> Entropy for Octree<D> {
    /// `Σ_v H(v)` over the known voxels (a pruned leaf counts for every voxel it covers).
    fn entropy(&self) -> f64 {
        self.leaves()
            .iter()
            .map(|l| {
                let n = (1u64 << (3 * (TREE_DEPTH - l.depth))) as f64;
                n * voxel_entropy(probability(self.data(l.id).log_odds() as f64))
            })
            .sum()
    }
}

impl<D: VoxelData> ViewInformation for Octree<D> {
    type View = Viewpoint;

    fn expected_information_gain(&self, view: &Viewpoint) -> Result<f64> {
        view.intrinsics.validate()?;
        if view.stride == 0 {
            return Err(Error::Config("viewpoint stride must be ≥ 1".into()));
        }
        if !(0.0..=1.0).contains(&view.unknown_occupancy) {
            return Err(Error::Config(format!(
                "viewpoint unknown_occupancy {} must lie in [0, 1]",
                view.unknown_occupancy
            )));
        }
        let k = &view.intrinsics;
        let origin = view.pose.translation;
        let mut total = 0.0;
        for v in (0..k.height).step_by(view.stride) {
            for u in (0..k.width).step_by(view.stride) {
                let ray = [(u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0];
                let w = view.pose.apply(ray);
                let dir = [0, 1, 2].map(|i| w[i] - origin[i]);
                total += self.ray_gain(origin, dir, view.max_range, view.unknown_occupancy)?;
            }
        }
        Ok(total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::map::OccupancyOctree;

    #[test]
    fn entropy_of_an_empty_box_is_ln2_per_voxel_and_falls_when_observed() {
        let mut t = OccupancyOctree::with_resolution(0.5).unwrap();
        let h0 = t.entropy_in_box([0.0; 3], [0.99; 3]);
        assert!((h0 - 8.0 * std::f64::consts::LN_2).abs() < 1e-12);
        assert_eq!(t.entropy(), 0.0);
        t.insert_point_cloud(&[[0.75, 0.25, 0.25]], [0.25, 0.25, 0.25], -1.0)
            .unwrap();
        let p_hit = probability(t.params().hit as f64);
        let p_miss = probability(t.params().miss as f64);
        let expect = voxel_entropy(p_hit) + voxel_entropy(p_miss) + 6.0 * std::f64::consts::LN_2;
        assert!((t.entropy_in_box([0.0; 3], [0.99; 3]) - expect).abs() < 1e-9);
        assert!((t.entropy() - voxel_entropy(p_hit) - voxel_entropy(p_miss)).abs() < 1e-9);
    }

    #[test]
    fn a_view_into_unknown_space_gains_more_than_a_view_at_a_known_wall() {
        let mut t = OccupancyOctree::with_resolution(0.1).unwrap();
        // A wall at x = 1 m seen many times from the origin.
        let wall: Vec<[f32; 3]> = (0..20)
            .flat_map(|i| (0..20).map(move |j| [1.0, -1.0 + 0.1 * i as f32, -1.0 + 0.1 * j as f32]))
            .collect();
        for _ in 0..6 {
            t.insert_point_cloud(&wall, [0.05, 0.05, 0.05], -1.0)
                .unwrap();
        }
        let k = Intrinsics::centred(8, 8, 8.0);
        let facing = |theta: f64| Viewpoint {
            pose: RigidTransform::level_camera(0.05, 0.05, theta, 0.05),
            intrinsics: k,
            stride: 1,
            max_range: 3.0,
            unknown_occupancy: 0.5,
        };
        let at_wall = t.expected_information_gain(&facing(0.0)).unwrap();
        let away = t
            .expected_information_gain(&facing(std::f64::consts::PI))
            .unwrap();
        assert!(away > 5.0 * at_wall, "away {away} vs wall {at_wall}");
        // Away, every ray leaves the sensor's own voxel (clamped free: nothing to learn, passed
        // with probability 1 − p_min) into unknown voxels only: a geometric series.
        let (r_unknown, _) = t.reducible_entropy(None);
        let (r_origin, p_origin) = t.reducible_entropy(Some(t.params().clamp_min));
        assert_eq!(r_origin, 0.0);
        let mut expect = 0.0;
        let view = facing(std::f64::consts::PI);
        for v in 0..8 {
            for u in 0..8 {
                let ray = [(u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0];
                let w = view.pose.apply(ray);
                let dir = [0, 1, 2].map(|i| w[i] - view.pose.translation[i]);
                let n = t.ray_voxels(view.pose.translation, dir, 3.0).unwrap().len() as i32;
                // Until the reach falls below 1e-4 (14 unknown voxels here).
                let m = (n - 1).min(14);
                expect += (1.0 - p_origin) * r_unknown * (2.0 - 2f64.powi(1 - m));
            }
        }
        assert!((away - expect).abs() < 1e-9, "{away} vs {expect}");
        // Unknown space that never blocks: every unknown voxel to the range is counted.
        let clear = Viewpoint {
            unknown_occupancy: 0.0,
            ..view
        };
        let mut expect_clear = 0.0;
        for v in 0..8 {
            for u in 0..8 {
                let ray = [(u as f64 - k.cx) / k.fx, (v as f64 - k.cy) / k.fy, 1.0];
                let w = view.pose.apply(ray);
                let dir = [0, 1, 2].map(|i| w[i] - view.pose.translation[i]);
                let n = t.ray_voxels(view.pose.translation, dir, 3.0).unwrap().len();
                expect_clear += (1.0 - p_origin) * r_unknown * (n - 1) as f64;
            }
        }
        let got = t.expected_information_gain(&clear).unwrap();
        assert!((got - expect_clear).abs() < 1e-9, "{got} vs {expect_clear}");
        assert!(got > 2.0 * away);
        let bad = Viewpoint {
            unknown_occupancy: 1.5,
            ..view
        };
        assert!(t.expected_information_gain(&bad).is_err());
    }

    #[test]
    fn empirical_occupancy_is_the_smoothed_share_of_occupied_voxels() {
        let mut t = OccupancyOctree::with_resolution(0.5).unwrap();
        assert_eq!(t.empirical_occupancy(), 0.5);
        // One free voxel (the sensor's) and one hit.
        t.insert_point_cloud(&[[0.75, 0.25, 0.25]], [0.25, 0.25, 0.25], -1.0)
            .unwrap();
        assert_eq!(t.empirical_occupancy(), 0.5);
        // A second ray along y: two more free voxels and a second hit, (2 + 1) / (5 + 2).
        t.insert_point_cloud(&[[0.25, 1.75, 0.25]], [0.25, 0.25, 0.25], -1.0)
            .unwrap();
        let expect = 3.0 / 7.0;
        assert!(
            (t.empirical_occupancy() - expect).abs() < 1e-12,
            "{}",
            t.empirical_occupancy()
        );
    }
}
