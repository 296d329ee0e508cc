//! Walking the leaves of an octree: all of them, or those overlapping a box.

use super::key::{OcTreeKey, TREE_DEPTH, TREE_MAX_VAL};
use super::tree::{NodeId, Octree};
use super::voxel::VoxelData;

/// One leaf: the node, its depth, and its key with the bits below the depth cleared.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Leaf {
    /// The node.
    pub id: NodeId,
    /// Its depth (16 for a finest voxel, less for a pruned leaf).
    pub depth: u32,
    /// Its key (OctoMap's `getIndexKey`).
    pub key: OcTreeKey,
}

/// The key of child `i` of the node at `depth` named `key`.
#[inline]
pub(crate) fn child_key(key: OcTreeKey, depth: u32, i: usize) -> OcTreeKey {
    let bit = 1u16 << (TREE_DEPTH - 1 - depth);
    let mut k = key;
    for (axis, v) in k.0.iter_mut().enumerate() {
        if i & (1 << axis) != 0 {
            *v |= bit;
        }
    }
    k
}

impl<D: VoxelData> Octree<D> {
    /// Every leaf, depth first, children in index order (OctoMap's leaf iterator order).
    pub fn leaves(&self) -> Vec<Leaf> {
        self.leaves_in_keys(OcTreeKey([0; 3]), OcTreeKey([u16::MAX; 3]))
    }

    /// Number of leaves.
    pub fn num_leaves(&self) -> usize {
        self.leaves().len()
    }

    /// The leaves that overlap the key box `[lo, hi]` (inclusive, finest keys).
    pub fn leaves_in_keys(&self, lo: OcTreeKey, hi: OcTreeKey) -> Vec<Leaf> {
        let mut out = Vec::new();
        let Some(root) = self.root() else {
            return out;
        };
        let mut stack = vec![(root, 0u32, OcTreeKey([0; 3]))];
        while let Some((id, depth, key)) = stack.pop() {
            let span = if depth >= TREE_DEPTH {
                0
            } else {
                (1u32 << (TREE_DEPTH - depth)) - 1
            };
            let overlaps = (0..3).all(|a| {
                let k = key.0[a] as u32;
                k <= hi.0[a] as u32 && k + span >= lo.0[a] as u32
            });
            if !overlaps {
                continue;
            }
            if !self.has_children(id) {
                out.push(Leaf { id, depth, key });
                continue;
            }
            for i in (0..8).rev() {
                if let Some(c) = self.child(id, i) {
                    stack.push((c, depth + 1, child_key(key, depth, i)));
                }
            }
        }
        out
    }

    /// The leaves overlapping the metric box `[min, max]` (m); the box is clipped to the
    /// map's span.
    pub fn leaves_in_box(&self, min: [f64; 3], max: [f64; 3]) -> Vec<Leaf> {
        let r = self.resolution();
        let key = |v: f64| {
            let k = (v / r).floor() + TREE_MAX_VAL as f64;
            if k.is_nan() {
                0
            } else {
                k.clamp(0.0, u16::MAX as f64) as u16
            }
        };
        let lo = OcTreeKey(min.map(key));
        let hi = OcTreeKey(max.map(key));
        self.leaves_in_keys(lo, hi)
    }

    /// The centre (m) of a leaf.
    pub fn leaf_center(&self, leaf: &Leaf) -> [f64; 3] {
        leaf.key
            .0
            .map(|k| self.coder().key_to_coord_at_depth(k, leaf.depth))
    }

    /// A text dump of the leaves, one `k0 k1 k2 depth log_odds` line each, sorted, after a
    /// `# leaves N resolution R` line: the format of the OctoMap reference fixtures.
    pub fn leaf_dump(&self) -> String {
        self.leaf_dump_with(|_| String::new())
    }

    /// [`Octree::leaf_dump`] with `extra(data)` appended to each line (the reference tool
    /// appends ` r g b` for a `ColorOcTree`).
    pub fn leaf_dump_with(&self, extra: impl Fn(&D) -> String) -> String {
        let mut lines: Vec<String> = self
            .leaves()
            .iter()
            .map(|l| {
                let k = l.key.0;
                let d = self.data(l.id);
                format!(
                    "{} {} {} {} {}{}",
                    k[0],
                    k[1],
                    k[2],
                    l.depth,
                    format_g9(d.log_odds()),
                    extra(d)
                )
            })
            .collect();
        lines.sort();
        let mut s = format!(
            "# leaves {} resolution {}\n",
            lines.len(),
            format_g(self.resolution(), 17)
        );
        for l in lines {
            s.push_str(&l);
            s.push('\n');
        }
        s
    }
}

/// A float as C's `%.9g` prints it (nine significant digits, trailing zeros removed).
pub fn format_g9(v: f32) -> String {
    format_g(v as f64, 9)
}

/// A number as C's `%.{digits}g` (and C++ streams at that precision) print it.
pub fn format_g(v: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if v == 0.0 {
        return if v.is_sign_negative() {
            "-0".into()
        } else {
            "0".into()
        };
    }
    let exp = v.abs().log10().floor() as i32;
    if exp < -4 || exp >= digits as i32 {
        let s = format!("{:.*e}", digits - 1, v);
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = trim_zeros(m);
        let e: i32 = e.parse().unwrap_or(0);
        return format!("{m}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs());
    }
    let decimals = (digits as i32 - 1 - exp).max(0) as usize;
    trim_zeros(&format!("{:.*}", decimals, v)).to_string()
}

fn trim_zeros(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn g9_matches_printf() {
        assert_eq!(format_g9(0.847_297_85), "0.847297847");
        assert_eq!(format_g9(-0.405_465_1), "-0.405465096");
        assert_eq!(format_g9(3.476_098_8), "3.47609878");
        assert_eq!(format_g9(-2.0), "-2");
        assert_eq!(format_g9(1.5e-7), "1.50000005e-07");
    }
}
