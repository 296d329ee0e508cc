//! The two-factor topological memory of paper 000 (§III-B, Algorithm 1) as a
//! [`LocationModel`].
//!
//! Each node `v_i` holds an observation embedding `h_i` and an odometry position
//! `l_i`. A frame with embedding `h_t` at odometry pose `l_t` is verified by two
//! factors, perceptual similarity `s_i = cos(h_i, h_t)` and spatial distance
//! `d_i = ‖l_i − l_t‖`, with `k = argmax S`, `k' = argmin D`:
//!
//! * `s_k ≥ s_th` and `d_k ≤ d_th` — localised at `v_k`; `h_k ← h_t`; edge `(v_k, v_n)`.
//! * `s_k ≥ s_th` but `d_k > d_th` — a look-alike far away (aliasing): localised at the
//!   nearest node `v_k'` by odometry, `h_k' ← h_t`, no edge.
//! * `s_k < s_th` — a new place: a node and an edge `(v_t, v_n)`, unless `M` nodes already
//!   lie within `B` of `l_t`; then `v_t` replaces the earliest created of them.
//!
//! No edge is ever longer than `d_th` (rule a of §III-B-2). Positions are metric
//! (metres), headings in radians; the heading is kept as the node's expected pose but
//! takes no part in the two factors, so one place seen at two headings stays one node
//! when its embedding is heading-tolerant (as the paper's `F_sim` is trained to be).

use super::{LocationModel, MapUpdate, Move, StatePose};
use crate::belief::Categorical;
use crate::generative::pose::state_norm;
use crate::geometry::Pose2;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;

/// The thresholds of Algorithm 1 and of the soft localisation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TopologicalConfig {
    /// Similarity threshold `s_th` (paper: 0.4).
    pub similarity_threshold: f64,
    /// Distance threshold `d_th` in metres (paper: 1.0): the odometry check and the
    /// longest edge.
    pub distance_threshold: f64,
    /// Node budget `M` per neighbourhood (paper: 3).
    pub max_nearby: usize,
    /// Neighbourhood radius `B` in metres (paper: 1.2).
    pub radius: f64,
    /// Sharpness `κ` of the soft localisation `Q(l) ∝ exp(κ s_l − d_l² / 2 d_th²)`.
    pub sharpness: f64,
    /// The pose estimate within this many metres of a node counts as arriving there
    /// ([`LocationModel::reached`]).
    pub reach_radius: f64,
    /// Use the odometry factor (the paper's two-factor map, default). Off, the map is the
    /// similarity-only baseline of paper 000's ablation: verification by `s_k ≥ s_th`
    /// alone, no distance veto, no edge-length limit, no `M`-within-`B` replacement and no
    /// distance gate in the soft localisation.
    #[serde(default = "odometry_on")]
    pub odometry_factor: bool,
}

fn odometry_on() -> bool {
    true
}

impl Default for TopologicalConfig {
    /// The paper's `s_th = 0.4`, `d_th = 1 m`, `M = 3`, `B = 1.2 m`; `κ = 10`, 0.5 m reach.
    fn default() -> Self {
        Self {
            similarity_threshold: 0.4,
            distance_threshold: 1.0,
            max_nearby: 3,
            radius: 1.2,
            sharpness: 10.0,
            reach_radius: 0.5,
            odometry_factor: true,
        }
    }
}

impl TopologicalConfig {
    pub(super) fn check(&self) -> Result<()> {
        let positive = [
            ("distance threshold d_th", self.distance_threshold),
            ("neighbourhood radius B", self.radius),
            ("localisation sharpness", self.sharpness),
            ("reach radius", self.reach_radius),
        ];
        for (what, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Config(format!(
                    "topological map {what} must be finite and > 0, got {v}"
                )));
            }
        }
        if !(-1.0..=1.0).contains(&self.similarity_threshold) {
            return Err(Error::Config(format!(
                "similarity threshold s_th must lie in [−1, 1], got {}",
                self.similarity_threshold
            )));
        }
        if self.max_nearby == 0 {
            return Err(Error::Config("node budget M must be at least 1".into()));
        }
        Ok(())
    }
}

/// One node `v_i`: its embedding `h_i`, odometry pose `l_i` and creation order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopologicalNode {
    /// Embedding `h_i` (refreshed at every localisation).
    pub embedding: Vec<f64>,
    /// Odometry pose `l_i = (x, y, θ)`, metres and radians.
    pub pose: [f64; 3],
    /// Creation order: a replaced node takes a new, later stamp.
    pub created: u64,
    /// Localisations at this node (1 when created).
    pub visits: u64,
    /// Sum of `(1 − s)²` over the localisations (the perceptual spread).
    pub dissimilarity_sq: f64,
}

/// The online topological map of paper 000 (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TopologicalMap {
    pub(super) cfg: TopologicalConfig,
    pub(super) nodes: Vec<TopologicalNode>,
    pub(super) edges: BTreeSet<(usize, usize)>,
    pub(super) current: Option<usize>,
    pub(super) clock: u64,
    pub(super) replacements: u64,
}

/// Planar distance of two poses.
pub(super) fn planar(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl TopologicalMap {
    /// An empty map; errors on an invalid configuration.
    pub fn new(cfg: TopologicalConfig) -> Result<Self> {
        cfg.check()?;
        Ok(Self {
            cfg,
            nodes: Vec::new(),
            edges: BTreeSet::new(),
            current: None,
            clock: 0,
            replacements: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TopologicalConfig {
        &self.cfg
    }

    /// Node `i`.
    ///
    /// # Errors
    /// An index out of range.
    pub fn node(&self, i: usize) -> Result<&TopologicalNode> {
        self.check_location(i)?;
        Ok(&self.nodes[i])
    }

    /// The undirected edges `(i, j)`, `i < j`.
    pub fn edges(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.edges.iter().copied()
    }

    /// How many times a new place replaced an earliest node (rule b of §III-B-2);
    /// a change of this count means locations moved.
    pub fn replacements(&self) -> u64 {
        self.replacements
    }

    /// Checks a frame's evidence: a finite, non-zero embedding of the map's dimension
    /// and a finite pose. Returns the embedding's norm.
    fn check_evidence(&self, e: &StatePose) -> Result<f64> {
        let norm = state_norm(&e.state, "topological map embedding")?;
        if let Some(n) = self.nodes.first()
            && n.embedding.len() != e.state.len()
        {
            return Err(Error::Shape {
                what: "topological map embedding".into(),
                expected: format!("{} entries", n.embedding.len()),
                found: format!("{} entries", e.state.len()),
            });
        }
        if let Some(i) = e.pose.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidValue {
                what: "topological map pose".into(),
                index: format!("[{i}]"),
                value: e.pose[i].to_string(),
                reason: "must be finite".into(),
            });
        }
        Ok(norm)
    }

    /// The two factors of every node: `(s_i, d_i)` (`d_i = 0` without the odometry factor).
    fn factors(&self, e: &StatePose, norm: f64) -> Vec<(f64, f64)> {
        self.nodes
            .iter()
            .map(|n| {
                let nn: f64 = n.embedding.iter().map(|v| v * v).sum::<f64>().sqrt();
                let dot: f64 = n.embedding.iter().zip(&e.state).map(|(a, b)| a * b).sum();
                let d = if self.cfg.odometry_factor {
                    planar(&n.pose, &e.pose)
                } else {
                    0.0
                };
                (dot / (nn * norm), d)
            })
            .collect()
    }

    /// Adds edge `(a, b)` when it is not a self-loop and not longer than `d_th`;
    /// returns whether a new edge was added.
    fn link(&mut self, a: usize, b: usize) -> bool {
        let too_long = self.cfg.odometry_factor
            && planar(&self.nodes[a].pose, &self.nodes[b].pose) > self.cfg.distance_threshold;
        if a == b || too_long {
            return false;
        }
        self.edges.insert((a.min(b), a.max(b)))
    }

    /// Localised at `i` with similarity `s`: the embedding is refreshed, the spread
    /// recorded.
    fn refresh(&mut self, i: usize, e: &StatePose, s: f64) {
        let n = &mut self.nodes[i];
        n.embedding.clone_from(&e.state);
        n.visits += 1;
        n.dissimilarity_sq += (1.0 - s).powi(2);
    }

    /// A new place at `e`: a node, or the replacement of the earliest created node
    /// within `B` when `M` already lie there (rule b). Returns the node and whether it
    /// is new.
    fn place(&mut self, e: &StatePose) -> (usize, bool) {
        self.clock += 1;
        let fresh = TopologicalNode {
            embedding: e.state.clone(),
            pose: e.pose,
            created: self.clock,
            visits: 1,
            dissimilarity_sq: 0.0,
        };
        let nearby: Vec<usize> = (0..self.nodes.len())
            .filter(|&i| planar(&self.nodes[i].pose, &e.pose) <= self.cfg.radius)
            .collect();
        if !self.cfg.odometry_factor || nearby.len() < self.cfg.max_nearby {
            self.nodes.push(fresh);
            return (self.nodes.len() - 1, true);
        }
        let oldest = *nearby
            .iter()
            .min_by_key(|&&i| self.nodes[i].created)
            .expect("M ≥ 1 nodes nearby");
        self.nodes[oldest] = fresh;
        self.replacements += 1;
        // the node moved: drop its edges that are now longer than d_th
        let (nodes, d_th) = (&self.nodes, self.cfg.distance_threshold);
        self.edges.retain(|&(a, b)| {
            (a != oldest && b != oldest) || planar(&nodes[a].pose, &nodes[b].pose) <= d_th
        });
        (oldest, false)
    }
}

impl LocationModel for TopologicalMap {
    /// An embedding `h_t` (in `state`) and the odometry pose `l_t` (metres, radians).
    type Evidence = StatePose;
    /// The odometry increment; unused, since the evidence carries the accumulated pose
    /// `l_t` that both factors need.
    type Motion = Pose2;
    /// An embedding `h`.
    type View = [f64];

    fn len(&self) -> usize {
        self.nodes.len()
    }

    fn current(&self) -> Option<usize> {
        self.current
    }

    /// Soft two-factor localisation `Q(l) ∝ exp(κ s_l − d_l² / (2 d_th²))`: the
    /// similarity likelihood times a Gaussian distance gate of width `d_th`. It never
    /// collapses: disjoint evidence spreads `Q(l)` instead of failing.
    fn localise(&self, evidence: &StatePose) -> Result<Categorical> {
        let norm = self.check_evidence(evidence)?;
        if self.nodes.is_empty() {
            return Err(Error::Config(
                "cannot localise in an empty topological map".into(),
            ));
        }
        let d_th = self.cfg.distance_threshold;
        let logits: Vec<f64> = self
            .factors(evidence, norm)
            .into_iter()
            .map(|(s, d)| self.cfg.sharpness * s - d * d / (2.0 * d_th * d_th))
            .collect();
        Categorical::new(crate::math::softmax(&logits))
    }

    /// The replacements so far (rule b moves a node to the new place).
    fn revision(&self) -> u64 {
        self.replacements
    }

    /// `Q(l | h) ∝ exp(κ cos(h, h_l))`: the similarity factor alone.
    fn recognise(&self, view: &[f64]) -> Result<Categorical> {
        let probe = StatePose {
            state: view.to_vec(),
            pose: [0.0; 3],
        };
        let norm = self.check_evidence(&probe)?;
        if self.nodes.is_empty() {
            return Err(Error::Config(
                "cannot recognise a view in an empty topological map".into(),
            ));
        }
        let logits: Vec<f64> = self
            .factors(&probe, norm)
            .into_iter()
            .map(|(s, _)| self.cfg.sharpness * s)
            .collect();
        Categorical::new(crate::math::softmax(&logits))
    }

    /// Algorithm 1, one frame (module docs).
    fn learn(&mut self, evidence: &StatePose, _motion: &Pose2) -> Result<MapUpdate> {
        let norm = self.check_evidence(evidence)?;
        let previous = self.current;
        let factors = self.factors(evidence, norm);
        let best = (0..factors.len()).max_by(|&a, &b| factors[a].0.total_cmp(&factors[b].0));
        let (location, created, linked) = match best {
            Some(k) if factors[k].0 >= self.cfg.similarity_threshold => {
                if factors[k].1 <= self.cfg.distance_threshold {
                    self.refresh(k, evidence, factors[k].0);
                    let linked = previous.is_some_and(|n| self.link(k, n));
                    (k, false, linked)
                } else {
                    let near = (0..factors.len())
                        .min_by(|&a, &b| factors[a].1.total_cmp(&factors[b].1))
                        .expect("a non-empty map");
                    self.refresh(near, evidence, factors[near].0);
                    (near, false, false)
                }
            }
            _ => {
                let (v, created) = self.place(evidence);
                let linked = previous.is_some_and(|n| n != v && self.link(v, n));
                (v, created, linked)
            }
        };
        self.current = Some(location);
        Ok(MapUpdate {
            location,
            created,
            linked,
            loop_closure: linked && !created,
        })
    }

    /// The neighbours, with the planar distance as the length.
    fn moves(&self, location: usize) -> Result<Vec<Move>> {
        self.check_location(location)?;
        let p = self.nodes[location].pose;
        Ok(self
            .edges
            .iter()
            .filter_map(|&(a, b)| match (a == location, b == location) {
                (true, _) => Some(b),
                (_, true) => Some(a),
                _ => None,
            })
            .map(|to| Move {
                from: location,
                to,
                length: planar(&p, &self.nodes[to].pose),
            })
            .collect())
    }

    fn expected_evidence(&self, location: usize) -> Result<StatePose> {
        let n = self.node(location)?;
        Ok(StatePose {
            state: n.embedding.clone(),
            pose: n.pose,
        })
    }

    /// The mean `(1 − s)²` of the localisations at the node in units of `(1 − s_th)²`
    /// (0 for a node seen once): how much the views it explained differ.
    fn ambiguity(&self, location: usize) -> Result<f64> {
        let n = self.node(location)?;
        let unit = (1.0 - self.cfg.similarity_threshold).powi(2).max(1e-12);
        Ok(n.dissimilarity_sq / n.visits.max(1) as f64 / unit)
    }

    fn distance(&self, a: usize, b: usize) -> Result<f64> {
        Ok(planar(&self.node(a)?.pose, &self.node(b)?.pose))
    }

    /// The odometry pose within [`TopologicalConfig::reach_radius`] of the node.
    fn reached(&self, location: usize, evidence: &StatePose) -> Result<bool> {
        Ok(planar(&self.node(location)?.pose, &evidence.pose) <= self.cfg.reach_radius)
    }

    fn evidence_distance(&self, location: usize, evidence: &StatePose) -> Result<Option<f64>> {
        Ok(Some(planar(&self.node(location)?.pose, &evidence.pose)))
    }
}

#[cfg(test)]
mod tests;
