//! An image-goal navigator on paper 000's topological memory, without a learned policy
//! (the "w/o TMFT" family of the benchmark): the map is built online from `F_sim`
//! embeddings and odometry (Algorithm 1); the goal image is recognised among the nodes as a
//! goal belief `Q(g)` (the nodes within the similarity threshold, weighted by the map's
//! recognition); the route minimising `G_high − ln Q(g)` over the map's edges
//! ([`plan_route_to_belief`], paper 003's eq. 11 with the goal as a belief) is followed node
//! pose by node pose; until then the agent explores towards the free direction
//! that is most open and whose end point lies farthest from the nodes (novelty in the map),
//! checked against the depth image ([`free_space`](super::free_space)).
//!
//! A goal in the current view (similarity at the threshold) is approached straight ahead
//! first. With `use_map = false` the same agent keeps no memory (the ablation): it explores
//! the most open direction and recognises the goal only in its current view.

use super::free_space::{FreeRay, free_rays, range_towards};
use super::goal_input::{action_index, action_of_index};
use super::image_goal::GoalPolicy;
use super::map_drive::OnlineTopologicalMap;
use super::net_nav::NetNavigator;
use super::odometry_source::{OdometryEstimator, OdometrySource};
use super::place_data::{check_camera, embed_frame};
use crate::belief::Categorical;
use crate::generative::location::{LocationModel, TopologicalConfig};
use crate::generative::neural::place::{PlaceEncoder, cosine};
use crate::geometry::{Pose2, Vec2, wrap_angle};
use crate::planning::goal_belief::plan_route_to_belief;
use crate::planning::route::RouteConfig;
use crate::world::NavObservation;
use crate::world::camera::{CameraConfig, Frame};
use crate::world::robot::DiscreteAction;
use crate::{Error, Result};
use std::sync::Arc;

/// Settings of a [`TopoNavigator`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopoNavConfig {
    /// The map's thresholds (Algorithm 1).
    pub map: TopologicalConfig,
    /// Keep the topological memory (false: the memoryless ablation).
    pub use_map: bool,
    /// Cosine similarity to the goal image at which the current view is taken for the goal.
    pub goal_threshold: f64,
    /// Cosine similarity to the goal image at which a map node is a goal candidate.
    pub node_goal_threshold: f64,
    /// A waypoint this close (m, odometry) is reached.
    pub waypoint_radius: f64,
    /// Exploration targets lie at most this far (m).
    pub explore_horizon: f64,
    /// Heading error (rad) above which the agent turns instead of moving.
    pub turn_tolerance: f64,
    /// Steps after which an exploration target is re-chosen.
    pub target_age: usize,
}

impl Default for TopoNavConfig {
    /// The paper's map; the goal in view at `s ≥ 0.8`, a goal node at `s ≥ 0.9` (chosen on
    /// training apartments); 0.35 m waypoints; 2 m exploration horizon;
    /// 20° turn tolerance; targets renewed every 30 steps.
    fn default() -> Self {
        Self {
            map: TopologicalConfig::default(),
            use_map: true,
            goal_threshold: 0.8,
            node_goal_threshold: 0.9,
            waypoint_radius: 0.35,
            explore_horizon: 2.0,
            turn_tolerance: 20f64.to_radians(),
            target_age: 30,
        }
    }
}

/// A learned policy prior for the navigator: the action posterior is
/// `q(a) ∝ exp(ln E(a) − G(a))` with `ln E` from the policy (TMFT's action distribution) and
/// the planner's `G`. While the planner explores (no goal in view, no route to a goal
/// belief), its preference over directions is a heuristic score, weakly held:
/// `G(a) = 0` for the action towards its exploration target and `deviation_cost` for the
/// others. While it follows a route, approaches the goal in view or turns away from an
/// obstacle, `G(a) = ∞` for any other action. The most probable action is taken. With a
/// uniform `E` the navigator acts exactly as without a prior.
#[derive(Debug)]
pub struct PolicyPrior {
    /// The learned policy giving `ln E`.
    pub policy: NetNavigator,
    /// `G` of an action other than the planner's (nats).
    pub deviation_cost: f64,
}

/// The navigator (module docs).
#[derive(Debug)]
pub struct TopoNavigator {
    prior: Option<PolicyPrior>,
    overrides: usize,
    odometry: OdometryEstimator,
    cfg: TopoNavConfig,
    encoder: Arc<PlaceEncoder>,
    camera: CameraConfig,
    online: OnlineTopologicalMap,
    goal: Vec<f64>,
    rejected: Vec<usize>,
    explore: Option<(Vec2, usize)>,
    pending_turns: usize,
    turn_left: bool,
    route_cfg: RouteConfig,
}

impl TopoNavigator {
    /// A navigator embedding frames of `camera` with `encoder`.
    ///
    /// # Errors
    /// An invalid map configuration, or a camera of another size than the encoder's input.
    pub fn new(
        cfg: TopoNavConfig,
        encoder: Arc<PlaceEncoder>,
        camera: CameraConfig,
    ) -> Result<Self> {
        let e = encoder.config();
        check_camera(&camera, e)?;
        Ok(Self {
            prior: None,
            overrides: 0,
            odometry: OdometryEstimator::new(OdometrySource::Wheel, camera)?,
            online: OnlineTopologicalMap::new(cfg.map)?,
            cfg,
            encoder,
            camera,
            goal: Vec::new(),
            rejected: Vec::new(),
            explore: None,
            pending_turns: 0,
            turn_left: true,
            route_cfg: RouteConfig {
                per_metre: true,
                ..RouteConfig::default()
            },
        })
    }

    /// The same navigator with a learned policy prior ([`PolicyPrior`]).
    ///
    /// # Errors
    /// A negative or NaN deviation cost.
    pub fn with_prior(mut self, prior: PolicyPrior) -> Result<Self> {
        if prior.deviation_cost.is_nan() || prior.deviation_cost < 0.0 {
            return Err(Error::Config(format!(
                "deviation cost {} must be ≥ 0",
                prior.deviation_cost
            )));
        }
        self.prior = Some(prior);
        Ok(self)
    }

    /// The same navigator with its map's odometry from `source` (default: the wheel).
    ///
    /// # Errors
    /// As [`OdometryEstimator::new`].
    pub fn with_odometry(mut self, source: OdometrySource) -> Result<Self> {
        self.odometry = OdometryEstimator::new(source, self.camera)?;
        Ok(self)
    }

    /// Steps at which the policy prior chose another action than the planner (all
    /// episodes).
    pub fn overrides(&self) -> usize {
        self.overrides
    }

    /// The map built so far.
    pub fn map(&self) -> &OnlineTopologicalMap {
        &self.online
    }

    fn embed(&self, frame: &Frame) -> Result<Vec<f64>> {
        embed_frame(&self.encoder, frame)
    }

    fn pose(&self) -> Pose2 {
        self.online.odometry()
    }

    /// The goal belief over the map: `Q(g) ∝ exp(κ s_g)` (the map's
    /// [`recognise`](LocationModel::recognise)) restricted to the nodes whose similarity to
    /// the goal image reaches the threshold and that were not found false; `None` when no
    /// node qualifies.
    fn goal_belief(&self) -> Option<(Categorical, usize)> {
        let map = self.online.map();
        let q = map.recognise(&self.goal).ok()?;
        let mut best = None;
        let p: Vec<f64> = (0..map.len())
            .map(|i| {
                let s = cosine(&self.goal, &map.node(i).expect("a node").embedding);
                let ok = s >= self.cfg.node_goal_threshold && !self.rejected.contains(&i);
                if ok && best.is_none_or(|(_, b)| s > b) {
                    best = Some((i, s));
                }
                if ok { q.probs()[i] } else { 0.0 }
            })
            .collect();
        let z: f64 = p.iter().sum();
        let (i, _) = best?;
        Some((Categorical::new(p.iter().map(|v| v / z).collect()).ok()?, i))
    }

    /// The next waypoint towards the recognised goal: `G_high` towards the goal belief
    /// ([`plan_route_to_belief`], per-metre accrual), the first route node not yet reached;
    /// straight to the most similar candidate when no route joins it. A candidate the
    /// agent stands on without success was a false match and is dropped.
    fn goal_waypoint(&mut self) -> Option<Vec2> {
        let here = self.pose().position();
        loop {
            let (belief, best) = self.goal_belief()?;
            let map = self.online.map();
            let at = |i: usize| {
                let p = map.node(i).expect("a node of the map").pose;
                Vec2::new(p[0], p[1])
            };
            let routed = map
                .current()
                .and_then(|c| plan_route_to_belief(map, c, &belief, &self.route_cfg).ok());
            let (goal, path) = match routed {
                Some((g, r)) => (g, r.locations),
                None => (best, vec![best]),
            };
            if at(goal).dist(here) < self.cfg.waypoint_radius {
                self.rejected.push(goal);
                continue;
            }
            let next = path
                .into_iter()
                .find(|&i| at(i).dist(here) >= self.cfg.waypoint_radius)
                .unwrap_or(goal);
            return Some(at(next));
        }
    }

    /// Score of an exploration point at free `range`: the range plus its distance to the
    /// nearest node (capped at the exploration horizon); the range alone without a map.
    fn novelty(&self, p: Vec2, range: f64) -> f64 {
        if !self.cfg.use_map {
            return range;
        }
        let map = self.online.map();
        let nearest = (0..map.len())
            .filter_map(|i| map.node(i).ok())
            .map(|n| p.dist(Vec2::new(n.pose[0], n.pose[1])))
            .fold(f64::INFINITY, f64::min);
        // open directions first (as without a map), unvisited ones preferred
        range + nearest.min(self.cfg.explore_horizon)
    }

    /// A new exploration target among the free visible directions, or `None`.
    fn pick_exploration(&self, rays: &[FreeRay]) -> Option<Vec2> {
        let pose = self.pose();
        let mut best: Option<(f64, Vec2)> = None;
        for ray in rays.iter().step_by(4).filter(|r| r.range >= 1.0) {
            let d = (ray.range - 0.4).min(self.cfg.explore_horizon);
            let phi = pose.theta + ray.bearing;
            let p = pose.position() + Vec2::new(phi.cos(), phi.sin()).scale(d);
            let score = self.novelty(p, ray.range);
            if best.is_none_or(|(b, _)| score > b) {
                best = Some((score, p));
            }
        }
        best.map(|(_, p)| p)
    }

    /// Turn towards `target`, or move forward when facing it and the way is free.
    fn steer(&mut self, target: Vec2, rays: &[FreeRay]) -> DiscreteAction {
        let pose = self.pose();
        let d = target - pose.position();
        let bearing = wrap_angle(d.y.atan2(d.x) - pose.theta);
        if bearing.abs() > self.cfg.turn_tolerance {
            return if bearing > 0.0 {
                DiscreteAction::TurnLeft
            } else {
                DiscreteAction::TurnRight
            };
        }
        if range_towards(rays, bearing, 0.2) > 0.5 {
            return DiscreteAction::MoveForward;
        }
        self.blocked(rays)
    }

    /// The way ahead is blocked: drop the exploration target and turn to the more open side.
    fn blocked(&mut self, rays: &[FreeRay]) -> DiscreteAction {
        self.explore = None;
        let left = range_towards(rays, 0.6, 0.2);
        let right = range_towards(rays, -0.6, 0.2);
        self.turn_left = left >= right;
        self.pending_turns = 2;
        self.turn()
    }

    fn turn(&mut self) -> DiscreteAction {
        self.pending_turns = self.pending_turns.saturating_sub(1);
        if self.turn_left {
            DiscreteAction::TurnLeft
        } else {
            DiscreteAction::TurnRight
        }
    }
}

impl GoalPolicy for TopoNavigator {
    fn begin(&mut self, goal: &Frame) -> Result<()> {
        self.goal = self.embed(goal)?;
        self.online = OnlineTopologicalMap::new(self.cfg.map)?;
        self.rejected.clear();
        self.explore = None;
        self.pending_turns = 0;
        self.odometry.reset();
        if let Some(p) = &mut self.prior {
            p.policy.begin(goal)?;
        }
        Ok(())
    }

    fn act(&mut self, obs: &NavObservation) -> Result<DiscreteAction> {
        let h = self.embed(&obs.frame)?;
        let (planned, exploring) = self.plan(obs, h.clone())?;
        let Some(prior) = &mut self.prior else {
            return Ok(planned);
        };
        // the policy sees every step (its map and recurrent state), decides only while exploring
        let ln_e = prior.policy.prior(obs, &h)?;
        let planned_i = action_index(planned).unwrap_or(0);
        let cost = if exploring {
            prior.deviation_cost
        } else {
            f64::INFINITY
        };
        let score = |i: usize| ln_e[i] - if i == planned_i { 0.0 } else { cost };
        let best = (0..ln_e.len()).fold(planned_i, |b, i| if score(i) > score(b) { i } else { b });
        let a = action_of_index(best);
        self.overrides += usize::from(best != planned_i);
        prior.policy.acted(a);
        Ok(a)
    }
}

impl TopoNavigator {
    /// The planner's action for this observation (embedding `h`): the map takes the view,
    /// then the goal in view, the route to the goal belief or exploration decides; true
    /// when exploration did.
    fn plan(&mut self, obs: &NavObservation, h: Vec<f64>) -> Result<(DiscreteAction, bool)> {
        let s_view = cosine(&h, &self.goal);
        let dl = self.odometry.increment(obs)?;
        self.online.observe(h, &dl, None)?;
        let rays = free_rays(&obs.frame, &self.camera);
        if obs.collided {
            return Ok((self.blocked(&rays), false));
        }
        if self.pending_turns > 0 {
            return Ok((self.turn(), false));
        }
        let pose = self.pose();
        // the goal in view is approached directly; otherwise the map's goal belief routes
        let goal = if s_view >= self.cfg.goal_threshold {
            Some(pose.position() + pose.forward().scale(1.0))
        } else if self.cfg.use_map {
            self.goal_waypoint()
        } else {
            None
        };
        if let Some(t) = goal {
            return Ok((self.steer(t, &rays), false));
        }
        let stale = self.explore.is_none_or(|(t, age)| {
            age >= self.cfg.target_age || t.dist(pose.position()) < self.cfg.waypoint_radius
        });
        if stale {
            self.explore = self.pick_exploration(&rays).map(|t| (t, 0));
        }
        match &mut self.explore {
            Some((t, age)) => {
                *age += 1;
                let t = *t;
                Ok((self.steer(t, &rays), true))
            }
            None => {
                self.pending_turns = 3;
                Ok((self.turn(), false))
            }
        }
    }
}
