//! What a node of the octree holds: occupancy alone (OctoMap's `OcTreeNode`) or occupancy
//! with fused semantic labels.

/// The data of one octree node. Leaves hold measurements; an inner node holds a summary of
/// its children (OctoMap: the maximum child occupancy, a conservative bound). Eight sibling
/// leaves that compare equal are pruned into their parent.
pub trait VoxelData: Clone + PartialEq + Default {
    /// Occupancy in log-odds.
    fn log_odds(&self) -> f32;
    /// Sets the occupancy in log-odds.
    fn set_log_odds(&mut self, log_odds: f32);
    /// The summary an inner node holds of its existing children.
    fn summarise(children: [Option<&Self>; 8]) -> Self;
}

/// The child of maximum log-odds (the first on ties), as OctoMap's `getMaxChildLogOdds`.
pub(crate) fn max_child<D: VoxelData>(children: [Option<&D>; 8]) -> Option<&D> {
    let mut best: Option<&D> = None;
    for c in children.into_iter().flatten() {
        if best.is_none_or(|b| c.log_odds() > b.log_odds()) {
            best = Some(c);
        }
    }
    best
}

/// Occupancy only: one `f32` log-odds, OctoMap's `OcTreeNode`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Occupancy(pub f32);

impl VoxelData for Occupancy {
    #[inline]
    fn log_odds(&self) -> f32 {
        self.0
    }
    #[inline]
    fn set_log_odds(&mut self, log_odds: f32) {
        self.0 = log_odds;
    }
    fn summarise(children: [Option<&Self>; 8]) -> Self {
        max_child(children).copied().unwrap_or_default()
    }
}
