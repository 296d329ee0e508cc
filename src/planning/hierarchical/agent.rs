//! The two-level navigator (paper 003 §4.4).

mod lookahead;

use super::GoalConditioned;
use super::NavigatorConfig;
use crate::belief::Categorical;
use crate::generative::GenerativeModel;
use crate::generative::location::LocationModel;
use crate::planning::route::{Route, plan_route};
use crate::planning::{Efe, Planner, Policy, PolicyEvaluator, select_policy};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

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

impl<A> NavStep<A> {
    /// The step at the goal location: no route, no target, no action.
    fn at_goal(location: usize, location_prob: f64, reached_next: bool) -> Self {
        Self {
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
        }
    }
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
    /// The location model's [`LocationModel::revision`] the caches above refer to.
    map_revision: u64,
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
        let map_revision = high.revision();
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
            map_revision,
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

    /// Sets the goal from a view of it, with no pose (paper 000's image goal): the
    /// mode of [`LocationModel::recognise`]. Returns the goal location.
    ///
    /// # Errors
    /// The location model's recognition errors (an empty map, a view of the wrong size).
    pub fn set_goal_view(&mut self, view: &L::View) -> Result<usize> {
        let goal = mode(&self.high.recognise(view)?)?;
        self.set_goal(goal)?;
        Ok(goal)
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
        if self.high.revision() != self.map_revision {
            // locations were replaced or moved: the old belief and route are stale
            self.map_revision = self.high.revision();
            self.q_location = None;
            self.route = None;
            self.cost_to_go = None;
            self.target = None;
        }
        let q = self.localise(evidence)?;
        let location = mode(&q)?;
        let location_prob = q.probs()[location];
        let previous_next = self
            .route
            .as_ref()
            .and_then(|r| r.locations.get(self.progress + 1).copied());
        let route_support = self.route_support(&q);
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
            return Ok(NavStep::at_goal(location, location_prob, reached_next));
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
        let (next, replan) = self.advance_route(location, goal, reached_next, route_support)?;
        self.act(belief, location, location_prob, next, replan, reached_next)
    }

    /// `Q(l)` on the rest of the current route (from the furthest location
    /// reached), and the route index it favours (the most probable remaining
    /// location short of the goal; the progress itself without a route).
    fn route_support(&self, q: &Categorical) -> (f64, usize) {
        self.route.as_ref().map_or((0.0, self.progress), |r| {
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
        })
    }

    /// Route progress with hysteresis, re-planning when needed: the next
    /// route location to head for and whether the route was re-planned.
    ///
    /// A location on the current route at or beyond the furthest one reached
    /// advances along it (the rest of a shortest route is a shortest route,
    /// so no re-plan is needed); one behind it (localisation flickering
    /// between neighbouring nodes) keeps the progress instead of turning the
    /// agent back. Arriving at the next location by `reached` advances too,
    /// even when the mode lags. Off the route with at least `keep_route` of
    /// `Q(l)` left on it (`route_support`, see [`Self::route_support`]), the
    /// agent stays on the route at its most probable remaining location; with
    /// less, it relocalised elsewhere and re-plans from where it is.
    fn advance_route(
        &mut self,
        location: usize,
        goal: usize,
        reached_next: bool,
        (route_mass, route_best): (f64, usize),
    ) -> Result<(usize, bool)> {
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
        Ok((next, replan))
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
}

/// The mode of a location belief (the first on ties), via [`crate::math::argmax_first`].
fn mode(q: &Categorical) -> Result<usize> {
    crate::math::argmax_first(q.probs())
        .ok_or_else(|| Error::Numerical("location belief is empty or NaN".into()))
}
