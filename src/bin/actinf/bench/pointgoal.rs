//! `actinf bench pointgoal`: paper 001's point-goal navigation — A* on the semantic octree
//! built online from depth (and, with `--regressor`, the learned velocity regressor) against
//! the shortest-path expert on the true scene.

use actinf::Result;
use actinf::agent::point_goal::{PointGoalConfig, PointGoalMethod, run_point_goal_suite};
use clap::Args;
use std::fmt::Write as _;

/// Options of the point-goal benchmark.
#[derive(Args, Debug)]
pub struct PointGoalArgs {
    /// Scenes (`room` is paper 001's 7 x 7 m room; `apartment-test-N` are unseen apartments).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "room,apartment-test-0,apartment-test-1,apartment-test-2"
    )]
    scenes: Vec<String>,
    /// Episodes per scene.
    #[arg(long, default_value_t = 10)]
    episodes: usize,
    /// Geodesic start-goal range (m).
    #[arg(long, value_delimiter = ',', num_args = 2, default_values_t = [1.5, 5.0])]
    range: Vec<f64>,
    /// Seed of the episodes.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Step limit per episode (0.1 s each).
    #[arg(long, default_value_t = 1000)]
    max_steps: usize,
    /// Also drive with this velocity regressor (`actinf train velocity --out`); `shipped`
    /// for the one in `models/`.
    #[cfg(feature = "neural")]
    #[arg(long)]
    regressor: Option<String>,
}

/// Runs the benchmark and returns a Markdown table.
pub fn run(a: &PointGoalArgs) -> Result<String> {
    let cfg = PointGoalConfig {
        max_steps: a.max_steps,
        ..PointGoalConfig::default()
    };
    #[cfg(feature = "neural")]
    let net = match a.regressor.as_deref() {
        None => None,
        Some("shipped") => Some(actinf::generative::neural::velocity::shipped::room()?),
        Some(p) => Some(
            actinf::generative::neural::velocity::VelocityRegressor::load_bundle(
                std::path::Path::new(p),
                None,
            )?,
        ),
    };
    #[allow(unused_mut)]
    let mut methods = vec![
        PointGoalMethod::Expert,
        PointGoalMethod::OnlineMap,
        PointGoalMethod::GoalBearing,
    ];
    #[cfg(feature = "neural")]
    if let Some(n) = &net {
        methods.push(PointGoalMethod::Regressor(n));
    }
    let mut r = format!(
        "# actinf bench pointgoal: {} episodes per scene, geodesic {}-{} m, success within {} m, seed {}\n\n| scene | method | SR | SPL | collisions / episode | final distance (m) |\n|---|---|---|---|---|---|\n",
        a.episodes, a.range[0], a.range[1], cfg.success_distance, a.seed
    );
    for name in &a.scenes {
        let scene = actinf::world::scenes::by_name(name)?;
        for s in run_point_goal_suite(
            &scene,
            (a.range[0], a.range[1]),
            a.episodes,
            a.seed,
            &methods,
            &cfg,
        )? {
            let _ = writeln!(
                r,
                "| {name} | {} | {:.1} % | {:.3} | {:.1} | {:.2} |",
                s.method,
                100.0 * s.success,
                s.spl,
                s.collisions,
                s.distance_to_goal
            );
        }
    }
    Ok(r)
}
