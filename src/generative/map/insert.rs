//! Scan insertion: the free and occupied voxels of one point cloud, each updated once per
//! scan (OctoMap's `insertPointCloud` with `computeUpdate`, Hornung et al. 2013, §5.1).

use super::key::{KeyCoder, OcTreeKey};
use super::key_marks::KeyMarks;
use super::ray::{for_each_ray_key, norm, sub};
use super::tree::Octree;
use super::voxel::VoxelData;
use crate::{Error, Result};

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

/// Where the ray to one point ends, and whether that end is a measured (occupied) voxel.
#[inline]
fn ray_end(p: [f32; 3], origin: [f32; 3], max_range: f64) -> ([f32; 3], bool) {
    if in_range(p, origin, max_range) {
        return (p, true);
    }
    // Beyond range: free space up to `max_range` along the ray, as OctoMap rounds it.
    let mut dir = sub(p, origin);
    let len = norm(dir);
    if len > 0.0 {
        for v in &mut dir {
            *v /= len as f32;
        }
    }
    let r = max_range as f32;
    ([0, 1, 2].map(|i| origin[i] + dir[i] * r), false)
}

/// The update of one scan taken from `origin` (world frame): rays to points within
/// `max_range` (negative: unlimited) free the voxels they cross and occupy their endpoint;
/// rays to farther points free the voxels up to `max_range` only. Points outside the map are
/// skipped, as OctoMap skips them. The rays are traced on all of rayon's threads into
/// per-thread bitmaps over the scan's key box; the result does not depend on the thread
/// count. Keys come out in Morton order.
///
/// # Errors
/// A non-finite origin or point.
pub fn compute_update(
    coder: &KeyCoder,
    points: &[[f32; 3]],
    origin: [f32; 3],
    max_range: f64,
) -> Result<ScanUpdate> {
    use rayon::prelude::*;
    check_cloud(points, origin)?;
    let ends: Vec<([f32; 3], bool)> = points
        .iter()
        .map(|&p| ray_end(p, origin, max_range))
        .collect();
    let (mut lo, mut hi) = ([u16::MAX; 3], [0u16; 3]);
    for k in std::iter::once(origin)
        .chain(ends.iter().map(|e| e.0))
        .filter_map(|p| coder.point_to_key(p))
    {
        for a in 0..3 {
            lo[a] = lo[a].min(k.0[a]);
            hi[a] = hi[a].max(k.0[a]);
        }
    }
    // One voxel of margin: rounding can carry a ray one voxel past its end's box.
    let (lo, hi) = (
        lo.map(|v| v.saturating_sub(1)),
        hi.map(|v| v.saturating_add(1)),
    );
    // Small chunks folded into one pair of bitmaps per worker: rays differ in length
    // (near floor, far walls), so work stealing balances the threads.
    let (free, occupied) = ends
        .par_chunks(1024)
        .fold(
            || (KeyMarks::new(lo, hi), KeyMarks::new(lo, hi)),
            |(mut free, mut occupied), part| {
                for &(end, measured) in part {
                    for_each_ray_key(coder, origin, end, |k| free.mark(k));
                    if measured && let Some(k) = coder.point_to_key(end) {
                        occupied.mark(k);
                    }
                }
                (free, occupied)
            },
        )
        .reduce(
            || (KeyMarks::new(lo, hi), KeyMarks::new(lo, hi)),
            |mut a, b| {
                a.0.merge(b.0);
                a.1.merge(b.1);
                a
            },
        );
    let none = KeyMarks::new([1; 3], [0; 3]);
    Ok(ScanUpdate {
        free: free.keys_except(&occupied),
        occupied: occupied.keys_except(&none),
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
        let (hit, miss) = (self.params().hit, self.params().miss);
        let mut merged = Vec::with_capacity(update.free.len() + update.occupied.len());
        let (mut f, mut o) = (
            update.free.iter().peekable(),
            update.occupied.iter().peekable(),
        );
        loop {
            let take_free = match (f.peek(), o.peek()) {
                (Some(a), Some(b)) => a.morton() < b.morton(),
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => break,
            };
            if take_free {
                merged.push((*f.next().expect("peeked"), miss));
            } else {
                merged.push((*o.next().expect("peeked"), hit));
            }
        }
        self.update_sorted(&merged);
    }
}
