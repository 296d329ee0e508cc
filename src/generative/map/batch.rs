//! Many voxel updates in one descent: the keys of a scan, in Morton order, are split among
//! the children of each node they pass, so every inner node on their paths is visited,
//! pruned and summarised once instead of once per key. The tree that results is the one
//! the key-by-key update ([`Octree::update_log_odds`]) gives: leaf values do not depend on
//! the order of updates to distinct voxels, and each touched node is checked for pruning
//! after its last change.

use super::key::{OcTreeKey, TREE_DEPTH};
use super::tree::{NodeId, Octree};
use super::voxel::VoxelData;

impl<D: VoxelData> Octree<D> {
    /// Adds each `(key, update)` log-odds update (distinct keys, in Morton order) with
    /// clamping, as [`Octree::update_log_odds`] would one by one.
    ///
    /// # Panics
    /// In debug builds, when the keys are not strictly increasing in Morton order.
    pub fn update_sorted(&mut self, updates: &[(OcTreeKey, f32)]) {
        debug_assert!(
            updates
                .windows(2)
                .all(|w| w[0].0.morton() < w[1].0.morton())
        );
        if updates.is_empty() {
            return;
        }
        let (root, created) = self.ensure_root();
        self.update_subtree(root, 0, created, updates);
    }

    fn update_subtree(
        &mut self,
        id: NodeId,
        depth: u32,
        just_created: bool,
        updates: &[(OcTreeKey, f32)],
    ) {
        if depth == TREE_DEPTH {
            let (key, delta) = updates[0];
            let params = *self.params();
            let before = self.data(id).log_odds();
            let after = params.apply(before, delta);
            self.data_mut(id).set_log_odds(after);
            self.note_change(
                key,
                just_created,
                params.is_occupied(before) != params.is_occupied(after),
            );
            return;
        }
        let level = TREE_DEPTH - 1 - depth;
        let mut rest = updates;
        while let Some(&(first, _)) = rest.first() {
            let pos = first.child_index(level);
            let n = rest
                .iter()
                .position(|(k, _)| k.child_index(level) != pos)
                .unwrap_or(rest.len());
            let (group, tail) = rest.split_at(n);
            rest = tail;
            let (child, created) = match self.child(id, pos) {
                Some(c) => (c, false),
                None if !self.has_children(id) && !just_created => {
                    // A pruned leaf: skip updates that push it further against its clamp
                    // (OctoMap's early abort), else expand it.
                    let value = self.data(id).log_odds();
                    if !group.iter().any(|(_, d)| self.params().changes(value, *d)) {
                        continue;
                    }
                    self.expand(id);
                    (self.child(id, pos).expect("expanded"), false)
                }
                None => (self.create_child(id, pos), true),
            };
            if !created && !self.has_children(child) && depth + 1 < TREE_DEPTH {
                // An existing pruned leaf below: same early abort.
                let value = self.data(child).log_odds();
                if !group.iter().any(|(_, d)| self.params().changes(value, *d)) {
                    continue;
                }
            }
            self.update_subtree(child, depth + 1, created, group);
        }
        if !self.prune(id) {
            self.summarise(id);
        }
    }
}
