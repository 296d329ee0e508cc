//! `actinf bench explore`: paper 002's exploration benchmark — random, nearest-frontier and
//! active-inference (information gain minus path cost) global policies on unseen apartments,
//! 1000 steps with actuation and odometry noise, paired seeds; coverage with 95 % intervals,
//! large/small scenes, coverage curves, map IoU and decisions per second.

use actinf::agent::explore::{
    ExploreMethod, ExploreRow, ExploreSettings, ExplorerConfig, OdometryKind, paired_difference,
    run_explore_suite, summarise,
};
use actinf::agent::image_goal_table::Estimate;
use actinf::io::chart::{LineChart, PALETTE, Series};
use actinf::planning::exploration::InformationGainGoal;
use actinf::world::scenes::{Split, apartment};
use actinf::{Error, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Options of the exploration benchmark.
#[derive(Args, Debug)]
pub struct ExploreArgs {
    /// Apartment split (`test`: unseen layouts; `train` for choosing settings).
    #[arg(long, default_value = "test")]
    split: String,
    /// First apartment index.
    #[arg(long, default_value_t = 0)]
    first: usize,
    /// Number of apartments.
    #[arg(long, default_value_t = 10)]
    scenes: usize,
    /// Episodes per apartment (each method runs the same seeds).
    #[arg(long, default_value_t = 2)]
    episodes: usize,
    /// Steps per episode.
    #[arg(long, default_value_t = 1000)]
    steps: usize,
    /// Seed of the episodes.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Global policies: random, frontier, info-gain, and the ablations
    /// info-gain-no-path-cost, info-gain-half-prior.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "random,frontier,info-gain"
    )]
    methods: Vec<String>,
    /// Path cost λ of the information-gain policies (nats per metre; not of the
    /// `info-gain-no-path-cost` ablation).
    #[arg(long)]
    cost_per_metre: Option<f64>,
    /// Pose increments of every agent: `wheel` (dead reckoning) or `scan` (ICP of
    /// consecutive horizon scans from the wheel increment).
    #[arg(long, default_value = "wheel")]
    odometry: String,
    /// Skip the reference map (no map IoU, about half the mapping time).
    #[arg(long)]
    no_map_iou: bool,
    /// Write rows.json, summary.json and coverage.png here.
    #[arg(long)]
    out: Option<PathBuf>,
}

fn ci(e: &Estimate, digits: usize) -> String {
    if e.mean.is_nan() {
        return "-".into();
    }
    format!(
        "{:.*} [{:.*}, {:.*}]",
        digits, e.mean, digits, e.lo, digits, e.hi
    )
}

fn methods(a: &ExploreArgs) -> Result<Vec<ExploreMethod>> {
    a.methods
        .iter()
        .map(|m| {
            Ok(match ExploreMethod::parse(m)? {
                ExploreMethod::InfoGain(p, name) if p.cost_per_metre > 0.0 => {
                    ExploreMethod::InfoGain(
                        InformationGainGoal {
                            cost_per_metre: a.cost_per_metre.unwrap_or(p.cost_per_metre),
                            ..p
                        },
                        name,
                    )
                }
                other => other,
            })
        })
        .collect()
}

/// Runs the benchmark and returns a Markdown report.
pub fn run(a: &ExploreArgs) -> Result<String> {
    let split = match a.split.as_str() {
        "test" => Split::Test,
        "train" => Split::Train,
        s => {
            return Err(Error::Config(format!(
                "--split {s}: expected test or train"
            )));
        }
    };
    let scenes = (a.first..a.first + a.scenes)
        .map(|i| apartment(split, i))
        .collect::<Result<Vec<_>>>()?;
    let methods = methods(a)?;
    let settings = ExploreSettings {
        steps: a.steps,
        reference_map: !a.no_map_iou,
        ..ExploreSettings::default()
    };
    let odometry = match a.odometry.as_str() {
        "wheel" => OdometryKind::Wheel,
        "scan" => OdometryKind::Scan,
        s => {
            return Err(Error::Config(format!(
                "--odometry {s}: expected wheel or scan"
            )));
        }
    };
    let cfg = ExplorerConfig {
        odometry,
        ..ExplorerConfig::default()
    };
    let start = std::time::Instant::now();
    let rows = run_explore_suite(
        &scenes,
        &methods,
        a.episodes,
        a.seed,
        &settings,
        cfg,
        &|r: &ExploreRow| {
            eprintln!(
                "{} episode {} {}: {:.2} m2 ({:.3})",
                r.scene,
                r.episode,
                r.method,
                r.outcome.coverage.area_m2,
                r.outcome.coverage.fraction
            )
        },
    )?;
    let wall = start.elapsed().as_secs_f64();
    let report = report(a, &methods, &rows, wall);
    if let Some(dir) = &a.out {
        write_outputs(dir, &rows)?;
    }
    Ok(report)
}

fn report(a: &ExploreArgs, methods: &[ExploreMethod], rows: &[ExploreRow], wall: f64) -> String {
    let summary = summarise(rows);
    let mut r = format!(
        "# actinf bench explore: {} {} apartments from {}, {} episodes each, {} steps, seed {}, {} odometry, {:.0} s wall\n\n",
        a.scenes, a.split, a.first, a.episodes, a.steps, a.seed, a.odometry, wall
    );
    r += "| method | episodes | coverage m² | fraction | large m² | large fraction | small m² | small fraction | IoU occupied | IoU free | final pose error m | steps/s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for s in &summary {
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} |",
            s.method,
            s.episodes,
            ci(&s.area, 2),
            ci(&s.fraction, 3),
            ci(&s.area_large, 2),
            ci(&s.fraction_large, 3),
            ci(&s.area_small, 2),
            ci(&s.fraction_small, 3),
            ci(&s.iou_occupied, 3),
            ci(&s.iou_free, 3),
            ci(&s.pose_error, 2),
            s.steps_per_second
        );
    }
    r += "\nCoverage (m²) along the episode:\n\n| step |";
    for s in &summary {
        let _ = write!(r, " {} |", s.method);
    }
    r += "\n|---|";
    r += &"---|".repeat(summary.len());
    r += "\n";
    if let Some(first) = summary.first() {
        for (k, (step, _)) in first.curve.iter().enumerate() {
            if step % 100 != 0 || *step == 0 {
                continue;
            }
            let _ = write!(r, "| {step} |");
            for s in &summary {
                let _ = write!(r, " {} |", ci(&s.curve[k].1, 2));
            }
            r += "\n";
        }
    }
    r += "\nPaired differences of final coverage (m², same scenes and seeds):\n\n";
    for (i, x) in methods.iter().enumerate() {
        for y in &methods[i + 1..] {
            let d = paired_difference(rows, y.name(), x.name());
            let resolved = if d.lo > 0.0 || d.hi < 0.0 {
                "resolved"
            } else {
                "not resolved"
            };
            let _ = writeln!(
                r,
                "- {} − {}: {} ({resolved})",
                y.name(),
                x.name(),
                ci(&d, 2)
            );
        }
    }
    r
}

fn write_outputs(dir: &std::path::Path, rows: &[ExploreRow]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    actinf::io::fsio::atomic_write(dir.join("rows.json"), to_json(&rows)?.as_bytes())?;
    let summary = summarise(rows);
    actinf::io::fsio::atomic_write(dir.join("summary.json"), to_json(&summary)?.as_bytes())?;
    let chart = LineChart {
        title: "coverage (m2) over steps".into(),
        x_label: "step".into(),
        log_y: false,
        series: summary
            .iter()
            .enumerate()
            .map(|(k, s)| Series {
                name: s.method.clone(),
                color: PALETTE[k % PALETTE.len()],
                points: s.curve.iter().map(|(t, e)| (*t as f64, e.mean)).collect(),
            })
            .collect(),
    };
    chart.write_png(dir.join("coverage.png"), 640, 420)
}

/// Pretty JSON with a typed error.
fn to_json<T: serde::Serialize>(v: &T) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| Error::Config(format!("JSON encoding failed: {e}")))
}
