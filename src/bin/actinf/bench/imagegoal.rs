//! `actinf bench imagegoal`: paper 000's image-goal benchmark (Table I) on unseen test
//! apartments, with the map quality of each map variant along expert drives.

use actinf::agent::image_goal::{EpisodeOutcome, GoalPolicy, ImageGoalSuite, run_suite};
use actinf::agent::image_goal_table::{markdown_table, summarise};
use actinf::agent::map_audit::{WrongEdge, audit_edges};
use actinf::agent::map_drive::{MapDriveConfig, embedded_drive};
use actinf::agent::net_nav::NetNavigator;
use actinf::agent::odometry_source::OdometrySource;
use actinf::agent::place_data::place_camera;
use actinf::agent::topo_nav::{PolicyPrior, TopoNavConfig, TopoNavigator};
use actinf::generative::location::{LocationModel, TopologicalConfig};
use actinf::generative::neural::goal_net::{GoalNet, MemoryKind, shipped as goal_shipped};
use actinf::generative::neural::odometry::{VisualOdometry, shipped as vo_shipped};
use actinf::generative::neural::place::{PlaceEncoder, shipped};
use actinf::generative::pose::ScanMatchConfig;
use actinf::world::scenes::apartment;
use actinf::{Error, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `actinf bench imagegoal`.
#[derive(Args, Debug, Clone)]
pub struct ImageGoalArgs {
    /// Test apartments (indices 0..N of the test split; the paper has 7 test scenes).
    #[arg(long, default_value_t = 7)]
    pub scenes: usize,
    /// Episodes per difficulty (the paper: 210, so 630 in all).
    #[arg(long, default_value_t = 210)]
    pub episodes: usize,
    /// Step limit per episode.
    #[arg(long, default_value_t = 300)]
    pub max_steps: usize,
    /// Seed of the episodes and noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Run on training apartments instead (for tuning; report the test split).
    #[arg(long)]
    pub train_split: bool,
    /// Cosine similarity to the goal image at which the current view counts as the goal.
    #[arg(long, default_value_t = 0.8)]
    pub goal_threshold: f64,
    /// Cosine similarity to the goal image at which a map node is a goal candidate.
    #[arg(long, default_value_t = 0.9)]
    pub node_goal_threshold: f64,
    /// F_sim bundle (default: the shipped one).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Methods, comma-separated, of: expert, reactive, lstm, memoryless, similarity,
    /// topological, topological-scan, topological-vo, tmft, topological+tmft.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "expert,reactive,lstm,memoryless,similarity,topological,topological-scan,topological-vo,tmft,topological+tmft"
    )]
    pub methods: Vec<String>,
    /// Directory of the behaviour-cloned policies `goal_<kind>_apartments.safetensors`
    /// (default: the shipped `models/`).
    #[arg(long)]
    pub policies: Option<PathBuf>,
    /// F_vo bundle for `topological-vo` (default: the shipped one).
    #[arg(long)]
    pub fvo: Option<PathBuf>,
    /// `G` of deviating from the route planner's action under the TMFT prior (nats; 4 was
    /// chosen on training apartments 0–3 among 0.5, 1 and 4).
    #[arg(long, default_value_t = 4.0)]
    pub deviation_cost: f64,
    /// Also run the topological navigator at s_th = 0.3, 0.5, 0.6, 0.7.
    #[arg(long)]
    pub sweep: bool,
    /// Steps of the expert drive per test apartment for the map-quality table (0: none).
    #[arg(long, default_value_t = 600)]
    pub drive_steps: usize,
    /// Write the report (markdown) here too.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Which odometry a planner's map integrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Odometry {
    Wheel,
    Scan,
    Visual,
}

/// How a method acts.
#[derive(Clone, Debug)]
enum Method {
    /// The shortest-path expert.
    Expert,
    /// The route-planning navigator (its map's odometry from the source).
    Planner(TopoNavConfig, Odometry),
    /// A behaviour-cloned policy alone.
    Learned(MemoryKind),
    /// The route-planning navigator with the TMFT policy prior.
    PlannerWithPrior(TopoNavConfig),
}

fn method(name: &str, s_th: f64, a: &ImageGoalArgs) -> Result<Method> {
    Ok(match name {
        "reactive" => Method::Learned(MemoryKind::Reactive),
        "lstm" => Method::Learned(MemoryKind::Recurrent),
        "tmft" => Method::Learned(MemoryKind::Tmft),
        "topological+tmft" => match method_config("topological", s_th, a)? {
            Some(c) => Method::PlannerWithPrior(c),
            None => Method::Expert,
        },
        "topological-scan" | "topological-vo" => {
            let c = method_config("topological", s_th, a)?.expect("a planner");
            let o = if name == "topological-scan" {
                Odometry::Scan
            } else {
                Odometry::Visual
            };
            Method::Planner(c, o)
        }
        other => match method_config(other, s_th, a)? {
            Some(c) => Method::Planner(c, Odometry::Wheel),
            None => Method::Expert,
        },
    })
}

fn method_config(name: &str, s_th: f64, a: &ImageGoalArgs) -> Result<Option<TopoNavConfig>> {
    let base = TopoNavConfig {
        goal_threshold: a.goal_threshold,
        node_goal_threshold: a.node_goal_threshold,
        ..TopoNavConfig::default()
    };
    let map = TopologicalConfig {
        similarity_threshold: s_th,
        ..base.map
    };
    Ok(match name {
        "expert" => None,
        "memoryless" => Some(TopoNavConfig {
            use_map: false,
            ..base
        }),
        "similarity" => Some(TopoNavConfig {
            map: TopologicalConfig {
                odometry_factor: false,
                ..map
            },
            ..base
        }),
        "topological" => Some(TopoNavConfig { map, ..base }),
        other => {
            return Err(Error::Config(format!(
                "unknown method {other} (expert, reactive, lstm, memoryless, similarity, \
                 topological, topological-scan, topological-vo, tmft, topological+tmft)"
            )));
        }
    })
}

fn label(name: &str) -> &'static str {
    match name {
        "expert" => "shortest-path expert (true pose; upper bound)",
        "memoryless" => "explorer without memory (ablation)",
        "similarity" => "similarity-only topological map + route planner",
        "reactive" => "reactive (MLP, cloned from the expert)",
        "lstm" => "LSTM (cloned from the expert)",
        "tmft" => "TMFT on the two-factor map (cloned from the expert)",
        "topological+tmft" => "two-factor map + route planner, TMFT policy prior ln E",
        "topological-scan" => "two-factor map (scan-matched odometry) + route planner",
        "topological-vo" => "two-factor map (F_vo odometry) + route planner",
        _ => "two-factor topological map + route planner (w/o TMFT)",
    }
}

/// The learned policies and F_vo, loaded once.
struct Policies {
    dir: Option<PathBuf>,
    fvo: Option<PathBuf>,
    visual: std::sync::OnceLock<Arc<VisualOdometry>>,
    loaded: std::sync::Mutex<Vec<(MemoryKind, Arc<GoalNet>)>>,
}

impl Policies {
    fn visual_odometry(&self) -> Result<Arc<VisualOdometry>> {
        if let Some(v) = self.visual.get() {
            return Ok(v.clone());
        }
        let vo = Arc::new(match &self.fvo {
            Some(p) => VisualOdometry::load_bundle(p, None)?,
            None => vo_shipped::apartments()?,
        });
        Ok(self.visual.get_or_init(|| vo).clone())
    }

    fn source(&self, o: Odometry) -> Result<OdometrySource> {
        Ok(match o {
            Odometry::Wheel => OdometrySource::Wheel,
            Odometry::Scan => OdometrySource::Scan(ScanMatchConfig::default()),
            Odometry::Visual => OdometrySource::Visual(self.visual_odometry()?),
        })
    }

    fn get(&self, kind: MemoryKind) -> Result<Arc<GoalNet>> {
        let mut l = self.loaded.lock().expect("not poisoned");
        if let Some((_, n)) = l.iter().find(|(k, _)| *k == kind) {
            return Ok(n.clone());
        }
        let net = Arc::new(match &self.dir {
            Some(d) => GoalNet::load_bundle(
                &d.join(format!("goal_{}_apartments.safetensors", kind.name())),
                None,
            )?,
            None => goal_shipped::apartments(kind)?,
        });
        if net.config().kind != kind {
            return Err(Error::Config(format!(
                "the {} policy file holds a {} policy",
                kind.name(),
                net.config().kind.name()
            )));
        }
        l.push((kind, net.clone()));
        Ok(net)
    }
}

fn run_method(
    suite: &ImageGoalSuite,
    enc: &Arc<PlaceEncoder>,
    policies: &Policies,
    m: &Method,
    deviation_cost: f64,
) -> Result<Vec<EpisodeOutcome>> {
    let map = TopologicalConfig::default();
    run_suite(suite, || {
        Ok(match m {
            Method::Expert => None,
            Method::Planner(c, o) => Some(Box::new(
                TopoNavigator::new(*c, enc.clone(), suite.camera)?
                    .with_odometry(policies.source(*o)?)?,
            ) as Box<dyn GoalPolicy>),
            Method::Learned(k) => Some(Box::new(NetNavigator::new(
                policies.get(*k)?,
                enc.clone(),
                suite.camera,
                map,
            )?)),
            Method::PlannerWithPrior(c) => {
                let policy = NetNavigator::new(
                    policies.get(MemoryKind::Tmft)?,
                    enc.clone(),
                    suite.camera,
                    c.map,
                )?;
                Some(Box::new(
                    TopoNavigator::new(*c, enc.clone(), suite.camera)?.with_prior(PolicyPrior {
                        policy,
                        deviation_cost,
                    })?,
                ))
            }
        })
    })
}

/// Map quality of each variant along one expert drive per test apartment.
fn map_quality(
    a: &ImageGoalArgs,
    enc: &PlaceEncoder,
    split: actinf::world::scenes::Split,
) -> Result<String> {
    let paper = TopologicalConfig::default();
    let variants = [
        ("two-factor (paper defaults)".to_string(), paper),
        (
            "similarity only".to_string(),
            TopologicalConfig {
                odometry_factor: false,
                ..paper
            },
        ),
    ]
    .into_iter()
    .chain([0.3, 0.5, 0.6, 0.7].map(|s| {
        (
            format!("two-factor, s_th = {s}"),
            TopologicalConfig {
                similarity_threshold: s,
                ..paper
            },
        )
    }));
    let mut totals: Vec<(String, [usize; 5])> = variants.map(|(n, _)| (n, [0; 5])).collect();
    let configs: Vec<TopologicalConfig> = [
        paper,
        TopologicalConfig {
            odometry_factor: false,
            ..paper
        },
    ]
    .into_iter()
    .chain([0.3, 0.5, 0.6, 0.7].map(|s| TopologicalConfig {
        similarity_threshold: s,
        ..paper
    }))
    .collect();
    for i in 0..a.scenes {
        let scene = apartment(split, i)?;
        let cfg = MapDriveConfig {
            steps: a.drive_steps,
            seed: a.seed ^ i as u64,
            ..MapDriveConfig::default()
        };
        let drive = embedded_drive(&scene, enc, &cfg)?;
        for (t, c) in totals.iter_mut().zip(&configs) {
            let m = drive.build_map(*c)?;
            let audit = audit_edges(m.map(), m.truth(), &scene);
            let count = |k: WrongEdge| audit.wrong.iter().filter(|w| w.2 == k).count();
            let add = [
                m.map().len(),
                audit.edges,
                audit.wrong_count(),
                count(WrongEdge::TooLong),
                count(WrongEdge::Blocked),
            ];
            t.1.iter_mut().zip(add).for_each(|(x, y)| *x += y);
        }
    }
    let mut s = format!(
        "\n## Map quality along expert drives ({} steps in each of {} apartments of the same split, moderate noise)\n\n\
         | map | nodes | edges | wrong edges | > d_th in truth | through a wall |\n|---|---|---|---|---|---|\n",
        a.drive_steps, a.scenes
    );
    for (n, t) in totals {
        let _ = writeln!(
            s,
            "| {n} | {} | {} | {} | {} | {} |",
            t[0], t[1], t[2], t[3], t[4]
        );
    }
    Ok(s)
}

/// Runs the benchmark; returns the markdown report.
pub fn run(a: &ImageGoalArgs) -> Result<String> {
    let enc = Arc::new(match &a.model {
        Some(p) => PlaceEncoder::load_bundle(p, None)?,
        None => shipped::apartments()?,
    });
    let suite = ImageGoalSuite {
        episodes_per_difficulty: a.episodes,
        max_steps: a.max_steps,
        camera: place_camera(enc.config()),
        ..ImageGoalSuite::paper(a.scenes, a.seed)
    };
    let suite = if a.train_split {
        ImageGoalSuite {
            split: actinf::world::scenes::Split::Train,
            ..suite
        }
    } else {
        suite
    };
    let split = if a.train_split { "training" } else { "test" };
    let mut rows = Vec::new();
    let mut timing = String::new();
    let policies = Policies {
        dir: a.policies.clone(),
        fvo: a.fvo.clone(),
        visual: std::sync::OnceLock::new(),
        loaded: std::sync::Mutex::new(Vec::new()),
    };
    for m in &a.methods {
        let t0 = Instant::now();
        let out = run_method(
            &suite,
            &enc,
            &policies,
            &method(m, 0.4, a)?,
            a.deviation_cost,
        )?;
        let _ = writeln!(
            timing,
            "- {}: {:.0} s",
            label(m),
            t0.elapsed().as_secs_f64()
        );
        rows.push((label(m).to_string(), out));
    }
    let mut report = format!(
        "# Image-goal navigation (paper 000, Table I protocol)\n\n{} episodes per difficulty in \
         {split} apartments 0..{}, {} steps at most, success within {} m (geodesic, no STOP), \
         moderate actuation and odometry noise, RGB-D {}x{} at 90° HFOV, seed {}. SR with \
         Wilson 95 % intervals; SPL and DTS as mean ± 95 % half-width; DTS = closest distance \
         minus 1 m (paper eq. 14). The view counts as the goal at cosine similarity ≥ {}, a map node at ≥ {}.\n\n",
        a.episodes,
        a.scenes,
        a.max_steps,
        suite.success_distance,
        suite.camera.height,
        suite.camera.width,
        a.seed,
        a.goal_threshold,
        a.node_goal_threshold
    );
    report.push_str(&markdown_table(&rows));
    if a.sweep {
        report.push_str("\n## s_th sweep (two-factor map + route planner)\n\n| s_th | SR | SPL | DTS |\n|---|---|---|---|\n");
        for s in [0.3, 0.4, 0.5, 0.6, 0.7] {
            let out = run_method(
                &suite,
                &enc,
                &policies,
                &method("topological", s, a)?,
                a.deviation_cost,
            )?;
            let (_, t) = summarise(&out);
            let _ = writeln!(
                report,
                "| {s} | {:.3} | {:.3} | {:.3} |",
                t.sr.mean, t.spl.mean, t.dts.mean
            );
        }
    }
    if a.drive_steps > 0 {
        report.push_str(&map_quality(a, &enc, suite.split)?);
    }
    let _ = write!(report, "\n## Wall time (2 threads)\n\n{timing}");
    if let Some(p) = &a.out {
        actinf::io::fsio::atomic_write(p, report.as_bytes())?;
    }
    Ok(report)
}
