//! Higher-level location models: the `l` level of paper 003's hierarchical
//! generative model (§3.2–3.3, §4.3), a map whose nodes are locations, whose
//! edges are moves, and whose likelihood `P(s, p | l)` links each location to
//! the lower level's latent state and pose.
//!
//! * [`LocationModel`] — the trait: localise `Q(l | evidence)`, grow the map
//!   (structure learning), the moves from a location and the dynamics
//!   `P(l_T | l_{T−1}, m)`, the expected evidence of a location (the lower
//!   level's preferred state), and the two route-cost terms of `G_high`
//!   (distance and ambiguity). It is written so that the two-factor
//!   topological map and the TMFT of paper 000 can implement it unchanged.
//! * [`ExperienceMap`] — the RatSLAM-style implementor: nodes hold a latent
//!   state and a pose, links hold odometric transforms, graph relaxation
//!   (eq. 16) keeps it consistent after loop closures.
//! * [`TopologicalMap`] — the two-factor topological memory of paper 000
//!   (Algorithm 1): nodes hold an embedding and an odometry pose, localisation is
//!   verified by similarity and by distance, crowded neighbourhoods replace their
//!   earliest node.
//! * [`align_similarity`] — the least-squares similarity (or rigid) transform
//!   between two point sets, for measuring map error against ground truth.
//!
//! ```
//! use actinf::generative::location::{ExperienceMap, ExperienceConfig, LocationModel, StatePose};
//! use actinf::geometry::Pose2;
//! let mut map = ExperienceMap::new(ExperienceConfig::default())?;
//! let here = StatePose { state: vec![1.0, 0.0, 0.0], pose: [30.0, 30.0, 18.0] };
//! map.learn(&here, &Pose2::default())?;
//! // a very different view after driving 2 m: a new location, linked to the first
//! let there = StatePose { state: vec![0.0, 1.0, 0.0], pose: [32.0, 30.0, 18.0] };
//! let up = map.learn(&there, &Pose2::new(2.0, 0.0, 0.0))?;
//! assert!(up.created && map.len() == 2);
//! assert_eq!(map.moves(0)?[0].to, 1);
//! let q = map.localise(&here)?;
//! assert!(q.probs()[0] > q.probs()[1]);
//! # Ok::<(), actinf::Error>(())
//! ```

mod align;
mod experience;
mod io;
mod relax;
mod relax_jacobi;
mod relax_schedule;
mod topological;
mod topological_io;

pub use align::{Similarity2, align_similarity};
pub use experience::{Experience, ExperienceConfig, ExperienceMap, Link, StatePose};
pub use relax::{relax_links, relax_links_reference};
pub use relax_jacobi::relax_links_jacobi;
pub use relax_schedule::{RelaxationSchedule, relax_links_with};
pub use topological::{TopologicalConfig, TopologicalMap, TopologicalNode};

use crate::belief::Categorical;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// A move `m`: a traversable edge from one location to a neighbour.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Move {
    /// Location the move starts from.
    pub from: usize,
    /// Location the move leads to.
    pub to: usize,
    /// Its length (metres for an experience map), the route-cost edge weight.
    pub length: f64,
}

/// What one structure-learning step did to the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MapUpdate {
    /// The location the agent is at after the step.
    pub location: usize,
    /// A new location was created (no existing one matched the evidence).
    pub created: bool,
    /// A new link was added.
    pub linked: bool,
    /// The new link closes a loop (it joins two locations already in the map).
    pub loop_closure: bool,
}

/// A higher-level location model (paper 003 §3.2–3.3, §4.3): the map over
/// locations `l` that the lower level's evidence `(s, p)` localises in, that
/// moves `m` traverse, and that routes are planned on (eq. 11).
///
/// Locations are numbered `0..len()`; numbers never change when the map grows.
///
/// Required methods are the model's own knowledge; the dynamics, the
/// Bayesian posterior with a prior and the localisation complexity of eq. 9
/// come as default methods built on them.
pub trait LocationModel {
    /// The lower-level evidence a location explains (for the experience map,
    /// a latent state and a pose).
    type Evidence;
    /// The self-motion between two evidence frames (for the experience map, an
    /// odometric transform in the robot's previous frame).
    type Motion;
    /// What a goal can be given as without a pose: a view of it (paper 000's image
    /// goal, as an embedding or latent state).
    type View: ?Sized;

    /// Number of locations.
    fn len(&self) -> usize;

    /// True when the map has no location yet.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The location the agent was last placed at by [`LocationModel::learn`].
    fn current(&self) -> Option<usize>;

    /// Localisation `Q(l | evidence)` under a flat prior.
    fn localise(&self, evidence: &Self::Evidence) -> Result<Categorical>;

    /// A counter that changes whenever existing locations are replaced, moved or merged
    /// (not when one is added): a belief over locations, a route or a cost computed
    /// before a change refers to places that are no longer there. The navigator drops
    /// its location belief and route when it sees the counter change.
    fn revision(&self) -> u64;

    /// Goal recognition `Q(l | view)`: which locations look like `view`, with no pose
    /// (the perceptual factor of the localisation alone), for goals given as images.
    fn recognise(&self, view: &Self::View) -> Result<Categorical>;

    /// Structure learning: absorb one frame of evidence and self-motion,
    /// creating a location when none explains the evidence and linking it to
    /// the previously visited one.
    fn learn(&mut self, evidence: &Self::Evidence, motion: &Self::Motion) -> Result<MapUpdate>;

    /// The moves (edges) available from `location`.
    fn moves(&self, location: usize) -> Result<Vec<Move>>;

    /// The evidence expected at a location, `E[(s, p) | l]`: what the lower
    /// level should prefer when this location is the next goal (eq. 12).
    fn expected_evidence(&self, location: usize) -> Result<Self::Evidence>;

    /// The route-ambiguity term of eq. 11 for one location, a non-negative
    /// measure of how spread its evidence `P(s, p | l)` is.
    fn ambiguity(&self, location: usize) -> Result<f64>;

    /// The distance between two locations used by the goal term of eq. 11
    /// (Euclidean in the map for an experience map).
    fn distance(&self, a: usize, b: usize) -> Result<f64>;

    /// True when `evidence` shows the agent has arrived at `location` even
    /// though the localisation mode may still be elsewhere — e.g. the pose
    /// estimate has reached the location's pose while the view, seen from
    /// another heading, does not match yet. The navigator ends a high-level
    /// step (paper 003 §4.4, "when the next node is reached") on either
    /// signal. Default: never, so only the localisation mode counts.
    fn reached(&self, location: usize, evidence: &Self::Evidence) -> Result<bool> {
        let _ = evidence;
        self.check_location(location)?;
        Ok(false)
    }

    /// How far (in the model's metric units) `evidence` places the agent
    /// from `location`, when the evidence carries a metric pose in the
    /// locations' frame; `None` (the default) when it does not. The
    /// navigator's lookahead target rule
    /// ([`NavigatorConfig::lookahead`](crate::planning::hierarchical::NavigatorConfig::lookahead))
    /// needs it.
    fn evidence_distance(&self, location: usize, evidence: &Self::Evidence) -> Result<Option<f64>> {
        let _ = evidence;
        self.check_location(location)?;
        Ok(None)
    }

    /// Checks a location number.
    fn check_location(&self, location: usize) -> Result<()> {
        if location >= self.len() {
            return Err(Error::OutOfRange {
                what: "location".into(),
                index: location,
                bound: self.len(),
            });
        }
        Ok(())
    }

    /// The dynamics `P(l_T | l_{T−1}, m)` from the adjacency (paper 003 §4.3):
    /// a known move lands on its target; with no move, the next location is
    /// uniform over staying and the neighbours.
    fn transition(&self, from: usize, mv: Option<&Move>) -> Result<Categorical> {
        self.check_location(from)?;
        let moves = self.moves(from)?;
        match mv {
            Some(m) => {
                if m.from != from || !moves.iter().any(|k| k.to == m.to) {
                    return Err(Error::Config(format!(
                        "no move from location {from} to {} in the map",
                        m.to
                    )));
                }
                Categorical::one_hot(m.to, self.len())
            }
            None => {
                let mut p = vec![0.0; self.len()];
                p[from] = 1.0;
                moves.iter().for_each(|m| p[m.to] = 1.0);
                let s: f64 = p.iter().sum();
                p.iter_mut().for_each(|v| *v /= s);
                Categorical::new(p)
            }
        }
    }

    /// The posterior with a prior (e.g. [`LocationModel::transition`]):
    /// `Q(l) ∝ P(l) · Q(l | evidence)`, treating the flat-prior localisation
    /// as the likelihood.
    fn posterior(&self, evidence: &Self::Evidence, prior: &Categorical) -> Result<Categorical> {
        let lik = self.localise(evidence)?;
        if lik.len() != prior.len() {
            return Err(Error::Shape {
                what: "location prior".into(),
                expected: format!("{} locations", lik.len()),
                found: format!("{} locations", prior.len()),
            });
        }
        let p: Vec<f64> = lik
            .probs()
            .iter()
            .zip(prior.probs())
            .map(|(a, b)| a * b)
            .collect();
        let s: f64 = p.iter().sum();
        if s <= 0.0 {
            return Err(Error::Numerical(
                "evidence and prior over locations do not overlap".into(),
            ));
        }
        Categorical::new(p.into_iter().map(|v| v / s).collect())
    }
}

#[cfg(test)]
mod tests;
