//! `G_high` towards a goal known only as a belief `Q(g)` over locations: an image goal
//! recognised in the map ([`LocationModel::recognise`], paper 000) planned on with eq. 11
//! of paper 003.
//!
//! The goal prior becomes the mixture `P(l) = Σ_g Q(g) softmax_l(−d(l, g)/λ)` of the
//! point-goal priors of [`crate::planning::route`], so the goal term `−ln P(l)` stays
//! non-negative and reduces to the point-goal term when `Q` is one-hot. The route ends at
//! the candidate `g` minimising `G_high(route to g) − ln Q(g)`: a likely goal a little
//! further away beats an unlikely one close by.

use crate::belief::Categorical;
use crate::generative::location::LocationModel;
use crate::planning::route::{
    Route, RouteConfig, RouteStep, move_graph, node_costs, route_on_graph,
};
use crate::{Error, Result};

/// The per-location `G_high` under the mixture goal prior (module docs).
///
/// # Errors
/// A belief of another size than the map, and the errors of
/// [`node_costs`](crate::planning::route::node_costs).
pub fn belief_node_costs<L: LocationModel>(
    model: &L,
    goal: &Categorical,
    cfg: &RouteConfig,
) -> Result<Vec<RouteStep>> {
    let n = model.len();
    if goal.len() != n {
        return Err(Error::Shape {
            what: "goal belief".into(),
            expected: format!("{n} locations"),
            found: format!("{} locations", goal.len()),
        });
    }
    // ln P(l) = ln Σ_g exp(ln Q(g) − risk_g(l)), risk_g the point-goal term
    let mut terms: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut ambiguity = vec![0.0; n];
    for (g, &q) in goal.probs().iter().enumerate() {
        if q <= 0.0 {
            continue;
        }
        for (l, c) in node_costs(model, g, cfg)?.into_iter().enumerate() {
            terms[l].push(q.ln() - c.risk);
            ambiguity[l] = c.ambiguity;
        }
    }
    Ok((0..n)
        .map(|l| RouteStep {
            location: l,
            risk: (-crate::math::ln_sum_exp(&terms[l])).max(0.0),
            ambiguity: ambiguity[l],
        })
        .collect())
}

/// The route from `start` minimising `G_high(route to g) − ln Q(g)` over the candidate
/// goals `Q(g) > 0` (module docs); returns the chosen goal and its route. Unreachable
/// candidates are skipped; ties go to the lowest location number.
/// Cost: one move graph, one shortest-path search per candidate.
///
/// # Errors
/// A start out of range, a belief of another size, no reachable candidate.
pub fn plan_route_to_belief<L: LocationModel>(
    model: &L,
    start: usize,
    goal: &Categorical,
    cfg: &RouteConfig,
) -> Result<(usize, Route)> {
    model.check_location(start)?;
    let costs = belief_node_costs(model, goal, cfg)?;
    let graph = move_graph(model, &costs, cfg, false)?;
    let mut best: Option<(f64, usize, Route)> = None;
    for (g, &q) in goal.probs().iter().enumerate() {
        if q <= 0.0 {
            continue;
        }
        let Ok(route) = route_on_graph(model, &graph, start, g, &costs, cfg) else {
            continue;
        };
        let total = route.total() - q.ln();
        if best.as_ref().is_none_or(|b| total < b.0) {
            best = Some((total, g, route));
        }
    }
    best.map(|(_, g, r)| (g, r)).ok_or_else(|| {
        Error::Config(format!(
            "no location the goal belief allows is reachable from {start}"
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::location::{ExperienceConfig, ExperienceMap, StatePose};
    use crate::geometry::Pose2;
    use crate::planning::route::plan_route;

    /// Five places in a row 10 cells apart, distinct states.
    fn row() -> ExperienceMap {
        let mut map = ExperienceMap::new(ExperienceConfig::default()).unwrap();
        for i in 0..5 {
            let mut s = vec![0.0; 5];
            s[i] = 1.0;
            let e = StatePose {
                state: s,
                pose: [i as f64 * 10.0, 0.0, 0.0],
            };
            map.learn(&e, &Pose2::new(1.0, 0.0, 0.0)).unwrap();
        }
        map
    }

    #[test]
    fn a_one_hot_belief_is_the_point_goal() {
        let map = row();
        let cfg = RouteConfig::default();
        let point = plan_route(&map, 0, 3, &cfg).unwrap();
        let (g, r) =
            plan_route_to_belief(&map, 0, &Categorical::one_hot(3, 5).unwrap(), &cfg).unwrap();
        assert_eq!((g, &r.locations), (3, &point.locations));
        assert!((r.total() - point.total()).abs() < 1e-12);
        let a = belief_node_costs(&map, &Categorical::one_hot(3, 5).unwrap(), &cfg).unwrap();
        let b = node_costs(&map, 3, &cfg).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!((x.risk - y.risk).abs() < 1e-12 && x.ambiguity == y.ambiguity);
        }
    }

    #[test]
    fn likelihood_and_distance_trade_off() {
        let map = row();
        let cfg = RouteConfig {
            length_scale: 10.0,
            ..RouteConfig::default()
        };
        // equally likely goals: the nearer one
        let even = Categorical::new(vec![0.0, 0.0, 0.5, 0.0, 0.5]).unwrap();
        assert_eq!(plan_route_to_belief(&map, 0, &even, &cfg).unwrap().0, 2);
        // the far goal much more likely: it wins
        let far = Categorical::new(vec![0.0, 0.0, 0.001, 0.0, 0.999]).unwrap();
        let (g, r) = plan_route_to_belief(&map, 0, &far, &cfg).unwrap();
        assert_eq!((g, r.locations), (4, vec![0, 1, 2, 3, 4]));
        // the goal term is the mixture's −ln P(l): never negative, least near the goals
        let c = belief_node_costs(&map, &even, &cfg).unwrap();
        assert!(c.iter().all(|s| s.risk >= 0.0));
        assert!(c[2].risk < c[0].risk && c[4].risk < c[0].risk);
    }

    #[test]
    fn bad_beliefs_are_typed_errors() {
        let map = row();
        let cfg = RouteConfig::default();
        let short = Categorical::uniform(3).unwrap();
        assert!(matches!(
            plan_route_to_belief(&map, 0, &short, &cfg),
            Err(Error::Shape { .. })
        ));
        let q = Categorical::uniform(5).unwrap();
        assert!(plan_route_to_belief(&map, 9, &q, &cfg).is_err());
    }
}
