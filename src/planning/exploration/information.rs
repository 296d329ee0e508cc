//! The active-inference global policy: the long-term goal that minimises expected free
//! energy over the occupancy belief,
//!
//! `G(g) = −IG(g) + λ d(g)`,
//!
//! with `IG(g)` the expected information gain of the best view at `g` (the octree's
//! occlusion-aware [`ViewInformation`](crate::generative::map::ViewInformation), the
//! epistemic term) and `λ d(g)` the path cost in nats — a log preference `ln p̃ = −λ d` for
//! short paths, the pragmatic term — where `d` is the geodesic distance on the planning grid.
//! The ledger is the framework's [`Efe`]: utility `−λ d`, state information gain `IG`.
//! Candidates are frontier cells (where unknown space starts), thinned evenly to a budget,
//! each looked from at `headings` evenly spaced headings.

use super::goal::{GlobalPolicy, GoalChoice, GoalContext, reachable_frontiers};
use crate::planning::Efe;
use crate::{Error, Result};
use rayon::prelude::*;

/// The expected-free-energy goal (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InformationGainGoal {
    /// `λ`: path cost in nats per metre.
    pub cost_per_metre: f64,
    /// Headings looked at per candidate.
    pub headings: usize,
    /// At most this many candidates (frontier cells thinned evenly in index order).
    pub max_candidates: usize,
    /// Smallest frontier cluster considered (cells).
    pub min_cluster: usize,
    /// Nearest goal distance (m).
    pub min_distance: f64,
    /// The prior that an unknown voxel blocks a ray: `None` takes the context's view model
    /// (the agent's estimate from its map), `Some(½)` is Isler et al.'s choice.
    pub unknown_occupancy: Option<f64>,
}

impl Default for InformationGainGoal {
    /// `λ = 2` nats/m, 4 headings (a 90° camera sees all around), 48 candidates, clusters of
    /// ≥ 5 cells, goals ≥ 0.5 m away, the view model's unknown-voxel prior.
    fn default() -> Self {
        Self {
            cost_per_metre: 2.0,
            headings: 4,
            max_candidates: 48,
            min_cluster: 5,
            min_distance: 0.5,
            unknown_occupancy: None,
        }
    }
}

impl InformationGainGoal {
    /// The ledger of a goal `d` metres away whose best view gains `ig` nats.
    pub fn ledger(&self, ig: f64, d: f64) -> Efe {
        Efe::from_terms(-self.cost_per_metre * d, ig, 0.0, 0.0)
    }
}

impl GlobalPolicy for InformationGainGoal {
    fn name(&self) -> &'static str {
        "info-gain"
    }

    fn choose(&mut self, ctx: &GoalContext<'_>) -> Result<Option<GoalChoice>> {
        if !(self.cost_per_metre.is_finite() && self.cost_per_metre >= 0.0) || self.headings == 0 {
            return Err(Error::Config(format!(
                "information-gain goal: cost per metre {} must be finite and ≥ 0 and headings ≥ 1",
                self.cost_per_metre
            )));
        }
        let all = reachable_frontiers(ctx, self.min_cluster, self.min_distance);
        let step = all.len().div_ceil(self.max_candidates.max(1)).max(1);
        let candidates: Vec<(usize, f64)> = all.iter().copied().step_by(step).collect();
        let view = super::ViewModel {
            unknown_occupancy: self.unknown_occupancy.unwrap_or(ctx.view.unknown_occupancy),
            ..ctx.view
        };
        let scored: Vec<(usize, f64, f64, Efe)> = candidates
            .par_iter()
            .map(|&(cell, d)| {
                let p = ctx.reach.center(cell);
                let mut best = (f64::NEG_INFINITY, 0.0);
                for k in 0..self.headings {
                    let heading = std::f64::consts::TAU * k as f64 / self.headings as f64;
                    let ig = ctx.map.expected_information_gain(&view.at(p, heading))?;
                    if ig > best.0 {
                        best = (ig, heading);
                    }
                }
                Ok((cell, d, best.1, self.ledger(best.0, d)))
            })
            .collect::<Result<_>>()?;
        let best = scored
            .iter()
            .min_by(|a, b| a.3.total().total_cmp(&b.3.total()).then(a.0.cmp(&b.0)));
        Ok(best.map(|&(cell, _, heading, efe)| GoalChoice {
            cell,
            point: ctx.reach.center(cell),
            heading: Some(heading),
            efe: Some(efe),
            candidates: candidates.len(),
        }))
    }
}
