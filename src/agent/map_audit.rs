//! Ground-truth audit of a topological map built in a simulated world (paper 000's wrong
//! edges): where each node really was when its pose `l_i` was set, and which edges join
//! nodes that are in truth farther apart than `d_th` or separated by an obstacle.

use crate::generative::location::{LocationModel, MapUpdate, TopologicalMap};
use crate::geometry::{Pose2, Vec2};
use crate::world::scene::Scene;
use crate::world::topdown::GraphOverlay;
use serde::{Deserialize, Serialize};

/// True positions of a map's nodes, kept in step with the map.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MapTruth {
    stamps: Vec<u64>,
    positions: Vec<Vec2>,
}

impl MapTruth {
    /// An empty record.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records the true pose for the node `update` placed the agent at, when that node was
    /// just created or replaced (its creation stamp changed); a localisation leaves it.
    pub fn record(&mut self, map: &TopologicalMap, update: &MapUpdate, true_pose: &Pose2) {
        let i = update.location;
        let Ok(node) = map.node(i) else { return };
        if i >= self.stamps.len() {
            self.stamps.resize(i + 1, u64::MAX);
            self.positions.resize(i + 1, Vec2::new(f64::NAN, f64::NAN));
        }
        if self.stamps[i] != node.created {
            self.stamps[i] = node.created;
            self.positions[i] = true_pose.position();
        }
    }

    /// The true position of node `i` (`None` for a node never recorded).
    pub fn position(&self, i: usize) -> Option<Vec2> {
        self.positions.get(i).copied().filter(|p| p.x.is_finite())
    }

    /// All recorded positions, by node.
    pub fn positions(&self) -> &[Vec2] {
        &self.positions
    }
}

/// Why an edge is wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WrongEdge {
    /// The nodes are in truth farther apart than `d_th`.
    TooLong,
    /// The straight segment between them crosses an obstacle (a wall).
    Blocked,
}

/// The audit of every edge.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EdgeAudit {
    /// Edges in the map.
    pub edges: usize,
    /// The wrong ones and why (too long takes precedence).
    pub wrong: Vec<(usize, usize, WrongEdge)>,
}

impl EdgeAudit {
    /// Wrong edges of either kind.
    pub fn wrong_count(&self) -> usize {
        self.wrong.len()
    }
}

/// True when the segment `a → b` passes through a blocking object (sampled every 2 cm).
pub fn segment_blocked(scene: &Scene, a: Vec2, b: Vec2) -> bool {
    let n = ((a.dist(b) / 0.02).ceil() as usize).max(1);
    (0..=n).any(|k| scene.clearance(a + (b - a).scale(k as f64 / n as f64)).0 <= 0.0)
}

/// Audits every edge of `map` against the true node positions in `scene`.
pub fn audit_edges(map: &TopologicalMap, truth: &MapTruth, scene: &Scene) -> EdgeAudit {
    let d_th = map.config().distance_threshold;
    let mut audit = EdgeAudit::default();
    for (a, b) in map.edges() {
        audit.edges += 1;
        let (Some(pa), Some(pb)) = (truth.position(a), truth.position(b)) else {
            continue;
        };
        if pa.dist(pb) > d_th {
            audit.wrong.push((a, b, WrongEdge::TooLong));
        } else if segment_blocked(scene, pa, pb) {
            audit.wrong.push((a, b, WrongEdge::Blocked));
        }
    }
    audit
}

/// The map drawn at the nodes' true positions, wrong edges flagged (for
/// [`topdown`](crate::world::topdown)).
pub fn graph_overlay(map: &TopologicalMap, truth: &MapTruth, audit: &EdgeAudit) -> GraphOverlay {
    let nodes = (0..map.len())
        .map(|i| truth.position(i).unwrap_or(Vec2::new(f64::NAN, f64::NAN)))
        .collect();
    let edges = map
        .edges()
        .map(|(a, b)| (a, b, audit.wrong.iter().any(|w| (w.0, w.1) == (a, b))))
        .collect();
    GraphOverlay { nodes, edges }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::location::{StatePose, TopologicalConfig};
    use crate::world::scenes::room;

    fn unit(i: usize) -> Vec<f64> {
        let mut v = vec![0.0; 8];
        v[i] = 1.0;
        v
    }

    #[test]
    fn audit_flags_long_and_blocked_edges() {
        let scene = room();
        // the room's table blocks the segment between (1, 2) and (3, 2)
        assert!(segment_blocked(
            &scene,
            Vec2::new(1.0, 2.0),
            Vec2::new(3.0, 2.0)
        ));
        assert!(!segment_blocked(
            &scene,
            Vec2::new(0.5, 0.5),
            Vec2::new(1.0, 0.5)
        ));

        let mut map = TopologicalMap::new(TopologicalConfig::default()).unwrap();
        let mut truth = MapTruth::new();
        // odometry says 0.8 m steps; the truth drifted: the third node is 1.6 m from the
        // second and the second edge is too long in truth
        let steps = [
            (unit(0), [0.0, 0.0], Vec2::new(0.5, 0.5)),
            (unit(1), [0.8, 0.0], Vec2::new(1.2, 0.5)),
            (unit(2), [1.6, 0.0], Vec2::new(2.8, 0.5)),
        ];
        for (h, xy, true_xy) in steps {
            let e = StatePose {
                state: h,
                pose: [xy[0], xy[1], 0.0],
            };
            let up = map.learn(&e, &Pose2::default()).unwrap();
            truth.record(&map, &up, &Pose2::new(true_xy.x, true_xy.y, 0.0));
        }
        // a localisation at node 1 does not move its true position
        let e = StatePose {
            state: unit(1),
            pose: [0.9, 0.0, 0.0],
        };
        let up = map.learn(&e, &Pose2::default()).unwrap();
        truth.record(&map, &up, &Pose2::new(2.0, 2.0, 0.0));
        assert_eq!(truth.position(1), Some(Vec2::new(1.2, 0.5)));
        let audit = audit_edges(&map, &truth, &scene);
        assert_eq!(audit.edges, 2);
        assert_eq!(audit.wrong, vec![(1, 2, WrongEdge::TooLong)]);
        let g = graph_overlay(&map, &truth, &audit);
        assert_eq!(g.nodes.len(), 3);
        assert!(g.edges.contains(&(1, 2, true)) && g.edges.contains(&(0, 1, false)));
    }
}
