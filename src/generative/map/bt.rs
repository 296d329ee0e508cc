//! OctoMap's binary `.bt` format: the maximum-likelihood tree, two bits per child
//! (`01` occupied leaf, `10` free leaf, `11` inner node, `00` unknown), depth first.

use super::header::{BINARY_HEADER, read_header, write_header};
use super::key::{KeyCoder, TREE_DEPTH};
use super::params::OccupancyParams;
use super::tree::{NodeId, Octree};
use super::voxel::{Occupancy, VoxelData};
use crate::io::fsio::{atomic_write, read};
use crate::{Error, Result};
use std::path::Path;

impl<D: VoxelData> Octree<D> {
    /// The `.bt` bytes of this tree: a maximum-likelihood, pruned copy of its occupancy
    /// (OctoMap's `writeBinary`, which does the same to the tree itself before writing).
    /// Node data beyond occupancy (labels) is not part of the format and does not stop
    /// pruning.
    pub fn to_bt_bytes(&self) -> Vec<u8> {
        let mut ml = self.map_data(|d| Occupancy(d.log_odds()));
        ml.to_max_likelihood();
        let mut out = write_header(BINARY_HEADER, "OcTree", ml.size(), ml.resolution());
        if let Some(r) = ml.root() {
            ml.write_bt_node(r, &mut out);
        }
        out
    }

    fn write_bt_node(&self, id: NodeId, out: &mut Vec<u8>) {
        let mut bits = 0u16;
        for i in 0..8 {
            if let Some(c) = self.child(id, i) {
                let code: u16 = if self.has_children(c) {
                    0b11
                } else if self.params().is_occupied(self.data(c).log_odds()) {
                    0b10
                } else {
                    0b01
                };
                bits |= code << (2 * i);
            }
        }
        out.extend_from_slice(&bits.to_le_bytes());
        for i in 0..8 {
            if let Some(c) = self.child(id, i)
                && self.has_children(c)
            {
                self.write_bt_node(c, out);
            }
        }
    }

    /// Writes a `.bt` file atomically (temporary file, then rename).
    ///
    /// # Errors
    /// I/O failure; nothing is left at `path` then.
    pub fn write_bt(&self, path: impl AsRef<Path>) -> Result<()> {
        atomic_write(path, &self.to_bt_bytes())
    }

    /// Reads `.bt` bytes: free leaves get `l_min`, occupied leaves `l_max`, inner nodes the
    /// maximum of their children, as OctoMap's `readBinary` sets them.
    ///
    /// # Errors
    /// A header that is not OctoMap's, a tree type other than `OcTree`, truncated or extra
    /// data, a node count that disagrees with the header, or a tree deeper than 16 levels.
    pub fn from_bt_bytes(bytes: &[u8], params: OccupancyParams, source: &str) -> Result<Self> {
        let (header, start) = read_header(bytes, BINARY_HEADER, source)?;
        if !(header.id.is_empty() || header.id == "OcTree") {
            return Err(Error::Parse {
                source_name: source.into(),
                message: format!(
                    "tree type {:?} cannot be read from a .bt file (expected OcTree)",
                    header.id
                ),
            });
        }
        let mut tree = Octree::new(KeyCoder::new(header.resolution)?, params);
        let mut reader = BtReader {
            bytes,
            pos: start,
            source,
        };
        if header.size > 0 {
            let (root, _) = tree.ensure_root();
            reader.node(&mut tree, root, 0)?;
            tree.summarise(root);
        }
        if reader.pos != bytes.len() {
            return Err(reader.error(format!(
                "{} bytes after the tree data",
                bytes.len() - reader.pos
            )));
        }
        if tree.size() != header.size {
            return Err(reader.error(format!(
                "header says {} nodes, the data holds {}",
                header.size,
                tree.size()
            )));
        }
        Ok(tree)
    }

    /// Reads a `.bt` file (see [`Octree::from_bt_bytes`]).
    ///
    /// # Errors
    /// I/O failure or a malformed file.
    pub fn read_bt(path: impl AsRef<Path>, params: OccupancyParams) -> Result<Self> {
        let p = path.as_ref();
        Self::from_bt_bytes(&read(p)?, params, &p.display().to_string())
    }
}

struct BtReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    source: &'a str,
}

impl BtReader<'_> {
    fn error(&self, message: String) -> Error {
        Error::Parse {
            source_name: self.source.into(),
            message: format!("{message} (byte {})", self.pos),
        }
    }

    fn node<D: VoxelData>(&mut self, tree: &mut Octree<D>, id: NodeId, depth: u32) -> Result<()> {
        if depth >= TREE_DEPTH {
            return Err(self.error("a finest-level voxel is marked as having children".into()));
        }
        let Some(b) = self.bytes.get(self.pos..self.pos + 2) else {
            return Err(self.error("truncated tree data".into()));
        };
        let bits = u16::from_le_bytes([b[0], b[1]]);
        if bits == 0 && depth > 0 {
            return Err(self.error("a node marked as having children has none".into()));
        }
        self.pos += 2;
        let (lo, hi) = (tree.params().clamp_min, tree.params().clamp_max);
        let mut inner = Vec::new();
        for i in 0..8 {
            let value = match (bits >> (2 * i)) & 0b11 {
                0b00 => continue,
                0b01 => lo,
                0b10 => hi,
                _ => {
                    inner.push(i);
                    hi
                }
            };
            let c = tree.create_child(id, i);
            tree.data_mut(c).set_log_odds(value);
        }
        for i in inner {
            let c = tree.child(id, i).expect("child just created");
            self.node(tree, c, depth + 1)?;
            tree.summarise(c);
        }
        Ok(())
    }
}
