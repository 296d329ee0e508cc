//! The navigator's lookahead target rule (see
//! [`NavigatorConfig::lookahead`](super::NavigatorConfig::lookahead)): the
//! next location is chosen from the agent's pose rather than from the
//! localisation mode.

use super::HierarchicalAgent;
use crate::generative::GenerativeModel;
use crate::generative::location::LocationModel;
use crate::planning::PolicyEvaluator;
use crate::planning::route::{Route, RouteStep, cost_to_go, node_costs, plan_route};
use crate::{Error, Result};

impl<M, L, V> HierarchicalAgent<M, L, V>
where
    M: GenerativeModel,
    L: LocationModel,
    V: PolicyEvaluator<M>,
{
    /// The lookahead rule (see [`NavigatorConfig::lookahead`](super::NavigatorConfig::lookahead)):
    /// the target, the route `[location, target, …, goal]` and whether the
    /// target changed; `None` when the location model gives no metric
    /// distance or no location within the lookahead can reach the goal.
    pub(super) fn lookahead_target(
        &mut self,
        evidence: &L::Evidence,
        location: usize,
        goal: usize,
    ) -> Result<Option<(usize, Route, bool)>> {
        if self.cost_to_go.is_none() {
            self.cost_to_go = Some(cost_to_go(&self.high, goal, &self.cfg.route)?);
        }
        if let Some(held) = self.held_target(evidence)? {
            return Ok(Some(held));
        }
        let n = self.cost_to_go.as_ref().expect("computed above").len();
        let Some(dist) = self.evidence_distances(evidence, n)? else {
            return Ok(None);
        };
        let hops = self.hops_from(nearest(location, &dist), n)?;
        let ctg = self.cost_to_go.as_ref().expect("computed above");
        let Some(best) = self.best_candidate(ctg, &dist, &hops) else {
            return Ok(None);
        };
        let target = if best != goal && self.high.reached(best, evidence)? {
            self.first_unreached(best, goal, evidence)?
        } else {
            best
        };
        let changed = self.target != Some(target);
        self.target_age = 0;
        let route = match (&self.route, changed) {
            (Some(r), false) => r.clone(),
            _ => self.route_via(location, target, goal, evidence)?,
        };
        Ok(Some((target, route, changed)))
    }

    /// Commitment: the current target with the current route while it is
    /// not reached, within 1.5 × the lookahead and held fewer than
    /// `replan_every` × 3 steps (so the agent does not dither as the mode
    /// flickers); counts the step the target is held.
    fn held_target(&mut self, evidence: &L::Evidence) -> Result<Option<(usize, Route, bool)>> {
        let Some(t) = self.target else {
            return Ok(None);
        };
        self.target_age += 1;
        let near = self
            .high
            .evidence_distance(t, evidence)?
            .is_some_and(|d| d <= 1.5 * self.cfg.lookahead);
        let ctg = self.cost_to_go.as_ref().expect("computed by the caller");
        if near
            && ctg[t].is_finite()
            && self.target_age < 3 * self.cfg.replan_every
            && !self.high.reached(t, evidence)?
            && let Some(route) = self.route.clone()
        {
            return Ok(Some((t, route, false)));
        }
        Ok(None)
    }

    /// The metric distance of the evidence from each of the first `n`
    /// locations; `None` when the location model measures none.
    fn evidence_distances(&self, evidence: &L::Evidence, n: usize) -> Result<Option<Vec<f64>>> {
        let mut dist = Vec::with_capacity(n);
        for l in 0..n {
            let Some(d) = self.high.evidence_distance(l, evidence)? else {
                return Ok(None);
            };
            dist.push(d);
        }
        Ok(Some(dist))
    }

    /// Moves from `origin` to each of `n` locations, breadth first up to
    /// `lookahead_hops` (`usize::MAX` beyond). Counted from the location
    /// nearest the evidence: a localisation mode that lags behind (the
    /// location filter's transition prior holds it among the neighbours of
    /// the last mode) would offer candidates near it in metres but across a
    /// wall from the agent.
    fn hops_from(&self, origin: usize, n: usize) -> Result<Vec<usize>> {
        let mut hops = vec![usize::MAX; n];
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
        Ok(hops)
    }

    /// Among the locations within the hop limit and `lookahead` metres that
    /// can reach the goal, the one of least cost-to-go (then distance).
    fn best_candidate(&self, ctg: &[f64], dist: &[f64], hops: &[usize]) -> Option<usize> {
        let mut best: Option<(usize, f64, f64)> = None;
        for (l, (&c, &d)) in ctg.iter().zip(dist).enumerate() {
            if hops[l] == usize::MAX {
                continue;
            }
            if d <= self.cfg.lookahead && c.is_finite() && best.is_none_or(|b| (c, d) < (b.1, b.2))
            {
                best = Some((l, c, d));
            }
        }
        best.map(|(l, ..)| l)
    }

    /// The first location on `from`'s route to the goal that the agent has
    /// not arrived at (a reached target is a goal inside the lower level's
    /// stride, which no policy can approach); the goal at the latest.
    fn first_unreached(&self, from: usize, goal: usize, evidence: &L::Evidence) -> Result<usize> {
        let route = plan_route(&self.high, from, goal, &self.cfg.route)?;
        let mut ahead = route.locations.iter().skip(1);
        loop {
            let Some(&l) = ahead.next() else {
                return Err(Error::Numerical(format!(
                    "route from location {from} to goal {goal} has no next location"
                )));
            };
            if l == goal || !self.high.reached(l, evidence)? {
                return Ok(l);
            }
        }
    }

    /// The route `[location, target, …, goal]`: `G_high`'s route from the
    /// target, headed by the agent's own way to the target, whose step costs
    /// are scaled to its metric length.
    fn route_via(
        &self,
        location: usize,
        target: usize,
        goal: usize,
        evidence: &L::Evidence,
    ) -> Result<Route> {
        let mut r = plan_route(&self.high, target, goal, &self.cfg.route)?;
        r.locations.insert(0, location);
        let head = node_costs(&self.high, goal, &self.cfg.route)?;
        let d = self
            .high
            .evidence_distance(target, evidence)?
            .unwrap_or(0.0);
        let f = self.cfg.route.move_factor(d);
        let h = head[target];
        r.steps.insert(
            0,
            RouteStep {
                location: h.location,
                risk: h.risk * f,
                ambiguity: h.ambiguity * f,
            },
        );
        Ok(r)
    }
}

/// The location nearest the evidence (the first on ties); `location` when no
/// distance is finite.
fn nearest(location: usize, dist: &[f64]) -> usize {
    let mut origin = (location, f64::INFINITY);
    for (l, &d) in dist.iter().enumerate() {
        if d < origin.1 {
            origin = (l, d);
        }
    }
    origin.0
}
