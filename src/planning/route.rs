//! Route planning on a location model: the higher-level expected free energy
//! `G_high` of paper 003 eq. 11, minimised by a shortest path (§4.4).
//!
//! For a route `l_1 … l_T` (the start `l_0` excluded: the agent is there), eq. 11
//! sums, per visited location, a **goal term** `KL[Q(l_τ | m̃) ‖ P(l_τ)]` and a
//! **route ambiguity** `E_Q[H[P(p | l_τ)] + H[P(s | l_τ)]]`. Moves are
//! deterministic, so `Q(l_τ | m̃)` is a point mass and the goal term is
//! `−ln P(l_τ)`; the goal prior is `P(l) = softmax(−d(l, goal)/λ)` over all
//! locations, with `d` the model's [`distance`](LocationModel::distance), so
//! the term is `d(l, goal)/λ + ln Z ≥ 0` (it "reduces to the Euclidean distance
//! between the visited and the goal location", §4.4). The ambiguity is the
//! model's [`ambiguity`](LocationModel::ambiguity) (the variance of a node's
//! `(s, p)` evidence). Both are non-negative node weights, so the optimal
//! route is a shortest path (petgraph's A* with a zero heuristic, i.e.
//! Dijkstra) where entering a location costs its `G_high`.
//!
//! ```
//! use actinf::generative::location::{ExperienceMap, ExperienceConfig, LocationModel, StatePose};
//! use actinf::geometry::Pose2;
//! use actinf::planning::route::{plan_route, RouteConfig};
//! let mut map = ExperienceMap::new(ExperienceConfig::default())?;
//! for i in 0..4 {
//!     let mut s = vec![0.0; 4];
//!     s[i] = 1.0;
//!     map.learn(&StatePose { state: s, pose: [i as f64 * 10.0, 0.0, 0.0] }, &Pose2::new(1.0, 0.0, 0.0))?;
//! }
//! let route = plan_route(&map, 0, 3, &RouteConfig::default())?;
//! assert_eq!(route.locations, vec![0, 1, 2, 3]);
//! assert_eq!(route.next(), Some(1));
//! // the next location's (s, p) is the lower level's preferred state and pose
//! assert_eq!(route.preferred_evidence(&map)?.unwrap().state[1], 1.0);
//! # Ok::<(), actinf::Error>(())
//! ```

use crate::generative::location::LocationModel;
use crate::{Error, Result};
use petgraph::graph::{DiGraph, NodeIndex};
use serde::{Deserialize, Serialize};

/// Parameters of `G_high`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RouteConfig {
    /// Length scale `λ` of the goal prior `P(l) ∝ exp(−d(l, goal)/λ)` (map units).
    pub length_scale: f64,
    /// Weight of the route-ambiguity term.
    pub ambiguity_weight: f64,
    /// Accrue each location's `G_high` over the time spent reaching it: the
    /// cost of entering a location is multiplied by the length of the move
    /// (at constant speed, its duration). `false` (the default) charges it
    /// once per move, as eq. 11 sums over high-level steps; on a densely
    /// mapped aisle that prefers routes through few long links, a detour
    /// included. With it, the route cost is the path integral of the goal
    /// distance, independent of how densely the route was mapped, which is
    /// §4.4's "equivalent to shortest path planning" in a certain world.
    #[serde(default)]
    pub per_metre: bool,
}

impl Default for RouteConfig {
    fn default() -> Self {
        Self {
            length_scale: 1.0,
            ambiguity_weight: 1.0,
            per_metre: false,
        }
    }
}

impl RouteConfig {
    /// The factor a move of `length` scales its target's cost by (1, or the
    /// length with [`per_metre`](RouteConfig::per_metre)).
    pub fn move_factor(&self, length: f64) -> f64 {
        if self.per_metre { length.max(0.0) } else { 1.0 }
    }
}

/// The `G_high` ledger of one location on a route.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RouteStep {
    /// The location.
    pub location: usize,
    /// Goal term `−ln P(l)` = `d(l, goal)/λ + ln Z` (nats).
    pub risk: f64,
    /// Weighted route ambiguity of the location.
    pub ambiguity: f64,
}

impl RouteStep {
    /// `G_high(l) = risk + ambiguity`.
    pub fn total(&self) -> f64 {
        self.risk + self.ambiguity
    }
}

/// A planned route and its cost ledger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Route {
    /// Locations from the start to the goal, both included.
    pub locations: Vec<usize>,
    /// One ledger entry per location after the start.
    pub steps: Vec<RouteStep>,
}

impl Route {
    /// Total `G_high` of the route (sum over its steps).
    pub fn total(&self) -> f64 {
        self.steps.iter().map(RouteStep::total).sum()
    }

    /// The next location to reach (`None` when already at the goal).
    pub fn next(&self) -> Option<usize> {
        self.locations.get(1).copied()
    }

    /// The evidence expected at the next location, `Q(s_{T+1,0}, p_{T+1,0} | l_T, m_T)`:
    /// the preferred state and pose for the lower level (eq. 12).
    pub fn preferred_evidence<L: LocationModel>(&self, model: &L) -> Result<Option<L::Evidence>> {
        self.next().map(|l| model.expected_evidence(l)).transpose()
    }
}

/// `G_high(l)` of every location for a given goal (the node weights).
pub fn node_costs<L: LocationModel>(
    model: &L,
    goal: usize,
    cfg: &RouteConfig,
) -> Result<Vec<RouteStep>> {
    model.check_location(goal)?;
    if !(cfg.length_scale.is_finite() && cfg.length_scale > 0.0) {
        return Err(Error::Config(format!(
            "route length scale {} must be finite and > 0",
            cfg.length_scale
        )));
    }
    if !(cfg.ambiguity_weight.is_finite() && cfg.ambiguity_weight >= 0.0) {
        return Err(Error::Config(format!(
            "route ambiguity weight {} must be finite and ≥ 0",
            cfg.ambiguity_weight
        )));
    }
    let n = model.len();
    let mut scaled = Vec::with_capacity(n);
    for l in 0..n {
        let d = model.distance(l, goal)?;
        if !(d.is_finite() && d >= 0.0) {
            return Err(Error::InvalidValue {
                what: "location distance".into(),
                index: format!("({l}, {goal})"),
                value: d.to_string(),
                reason: "distances must be finite and ≥ 0".into(),
            });
        }
        scaled.push(-d / cfg.length_scale);
    }
    let ln_z = crate::math::ln_sum_exp(&scaled);
    (0..n)
        .map(|l| {
            let a = model.ambiguity(l)?;
            if !(a.is_finite() && a >= 0.0) {
                return Err(Error::InvalidValue {
                    what: "location ambiguity".into(),
                    index: format!("[{l}]"),
                    value: a.to_string(),
                    reason: "ambiguity must be finite and ≥ 0".into(),
                });
            }
            Ok(RouteStep {
                location: l,
                risk: (ln_z - scaled[l]).max(0.0),
                ambiguity: cfg.ambiguity_weight * a,
            })
        })
        .collect()
}

/// The route from `start` to `goal` minimising `G_high` (eq. 11), with its
/// per-location ledger.
///
/// Complexity: `O(n)` node costs plus Dijkstra, `O((n + e) log n)`.
/// Errors when a location is out of range or the goal is unreachable.
pub fn plan_route<L: LocationModel>(
    model: &L,
    start: usize,
    goal: usize,
    cfg: &RouteConfig,
) -> Result<Route> {
    model.check_location(start)?;
    let costs = node_costs(model, goal, cfg)?;
    let g = move_graph(model, &costs, cfg, false)?;
    route_on_graph(model, &g, start, goal, &costs, cfg)
}

/// The least-`G_high` route from `start` to `goal` on the move graph `g` built from the
/// per-location `costs` (by [`move_graph`], not reversed).
pub(crate) fn route_on_graph<L: LocationModel>(
    model: &L,
    g: &DiGraph<(), f64>,
    start: usize,
    goal: usize,
    costs: &[RouteStep],
    cfg: &RouteConfig,
) -> Result<Route> {
    let (_, path) = petgraph::algo::astar(
        g,
        NodeIndex::new(start),
        |v| v.index() == goal,
        |e| *e.weight(),
        |_| 0.0,
    )
    .ok_or_else(|| Error::Config(format!("location {goal} is not reachable from {start}")))?;
    let locations: Vec<usize> = path.iter().map(|v| v.index()).collect();
    let mut steps = Vec::with_capacity(locations.len() - 1);
    for w in locations.windows(2) {
        let f = match cfg.per_metre {
            false => 1.0,
            true => {
                let m = model.moves(w[0])?;
                let len = m.iter().filter(|m| m.to == w[1]).map(|m| m.length);
                cfg.move_factor(len.fold(f64::INFINITY, f64::min))
            }
        };
        let c = costs[w[1]];
        steps.push(RouteStep {
            location: c.location,
            risk: c.risk * f,
            ambiguity: c.ambiguity * f,
        });
    }
    Ok(Route { locations, steps })
}

/// The moves as a weighted graph: entering location `to` costs its `G_high`
/// (`costs[to]`, times the move's length when per metre); `reversed` points
/// every edge from the move's target back to its source.
pub(crate) fn move_graph<L: LocationModel>(
    model: &L,
    costs: &[RouteStep],
    cfg: &RouteConfig,
    reversed: bool,
) -> Result<DiGraph<(), f64>> {
    let n = model.len();
    let mut g: DiGraph<(), f64> = DiGraph::with_capacity(n, 2 * n);
    for _ in 0..n {
        g.add_node(());
    }
    for l in 0..n {
        for m in model.moves(l)? {
            model.check_location(m.to)?;
            let w = costs[m.to].total() * cfg.move_factor(m.length);
            let (a, b) = if reversed { (m.to, l) } else { (l, m.to) };
            g.add_edge(NodeIndex::new(a), NodeIndex::new(b), w);
        }
    }
    Ok(g)
}

/// The `G_high` cost-to-go of every location: the least total of eq. 11's
/// per-location costs ([`node_costs`]) over the moves from it to `goal`, the
/// cost [`plan_route`] would find from that start (`+∞` where the goal cannot
/// be reached, 0 at the goal). One Dijkstra search from the goal over the
/// reversed moves, `O(E log V)`, so a navigator can compare many candidate
/// next locations at once.
pub fn cost_to_go<L: LocationModel>(model: &L, goal: usize, cfg: &RouteConfig) -> Result<Vec<f64>> {
    model.check_location(goal)?;
    let costs = node_costs(model, goal, cfg)?;
    let n = model.len();
    let g = move_graph(model, &costs, cfg, true)?;
    let d = petgraph::algo::dijkstra(&g, NodeIndex::new(goal), None, |e| *e.weight());
    Ok((0..n)
        .map(|l| d.get(&NodeIndex::new(l)).copied().unwrap_or(f64::INFINITY))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::Categorical;
    use crate::generative::location::{
        ExperienceConfig, ExperienceMap, LocationModel, MapUpdate, Move, StatePose,
    };
    use crate::geometry::Pose2;

    use rand::{Rng, SeedableRng};

    /// A location model with explicit positions, ambiguities and undirected
    /// adjacency: a stand-in for any non-experience-map implementor.
    struct Toy {
        pos: Vec<[f64; 2]>,
        amb: Vec<f64>,
        adj: Vec<Vec<usize>>,
    }

    impl LocationModel for Toy {
        type Evidence = [f64; 2];
        type Motion = ();
        type View = [f64; 2];
        fn recognise(&self, v: &[f64; 2]) -> Result<Categorical> {
            self.localise(v)
        }
        fn revision(&self) -> u64 {
            0
        }
        fn len(&self) -> usize {
            self.pos.len()
        }
        fn current(&self) -> Option<usize> {
            None
        }
        fn localise(&self, e: &[f64; 2]) -> Result<Categorical> {
            let w: Vec<f64> = self
                .pos
                .iter()
                .map(|p| 1.0 / ((p[0] - e[0]).hypot(p[1] - e[1]) + 1e-6))
                .collect();
            let s: f64 = w.iter().sum();
            Categorical::new(w.iter().map(|v| v / s).collect())
        }
        fn learn(&mut self, _: &[f64; 2], _: &()) -> Result<MapUpdate> {
            Err(Error::Config("toy map is fixed".into()))
        }
        fn moves(&self, l: usize) -> Result<Vec<Move>> {
            self.check_location(l)?;
            Ok(self.adj[l]
                .iter()
                .map(|&to| Move {
                    from: l,
                    to,
                    length: self.distance(l, to).unwrap(),
                })
                .collect())
        }
        fn expected_evidence(&self, l: usize) -> Result<[f64; 2]> {
            self.check_location(l)?;
            Ok(self.pos[l])
        }
        fn ambiguity(&self, l: usize) -> Result<f64> {
            self.check_location(l)?;
            Ok(self.amb[l])
        }
        fn distance(&self, a: usize, b: usize) -> Result<f64> {
            self.check_location(a)?;
            self.check_location(b)?;
            let (p, q) = (self.pos[a], self.pos[b]);
            Ok((p[0] - q[0]).hypot(p[1] - q[1]))
        }
    }

    fn random_toy(rng: &mut impl Rng, n: usize) -> Toy {
        let pos = (0..n)
            .map(|_| [rng.random::<f64>() * 10.0, rng.random::<f64>() * 10.0])
            .collect();
        let amb = (0..n).map(|_| rng.random::<f64>() * 3.0).collect();
        let mut adj = vec![Vec::new(); n];
        for a in 0..n {
            for b in a + 1..n {
                if rng.random::<f64>() < 0.4 {
                    adj[a].push(b);
                    adj[b].push(a);
                }
            }
        }
        Toy { pos, amb, adj }
    }

    /// Minimum route cost over all simple paths, by exhaustive DFS.
    fn brute_force(t: &Toy, start: usize, goal: usize, cost: &[f64]) -> Option<f64> {
        brute_force_with(t, start, goal, cost, false)
    }

    /// [`brute_force`], each entered location's cost times the move's length
    /// when `per_metre`.
    fn brute_force_with(
        t: &Toy,
        start: usize,
        goal: usize,
        cost: &[f64],
        per_metre: bool,
    ) -> Option<f64> {
        #[allow(clippy::too_many_arguments)]
        fn dfs(
            t: &Toy,
            v: usize,
            goal: usize,
            cost: &[f64],
            per_metre: bool,
            seen: &mut Vec<bool>,
            acc: f64,
            best: &mut Option<f64>,
        ) {
            if v == goal {
                *best = Some(best.map_or(acc, |b: f64| b.min(acc)));
                return;
            }
            for &w in &t.adj[v] {
                if !seen[w] {
                    seen[w] = true;
                    let f = if per_metre {
                        t.distance(v, w).unwrap()
                    } else {
                        1.0
                    };
                    dfs(t, w, goal, cost, per_metre, seen, acc + cost[w] * f, best);
                    seen[w] = false;
                }
            }
        }
        let mut seen = vec![false; t.pos.len()];
        seen[start] = true;
        let mut best = None;
        dfs(t, start, goal, cost, per_metre, &mut seen, 0.0, &mut best);
        best
    }

    #[test]
    fn shortest_route_matches_brute_force_enumeration() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let cfg = RouteConfig {
            length_scale: 2.0,
            ambiguity_weight: 1.5,
            per_metre: false,
        };
        let (mut checked, mut unreachable) = (0, 0);
        for _ in 0..60 {
            let n = rng.random_range(2..9);
            let t = random_toy(&mut rng, n);
            let (s, g) = (rng.random_range(0..n), rng.random_range(0..n));
            let costs = node_costs(&t, g, &cfg).unwrap();
            let cost: Vec<f64> = costs.iter().map(RouteStep::total).collect();
            // closed form of one node weight
            let z: f64 = (0..n)
                .map(|l| (-t.distance(l, g).unwrap() / 2.0).exp())
                .sum();
            let l = n - 1;
            let expect = t.distance(l, g).unwrap() / 2.0 + z.ln() + 1.5 * t.amb[l];
            assert!((cost[l] - expect).abs() < 1e-12);
            match (plan_route(&t, s, g, &cfg), brute_force(&t, s, g, &cost)) {
                (Ok(r), Some(best)) => {
                    assert!((r.total() - best).abs() < 1e-9, "{} vs {best}", r.total());
                    assert_eq!(*r.locations.first().unwrap(), s);
                    assert_eq!(*r.locations.last().unwrap(), g);
                    for w in r.locations.windows(2) {
                        assert!(t.adj[w[0]].contains(&w[1]), "route uses a non-edge");
                    }
                    let ledger: f64 = r.steps.iter().map(|st| cost[st.location]).sum();
                    assert!((ledger - r.total()).abs() < 1e-12);
                    checked += 1;
                }
                (Err(_), None) => unreachable += 1,
                (a, b) => panic!("planner {a:?} disagrees with enumeration {b:?}"),
            }
        }
        assert!(checked > 30 && unreachable > 0, "{checked} {unreachable}");
    }

    #[test]
    fn cost_to_go_matches_brute_force_from_every_start() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut finite, mut infinite) = (0, 0);
        for k in 0..80 {
            let cfg = RouteConfig {
                length_scale: 1.5,
                ambiguity_weight: 0.7,
                per_metre: k % 2 == 1,
            };
            let n = rng.random_range(2..8);
            let t = random_toy(&mut rng, n);
            let g = rng.random_range(0..n);
            let cost: Vec<f64> = node_costs(&t, g, &cfg)
                .unwrap()
                .iter()
                .map(RouteStep::total)
                .collect();
            let ctg = cost_to_go(&t, g, &cfg).unwrap();
            assert_eq!(ctg[g], 0.0);
            for (s, &c) in ctg.iter().enumerate() {
                match brute_force_with(&t, s, g, &cost, cfg.per_metre) {
                    Some(best) if s != g => {
                        assert!((c - best).abs() < 1e-9, "{c} vs {best}");
                        // plan_route finds the same cost, and its ledger adds up to it
                        let r = plan_route(&t, s, g, &cfg).unwrap();
                        assert!((r.total() - best).abs() < 1e-9, "{} vs {best}", r.total());
                        finite += 1;
                    }
                    Some(_) => {}
                    None => {
                        assert!(c.is_infinite());
                        infinite += 1;
                    }
                }
            }
        }
        assert!(finite > 100 && infinite > 0, "{finite} {infinite}");
        let cfg = RouteConfig::default();
        assert!(cost_to_go(&random_toy(&mut rng, 3), 5, &cfg).is_err());
    }

    #[test]
    fn ambiguity_steers_the_route() {
        // a diamond 0–{1,2}–3 with equal geometry: the less ambiguous branch wins
        let t = Toy {
            pos: vec![[0.0, 0.0], [1.0, 1.0], [1.0, -1.0], [2.0, 0.0]],
            amb: vec![0.0, 2.0, 0.5, 0.0],
            adj: vec![vec![1, 2], vec![0, 3], vec![0, 3], vec![1, 2]],
        };
        let r = plan_route(&t, 0, 3, &RouteConfig::default()).unwrap();
        assert_eq!(r.locations, vec![0, 2, 3]);
        let r = plan_route(
            &t,
            0,
            3,
            &RouteConfig {
                ambiguity_weight: 0.0,
                per_metre: false,
                ..RouteConfig::default()
            },
        )
        .unwrap();
        assert_eq!(r.total(), r.steps[0].risk + r.steps[1].risk);
        assert_eq!(
            plan_route(&t, 3, 3, &RouteConfig::default())
                .unwrap()
                .next(),
            None
        );
        assert!(plan_route(&t, 0, 9, &RouteConfig::default()).is_err());
    }

    #[test]
    fn next_node_supplies_preferred_state_and_pose() {
        let mut map = ExperienceMap::new(ExperienceConfig::default()).unwrap();
        for i in 0..5 {
            let mut s = vec![0.1; 5];
            s[i] = 1.0;
            map.learn(
                &StatePose {
                    state: s,
                    pose: [i as f64 * 8.0, 0.0, 0.0],
                },
                &Pose2::new(2.0, 0.0, 0.0),
            )
            .unwrap();
        }
        let r = plan_route(&map, 4, 0, &RouteConfig::default()).unwrap();
        assert_eq!(r.locations, vec![4, 3, 2, 1, 0]);
        let e = r.preferred_evidence(&map).unwrap().unwrap();
        assert_eq!(e, map.expected_evidence(3).unwrap());
        // the goal term falls along the route towards the goal
        assert!(r.steps.windows(2).all(|w| w[1].risk < w[0].risk));
    }
}
