//! Ray casting on the map: the first occupied (or unknown) voxel along a direction
//! (OctoMap's `castRay`).

use super::key::OcTreeKey;
use super::ray::ray_keys;
use super::tree::Octree;
use super::voxel::VoxelData;
use crate::{Error, Result};

/// Where a cast ray stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RayHit {
    /// At an occupied voxel (its key and centre).
    Occupied(OcTreeKey, [f64; 3]),
    /// At a voxel the map knows nothing of (only when unknown space stops the ray).
    Unknown(OcTreeKey, [f64; 3]),
    /// Through free (or ignored unknown) space up to the maximum range.
    MaxRange,
}

impl<D: VoxelData> Octree<D> {
    /// The voxels from `origin` along `direction` up to `max_range` metres, origin's voxel
    /// first and the voxel at the range included.
    ///
    /// # Errors
    /// A non-finite or zero direction, a range that is not finite and positive, or a ray
    /// that leaves the map.
    pub fn ray_voxels(
        &self,
        origin: [f64; 3],
        direction: [f64; 3],
        max_range: f64,
    ) -> Result<Vec<OcTreeKey>> {
        let n = direction.iter().map(|v| v * v).sum::<f64>().sqrt();
        let bad = !(n.is_finite() && n > 0.0 && max_range.is_finite() && max_range > 0.0)
            || origin.iter().any(|v| !v.is_finite());
        if bad {
            return Err(Error::InvalidValue {
                what: "ray".into(),
                index: "origin, direction, max_range".into(),
                value: format!("{origin:?}, {direction:?}, {max_range}"),
                reason: "need a finite origin, a non-zero finite direction and a range > 0".into(),
            });
        }
        let end: [f32; 3] =
            std::array::from_fn(|i| (origin[i] + direction[i] / n * max_range) as f32);
        let start = origin.map(|v| v as f32);
        let mut keys = Vec::new();
        let end_key = self.coder().point_to_key(end);
        if !ray_keys(self.coder(), start, end, &mut keys) || end_key.is_none() {
            return Err(Error::InvalidValue {
                what: "ray".into(),
                index: "end".into(),
                value: format!("{end:?}"),
                reason: "the ray leaves the map".into(),
            });
        }
        if keys.is_empty() {
            keys.push(
                self.coder()
                    .point_to_key(start)
                    .expect("origin is in the map"),
            );
        }
        let last = end_key.expect("checked");
        if keys.last() != Some(&last) {
            keys.push(last);
        }
        Ok(keys)
    }

    /// Casts a ray: the first occupied voxel, or the first unknown one unless
    /// `ignore_unknown`, else [`RayHit::MaxRange`].
    ///
    /// # Errors
    /// As [`Octree::ray_voxels`].
    pub fn cast_ray(
        &self,
        origin: [f64; 3],
        direction: [f64; 3],
        max_range: f64,
        ignore_unknown: bool,
    ) -> Result<RayHit> {
        for k in self.ray_voxels(origin, direction, max_range)? {
            match self.search(k) {
                Some((id, _)) if self.params().is_occupied(self.data(id).log_odds()) => {
                    return Ok(RayHit::Occupied(k, self.coder().key_to_point(k)));
                }
                None if !ignore_unknown => {
                    return Ok(RayHit::Unknown(k, self.coder().key_to_point(k)));
                }
                _ => {}
            }
        }
        Ok(RayHit::MaxRange)
    }
}
