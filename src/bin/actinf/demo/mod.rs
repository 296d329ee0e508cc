//! The end-to-end hierarchical active-inference demo of paper 003 in the
//! simulated warehouse (`cargo run --release`, or `actinf demo`).
//!
//! 1. **Mapping drive** ([`drive`]): a long teleop-like route (default 9000
//!    frames at 200 ms, 30 minutes) through all four aisles with loops, with
//!    noisy twists and odometry; every frame is rendered and filtered through
//!    the deep state-space model (posterior mean = latent state).
//! 2. **Maps** ([`mapping`]): on the same recording, the full model (latent +
//!    pose cells + view injection) and two ablations (odometry only; latent
//!    similarity only) each build an experience map; wrong loop closures, map
//!    error after the best similarity transform and memory are measured.
//! 3. **Navigation** ([`navigate`]): chained goal episodes from where the drive
//!    ended (run twice: with the agent's own pose estimate, then given the true
//!    pose on the map); each goal is an image, recognised as the node with the closest
//!    latent, reached by the [`HierarchicalAgent`](actinf::planning::hierarchical::HierarchicalAgent)
//!    (G_high route, G_low actions); success and SPL as Habitat defines them.
//! 4. **Report** ([`report`]): `report.md` with the table, figures as SVG and PNG,
//!    the map as JSON.
//!
//! Ground truth (true poses, geodesic distances) is used only to evaluate and
//! to draw, never by the agent — except in the report's second navigation
//! pass, which is handed the true pose on the map on purpose
//! ([`navigate::Localisation::Oracle`]): an upper bound that tells a failure of
//! the pose estimate from one of the map or the planner.

pub mod drive;
mod episodes;
pub mod lab;
pub mod latent;
pub mod map_frame;
pub mod mapping;
pub mod navigate;
pub mod report;
mod summary;
#[cfg(test)]
mod tests;

use actinf::generative::location::{ExperienceMap, LocationModel};
use actinf::generative::neural::ssm::DeepSsm;
use actinf::world::{CameraConfig, OccupancyGrid, Renderer, Scene, scenes};
use actinf::{Error, Result};
use mapping::{MapRun, MapStats, Variant};
use navigate::{EpisodeResult, NavSettings};
use std::path::{Path, PathBuf};
use std::time::Instant;
use summary::{markdown, mean};

/// `actinf demo` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct DemoArgs {
    /// Frames of the mapping drive (200 ms each).
    #[arg(long, default_value_t = 9000)]
    pub frames: usize,
    /// Goal episodes with image goals.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Further episodes with the goal location given instead of an image
    /// (paper 003 §5.3.3's setting; separates navigation from recognition).
    #[arg(long, default_value_t = 5)]
    pub location_episodes: usize,
    /// Report directory.
    #[arg(long, default_value = "target/actinf-demo")]
    pub out: PathBuf,
    /// Seed (drive noise, goals, Monte-Carlo G_low).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// State-space model checkpoint (safetensors written by `actinf train ssm`);
    /// default: the model embedded in the crate.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Step limit per goal episode.
    #[arg(long, default_value_t = 250)]
    pub max_steps: usize,
    /// Weight of G_low's latent-state term against its pose term (eq. 12);
    /// 0 (the default) plans on the pose alone. An untrained model always
    /// uses 0.
    #[arg(long, default_value_t = 0.0)]
    pub state_weight: f64,
    /// Which map (and path integrator) navigation runs on: `full`,
    /// `odometry` (the no-view-injection ablation) or `no-scan` (no scan
    /// alignment, in mapping or in tracking).
    #[arg(long, default_value = "full")]
    pub nav_map: String,
    /// How the navigator knows its map-frame pose: `particles` (Monte-Carlo
    /// localisation against the node scans), `tracking` (re-localised on the
    /// frozen map by pose cells and views, `ExperienceMap::track`: RatSLAM's
    /// way), `dead-reckoning` (the ablation) or `oracle` (evaluation-only
    /// upper bound: the true pose relative to the node created nearest it).
    #[arg(long, default_value = "particles")]
    pub localisation: String,
    /// Shortcut links after the drive join nodes closer than this (m, map
    /// frame) whose stored scans saw the straight path free
    /// (`ExperienceMap::link_nearby`); 0 adds none (the ablation).
    #[arg(long, default_value_t = mapping::SHORTCUT_RADIUS)]
    pub shortcut_radius: f64,
    /// Head for the next node in a straight line even where the free path
    /// bends (ablation of the free-space waypoints, `FreeSpace`).
    #[arg(long)]
    pub no_free_space: bool,
}

impl Default for DemoArgs {
    fn default() -> Self {
        Self {
            frames: 9000,
            episodes: 20,
            location_episodes: 5,
            out: PathBuf::from("target/actinf-demo"),
            seed: 1,
            model: None,
            max_steps: 250,
            state_weight: 0.0,
            nav_map: "full".into(),
            localisation: "particles".into(),
            shortcut_radius: mapping::SHORTCUT_RADIUS,
            no_free_space: false,
        }
    }
}

/// Where the state-space model came from.
#[derive(Debug, Clone)]
pub enum ModelSource {
    /// The pre-trained warehouse model embedded in the crate
    /// ([`shipped::warehouse`](actinf::generative::neural::ssm::shipped::warehouse)).
    Shipped,
    /// A checkpoint file.
    File(PathBuf),
    /// Freshly initialised weights (no training): a random-projection encoder (the
    /// demo's tests use it to run the whole pipeline fast).
    #[cfg_attr(not(test), expect(dead_code, reason = "constructed by the tests"))]
    Untrained(u64),
}

/// Everything the demo measured.
#[derive(Debug)]
pub struct DemoOutcome {
    /// Map figures per variant.
    pub maps: Vec<MapStats>,
    /// Goal episodes.
    pub episodes: Vec<EpisodeResult>,
    /// The same navigation given the true pose on the map
    /// ([`Localisation::Oracle`](navigate::Localisation::Oracle); empty when
    /// that was the main run's localisation).
    pub oracle_episodes: Vec<EpisodeResult>,
    /// The report file.
    pub report: PathBuf,
    /// The markdown text.
    #[cfg_attr(not(test), expect(dead_code, reason = "read by the tests"))]
    pub markdown: String,
}

/// Loads the state-space model the demo runs on.
pub fn load_model(args: &DemoArgs) -> Result<(DeepSsm, ModelSource)> {
    match &args.model {
        Some(p) => Ok((DeepSsm::load(p)?, ModelSource::File(p.clone()))),
        None => Ok((
            actinf::generative::neural::ssm::shipped::warehouse()?,
            ModelSource::Shipped,
        )),
    }
}

/// Runs the demo with `model`, writing the report under `args.out`.
pub fn run_with(args: &DemoArgs, model: DeepSsm, source: &ModelSource) -> Result<DemoOutcome> {
    let t_all = Instant::now();
    let dt = 0.2;
    let scene = scenes::warehouse();
    // the camera the model sees: its own image size, Habitat's 90° HFOV at 0.88 m
    let camera = CameraConfig {
        width: model.config().width,
        height: model.config().height,
        ..CameraConfig::default()
    };
    let renderer = Renderer::new(&scene, camera)?;
    let robot = drive::robot_config();
    let grid = OccupancyGrid::from_scene(&scene, 0.05, robot.radius)?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::io(&args.out, e))?;
    let t0 = Instant::now();
    let experts = drive::WaypointExperts::new(&scene, &grid, robot)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let rec = drive::record(
        &scene,
        &renderer,
        &experts,
        &model,
        args.frames,
        dt,
        args.seed,
        32,
    )?;
    let runs = build_maps(&rec, dt, args.shortcut_radius)?;
    check_saved_map(&args.out.join("map.json"), &runs[0])?;
    let nav = nav_settings(args, source, dt)?;
    let nav_run = nav_map_index(&args.nav_map)?;
    let (episodes, nav_t, model) =
        navigate::run(&scene, &renderer, &grid, model, &rec, &runs[nav_run], &nav)?;
    // the same navigation given the true pose on the map: the upper bound
    // that separates localisation failures from the map's and the planner's
    let oracle = match nav.localisation {
        navigate::Localisation::Oracle => Vec::new(),
        _ => {
            let on_truth = NavSettings {
                localisation: navigate::Localisation::Oracle,
                ..nav
            };
            navigate::run(
                &scene,
                &renderer,
                &grid,
                model,
                &rec,
                &runs[nav_run],
                &on_truth,
            )?
            .0
        }
    };
    let total_s = t_all.elapsed().as_secs_f64();
    // figures
    let t0 = Instant::now();
    map_figures(&scene, &rec, &runs, &args.out)?;
    navigation_figure(&scene, &episodes, &runs[nav_run], &args.out)?;
    let fig_s = t0.elapsed().as_secs_f64();
    let timing = Timing {
        frames: args.frames,
        setup_s,
        render_s: rec.render_s,
        ssm_s: rec.ssm_s,
        drive_s: rec.drive_s,
        total_s,
        fig_s,
    };
    actinf::io::fsio::atomic_write(
        args.out.join("navigation_trace.csv"),
        navigate::trace_csv(&episodes).as_bytes(),
    )?;
    actinf::io::fsio::atomic_write(
        args.out.join("map_nodes.csv"),
        mapping::nodes_csv(&runs[nav_run])?.as_bytes(),
    )?;
    let md = markdown(args, source, &runs, &episodes, &oracle, &nav_t, &timing);
    let report_path = args.out.join("report.md");
    actinf::io::fsio::atomic_write(&report_path, md.as_bytes())?;
    Ok(DemoOutcome {
        maps: runs.into_iter().map(|r| r.stats).collect(),
        episodes,
        oracle_episodes: oracle,
        report: report_path,
        markdown: md,
    })
}

/// The experience maps of the four variants (full model, odometry only, latent only, no
/// scan alignment, in that order) built on the same recording.
fn build_maps(rec: &drive::Recording, dt: f64, shortcut_radius: f64) -> Result<Vec<MapRun>> {
    [
        Variant::Full,
        Variant::OdometryOnly,
        Variant::LatentOnly,
        Variant::NoScan,
    ]
    .iter()
    .map(|v| mapping::build(rec, *v, dt, shortcut_radius))
    .collect::<Result<_>>()
}

/// Saves the full map to `path` and checks that it reloads with the same nodes and links
/// (the map's file format round-trips).
fn check_saved_map(path: &Path, run: &MapRun) -> Result<()> {
    run.map.save(path)?;
    let back = ExperienceMap::load(path)?;
    if back.len() != run.map.len() || back.link_count() != run.map.link_count() {
        return Err(Error::Numerical(
            "saved map does not reload identically".into(),
        ));
    }
    Ok(())
}

/// The navigation settings of the goal episodes: 6 Monte-Carlo samples over a horizon of
/// 8 steps (G_low, eq. 12); an untrained model plans on the pose term alone.
fn nav_settings(args: &DemoArgs, source: &ModelSource, dt: f64) -> Result<NavSettings> {
    Ok(NavSettings {
        episodes: args.episodes,
        location_episodes: args.location_episodes,
        max_steps: args.max_steps,
        dt,
        samples: 6,
        horizon: 8,
        seed: args.seed,
        state_weight: match source {
            ModelSource::Untrained(_) => 0.0,
            ModelSource::File(_) | ModelSource::Shipped => args.state_weight,
        },
        localisation: navigate::Localisation::parse(&args.localisation)?,
        free_space: !args.no_free_space,
    })
}

/// The index in [`build_maps`]' order of the map `--nav-map` names.
fn nav_map_index(nav_map: &str) -> Result<usize> {
    match nav_map {
        "full" => Ok(0),
        "odometry" => Ok(1),
        "no-scan" => Ok(3),
        other => Err(Error::InvalidValue {
            what: "--nav-map".into(),
            index: String::new(),
            value: other.into(),
            reason: "must be full, odometry or no-scan".into(),
        }),
    }
}

/// One figure per map variant: the floor plan, the true drive (grey) and the map after
/// the best similarity transform (blue links and nodes).
fn map_figures(scene: &Scene, rec: &drive::Recording, runs: &[MapRun], out: &Path) -> Result<()> {
    let truth = report::truth_line(&rec.true_poses);
    for (run, name) in runs.iter().zip([
        "map_full",
        "map_odometry_only",
        "map_latent_only",
        "map_no_scan",
    ]) {
        let (pts, links) = report::aligned_map(run)?;
        report::figure(
            scene,
            &[
                report::Layer {
                    lines: vec![truth.clone()],
                    dots: &[],
                    color: [150, 150, 150],
                    width: 0.03,
                },
                report::Layer {
                    lines: links,
                    dots: &[],
                    color: [30, 90, 200],
                    width: 0.04,
                },
                report::Layer {
                    lines: vec![],
                    dots: &pts,
                    color: [20, 60, 160],
                    width: 0.06,
                },
            ],
            out,
            name,
        )?;
    }
    Ok(())
}

/// The navigation figure: up to three episodes (given locations first) over the aligned
/// navigated map, each with its planned route (green) and trajectory (red), starts (blue)
/// and goals (green dots).
fn navigation_figure(
    scene: &Scene,
    episodes: &[EpisodeResult],
    run: &MapRun,
    out: &Path,
) -> Result<()> {
    let (pts, links) = report::aligned_map(run)?;
    let show: Vec<&EpisodeResult> = episodes
        .iter()
        .filter(|e| !e.image_goal)
        .take(3)
        .chain(
            episodes
                .iter()
                .filter(|e| e.image_goal)
                .take(3 - episodes.iter().filter(|e| !e.image_goal).count().min(3)),
        )
        .collect();
    let mut layers = vec![report::Layer {
        lines: links,
        dots: &[],
        color: [150, 170, 220],
        width: 0.03,
    }];
    let goals: Vec<[f64; 2]> = show.iter().map(|e| e.goal).collect();
    let starts: Vec<[f64; 2]> = show.iter().map(|e| e.start).collect();
    for e in &show {
        layers.push(report::Layer {
            lines: vec![report::route_line(&pts, e)],
            dots: &[],
            color: [20, 160, 60],
            width: 0.08,
        });
        layers.push(report::Layer {
            lines: vec![e.trajectory.clone()],
            dots: &[],
            color: [210, 30, 30],
            width: 0.04,
        });
    }
    layers.push(report::Layer {
        lines: vec![],
        dots: &goals,
        color: [20, 160, 60],
        width: 0.18,
    });
    layers.push(report::Layer {
        lines: vec![],
        dots: &starts,
        color: [20, 60, 200],
        width: 0.15,
    });
    report::figure(scene, &layers, out, "navigation")
}

struct Timing {
    frames: usize,
    setup_s: f64,
    render_s: f64,
    ssm_s: f64,
    drive_s: f64,
    total_s: f64,
    fig_s: f64,
}

/// `actinf demo`: runs and returns the console summary.
pub fn run(args: &DemoArgs) -> Result<String> {
    let (model, source) = load_model(args)?;
    let out = run_with(args, model, &source)?;
    let m = &out.maps[0];
    let img: Vec<&EpisodeResult> = out.episodes.iter().filter(|e| e.image_goal).collect();
    let loc: Vec<&EpisodeResult> = out.episodes.iter().filter(|e| !e.image_goal).collect();
    let oracle = match out.oracle_episodes.iter().filter(|e| e.image_goal).count() {
        0 => String::new(),
        n => format!(
            "; image goals with the true pose on the map SR {:.2} ({n})",
            mean(
                out.oracle_episodes
                    .iter()
                    .filter(|e| e.image_goal)
                    .map(|e| e.metrics.success)
            )
        ),
    };
    Ok(format!(
        "hierarchical active inference demo: {} nodes, {} wrong closures, map RMSE {:.2} m; image goals SR {:.2} SPL {:.2} ({} episodes); given locations SR {:.2} SPL {:.2} ({}){oracle}\nreport: {}",
        m.nodes,
        m.wrong_closures,
        m.map_rmse,
        mean(img.iter().map(|e| e.metrics.success)),
        mean(img.iter().map(|e| e.metrics.spl)),
        img.len(),
        mean(loc.iter().map(|e| e.metrics.success)),
        mean(loc.iter().map(|e| e.metrics.spl)),
        loc.len(),
        display(&out.report)
    ))
}

fn display(p: &Path) -> String {
    std::fs::canonicalize(p)
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}
