//! Voxel addressing of an OctoMap-compatible octree (Hornung et al., Auton. Robots 2013, §3).
//!
//! The tree has a fixed depth of 16 levels. A finest-level voxel is named by a key of three
//! 16-bit integers, `k = ⌊x / r⌋ + 2¹⁵` per axis (`r` the resolution), so the map spans
//! `[-2¹⁵ r, 2¹⁵ r)` on each axis with the origin on a voxel corner. A node at depth `d`
//! covers the `2^(16−d)` finest keys that share its top `d` bits; its child index is made of
//! bit `15 − d` of each key component (`x` is bit 0, `y` bit 1, `z` bit 2 of the index).

use crate::{Error, Result};

/// Number of levels below the root (OctoMap's `tree_depth`).
pub const TREE_DEPTH: u32 = 16;
/// Key of the voxel whose lower corner is the origin (OctoMap's `tree_max_val`).
pub const TREE_MAX_VAL: i32 = 32768;

/// The key of a voxel: one 16-bit index per axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct OcTreeKey(pub [u16; 3]);

impl OcTreeKey {
    /// The three components packed into one integer (`x | y << 16 | z << 32`), for hashing
    /// and sorting.
    #[inline]
    pub fn packed(self) -> u64 {
        self.0[0] as u64 | (self.0[1] as u64) << 16 | (self.0[2] as u64) << 32
    }

    /// The Morton code (bits of x, y, z interleaved, x lowest): sorting by it lists the
    /// voxels of every subtree contiguously, children in index order.
    #[inline]
    pub fn morton(self) -> u64 {
        spread(self.0[0]) | spread(self.0[1]) << 1 | spread(self.0[2]) << 2
    }

    /// Inverse of [`OcTreeKey::morton`].
    #[inline]
    pub fn from_morton(m: u64) -> Self {
        OcTreeKey([compact(m), compact(m >> 1), compact(m >> 2)])
    }

    /// Inverse of [`OcTreeKey::packed`].
    #[inline]
    pub fn from_packed(p: u64) -> Self {
        OcTreeKey([p as u16, (p >> 16) as u16, (p >> 32) as u16])
    }

    /// The index (0–7) of the child that contains this key below a node whose children live
    /// at `level` bits from the bottom (`level = 15 − depth` of the parent).
    #[inline]
    pub fn child_index(self, level: u32) -> usize {
        let b = |i: usize| ((self.0[i] >> level) & 1) as usize;
        b(0) | b(1) << 1 | b(2) << 2
    }

    /// The key with the bits below depth `depth` cleared: the name OctoMap gives a node at
    /// that depth (its `getIndexKey`).
    #[inline]
    pub fn at_depth(self, depth: u32) -> Self {
        if depth >= TREE_DEPTH {
            return self;
        }
        let mask = !((1u32 << (TREE_DEPTH - depth)) - 1) as u16;
        OcTreeKey([self.0[0] & mask, self.0[1] & mask, self.0[2] & mask])
    }
}

/// Spreads 16 bits to every third bit.
#[inline]
fn spread(v: u16) -> u64 {
    let mut x = v as u64;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// Inverse of [`spread`].
#[inline]
fn compact(m: u64) -> u16 {
    let mut x = m & 0x1249_2492_4924_9249;
    x = (x | x >> 2) & 0x10c3_0c30_c30c_30c3;
    x = (x | x >> 4) & 0x100f_00f0_0f00_f00f;
    x = (x | x >> 8) & 0x001f_0000_ff00_00ff;
    x = (x | x >> 16) & 0x001f_0000_0000_ffff;
    x = (x | x >> 32) & 0xffff;
    x as u16
}

/// Converts between metric coordinates and keys at a fixed resolution, with OctoMap's
/// arithmetic (double precision, `floor`), so that the same point lands in the same voxel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyCoder {
    resolution: f64,
    resolution_factor: f64,
}

impl KeyCoder {
    /// A coder for voxels of edge `resolution` metres.
    ///
    /// # Errors
    /// A resolution that is not finite and positive.
    pub fn new(resolution: f64) -> Result<Self> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::InvalidValue {
                what: "octree resolution".into(),
                index: "-".into(),
                value: format!("{resolution}"),
                reason: "must be finite and > 0 (metres)".into(),
            });
        }
        Ok(Self {
            resolution,
            resolution_factor: 1.0 / resolution,
        })
    }

    /// Voxel edge length (m).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The key of one coordinate, or `None` outside the map's span (or not finite).
    #[inline]
    pub fn coord_to_key(&self, coordinate: f64) -> Option<u16> {
        let scaled = (self.resolution_factor * coordinate).floor();
        if !scaled.is_finite() {
            return None;
        }
        // OctoMap casts the floored value to `int` before adding the offset.
        let k = scaled as i64 + TREE_MAX_VAL as i64;
        (0..2 * TREE_MAX_VAL as i64)
            .contains(&k)
            .then_some(k as u16)
    }

    /// The key of a point, or `None` when any coordinate is outside the map.
    #[inline]
    pub fn point_to_key(&self, p: [f32; 3]) -> Option<OcTreeKey> {
        Some(OcTreeKey([
            self.coord_to_key(p[0] as f64)?,
            self.coord_to_key(p[1] as f64)?,
            self.coord_to_key(p[2] as f64)?,
        ]))
    }

    /// The centre coordinate of a finest-level key.
    #[inline]
    pub fn key_to_coord(&self, key: u16) -> f64 {
        ((key as i32 - TREE_MAX_VAL) as f64 + 0.5) * self.resolution
    }

    /// The centre of the node at `depth` named by `key` (bits below the depth ignored).
    pub fn key_to_coord_at_depth(&self, key: u16, depth: u32) -> f64 {
        if depth >= TREE_DEPTH {
            return self.key_to_coord(key);
        }
        let size = (1u32 << (TREE_DEPTH - depth)) as f64;
        let k = OcTreeKey([key, 0, 0]).at_depth(depth).0[0] as i32 - TREE_MAX_VAL;
        (k as f64 + size / 2.0) * self.resolution
    }

    /// The centre of a finest-level voxel.
    pub fn key_to_point(&self, key: OcTreeKey) -> [f64; 3] {
        key.0.map(|k| self.key_to_coord(k))
    }

    /// The edge length of a node at `depth` (m).
    pub fn node_size(&self, depth: u32) -> f64 {
        self.resolution * (1u64 << (TREE_DEPTH - depth.min(TREE_DEPTH))) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_octomap_floor_convention() {
        let c = KeyCoder::new(0.1).unwrap();
        assert_eq!(c.coord_to_key(0.0), Some(32768));
        assert_eq!(c.coord_to_key(-1e-9), Some(32767));
        assert_eq!(c.coord_to_key(0.25), Some(32770));
        assert!((c.key_to_coord(32770) - 0.25).abs() < 1e-12);
        assert_eq!(c.coord_to_key(-3276.8), Some(0));
        assert_eq!(c.coord_to_key(3276.8), None);
        assert_eq!(c.coord_to_key(f64::NAN), None);
        assert!(KeyCoder::new(0.0).is_err());
    }

    #[test]
    fn child_index_and_depth_masks() {
        let k = OcTreeKey([0b1, 0b10, 0b11]);
        assert_eq!(k.child_index(0), 0b101);
        assert_eq!(k.child_index(1), 0b110);
        assert_eq!(k.at_depth(15), OcTreeKey([0, 2, 2]));
        assert_eq!(OcTreeKey::from_packed(k.packed()), k);
        for k in [
            OcTreeKey([0xffff, 0, 0x8001]),
            OcTreeKey([12345, 54321, 777]),
            k,
        ] {
            assert_eq!(OcTreeKey::from_morton(k.morton()), k);
            // The top three bits of the code are the root's child index.
            assert_eq!((k.morton() >> 45) as usize, k.child_index(15));
        }
        let c = KeyCoder::new(1.0).unwrap();
        // The root (depth 0) is centred on the origin; depth 1 nodes on ±2^14.
        assert_eq!(c.key_to_coord_at_depth(12345, 0), 0.0);
        assert_eq!(c.key_to_coord_at_depth(40000, 1), 16384.0);
        assert_eq!(c.node_size(14), 4.0);
    }
}
