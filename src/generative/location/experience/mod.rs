//! The experience map: RatSLAM's topological-metric map as paper 003's
//! higher-level location model (§4.3, eq. 16).

use super::relax_schedule::relax_links_with;
use super::{LocationModel, MapUpdate, Move};
use crate::belief::Categorical;
use crate::generative::pose::{cosine_distance, cosine_distance_with_norms, state_norm};
use crate::geometry::Pose2;
use crate::{Error, Result};
use petgraph::Direction;
use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;
use serde::{Deserialize, Serialize};

mod config;

pub use config::ExperienceConfig;

/// The evidence of the experience map: a latent state `s` and a pose `p`
/// (pose-cell coordinates, the decoded centre of `Q(p_t)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatePose {
    /// Latent state `s` (e.g. 32-d).
    pub state: Vec<f64>,
    /// Pose `p` in the coordinates `pose_periods` refer to.
    pub pose: [f64; 3],
}

/// One node (location) of the experience map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Experience {
    /// The latent state stored at creation.
    pub state: Vec<f64>,
    /// Its norm (recomputed on load).
    #[serde(skip)]
    pub state_norm: f64,
    /// The pose (pose-cell coordinates) stored at creation.
    pub pose: [f64; 3],
    /// Position and heading in the map frame (moved by relaxation).
    pub map_pose: Pose2,
    /// Frames of evidence this node has explained (≥ 1).
    pub visits: u64,
    /// Sum of squared cosine distances of that evidence to `state`.
    pub state_sq: f64,
    /// Sum of squared pose distances of that evidence to `pose`.
    pub pose_sq: f64,
}

/// A link between two experiences: the odometric transform from the source's
/// map frame to the target's, and its Euclidean length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Link {
    /// `p_to = p_from ⊕ transform`, as measured by odometry.
    pub transform: Pose2,
    /// `‖transform.xy‖` in metres.
    pub length: f64,
}

/// The experience map (paper 003 §4.3; RatSLAM): a petgraph graph of
/// experiences (latent state, pose) joined by odometric links.
///
/// [`learn`](LocationModel::learn) matches the evidence against every node:
/// a node matches when the cosine distance of the states is below δ_s **and**
/// the pose distance below δ_p. If the current node still matches, the agent
/// stays; if another node matches, the agent moves there and, when the two
/// are not yet linked, a loop-closure link carrying the odometry since the
/// current node is added; otherwise a new node is created at the odometric
/// pose and linked to the current one. After every change, and on every
/// frame until the map has settled, [`relax_links_with`] runs `relax_loops`
/// passes of the configured schedule (RatSLAM relaxes every frame; a settled
/// map needs no more).
///
/// Localisation: `Q(l | s, p) ∝ 1 / (D_l + ε)`, with
/// `D_l = d_cos(s, s_l)/δ_s + ‖p − p_l‖/δ_p`, each term in units of its threshold.
#[derive(Debug, Clone)]
pub struct ExperienceMap {
    pub(super) cfg: ExperienceConfig,
    pub(super) graph: DiGraph<Experience, Link>,
    pub(super) current: Option<NodeIndex>,
    /// Odometry since the current node, in its map frame.
    pub(super) rel: Pose2,
    /// Largest pose movement of the last relaxation pass.
    pub(super) movement: f64,
    /// Relaxations that moved a node ([`LocationModel::revision`]); not saved.
    pub(super) revision: u64,
}

impl ExperienceMap {
    /// An empty map.
    pub fn new(cfg: ExperienceConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            graph: DiGraph::new(),
            current: None,
            rel: Pose2::default(),
            movement: 0.0,
            revision: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ExperienceConfig {
        &self.cfg
    }

    /// The underlying petgraph graph (node index = location number).
    pub fn graph(&self) -> &DiGraph<Experience, Link> {
        &self.graph
    }

    /// One node.
    pub fn node(&self, location: usize) -> Result<&Experience> {
        self.check_location(location)?;
        Ok(&self.graph[NodeIndex::new(location)])
    }

    /// Number of links.
    pub fn link_count(&self) -> usize {
        self.graph.edge_count()
    }

    /// The robot's odometric pose in the map frame: current node ⊕ odometry since.
    pub fn robot_pose(&self) -> Option<Pose2> {
        self.current
            .map(|c| self.graph[c].map_pose.compose(&self.rel))
    }

    /// The odometry since the current node, in its frame (with the heading
    /// offset of the last re-localisation): `robot_pose = map_pose(current) ⊕ this`.
    pub fn odometry_since_current(&self) -> Pose2 {
        self.rel
    }

    /// Largest pose movement in the last relaxation pass: 0 once the map has
    /// settled (for a tree, immediately).
    pub fn relaxation_movement(&self) -> f64 {
        self.movement
    }

    /// Bytes held by the map: nodes with their states, links, graph overhead.
    pub fn memory_bytes(&self) -> usize {
        let nodes: usize = self
            .graph
            .node_weights()
            .map(|e| e.state.capacity() * size_of::<f64>())
            .sum();
        nodes
            + self.graph.node_count() * size_of::<petgraph::graph::Node<Experience>>()
            + self.graph.edge_count() * size_of::<petgraph::graph::Edge<Link>>()
            + size_of::<Self>()
    }

    /// [`ExperienceMap::memory_bytes`] divided by the number of nodes (0 when empty).
    pub fn memory_per_node(&self) -> f64 {
        if self.graph.node_count() == 0 {
            0.0
        } else {
            self.memory_bytes() as f64 / self.graph.node_count() as f64
        }
    }

    /// Runs relaxation for at most `loops` passes; returns the largest pose
    /// movement of the last pass.
    pub fn relax(&mut self, loops: usize) -> f64 {
        let mut poses: Vec<Pose2> = self.graph.node_weights().map(|e| e.map_pose).collect();
        let links: Vec<(usize, usize, Pose2)> = self
            .graph
            .edge_references()
            .map(|e| (e.source().index(), e.target().index(), e.weight().transform))
            .collect();
        // endpoints come from the graph itself, so they are always in range
        let r = relax_links_with(
            self.cfg.relax_schedule,
            &mut poses,
            &links,
            self.cfg.correction,
            loops,
            self.cfg.relax_tolerance,
        )
        .unwrap_or(f64::INFINITY);
        // a node moved by at least the settling tolerance is a changed location
        let mut moved = false;
        for (e, p) in self.graph.node_weights_mut().zip(poses) {
            moved |= e.map_pose.distance(&p) >= self.cfg.relax_tolerance;
            e.map_pose = p;
        }
        self.revision += u64::from(moved);
        self.movement = r;
        r
    }

    fn check_evidence(&self, e: &StatePose) -> Result<f64> {
        let n = state_norm(&e.state, "experience state")?;
        if let Some(first) = self.graph.node_weights().next()
            && first.state.len() != e.state.len()
        {
            return Err(Error::Shape {
                what: "experience state".into(),
                expected: format!("{} entries", first.state.len()),
                found: format!("{} entries", e.state.len()),
            });
        }
        if let Some(i) = e.pose.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidValue {
                what: "experience pose".into(),
                index: format!("[{i}]"),
                value: e.pose[i].to_string(),
                reason: "poses must be finite".into(),
            });
        }
        Ok(n)
    }

    /// Cosine and pose distance of the evidence to every node.
    fn distances(&self, e: &StatePose, norm: f64) -> impl Iterator<Item = (usize, f64, f64)> + '_ {
        let pose = e.pose;
        let state = e.state.clone();
        self.graph.node_weights().enumerate().map(move |(i, n)| {
            (
                i,
                cosine_distance_with_norms(&state, norm, &n.state, n.state_norm),
                self.cfg.pose_distance(&pose, &n.pose),
            )
        })
    }

    /// The match of eq. 16's map update: `(ds, dp)` of node `current` when
    /// it matches (both distances below their thresholds), and the best
    /// matching node `(index, ds, dp, D)` by combined distance `D`.
    #[allow(clippy::type_complexity)]
    fn matches(
        &self,
        evidence: &StatePose,
        norm: f64,
        current: usize,
    ) -> (Option<(f64, f64)>, Option<(usize, f64, f64, f64)>) {
        let (ts, tp) = (self.cfg.state_threshold, self.cfg.pose_threshold);
        let mut best: Option<(usize, f64, f64, f64)> = None;
        let mut current_match = None;
        for (i, ds, dp) in self.distances(evidence, norm) {
            if ds < ts && dp < tp {
                if i == current {
                    current_match = Some((ds, dp));
                }
                let d = self.combined(ds, dp);
                if best.is_none_or(|b| d < b.3) {
                    best = Some((i, ds, dp, d));
                }
            }
        }
        (current_match, best)
    }

    /// [`learn`](LocationModel::learn) with the robot's pose relative to a
    /// node it re-localises to supplied by `refine(node, guess)`: `guess` is
    /// the map's own, `(0, 0, φ)` (standing on the node, with the pose-cell
    /// heading offset, see [`ExperienceConfig::relative_heading`]); `refine`
    /// returns it unchanged or a better estimate, e.g. from aligning the
    /// current range scan with the one stored at the node
    /// ([`match_scans`](crate::generative::pose::match_scans)). The loop-closure
    /// link then carries `rel ⊕ offset⁻¹` and the odometry since the node
    /// starts at `offset`.
    pub fn learn_refined(
        &mut self,
        evidence: &StatePose,
        motion: &Pose2,
        mut refine: impl FnMut(usize, Pose2) -> Pose2,
    ) -> Result<MapUpdate> {
        let norm = self.check_evidence(evidence)?;
        if !motion.is_finite() {
            return Err(Error::InvalidValue {
                what: "experience map motion".into(),
                index: String::new(),
                value: format!("{motion:?}"),
                reason: "odometry must be finite".into(),
            });
        }
        let Some(cur) = self.current else {
            let n = self.add_node(evidence, norm, Pose2::default());
            self.current = Some(n);
            self.rel = Pose2::default();
            return Ok(MapUpdate {
                location: n.index(),
                created: true,
                linked: false,
                loop_closure: false,
            });
        };
        self.rel = self.rel.compose(motion);
        let (current_match, best) = self.matches(evidence, norm, cur.index());
        let mut update = MapUpdate {
            location: cur.index(),
            created: false,
            linked: false,
            loop_closure: false,
        };
        let visit = |e: &mut Experience, ds: f64, dp: f64| {
            e.visits += 1;
            e.state_sq += ds * ds;
            e.pose_sq += dp * dp;
        };
        if let Some((ds, dp)) = current_match {
            visit(&mut self.graph[cur], ds, dp);
        } else if let Some((i, ds, dp, _)) = best {
            let to = NodeIndex::new(i);
            // the robot faces the node's heading plus its pose-cell offset
            let phi = self
                .cfg
                .relative_heading(&evidence.pose, &self.graph[to].pose);
            let offset = refine(i, Pose2::new(0.0, 0.0, phi));
            if !self.linked(cur, to) {
                // p_to = p_cur ⊕ rel ⊕ offset⁻¹
                let t = self.rel.compose(&Pose2::default().relative_to(&offset));
                self.graph.add_edge(
                    cur,
                    to,
                    Link {
                        transform: t,
                        length: t.norm(),
                    },
                );
                update.linked = true;
                update.loop_closure = true;
            }
            visit(&mut self.graph[to], ds, dp);
            self.current = Some(to);
            self.rel = offset;
            update.location = i;
        } else {
            let t = self.rel;
            let map_pose = self.graph[cur].map_pose.compose(&t);
            let n = self.add_node(evidence, norm, map_pose);
            self.graph.add_edge(
                cur,
                n,
                Link {
                    transform: t,
                    length: t.norm(),
                },
            );
            self.current = Some(n);
            self.rel = Pose2::default();
            update.location = n.index();
            update.created = true;
            update.linked = true;
        }
        if update.linked || self.movement >= self.cfg.relax_tolerance {
            self.relax(self.cfg.relax_loops);
        }
        Ok(update)
    }

    /// Shortcut links: joins every two nodes whose relaxed map positions are
    /// less than `radius` (m) apart, that are not linked yet and that
    /// `verify(from, to, transform)` accepts, by a link carrying the present
    /// relaxed transform `map_pose(to) ⊖ map_pose(from)`; returns how many
    /// were added. RatSLAM links only what was driven in sequence or closed
    /// by a view match, so one place passed at two headings (a corner taken
    /// once westward and once southward) stays two disconnected nodes and
    /// `G_high` routes round the building between them. The proximity factor
    /// alone would link through racks, hence the second factor (paper 000's
    /// two-factor edge verification: proximity plus a geometric check, e.g.
    /// [`Scan::path_seen_free`](crate::generative::pose::Scan::path_seen_free)
    /// on the scans stored at the nodes). The links agree with the relaxed
    /// poses, so relaxation leaves the map where it is. `O(n²)` pairs.
    pub fn link_nearby(
        &mut self,
        radius: f64,
        mut verify: impl FnMut(usize, usize, &Pose2) -> bool,
    ) -> Result<usize> {
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(Error::Config(format!(
                "shortcut radius {radius} must be finite and ≥ 0"
            )));
        }
        let n = self.graph.node_count();
        let mut added = 0;
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (NodeIndex::new(i), NodeIndex::new(j));
                let (pa, pb) = (self.graph[a].map_pose, self.graph[b].map_pose);
                if pa.distance(&pb) >= radius || self.linked(a, b) {
                    continue;
                }
                let t = pb.relative_to(&pa);
                if verify(i, j, &t) {
                    self.graph.add_edge(
                        a,
                        b,
                        Link {
                            transform: t,
                            length: t.norm(),
                        },
                    );
                    added += 1;
                }
            }
        }
        Ok(added)
    }

    /// Tracking on a frozen map: the node the robot would be re-localised to
    /// by [`learn`](LocationModel::learn) with `anchor` as the current node,
    /// and the robot's heading relative to it (radians, see
    /// [`ExperienceConfig::relative_heading`]). `None` while the anchor still
    /// matches, or when nothing matches (where `learn` would add a node). The
    /// robot's map pose is then `map_pose(node) ⊕ (0, 0, φ)`, as after a
    /// re-localisation in `learn`: RatSLAM's way of keeping the map-frame
    /// pose from drifting while navigating.
    pub fn track(&self, evidence: &StatePose, anchor: usize) -> Result<Option<(usize, f64)>> {
        let norm = self.check_evidence(evidence)?;
        self.check_location(anchor)?;
        let (current_match, best) = self.matches(evidence, norm, anchor);
        if current_match.is_some() {
            return Ok(None);
        }
        Ok(best.map(|(i, ..)| {
            let n = &self.graph[NodeIndex::new(i)];
            (i, self.cfg.relative_heading(&evidence.pose, &n.pose))
        }))
    }

    fn combined(&self, ds: f64, dp: f64) -> f64 {
        ds / self.cfg.state_threshold + dp / self.cfg.pose_threshold
    }

    fn add_node(&mut self, e: &StatePose, norm: f64, map_pose: Pose2) -> NodeIndex {
        self.graph.add_node(Experience {
            state: e.state.clone(),
            state_norm: norm,
            pose: e.pose,
            map_pose,
            visits: 1,
            state_sq: 0.0,
            pose_sq: 0.0,
        })
    }

    fn linked(&self, a: NodeIndex, b: NodeIndex) -> bool {
        self.graph.find_edge(a, b).is_some() || self.graph.find_edge(b, a).is_some()
    }
}

impl LocationModel for ExperienceMap {
    type Evidence = StatePose;
    type Motion = Pose2;
    /// A latent state `s`.
    type View = [f64];

    fn len(&self) -> usize {
        self.graph.node_count()
    }

    fn current(&self) -> Option<usize> {
        self.current.map(|c| c.index())
    }

    fn localise(&self, evidence: &StatePose) -> Result<Categorical> {
        let norm = self.check_evidence(evidence)?;
        if self.graph.node_count() == 0 {
            return Err(Error::Config("cannot localise in an empty map".into()));
        }
        let eps = self.cfg.distance_floor;
        let w: Vec<f64> = self
            .distances(evidence, norm)
            .map(|(_, ds, dp)| 1.0 / (self.combined(ds, dp) + eps))
            .collect();
        let s: f64 = w.iter().sum();
        Categorical::new(w.into_iter().map(|v| v / s).collect())
    }

    /// The number of relaxations that moved a node's map position by at least the
    /// settling tolerance `relax_tolerance` (distances, and so routes and costs,
    /// changed); counted from 0 for a map built or loaded here.
    fn revision(&self) -> u64 {
        self.revision
    }

    /// `Q(l | s) ∝ 1 / (d_cos(s, s_l)/δ_s + ε)`: the state term of [`Self::localise`].
    fn recognise(&self, view: &[f64]) -> Result<Categorical> {
        if self.graph.node_count() == 0 {
            return Err(Error::Config(
                "cannot recognise a view in an empty map".into(),
            ));
        }
        let (ts, eps) = (self.cfg.state_threshold, self.cfg.distance_floor);
        let w = self
            .graph
            .node_weights()
            .map(|n| Ok(1.0 / (cosine_distance(view, &n.state)? / ts + eps)))
            .collect::<Result<Vec<f64>>>()?;
        let s: f64 = w.iter().sum();
        Categorical::new(w.into_iter().map(|v| v / s).collect())
    }

    fn learn(&mut self, evidence: &StatePose, motion: &Pose2) -> Result<MapUpdate> {
        self.learn_refined(evidence, motion, |_, guess| guess)
    }

    fn moves(&self, location: usize) -> Result<Vec<Move>> {
        self.check_location(location)?;
        let n = NodeIndex::new(location);
        let mut out: Vec<Move> = Vec::new();
        for dir in [Direction::Outgoing, Direction::Incoming] {
            for e in self.graph.edges_directed(n, dir) {
                let to = if dir == Direction::Outgoing {
                    e.target()
                } else {
                    e.source()
                };
                if to == n {
                    continue;
                }
                match out.iter_mut().find(|m| m.to == to.index()) {
                    Some(m) => m.length = m.length.min(e.weight().length),
                    None => out.push(Move {
                        from: location,
                        to: to.index(),
                        length: e.weight().length,
                    }),
                }
            }
        }
        out.sort_by_key(|m| m.to);
        Ok(out)
    }

    fn expected_evidence(&self, location: usize) -> Result<StatePose> {
        let e = self.node(location)?;
        Ok(StatePose {
            state: e.state.clone(),
            pose: e.pose,
        })
    }

    /// Mean squared deviation of the evidence this node explained from its
    /// stored `(s, p)`, each in units of its threshold squared:
    /// `E[d_cos²]/δ_s² + E[d_p²]/δ_p²` (0 for a node seen once).
    fn ambiguity(&self, location: usize) -> Result<f64> {
        let e = self.node(location)?;
        let n = e.visits.max(1) as f64;
        Ok(e.state_sq / n / self.cfg.state_threshold.powi(2)
            + e.pose_sq / n / self.cfg.pose_threshold.powi(2))
    }

    fn distance(&self, a: usize, b: usize) -> Result<f64> {
        Ok(self.node(a)?.map_pose.distance(&self.node(b)?.map_pose))
    }
}
