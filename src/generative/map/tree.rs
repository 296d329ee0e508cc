//! The octree itself: node storage, search and the single-voxel update with OctoMap's
//! expansion and pruning rules (Hornung et al. 2013, §3.3–3.4), generic over node data.

use super::key::{KeyCoder, OcTreeKey, TREE_DEPTH};
use super::params::OccupancyParams;
use super::voxel::VoxelData;
use std::collections::HashMap;

/// Index of a node in the tree's storage.
pub type NodeId = u32;
const NONE: u32 = u32::MAX;

#[derive(Clone, Debug)]
pub(crate) struct Node<D> {
    pub(crate) data: D,
    /// First of eight consecutive child slots, or `NONE`.
    pub(crate) block: u32,
    /// Which of the eight slots hold a child.
    pub(crate) mask: u8,
}

impl<D: Default> Default for Node<D> {
    fn default() -> Self {
        Self {
            data: D::default(),
            block: NONE,
            mask: 0,
        }
    }
}

/// An occupancy octree of fixed depth 16 whose structure, values and pruning follow OctoMap's
/// `OccupancyOcTreeBase` exactly, so that the same scans give the same tree leaf for leaf.
///
/// Children are allocated eight at a time in one arena (`Vec`), freed blocks are reused; a
/// node is a leaf when it has no children. A pruned leaf above the finest depth stands for
/// all the voxels below it.
#[derive(Clone, Debug)]
pub struct Octree<D> {
    coder: KeyCoder,
    params: OccupancyParams,
    pub(crate) nodes: Vec<Node<D>>,
    free_blocks: Vec<u32>,
    pub(crate) root: Option<NodeId>,
    /// Number of live nodes.
    live: usize,
    /// Finest keys whose occupancy changed since the last reset (`true`: newly created),
    /// when change detection is on.
    changes: Option<HashMap<OcTreeKey, bool>>,
}

impl<D: VoxelData> Octree<D> {
    /// An empty tree of the given voxel coder and sensor model.
    pub fn new(coder: KeyCoder, params: OccupancyParams) -> Self {
        Self {
            coder,
            params,
            nodes: Vec::new(),
            free_blocks: Vec::new(),
            root: None,
            live: 0,
            changes: None,
        }
    }

    /// The voxel coder (resolution, key conversions).
    pub fn coder(&self) -> &KeyCoder {
        &self.coder
    }

    /// The occupancy sensor model.
    pub fn params(&self) -> &OccupancyParams {
        &self.params
    }

    /// Voxel edge length (m).
    pub fn resolution(&self) -> f64 {
        self.coder.resolution()
    }

    /// The root node, if the tree is not empty.
    pub fn root(&self) -> Option<NodeId> {
        self.root
    }

    /// A node's data.
    #[inline]
    pub fn data(&self, id: NodeId) -> &D {
        &self.nodes[id as usize].data
    }

    /// Whether a node has any child.
    #[inline]
    pub fn has_children(&self, id: NodeId) -> bool {
        self.nodes[id as usize].mask != 0
    }

    /// The child `i` (0–7) of a node, if it exists.
    #[inline]
    pub fn child(&self, id: NodeId, i: usize) -> Option<NodeId> {
        let n = &self.nodes[id as usize];
        (n.mask & (1 << i) != 0).then(|| n.block + i as u32)
    }

    /// Number of nodes, inner and leaf (OctoMap's `size()`).
    pub fn size(&self) -> usize {
        self.live
    }

    /// Bytes held by the node storage (capacity included).
    pub fn memory_usage(&self) -> usize {
        std::mem::size_of::<Self>() + self.nodes.capacity() * std::mem::size_of::<Node<D>>()
    }

    /// Removes every node.
    pub fn clear(&mut self) {
        self.nodes.clear();
        self.free_blocks.clear();
        self.root = None;
        self.live = 0;
    }

    /// The deepest node on the path to a finest key, if the path is known: a finest leaf, or
    /// a pruned leaf above it. `None` when the voxel is unknown (OctoMap's `search`).
    pub fn search(&self, key: OcTreeKey) -> Option<(NodeId, u32)> {
        self.search_to(key, TREE_DEPTH)
    }

    /// [`Octree::search`] stopping at `depth`.
    pub fn search_to(&self, key: OcTreeKey, depth: u32) -> Option<(NodeId, u32)> {
        let mut id = self.root?;
        for d in 0..depth.min(TREE_DEPTH) {
            match self.child(id, key.child_index(TREE_DEPTH - 1 - d)) {
                Some(c) => id = c,
                None if !self.has_children(id) => return Some((id, d)),
                None => return None,
            }
        }
        Some((id, depth.min(TREE_DEPTH)))
    }

    /// The node at a metric point, if known.
    pub fn search_point(&self, p: [f32; 3]) -> Option<(NodeId, u32)> {
        self.search(self.coder.point_to_key(p)?)
    }

    fn alloc_block(&mut self) -> u32 {
        if let Some(b) = self.free_blocks.pop() {
            return b;
        }
        let b = self.nodes.len() as u32;
        self.nodes.resize_with(self.nodes.len() + 8, Node::default);
        b
    }

    pub(crate) fn create_child(&mut self, id: NodeId, i: usize) -> NodeId {
        if self.nodes[id as usize].block == NONE {
            let b = self.alloc_block();
            self.nodes[id as usize].block = b;
        }
        let n = &mut self.nodes[id as usize];
        n.mask |= 1 << i;
        self.live += 1;
        let c = n.block + i as u32;
        self.nodes[c as usize] = Node::default();
        c
    }

    /// The root, created if the tree is empty; `true` when it was just created.
    pub(crate) fn ensure_root(&mut self) -> (NodeId, bool) {
        if let Some(r) = self.root {
            return (r, false);
        }
        if self.nodes.is_empty() {
            self.nodes.push(Node::default());
        }
        self.nodes[0] = Node::default();
        self.root = Some(0);
        self.live = 1;
        (0, true)
    }

    /// A node's data, mutable (callers keep the summaries of inner nodes true).
    #[inline]
    pub(crate) fn data_mut(&mut self, id: NodeId) -> &mut D {
        &mut self.nodes[id as usize].data
    }

    /// Gives a leaf eight children holding its data (OctoMap's `expandNode`).
    pub(crate) fn expand(&mut self, id: NodeId) {
        let data = self.nodes[id as usize].data.clone();
        for i in 0..8 {
            let c = self.create_child(id, i);
            self.nodes[c as usize].data = data.clone();
        }
    }

    /// Replaces eight equal leaf children by their parent (OctoMap's `pruneNode`); returns
    /// whether it did.
    pub(crate) fn prune(&mut self, id: NodeId) -> bool {
        let n = &self.nodes[id as usize];
        if n.mask != 0xff {
            return false;
        }
        let b = n.block as usize;
        let first = &self.nodes[b];
        let collapsible = self.nodes[b..b + 8]
            .iter()
            .all(|c| c.mask == 0 && c.data == first.data);
        if !collapsible {
            return false;
        }
        let data = first.data.clone();
        let n = &mut self.nodes[id as usize];
        n.data = data;
        n.mask = 0;
        self.free_blocks.push(n.block);
        n.block = NONE;
        self.live -= 8;
        true
    }

    /// Recomputes an inner node's summary from its children.
    pub(crate) fn summarise(&mut self, id: NodeId) {
        let n = &self.nodes[id as usize];
        let (b, mask) = (n.block as usize, n.mask);
        let kids: [Option<&D>; 8] =
            std::array::from_fn(|i| (mask & (1 << i) != 0).then(|| &self.nodes[b + i].data));
        let s = D::summarise(kids);
        self.nodes[id as usize].data = s;
    }

    /// Applies `f` to the finest leaf of `key`, creating or expanding nodes on the way, then
    /// prunes and re-summarises the path bottom-up (OctoMap's `updateNodeRecurs`, eager).
    /// `f` receives the leaf data and whether the leaf was just created.
    pub fn update_with(&mut self, key: OcTreeKey, f: impl FnOnce(&mut D, bool)) {
        let (root, mut just_created) = self.ensure_root();
        let mut path = [0 as NodeId; TREE_DEPTH as usize];
        let mut id = root;
        for d in 0..TREE_DEPTH {
            let pos = key.child_index(TREE_DEPTH - 1 - d);
            path[d as usize] = id;
            id = match self.child(id, pos) {
                Some(c) => {
                    just_created = false;
                    c
                }
                None if !self.has_children(id) && !just_created => {
                    self.expand(id);
                    just_created = false;
                    self.nodes[id as usize].block + pos as u32
                }
                None => {
                    just_created = true;
                    self.create_child(id, pos)
                }
            };
        }
        let was_occupied = self
            .params
            .is_occupied(self.nodes[id as usize].data.log_odds());
        f(&mut self.nodes[id as usize].data, just_created);
        if let Some(changes) = &mut self.changes {
            let now = self
                .params
                .is_occupied(self.nodes[id as usize].data.log_odds());
            record_change(changes, key, just_created, was_occupied != now);
        }
        for &p in path.iter().rev() {
            if !self.prune(p) {
                self.summarise(p);
            }
        }
    }

    /// Records a finest voxel's change when change detection is on.
    #[inline]
    pub(crate) fn note_change(&mut self, key: OcTreeKey, created: bool, flipped: bool) {
        if let Some(changes) = &mut self.changes {
            record_change(changes, key, created, flipped);
        }
    }

    /// Adds `update` to the log-odds of a finest voxel with clamping, skipping updates that
    /// cannot change it (OctoMap's `updateNode(key, log_odds_update)`).
    pub fn update_log_odds(&mut self, key: OcTreeKey, update: f32) {
        if let Some((id, _)) = self.search(key)
            && !self.params.changes(self.data(id).log_odds(), update)
        {
            return;
        }
        let params = self.params;
        self.update_with(key, |d, _| {
            d.set_log_odds(params.apply(d.log_odds(), update))
        });
    }

    /// Integrates a hit (`occupied`) or a miss at a finest voxel.
    pub fn update_occupied(&mut self, key: OcTreeKey, occupied: bool) {
        let u = if occupied {
            self.params.hit
        } else {
            self.params.miss
        };
        self.update_log_odds(key, u);
    }

    /// Occupancy probability of the voxel at `key`, `None` when unknown.
    pub fn occupancy(&self, key: OcTreeKey) -> Option<f64> {
        self.search(key)
            .map(|(id, _)| super::params::probability(self.data(id).log_odds() as f64))
    }

    /// Turns on (or resets) change detection: from now on every finest voxel whose
    /// occupancy state flips, or that is created, is recorded (OctoMap's
    /// `enableChangeDetection`).
    pub fn enable_change_detection(&mut self) {
        self.changes = Some(HashMap::new());
    }

    /// The voxels recorded since change detection was enabled or last reset, sorted, each
    /// with `true` when it was newly created.
    pub fn changed_keys(&self) -> Vec<(OcTreeKey, bool)> {
        let mut v: Vec<_> = self
            .changes
            .iter()
            .flatten()
            .map(|(k, b)| (*k, *b))
            .collect();
        v.sort();
        v
    }

    /// Forgets the recorded changes (detection stays on).
    pub fn reset_change_detection(&mut self) {
        if let Some(c) = &mut self.changes {
            c.clear();
        }
    }

    /// Sets every node to its maximum-likelihood value (`l_max` if occupied, else `l_min`)
    /// and prunes, as OctoMap does before writing a `.bt` file.
    pub fn to_max_likelihood(&mut self) {
        let p = self.params;
        for n in &mut self.nodes {
            let l = if p.is_occupied(n.data.log_odds()) {
                p.clamp_max
            } else {
                p.clamp_min
            };
            n.data.set_log_odds(l);
        }
        self.prune_all();
    }

    /// The same tree with every node's data mapped by `f` (not pruned again).
    pub fn map_data<E: VoxelData>(&self, f: impl Fn(&D) -> E) -> Octree<E> {
        Octree {
            coder: self.coder,
            params: self.params,
            nodes: self
                .nodes
                .iter()
                .map(|n| Node {
                    data: f(&n.data),
                    block: n.block,
                    mask: n.mask,
                })
                .collect(),
            free_blocks: self.free_blocks.clone(),
            root: self.root,
            live: self.live,
            changes: None,
        }
    }

    /// Prunes every collapsible node, bottom-up (OctoMap's `prune`).
    pub fn prune_all(&mut self) {
        if let Some(r) = self.root {
            self.prune_recursive(r);
        }
    }

    fn prune_recursive(&mut self, id: NodeId) {
        for i in 0..8 {
            if let Some(c) = self.child(id, i)
                && self.has_children(c)
            {
                self.prune_recursive(c);
            }
        }
        self.prune(id);
    }
}

/// OctoMap's bookkeeping of changed keys: a new voxel is recorded as new; a flip of an old
/// voxel is recorded, and a second flip cancels the first.
fn record_change(
    changes: &mut HashMap<OcTreeKey, bool>,
    key: OcTreeKey,
    created: bool,
    flipped: bool,
) {
    if created {
        changes.insert(key, true);
    } else if flipped {
        match changes.get(&key) {
            None => {
                changes.insert(key, false);
            }
            Some(false) => {
                changes.remove(&key);
            }
            Some(true) => {}
        }
    }
}
