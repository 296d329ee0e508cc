//! A set of voxel keys for one scan: a bitmap over the scan's key box (one bit per voxel,
//! so marking a voxel is a shift and an OR), with a hash set for keys outside the box or
//! boxes too large for a bitmap.

use super::key::OcTreeKey;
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

/// Largest bitmap (bits) a scan may use; larger boxes fall back to the hash set.
const MAX_BITS: usize = 1 << 28;

/// The marked keys of one scan (see module docs).
#[derive(Clone, Debug)]
pub(crate) struct KeyMarks {
    lo: [u16; 3],
    dims: [usize; 3],
    bits: Vec<u64>,
    overflow: KeySet,
}

impl KeyMarks {
    /// Marks for keys expected in the inclusive box `[lo, hi]` (others still work).
    pub(crate) fn new(lo: [u16; 3], hi: [u16; 3]) -> Self {
        let dims: [usize; 3] =
            std::array::from_fn(|a| (hi[a] as usize + 1).saturating_sub(lo[a] as usize));
        let volume = dims.iter().product::<usize>();
        let (dims, words) = if volume == 0 || volume > MAX_BITS {
            ([0; 3], 0)
        } else {
            (dims, volume.div_ceil(64))
        };
        Self {
            lo,
            dims,
            bits: vec![0; words],
            overflow: KeySet::default(),
        }
    }

    #[inline(always)]
    fn index(&self, k: OcTreeKey) -> Option<usize> {
        let x = (k.0[0] as usize).wrapping_sub(self.lo[0] as usize);
        let y = (k.0[1] as usize).wrapping_sub(self.lo[1] as usize);
        let z = (k.0[2] as usize).wrapping_sub(self.lo[2] as usize);
        (x < self.dims[0] && y < self.dims[1] && z < self.dims[2])
            .then(|| (z * self.dims[1] + y) * self.dims[0] + x)
    }

    /// Adds a key.
    #[inline(always)]
    pub(crate) fn mark(&mut self, k: OcTreeKey) {
        match self.index(k) {
            Some(i) => self.bits[i >> 6] |= 1 << (i & 63),
            None => {
                self.overflow.insert(k.packed());
            }
        }
    }

    /// Whether a key is marked.
    #[inline]
    pub(crate) fn contains(&self, k: OcTreeKey) -> bool {
        match self.index(k) {
            Some(i) => self.bits[i >> 6] & (1 << (i & 63)) != 0,
            None => self.overflow.contains(&k.packed()),
        }
    }

    /// Adds every key of `other` (built over the same box).
    pub(crate) fn merge(&mut self, other: KeyMarks) {
        debug_assert_eq!((self.lo, self.dims), (other.lo, other.dims));
        for (a, b) in self.bits.iter_mut().zip(&other.bits) {
            *a |= b;
        }
        self.overflow.extend(other.overflow);
    }

    /// The marked keys not marked in `except`, in Morton order.
    pub(crate) fn keys_except(&self, except: &KeyMarks) -> Vec<OcTreeKey> {
        let mut codes: Vec<u64> = Vec::new();
        let [dx, dy, _] = self.dims;
        for (w, &word) in self.bits.iter().enumerate() {
            let mut bits = word;
            while bits != 0 {
                let i = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let (x, y, z) = (i % dx, (i / dx) % dy, i / (dx * dy));
                let k = OcTreeKey([
                    self.lo[0] + x as u16,
                    self.lo[1] + y as u16,
                    self.lo[2] + z as u16,
                ]);
                if !except.contains(k) {
                    codes.push(k.morton());
                }
            }
        }
        for &p in &self.overflow {
            let k = OcTreeKey::from_packed(p);
            if !except.contains(k) {
                codes.push(k.morton());
            }
        }
        codes.sort_unstable();
        codes.into_iter().map(OcTreeKey::from_morton).collect()
    }
}
