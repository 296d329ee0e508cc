//! The exploration benchmark (paper `002`, Table 2's protocol on our worlds): every method
//! explores every scene from the same seeded starts (paired across methods), and the table
//! gives coverage in m² and as a fraction of the explorable area at the last step and along
//! the way, split into large and small scenes at the median explorable area, with 95 %
//! intervals over episodes, the belief's map IoU, and the agent's decisions per second.

use super::episode::{ExplorationOutcome, ExploreSettings, explore_episode};
use super::explorer::ExplorerConfig;
use crate::agent::image_goal_table::{Estimate, mean_ci};
use crate::planning::exploration::{InformationGainGoal, NearestFrontier, RandomGoal};
use crate::world::Scene;
use crate::{Error, Result};
use rayon::prelude::*;

/// A global policy of the benchmark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExploreMethod {
    /// A uniformly random reachable goal.
    Random,
    /// The nearest frontier.
    Frontier(NearestFrontier),
    /// The expected-free-energy goal (information gain minus path cost), under a name.
    InfoGain(InformationGainGoal, &'static str),
}

/// The names [`ExploreMethod::parse`] knows.
pub const METHOD_NAMES: [&str; 5] = [
    "random",
    "frontier",
    "info-gain",
    "info-gain-no-path-cost",
    "info-gain-half-prior",
];

impl ExploreMethod {
    /// The method's name in tables.
    pub fn name(&self) -> &'static str {
        match self {
            ExploreMethod::Random => "random",
            ExploreMethod::Frontier(_) => "frontier",
            ExploreMethod::InfoGain(_, name) => name,
        }
    }

    /// A method by name, default settings: `random`, `frontier`, `info-gain`, and the
    /// ablations `info-gain-no-path-cost` (`λ = 0`) and `info-gain-half-prior` (unknown voxels
    /// block rays with Isler et al.'s ½ instead of the map's estimate).
    ///
    /// # Errors
    /// Any other name.
    pub fn parse(name: &str) -> Result<Self> {
        let ig = InformationGainGoal::default();
        Ok(match name {
            "random" => ExploreMethod::Random,
            "frontier" => ExploreMethod::Frontier(NearestFrontier::default()),
            "info-gain" => ExploreMethod::InfoGain(ig, "info-gain"),
            "info-gain-no-path-cost" => ExploreMethod::InfoGain(
                InformationGainGoal {
                    cost_per_metre: 0.0,
                    ..ig
                },
                "info-gain-no-path-cost",
            ),
            "info-gain-half-prior" => ExploreMethod::InfoGain(
                InformationGainGoal {
                    unknown_occupancy: Some(0.5),
                    ..ig
                },
                "info-gain-half-prior",
            ),
            _ => {
                return Err(Error::Config(format!(
                    "unknown exploration method '{name}' (one of {})",
                    METHOD_NAMES.join(", ")
                )));
            }
        })
    }

    /// Runs one episode with this method.
    ///
    /// # Errors
    /// As [`explore_episode`].
    pub fn run(
        &self,
        scene: &Scene,
        settings: &ExploreSettings,
        cfg: ExplorerConfig,
        seed: u64,
    ) -> Result<ExplorationOutcome> {
        Ok(match *self {
            ExploreMethod::Random => {
                let policy = RandomGoal::new(seed ^ 0x9e37_79b9_7f4a_7c15);
                explore_episode(scene, policy, settings, cfg, seed)?.0
            }
            ExploreMethod::Frontier(p) => explore_episode(scene, p, settings, cfg, seed)?.0,
            ExploreMethod::InfoGain(p, _) => explore_episode(scene, p, settings, cfg, seed)?.0,
        })
    }
}

/// One episode of the benchmark.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExploreRow {
    /// Scene name.
    pub scene: String,
    /// Episode index within the scene.
    pub episode: usize,
    /// The episode's seed (the same for every method).
    pub seed: u64,
    /// Method name.
    pub method: String,
    /// What happened.
    pub outcome: ExplorationOutcome,
}

/// The seed of episode `e` of scene `s`: every method gets the same one.
pub fn episode_seed(seed: u64, scene: usize, episode: usize) -> u64 {
    seed.wrapping_add(1000 * scene as u64 + episode as u64)
}

/// Runs `methods` × `scenes` × `episodes` (episodes in parallel, results in that order);
/// `on_done` sees each row as it finishes.
///
/// # Errors
/// The first failing episode.
pub fn run_explore_suite(
    scenes: &[Scene],
    methods: &[ExploreMethod],
    episodes: usize,
    seed: u64,
    settings: &ExploreSettings,
    cfg: ExplorerConfig,
    on_done: &(dyn Fn(&ExploreRow) + Sync),
) -> Result<Vec<ExploreRow>> {
    let jobs: Vec<(usize, usize, usize)> = (0..scenes.len())
        .flat_map(|s| (0..episodes).flat_map(move |e| (0..methods.len()).map(move |m| (s, e, m))))
        .collect();
    jobs.par_iter()
        .map(|&(s, e, m)| {
            let seed = episode_seed(seed, s, e);
            let outcome = methods[m].run(&scenes[s], settings, cfg, seed)?;
            let row = ExploreRow {
                scene: scenes[s].name.clone(),
                episode: e,
                seed,
                method: methods[m].name().to_string(),
                outcome,
            };
            on_done(&row);
            Ok(row)
        })
        .collect()
}

/// One method's line of the table.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExploreSummary {
    /// Method name.
    pub method: String,
    /// Episodes.
    pub episodes: usize,
    /// Coverage (m²) at the last step.
    pub area: Estimate,
    /// Coverage fraction at the last step.
    pub fraction: Estimate,
    /// Coverage (m²) in the large scenes (explorable area above the median).
    pub area_large: Estimate,
    /// Coverage fraction in the large scenes.
    pub fraction_large: Estimate,
    /// Coverage (m²) in the small scenes.
    pub area_small: Estimate,
    /// Coverage fraction in the small scenes.
    pub fraction_small: Estimate,
    /// `(step, coverage m²)` at the curve's recorded steps.
    pub curve: Vec<(usize, Estimate)>,
    /// Map IoU of occupied cells.
    pub iou_occupied: Estimate,
    /// Map IoU of free cells.
    pub iou_free: Estimate,
    /// Distance between the estimated and the true position at the end (m).
    pub pose_error: Estimate,
    /// Agent decisions per second (all episodes together).
    pub steps_per_second: f64,
}

/// The scenes whose explorable area is above the median of the scenes' areas.
pub fn large_scenes(rows: &[ExploreRow]) -> Vec<String> {
    let mut areas: Vec<(String, f64)> = Vec::new();
    for r in rows {
        if !areas.iter().any(|(s, _)| *s == r.scene) {
            areas.push((r.scene.clone(), r.outcome.explorable_m2));
        }
    }
    let mut sorted: Vec<f64> = areas.iter().map(|a| a.1).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n == 0 {
        return Vec::new();
    }
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };
    areas
        .into_iter()
        .filter(|a| a.1 > median)
        .map(|a| a.0)
        .collect()
}

/// The table: one summary per method, in the order the methods first appear.
pub fn summarise(rows: &[ExploreRow]) -> Vec<ExploreSummary> {
    let large = large_scenes(rows);
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    methods
        .iter()
        .map(|m| {
            let mine: Vec<&ExploreRow> = rows.iter().filter(|r| r.method == *m).collect();
            let pick = |f: &dyn Fn(&ExploreRow) -> Option<f64>| -> Estimate {
                mean_ci(&mine.iter().filter_map(|r| f(r)).collect::<Vec<_>>())
            };
            let is_large = |r: &ExploreRow| large.contains(&r.scene);
            let steps: Vec<usize> = mine
                .first()
                .map(|r| r.outcome.curve.iter().map(|c| c.0).collect())
                .unwrap_or_default();
            let curve = steps
                .iter()
                .map(|&s| {
                    let at = |r: &ExploreRow| {
                        r.outcome
                            .curve
                            .iter()
                            .find(|c| c.0 == s)
                            .map(|c| c.1.area_m2)
                    };
                    (s, pick(&at))
                })
                .collect();
            let (steps_total, secs): (usize, f64) = mine.iter().fold((0, 0.0), |a, r| {
                (a.0 + r.outcome.steps, a.1 + r.outcome.agent_seconds)
            });
            ExploreSummary {
                method: m.to_string(),
                episodes: mine.len(),
                area: pick(&|r| Some(r.outcome.coverage.area_m2)),
                fraction: pick(&|r| Some(r.outcome.coverage.fraction)),
                area_large: pick(&|r| is_large(r).then_some(r.outcome.coverage.area_m2)),
                fraction_large: pick(&|r| is_large(r).then_some(r.outcome.coverage.fraction)),
                area_small: pick(&|r| (!is_large(r)).then_some(r.outcome.coverage.area_m2)),
                fraction_small: pick(&|r| (!is_large(r)).then_some(r.outcome.coverage.fraction)),
                curve,
                iou_occupied: pick(&|r| r.outcome.map_iou.map(|i| i.occupied)),
                iou_free: pick(&|r| r.outcome.map_iou.map(|i| i.free)),
                pose_error: pick(&|r| Some(r.outcome.pose_error_m)),
                steps_per_second: steps_total as f64 / secs.max(1e-12),
            }
        })
        .collect()
}

/// The paired difference `a − b` of coverage (m²) at `step` (`None`: the last step, of
/// episodes of equal length) over the episodes both methods ran (same scene, same seed), with
/// its 95 % interval: whether the benchmark resolves a gap. An episode's coverage up to a step
/// does not depend on its step limit, so rows of runs with different limits pair at the
/// steps both recorded.
pub fn paired_difference(rows: &[ExploreRow], a: &str, b: &str, step: Option<usize>) -> Estimate {
    let at = |r: &ExploreRow| match step {
        None => Some(r.outcome.coverage.area_m2),
        Some(s) => r
            .outcome
            .curve
            .iter()
            .find(|c| c.0 == s)
            .map(|c| c.1.area_m2),
    };
    let diffs: Vec<f64> = rows
        .iter()
        .filter(|r| r.method == a)
        .filter_map(|ra| {
            let rb = rows.iter().find(|rb| {
                rb.method == b
                    && rb.scene == ra.scene
                    && rb.seed == ra.seed
                    && (step.is_some() || rb.outcome.steps == ra.outcome.steps)
            })?;
            Some(at(ra)? - at(rb)?)
        })
        .collect();
    mean_ci(&diffs)
}
