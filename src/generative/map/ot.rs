//! OctoMap's full `.ot` format: every node depth first, each as its data (`f32` log-odds,
//! then whatever the tree type adds: `r g b` for a `ColorOcTree`) followed by one byte whose
//! bit `i` says child `i` exists.

use super::header::{FULL_HEADER, read_header, write_header};
use super::key::{KeyCoder, TREE_DEPTH};
use super::params::OccupancyParams;
use super::tree::{NodeId, Octree};
use super::voxel::{Occupancy, VoxelData};
use crate::io::fsio::{atomic_write, read};
use crate::{Error, Result};
use std::path::Path;

/// How one tree type lays out its node data in an `.ot` file.
pub(crate) struct OtLayout<'a, D> {
    /// The tree type named in the header.
    pub id: &'a str,
    /// Bytes of data per node.
    pub node_bytes: usize,
    /// Appends a node's data.
    pub encode: &'a dyn Fn(&D, &mut Vec<u8>),
    /// Reads a node's data from exactly `node_bytes` bytes.
    pub decode: &'a dyn Fn(&[u8]) -> D,
}

/// The `.ot` bytes of a tree in a layout.
pub(crate) fn encode_ot<D: VoxelData>(tree: &Octree<D>, layout: &OtLayout<D>) -> Vec<u8> {
    let mut out = write_header(FULL_HEADER, layout.id, tree.size(), tree.resolution());
    let mut stack: Vec<NodeId> = tree.root().into_iter().collect();
    while let Some(id) = stack.pop() {
        (layout.encode)(tree.data(id), &mut out);
        let mut mask = 0u8;
        for i in 0..8 {
            if tree.child(id, i).is_some() {
                mask |= 1 << i;
            }
        }
        out.push(mask);
        stack.extend((0..8).rev().filter_map(|i| tree.child(id, i)));
    }
    out
}

/// A tree from `.ot` bytes in a layout; `accept` lists the header ids this layout reads.
pub(crate) fn decode_ot<D: VoxelData>(
    bytes: &[u8],
    params: OccupancyParams,
    source: &str,
    accept: &[&OtLayout<D>],
) -> Result<Octree<D>> {
    let (header, start) = read_header(bytes, FULL_HEADER, source)?;
    let error = |message: String, pos: usize| Error::Parse {
        source_name: source.into(),
        message: format!("{message} (byte {pos})"),
    };
    let Some(layout) = accept.iter().find(|l| l.id == header.id) else {
        let ids: Vec<&str> = accept.iter().map(|l| l.id).collect();
        return Err(error(
            format!("tree type {:?} is not one of {ids:?}", header.id),
            start,
        ));
    };
    let mut tree = Octree::new(KeyCoder::new(header.resolution)?, params);
    let mut pos = start;
    if header.size > 0 {
        let (root, _) = tree.ensure_root();
        let mut stack = vec![(root, 0u32)];
        while let Some((id, depth)) = stack.pop() {
            let n = layout.node_bytes;
            let Some(chunk) = bytes.get(pos..pos + n + 1) else {
                return Err(error("truncated tree data".into(), pos));
            };
            let data = (layout.decode)(&chunk[..n]);
            if !data.log_odds().is_finite() {
                return Err(error(
                    format!("node log-odds {} is not finite", data.log_odds()),
                    pos,
                ));
            }
            *tree.data_mut(id) = data;
            let mask = chunk[n];
            pos += n + 1;
            if mask != 0 && depth >= TREE_DEPTH {
                return Err(error(
                    "a finest-level voxel is marked as having children".into(),
                    pos,
                ));
            }
            for i in (0..8).rev() {
                if mask & (1 << i) != 0 {
                    stack.push((tree.create_child(id, i), depth + 1));
                }
            }
        }
    }
    if pos != bytes.len() {
        return Err(error(
            format!("{} bytes after the tree data", bytes.len() - pos),
            pos,
        ));
    }
    if tree.size() != header.size {
        return Err(error(
            format!(
                "header says {} nodes, the data holds {}",
                header.size,
                tree.size()
            ),
            pos,
        ));
    }
    Ok(tree)
}

fn f32_at(b: &[u8]) -> f32 {
    f32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

fn occupancy_layouts() -> [OtLayout<'static, Occupancy>; 2] {
    [
        OtLayout {
            id: "OcTree",
            node_bytes: 4,
            encode: &|d: &Occupancy, out: &mut Vec<u8>| out.extend_from_slice(&d.0.to_le_bytes()),
            decode: &|b: &[u8]| Occupancy(f32_at(b)),
        },
        OtLayout {
            id: "ColorOcTree",
            node_bytes: 7,
            encode: &|d: &Occupancy, out: &mut Vec<u8>| {
                out.extend_from_slice(&d.0.to_le_bytes());
                out.extend_from_slice(&[255, 255, 255]);
            },
            decode: &|b: &[u8]| Occupancy(f32_at(b)),
        },
    ]
}

impl Octree<Occupancy> {
    /// The `.ot` bytes of this tree as an OctoMap `OcTree` (log-odds kept exactly).
    pub fn to_ot_bytes(&self) -> Vec<u8> {
        encode_ot(self, &occupancy_layouts()[0])
    }

    /// Writes an `.ot` file atomically.
    ///
    /// # Errors
    /// I/O failure; nothing is left at `path` then.
    pub fn write_ot(&self, path: impl AsRef<Path>) -> Result<()> {
        atomic_write(path, &self.to_ot_bytes())
    }

    /// Reads `.ot` bytes of an `OcTree` or a `ColorOcTree` (colours dropped).
    ///
    /// # Errors
    /// Another tree type, truncated or extra data, a non-finite value, a node count that
    /// disagrees with the header, or a tree deeper than 16 levels.
    pub fn from_ot_bytes(bytes: &[u8], params: OccupancyParams, source: &str) -> Result<Self> {
        let layouts = occupancy_layouts();
        decode_ot(bytes, params, source, &[&layouts[0], &layouts[1]])
    }

    /// Reads an `.ot` file (see [`Octree::from_ot_bytes`]).
    ///
    /// # Errors
    /// I/O failure or a malformed file.
    pub fn read_ot(path: impl AsRef<Path>, params: OccupancyParams) -> Result<Self> {
        let p = path.as_ref();
        Self::from_ot_bytes(&read(p)?, params, &p.display().to_string())
    }
}
