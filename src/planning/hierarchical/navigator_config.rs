//! The navigator's parameters: route planning, re-planning, relocalisation,
//! route hysteresis and the lookahead target rule.

use crate::planning::route::RouteConfig;
use serde::{Deserialize, Serialize};

/// Parameters of the navigator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NavigatorConfig {
    /// `G_high` parameters.
    pub route: RouteConfig,
    /// Re-plan the route at least every this many steps (≥ 1), besides every
    /// change of location.
    pub replan_every: usize,
    /// Weight `ε` of a uniform component mixed into the location dynamics
    /// prior `P(l_T | l_{T−1})` before localising, so the agent can
    /// relocalise anywhere when the evidence insists (0 < ε ≤ 1; 1 = flat).
    pub relocalise: f64,
    /// Route hysteresis: while the location posterior puts at least this
    /// much probability on the rest of the current route, a localisation mode
    /// off the route does not trigger a re-plan: the agent takes itself to be
    /// at the most probable remaining route location and heads for the one
    /// after it. 0 (the default) re-plans on every off-route
    /// mode; a positive value stops the limit cycle in which two nearby
    /// locations, each seen from a different heading, each send the agent
    /// the other way round a loop.
    #[serde(default)]
    pub keep_route: f64,
    /// Lookahead target rule (metres; 0, the default, is off). When the
    /// location model measures how far the evidence is from its locations
    /// ([`LocationModel::evidence_distance`]), the next location is chosen
    /// from the agent's pose rather than from the localisation mode: among
    /// the locations within `lookahead`, the one with the least `G_high`
    /// cost-to-go ([`cost_to_go`]); if that one is already
    /// [reached](LocationModel::reached), the first location on its route
    /// that is not.
    /// Co-located locations made at different headings then no longer send
    /// the agent different ways as the mode flickers between them.
    #[serde(default)]
    pub lookahead: f64,
    /// The lookahead rule's candidates are also at most this many moves from
    /// the location nearest the evidence (linked locations were traversed one
    /// after the other, so a candidate across a wall is excluded even when it
    /// is near in metres; counted from the localisation mode instead, a mode
    /// lagging in the next aisle would offer that aisle's locations).
    #[serde(default = "default_hops")]
    pub lookahead_hops: usize,
    /// Seed of the stochastic action selection (unused when deterministic).
    pub seed: u64,
}

fn default_hops() -> usize {
    3
}

impl Default for NavigatorConfig {
    fn default() -> Self {
        Self {
            route: RouteConfig::default(),
            replan_every: 10,
            relocalise: 1e-3,
            keep_route: 0.0,
            lookahead: 0.0,
            lookahead_hops: default_hops(),
            seed: 0,
        }
    }
}
