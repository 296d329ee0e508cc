//! Navigation in the experience map's relaxed frame (RatSLAM's way): a
//! frozen [`ExperienceMap`] seen as a location model whose evidence carries
//! the agent's map-frame pose estimate, so the pose goal of eq. 12 is the next
//! node's relaxed map pose rather than its (drifting, view-reset) pose cell.

use actinf::belief::Categorical;
use actinf::generative::location::{ExperienceMap, LocationModel, MapUpdate, Move};
use actinf::generative::pose::cosine_distance;
use actinf::geometry::Pose2;
use actinf::planning::hierarchical::{GoalConditioned, PoseGoalEvaluator};
use actinf::{Error, Result};

/// Evidence in the map frame: latent state and map-frame pose `(x, y, θ)` (m, rad).
#[derive(Debug, Clone, PartialEq)]
pub struct MapEvidence {
    /// Latent state.
    pub state: Vec<f64>,
    /// Pose in the relaxed map frame.
    pub pose: [f64; 3],
}

/// A frozen experience map localising in its own relaxed frame:
/// `Q(l) ∝ 1/(d_cos/δ_s + ‖xy − xy_l‖/δ_m + ε)`; a location is
/// [reached](LocationModel::reached) when the map-frame pose is within
/// `reach` metres of it. Links the robot bumped into while following them
/// are [blocked](MapFrame::block) and no longer offered as moves, so the
/// route is re-planned around them.
#[derive(Debug, Clone)]
pub struct MapFrame {
    /// The map.
    pub map: ExperienceMap,
    /// Metric match scale δ_m (m).
    pub metres: f64,
    /// Arrival radius (m).
    pub reach: f64,
    /// Links found impassable (unordered node pairs).
    pub blocked: Vec<(usize, usize)>,
}

impl MapFrame {
    /// Marks the link between `a` and `b` impassable (both directions).
    pub fn block(&mut self, a: usize, b: usize) {
        let k = (a.min(b), a.max(b));
        if !self.blocked.contains(&k) {
            self.blocked.push(k);
        }
    }

    fn is_blocked(&self, a: usize, b: usize) -> bool {
        self.blocked.contains(&(a.min(b), a.max(b)))
    }
}

impl LocationModel for MapFrame {
    type Evidence = MapEvidence;
    type Motion = Pose2;
    type View = [f64];
    fn recognise(&self, view: &[f64]) -> Result<Categorical> {
        self.map.recognise(view)
    }
    fn revision(&self) -> u64 {
        self.map.revision()
    }
    fn len(&self) -> usize {
        self.map.len()
    }
    fn current(&self) -> Option<usize> {
        self.map.current()
    }
    fn localise(&self, e: &MapEvidence) -> Result<Categorical> {
        if self.map.is_empty() {
            return Err(Error::Config("cannot localise in an empty map".into()));
        }
        let ts = self.map.config().state_threshold;
        let eps = self.map.config().distance_floor;
        let mut w = Vec::with_capacity(self.map.len());
        for i in 0..self.map.len() {
            let n = self.map.node(i)?;
            let ds = cosine_distance(&e.state, &n.state)?;
            let dp = (n.map_pose.x - e.pose[0]).hypot(n.map_pose.y - e.pose[1]);
            w.push(1.0 / (ds / ts + dp / self.metres + eps));
        }
        let s: f64 = w.iter().sum();
        Categorical::new(w.into_iter().map(|v| v / s).collect())
    }
    fn reached(&self, l: usize, e: &MapEvidence) -> Result<bool> {
        let n = self.map.node(l)?;
        Ok((n.map_pose.x - e.pose[0]).hypot(n.map_pose.y - e.pose[1]) < self.reach)
    }
    fn evidence_distance(&self, l: usize, e: &MapEvidence) -> Result<Option<f64>> {
        let n = self.map.node(l)?;
        Ok(Some(
            (n.map_pose.x - e.pose[0]).hypot(n.map_pose.y - e.pose[1]),
        ))
    }
    fn learn(&mut self, _: &MapEvidence, _: &Pose2) -> Result<MapUpdate> {
        Err(Error::Config("the navigation map is frozen".into()))
    }
    fn moves(&self, l: usize) -> Result<Vec<Move>> {
        let mut m = self.map.moves(l)?;
        m.retain(|m| !self.is_blocked(m.from, m.to));
        Ok(m)
    }
    fn expected_evidence(&self, l: usize) -> Result<MapEvidence> {
        let n = self.map.node(l)?;
        Ok(MapEvidence {
            state: n.state.clone(),
            pose: [n.map_pose.x, n.map_pose.y, n.map_pose.theta],
        })
    }
    fn ambiguity(&self, l: usize) -> Result<f64> {
        self.map.ambiguity(l)
    }
    fn distance(&self, a: usize, b: usize) -> Result<f64> {
        self.map.distance(a, b)
    }
}

impl<V: GoalConditioned<[f64]>> GoalConditioned<MapEvidence> for PoseGoalEvaluator<V> {
    fn set_goal(&mut self, g: &MapEvidence) -> Result<()> {
        if g.pose.iter().any(|v| !v.is_finite()) {
            return Err(Error::Numerical("non-finite goal pose".into()));
        }
        self.inner.set_goal(&g.state)?;
        self.goal = Some(g.pose);
        Ok(())
    }
}
