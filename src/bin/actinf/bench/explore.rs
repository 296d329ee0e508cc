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
    /// Summarise the rows.json of an earlier run instead of running (the table, differences
    /// and, with --out, the figure).
    #[arg(long)]
    rows: Option<PathBuf>,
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
    if let Some(path) = &a.rows {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let rows: Vec<ExploreRow> = serde_json::from_str(&text).map_err(|e| Error::Parse {
            source_name: path.display().to_string(),
            message: format!("not the rows.json of actinf bench explore: {e}"),
        })?;
        if let Some(dir) = &a.out {
            write_outputs(dir, &rows)?;
        }
        return Ok(report(a, &rows, f64::NAN));
    }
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
    let report = report(a, &rows, wall);
    if let Some(dir) = &a.out {
        write_outputs(dir, &rows)?;
    }
    Ok(report)
}

fn report(a: &ExploreArgs, rows: &[ExploreRow], wall: f64) -> String {
    let summary = summarise(rows);
    let mut r = format!(
        "# actinf bench explore: {} {} apartments from {}, {} episodes each, {} steps, seed {}, {} odometry, {}\n\n",
        a.scenes,
        a.split,
        a.first,
        a.episodes,
        a.steps,
        a.seed,
        a.odometry,
        if wall.is_nan() {
            "summarised from saved rows".to_string()
        } else {
            format!("{wall:.0} s wall")
        }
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
    let last = summary
        .iter()
        .filter_map(|s| s.curve.last().map(|c| c.0))
        .max()
        .unwrap_or(0);
    for step in (100..=last).step_by(100) {
        let _ = write!(r, "| {step} |");
        for s in &summary {
            let cell = s
                .curve
                .iter()
                .find(|c| c.0 == step)
                .map_or("-".to_string(), |c| ci(&c.1, 2));
            let _ = write!(r, " {cell} |");
        }
        r += "\n";
    }
    r += "\nPaired differences of coverage (m², same scenes and seeds) at steps 300, 600 and the last:\n\n";
    let names: Vec<&str> = summary.iter().map(|s| s.method.as_str()).collect();
    for (i, x) in names.iter().enumerate() {
        for y in &names[i + 1..] {
            let mut parts = Vec::new();
            for step in [Some(300), Some(600), None] {
                let d = paired_difference(rows, y, x, step);
                if d.mean.is_nan() {
                    continue;
                }
                let resolved = if d.lo > 0.0 || d.hi < 0.0 {
                    "resolved"
                } else {
                    "not resolved"
                };
                let when = step.map_or("last".to_string(), |s| s.to_string());
                parts.push(format!("{when}: {} ({resolved})", ci(&d, 2)));
            }
            let _ = writeln!(r, "- {y} − {x}: {}", parts.join("; "));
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
