//! The two-level navigator (paper 003 §4.4).

use super::GoalConditioned;
use crate::belief::Categorical;
use crate::generative::GenerativeModel;
use crate::generative::location::LocationModel;
use crate::planning::route::{Route, RouteConfig, cost_to_go, plan_route};
use crate::planning::{Efe, Planner, Policy, PolicyEvaluator, select_policy};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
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
    /// is near in metres). Counted from the localisation mode instead, a mode
    /// left behind in the next aisle by the location filter offered that
    /// aisle's nodes: with the true pose given, the demo's robot then stood
    /// at a rack face for whole episodes (image-goal SR 0.43 / 0.58 / 0.25
    /// over seeds 1–3, against 0.57 / 0.70 / 0.68 counted from the nearest).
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

/// What one navigator step decided.
#[derive(Debug, Clone)]
pub struct NavStep<A> {
    /// The most probable location under `Q(l)`.
    pub location: usize,
    /// Its probability.
    pub location_prob: f64,
    /// The route to the goal in force after this step (it starts where it
    /// was last planned from, see `next`).
    pub route: Option<Route>,
    /// The route location the lower level is heading for (its expected
    /// evidence is the preference handed down); `None` at the goal.
    pub next: Option<usize>,
    /// True when the route was re-planned this step.
    pub replanned: bool,
    /// True when this step ended a high-level step: the agent reached the
    /// location that was next on the previous route.
    pub reached_next: bool,
    /// True when the agent is at the goal location (no action is taken).
    pub at_goal: bool,
    /// The lower-level `G` of every policy (empty at the goal).
    pub efe: Vec<Efe>,
    /// The policy posterior `q(π)` (empty at the goal).
    pub q_pi: Vec<f64>,
    /// The action to execute (`None` at the goal).
    pub action: Option<A>,
}

/// The hierarchical active-inference agent of paper 003: a lower-level
/// generative model `M` with its `G_low` evaluator `V`, and a higher-level
/// location model `L` planned on by `G_high`.
///
/// Each [`step`](HierarchicalAgent::step):
/// 1. **localise** — `Q(l_T) ∝ Q(l | s, p) · [(1 − ε) P(l_T | l_{T−1}) + ε/n]`
///    (eq. 9's accuracy and complexity), the location is its mode;
/// 2. **plan the route** with `G_high` (eq. 11) when there is none, when the
///    agent localised off the current route (it relocalised elsewhere) or every
///    `replan_every` steps; a location on the route advances the progress along
///    it (a high-level step ends when the next location is reached) and one
///    behind the furthest reached is ignored, so flickering between
///    neighbouring locations does not turn the agent back;
/// 3. **hand down the goal** — the next location's expected evidence
///    `Q(s_{T+1,0}, p_{T+1,0} | l_T, m_T)` becomes the lower level's preference
///    ([`GoalConditioned`]);
/// 4. **act** — the lower-level policy posterior `σ(−γ G_low)` over the
///    policies, and the selected policy's first action.
///
/// At the goal location (the localisation mode, or
/// [`LocationModel::reached`]) no action is returned. Nothing here depends on the
/// location model being an experience map: any [`LocationModel`] whose
/// evidence the evaluator accepts as a goal plugs in.
#[derive(Debug)]
pub struct HierarchicalAgent<M: GenerativeModel, L, V: PolicyEvaluator<M>> {
    low: M,
    high: L,
    planner: Planner<V>,
    policies: Vec<V::Policy>,
    cfg: NavigatorConfig,
    rng: ChaCha8Rng,
    goal: Option<usize>,
    q_location: Option<Categorical>,
    route: Option<Route>,
    since_plan: usize,
    /// Index on the current route of the furthest location reached.
    progress: usize,
    /// `G_high` cost-to-go to the goal (lookahead rule), until the map or goal changes.
    cost_to_go: Option<Vec<f64>>,
    /// The lookahead rule's current target.
    target: Option<usize>,
    /// Steps the target has been held.
    target_age: usize,
}

impl<M, L, V> HierarchicalAgent<M, L, V>
where
    M: GenerativeModel + Sync,
    M::Belief: Sync,
    L: LocationModel,
    V: PolicyEvaluator<M> + GoalConditioned<L::Evidence> + Sync,
    V::Policy: Policy<Action = M::Action> + Sync,
{
    /// Composes the two levels; errors on an empty policy set or a bad config.
    pub fn new(
        low: M,
        high: L,
        planner: Planner<V>,
        policies: Vec<V::Policy>,
        cfg: NavigatorConfig,
    ) -> Result<Self> {
        if policies.is_empty() {
            return Err(Error::Config(
                "the navigator needs at least one policy".into(),
            ));
        }
        if cfg.replan_every == 0 {
            return Err(Error::Config("replan_every must be ≥ 1".into()));
        }
        if !(cfg.lookahead.is_finite() && cfg.lookahead >= 0.0) {
            return Err(Error::Config(format!(
                "lookahead {} must be finite and ≥ 0",
                cfg.lookahead
            )));
        }
        if !(0.0..=1.0).contains(&cfg.keep_route) {
            return Err(Error::Config(format!(
                "keep_route {} must be in [0, 1]",
                cfg.keep_route
            )));
        }
        if !(cfg.relocalise > 0.0 && cfg.relocalise <= 1.0) {
            return Err(Error::Config(format!(
                "relocalise weight {} must be in (0, 1]",
                cfg.relocalise
            )));
        }
        Ok(Self {
            low,
            high,
            planner,
            policies,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            goal: None,
            q_location: None,
            route: None,
            since_plan: 0,
            progress: 0,
            cost_to_go: None,
            target: None,
            target_age: 0,
        })
    }

    /// The lower-level model.
    pub fn low(&self) -> &M {
        &self.low
    }

    /// Takes the agent apart, returning its lower-level model (e.g. to run
    /// another navigator on the same model).
    pub fn into_low(self) -> M {
        self.low
    }

    /// The location model.
    pub fn high(&self) -> &L {
        &self.high
    }

    /// The location model, mutably (e.g. to keep learning the map). Changing
    /// the map invalidates the route, which is re-planned at the next step.
    pub fn high_mut(&mut self) -> &mut L {
        self.route = None;
        self.cost_to_go = None;
        self.target = None;
        &mut self.high
    }

    /// The planner (evaluator, precision, selection).
    pub fn planner(&self) -> &Planner<V> {
        &self.planner
    }

    /// The planner, mutably (e.g. to hand the evaluator a new depth scan).
    pub fn planner_mut(&mut self) -> &mut Planner<V> {
        &mut self.planner
    }

    /// The policies considered at the lower level.
    pub fn policies(&self) -> &[V::Policy] {
        &self.policies
    }

    /// The goal location.
    pub fn goal(&self) -> Option<usize> {
        self.goal
    }

    /// The current route.
    pub fn route(&self) -> Option<&Route> {
        self.route.as_ref()
    }

    /// The current location posterior `Q(l)`.
    pub fn location_belief(&self) -> Option<&Categorical> {
        self.q_location.as_ref()
    }

    /// Sets the goal location `P(l)` is centred on; the route is re-planned.
    pub fn set_goal(&mut self, goal: usize) -> Result<()> {
        self.high.check_location(goal)?;
        self.goal = Some(goal);
        self.route = None;
        self.cost_to_go = None;
        self.target = None;
        Ok(())
    }

    /// Forgets the location belief (e.g. after the agent was moved), so the
    /// next step localises under a flat prior.
    pub fn reset_location(&mut self) {
        self.q_location = None;
        self.route = None;
        self.target = None;
    }

    /// `Q(l_T)` from the evidence and the previous belief (see the type docs).
    pub fn localise(&self, evidence: &L::Evidence) -> Result<Categorical> {
        let n = self.high.len();
        let prev = self.q_location.as_ref().filter(|q| q.len() == n);
        match prev {
            None => self.high.localise(evidence),
            Some(q) => {
                let from = mode(q)?;
                let t = self.high.transition(from, None)?;
                let eps = self.cfg.relocalise;
                let prior = Categorical::new(
                    t.probs()
                        .iter()
                        .map(|p| (1.0 - eps) * p + eps / n as f64)
                        .collect(),
                )?;
                self.high.posterior(evidence, &prior)
            }
        }
    }

    /// The lower level's action towards `location` itself (its expected
    /// evidence as the preference), e.g. for the final approach once the
    /// location posterior already puts the goal first.
    pub fn act_towards(
        &mut self,
        belief: &M::Belief,
        location: usize,
    ) -> Result<(crate::planning::PolicyPosterior, M::Action)> {
        let target = self.high.expected_evidence(location)?;
        self.act_for(belief, &target)
    }

    /// The lower level's action towards arbitrary expected evidence `target`
    /// (e.g. a waypoint on the free path to the next location, see
    /// [`FreeSpace`](super::FreeSpace)); the route and location belief are
    /// untouched.
    pub fn act_for(
        &mut self,
        belief: &M::Belief,
        target: &L::Evidence,
    ) -> Result<(crate::planning::PolicyPosterior, M::Action)> {
        self.planner.evaluator.set_goal(target)?;
        let post = self.planner.plan(&self.low, belief, &self.policies)?;
        let i = select_policy(&post.q_pi, self.planner.selection, &mut self.rng)?;
        Ok((post, self.policies[i].first_action()))
    }

    /// One perceive–plan–act step at the lower-level belief `belief` with the
    /// current evidence for the location model.
    pub fn step(
        &mut self,
        belief: &M::Belief,
        evidence: &L::Evidence,
    ) -> Result<NavStep<M::Action>> {
        let goal = self
            .goal
            .ok_or_else(|| Error::Config("navigator step without a goal: call set_goal".into()))?;
        self.high.check_location(goal)?;
        let q = self.localise(evidence)?;
        let location = mode(&q)?;
        let location_prob = q.probs()[location];
        let previous_next = self
            .route
            .as_ref()
            .and_then(|r| r.locations.get(self.progress + 1).copied());
        // Q(l) on the rest of the route, and the route index it favours
        let (route_mass, route_best) = self.route.as_ref().map_or((0.0, self.progress), |r| {
            let mut best = (self.progress, -1.0);
            let mut mass = 0.0;
            let last = r.locations.len() - 1;
            for (i, &l) in r.locations.iter().enumerate().skip(self.progress) {
                let p = q.probs().get(l).copied().unwrap_or(0.0);
                mass += p;
                // not the goal itself: the agent is not there (else at_goal),
                // so it heads for the goal at the latest
                if i < last && p > best.1 {
                    best = (i, p);
                }
            }
            (mass, best.0)
        });
        self.q_location = Some(q);
        // A high-level step ends when the next location is reached: the
        // localisation mode is on it, or the location model says the
        // evidence has arrived there (`LocationModel::reached`).
        let reached_next = match previous_next {
            Some(n) => n == location || self.high.reached(n, evidence)?,
            None => false,
        };
        if location == goal || self.high.reached(goal, evidence)? {
            self.route = None;
            self.target = None;
            return Ok(NavStep {
                location,
                location_prob,
                route: None,
                next: None,
                replanned: false,
                reached_next,
                at_goal: true,
                efe: Vec::new(),
                q_pi: Vec::new(),
                action: None,
            });
        }
        if self.cfg.lookahead > 0.0
            && let Some((target, route, replanned)) =
                self.lookahead_target(evidence, location, goal)?
        {
            let reached_next = match self.target {
                Some(t) => t != target && self.high.reached(t, evidence)?,
                None => false,
            };
            self.target = Some(target);
            // the route starts at the mode: progress restarts with it (a
            // progress kept from a longer route would index past this one's end)
            self.route = Some(route);
            self.progress = 0;
            return self.act(
                belief,
                location,
                location_prob,
                target,
                replanned,
                reached_next,
            );
        }
        self.since_plan += 1;
        // Route progress with hysteresis: a location on the current route at or
        // beyond the furthest one reached advances along it (the rest of a
        // shortest route is a shortest route, so no re-plan is needed); one
        // behind it (localisation flickering between neighbouring nodes) keeps
        // the progress instead of turning the agent back. Arriving at the next
        // location by `reached` advances too, even when the mode lags. Off the
        // route with at least `keep_route` of Q(l) left on it, the agent stays
        // on the route at its most probable remaining location; with less, it
        // relocalised elsewhere and re-plans from where it is.
        if reached_next {
            self.progress += 1;
        }
        let on_route = self.route.as_ref().and_then(|r| {
            r.locations
                .iter()
                .position(|&l| l == location)
                .or(reached_next.then_some(self.progress))
                .or(
                    (self.cfg.keep_route > 0.0 && route_mass >= self.cfg.keep_route)
                        .then_some(route_best),
                )
        });
        let anchor = match (&self.route, on_route) {
            (Some(r), Some(i)) => {
                self.progress = self.progress.max(i).min(r.locations.len() - 1);
                r.locations[self.progress]
            }
            _ => location,
        };
        let replan = on_route.is_none() || self.since_plan >= self.cfg.replan_every;
        if replan {
            self.route = Some(plan_route(&self.high, anchor, goal, &self.cfg.route)?);
            self.since_plan = 0;
            self.progress = 0;
        }
        let next = self
            .route
            .as_ref()
            .and_then(|r| r.locations.get(self.progress + 1).copied())
            .ok_or_else(|| {
                Error::Numerical(format!(
                    "route from location {anchor} to goal {goal} has no next location"
                ))
            })?;
        self.act(belief, location, location_prob, next, replan, reached_next)
    }

    /// Hands `next`'s expected evidence down as the preference and picks the action.
    fn act(
        &mut self,
        belief: &M::Belief,
        location: usize,
        location_prob: f64,
        next: usize,
        replanned: bool,
        reached_next: bool,
    ) -> Result<NavStep<M::Action>> {
        let target = self.high.expected_evidence(next)?;
        self.planner.evaluator.set_goal(&target)?;
        let post = self.planner.plan(&self.low, belief, &self.policies)?;
        let i = select_policy(&post.q_pi, self.planner.selection, &mut self.rng)?;
        Ok(NavStep {
            location,
            location_prob,
            route: self.route.clone(),
            next: Some(next),
            replanned,
            reached_next,
            at_goal: false,
            efe: post.efe,
            q_pi: post.q_pi,
            action: Some(self.policies[i].first_action()),
        })
    }

    /// The lookahead rule (see [`NavigatorConfig::lookahead`]): the target,
    /// the route `[location, target, …, goal]` and whether the target
    /// changed; `None` when the location model gives no metric distance or no
    /// location within the lookahead can reach the goal.
    fn lookahead_target(
        &mut self,
        evidence: &L::Evidence,
        location: usize,
        goal: usize,
    ) -> Result<Option<(usize, Route, bool)>> {
        if self.cost_to_go.is_none() {
            self.cost_to_go = Some(cost_to_go(&self.high, goal, &self.cfg.route)?);
        }
        let ctg = self.cost_to_go.as_ref().expect("computed above");
        // commitment: the current target is held until it is reached, drifts
        // out of 1.5 × the lookahead or has been held `replan_every` × 3
        // steps (so the agent does not dither as the mode flickers)
        if let Some(t) = self.target {
            self.target_age += 1;
            let near = self
                .high
                .evidence_distance(t, evidence)?
                .is_some_and(|d| d <= 1.5 * self.cfg.lookahead);
            if near
                && ctg[t].is_finite()
                && self.target_age < 3 * self.cfg.replan_every
                && !self.high.reached(t, evidence)?
                && let Some(route) = self.route.clone()
            {
                return Ok(Some((t, route, false)));
            }
        }
        // the locations within `lookahead_hops` moves of the location
        // nearest the evidence: a localisation mode that lags behind (the
        // location filter's transition prior holds it among the neighbours
        // of the last mode) would offer candidates near it in metres but
        // across a wall from the agent
        let mut dist = Vec::with_capacity(ctg.len());
        for l in 0..ctg.len() {
            let Some(d) = self.high.evidence_distance(l, evidence)? else {
                return Ok(None);
            };
            dist.push(d);
        }
        let mut origin = (location, f64::INFINITY);
        for (l, &d) in dist.iter().enumerate() {
            if d < origin.1 {
                origin = (l, d);
            }
        }
        let origin = origin.0;
        let mut hops = vec![usize::MAX; ctg.len()];
        hops[origin] = 0;
        let mut frontier = vec![origin];
        for h in 1..=self.cfg.lookahead_hops {
            let mut next = Vec::new();
            for &l in &frontier {
                for m in self.high.moves(l)? {
                    if hops.get(m.to) == Some(&usize::MAX) {
                        hops[m.to] = h;
                        next.push(m.to);
                    }
                }
            }
            frontier = next;
        }
        let mut best: Option<(usize, f64, f64)> = None;
        for (l, (&c, &d)) in ctg.iter().zip(&dist).enumerate() {
            if hops[l] == usize::MAX {
                continue;
            }
            if d <= self.cfg.lookahead && c.is_finite() && best.is_none_or(|b| (c, d) < (b.1, b.2))
            {
                best = Some((l, c, d));
            }
        }
        let Some((best, ..)) = best else {
            return Ok(None);
        };
        // skip what is already reached: the first location on best's route
        // the agent has not arrived at (a reached target is a goal inside
        // the lower level's stride, which no policy can approach)
        let target = if best != goal && self.high.reached(best, evidence)? {
            let route = plan_route(&self.high, best, goal, &self.cfg.route)?;
            let mut ahead = route.locations.iter().skip(1);
            loop {
                let Some(&l) = ahead.next() else {
                    return Err(Error::Numerical(format!(
                        "route from location {best} to goal {goal} has no next location"
                    )));
                };
                if l == goal || !self.high.reached(l, evidence)? {
                    break l;
                }
            }
        } else {
            best
        };
        let changed = self.target != Some(target);
        self.target_age = 0;
        let route = match (&self.route, changed) {
            (Some(r), false) => r.clone(),
            _ => {
                let mut r = plan_route(&self.high, target, goal, &self.cfg.route)?;
                r.locations.insert(0, location);
                // the first step is the agent's own way to the target, of its metric length
                let head = crate::planning::route::node_costs(&self.high, goal, &self.cfg.route)?;
                let d = self
                    .high
                    .evidence_distance(target, evidence)?
                    .unwrap_or(0.0);
                let f = self.cfg.route.move_factor(d);
                let h = head[target];
                r.steps.insert(
                    0,
                    crate::planning::route::RouteStep {
                        location: h.location,
                        risk: h.risk * f,
                        ambiguity: h.ambiguity * f,
                    },
                );
                r
            }
        };
        Ok(Some((target, route, changed)))
    }
}

/// The mode of a location belief (the first on ties), via [`crate::math::argmax_first`].
fn mode(q: &Categorical) -> Result<usize> {
    crate::math::argmax_first(q.probs())
        .ok_or_else(|| Error::Numerical("location belief is empty or NaN".into()))
}
