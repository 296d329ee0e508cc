//! Scan insertion: the free and occupied voxels of one point cloud, each updated once per
//! scan (OctoMap's `insertPointCloud` with `computeUpdate`, Hornung et al. 2013, §5.1).

use super::key::{KeyCoder, OcTreeKey};
use super::ray::{norm, ray_keys, sub};
use super::tree::Octree;
use super::voxel::VoxelData;
use crate::{Error, Result};
use std::collections::HashSet;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiplicative hash for packed keys (keys are already well spread integers).
#[derive(Default)]
pub(crate) struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 = (self.0.rotate_left(5) ^ *b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (v ^ (v >> 29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// A set of packed keys with [`KeyHasher`].
pub(crate) type KeySet = HashSet<u64, BuildHasherDefault<KeyHasher>>;

/// The voxels one scan updates: every voxel a ray crosses (free) and every endpoint voxel
/// (occupied), the two disjoint, occupied preferred, each sorted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScanUpdate {
    /// Voxels observed free.
    pub free: Vec<OcTreeKey>,
    /// Voxels observed occupied.
    pub occupied: Vec<OcTreeKey>,
}

/// Checks a sensor origin and the points of a cloud for NaN or infinity.
///
/// # Errors
/// The index and value of the first non-finite coordinate.
pub fn check_cloud(points: &[[f32; 3]], origin: [f32; 3]) -> Result<()> {
    if origin.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidValue {
            what: "scan origin".into(),
            index: "-".into(),
            value: format!("{origin:?}"),
            reason: "coordinates must be finite".into(),
        });
    }
    if let Some(i) = points.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(Error::InvalidValue {
            what: "point cloud".into(),
            index: format!("point {i}"),
            value: format!("{:?}", points[i]),
            reason: "coordinates must be finite".into(),
        });
    }
    Ok(())
}

/// Whether a point is a measurement within range (`max_range < 0`: unlimited).
#[inline]
pub(crate) fn in_range(p: [f32; 3], origin: [f32; 3], max_range: f64) -> bool {
    max_range < 0.0 || norm(sub(p, origin)) <= max_range
}

/// The update of one scan taken from `origin` (world frame): rays to points within
/// `max_range` (negative: unlimited) free the voxels they cross and occupy their endpoint;
/// rays to farther points free the voxels up to `max_range` only. Points outside the map are
/// skipped, as OctoMap skips them.
///
/// # Errors
/// A non-finite origin or point.
pub fn compute_update(
    coder: &KeyCoder,
    points: &[[f32; 3]],
    origin: [f32; 3],
    max_range: f64,
) -> Result<ScanUpdate> {
    check_cloud(points, origin)?;
    let mut free = KeySet::default();
    let mut occupied = KeySet::default();
    let mut ray = Vec::with_capacity(256);
    for &p in points {
        ray.clear();
        if in_range(p, origin, max_range) {
            if ray_keys(coder, origin, p, &mut ray) {
                free.extend(ray.iter().map(|k| k.packed()));
            }
            if let Some(k) = coder.point_to_key(p) {
                occupied.insert(k.packed());
            }
        } else {
            let d = sub(p, origin);
            let len = norm(d);
            let mut dir = d;
            if len > 0.0 {
                for v in &mut dir {
                    *v /= len as f32;
                }
            }
            let r = max_range as f32;
            let end = [0, 1, 2].map(|i| origin[i] + dir[i] * r);
            if ray_keys(coder, origin, end, &mut ray) {
                free.extend(ray.iter().map(|k| k.packed()));
            }
        }
    }
    free.retain(|k| !occupied.contains(k));
    let sorted = |s: KeySet| {
        let mut v: Vec<u64> = s.into_iter().collect();
        v.sort_unstable();
        v.into_iter().map(OcTreeKey::from_packed).collect()
    };
    Ok(ScanUpdate {
        free: sorted(free),
        occupied: sorted(occupied),
    })
}

impl<D: VoxelData> Octree<D> {
    /// Integrates one scan: a miss in every free voxel, then a hit in every occupied voxel
    /// (OctoMap's `insertPointCloud(cloud, origin, max_range)`, eager evaluation).
    ///
    /// # Errors
    /// A non-finite origin or point; the tree is left unchanged.
    pub fn insert_point_cloud(
        &mut self,
        points: &[[f32; 3]],
        origin: [f32; 3],
        max_range: f64,
    ) -> Result<ScanUpdate> {
        let update = compute_update(self.coder(), points, origin, max_range)?;
        self.apply_update(&update);
        Ok(update)
    }

    /// Applies a computed scan update.
    pub fn apply_update(&mut self, update: &ScanUpdate) {
        for &k in &update.free {
            self.update_occupied(k, false);
        }
        for &k in &update.occupied {
            self.update_occupied(k, true);
        }
    }
}
