//! The `actinf world …` command line: record TUM-layout sequences, render views and
//! maps, export scenes. [`WorldArgs`] is a clap `Args` struct the binary mounts as a
//! subcommand; [`run`] executes it and returns a short report (no printing here).

use super::camera::CameraConfig;
use super::drive::MixedDriver;
use super::episode::{Difficulty, sample_free_pose, sample_goal_from};
use super::expert::ShortestPathExpert;
use super::fmm::FmmOrder;
use super::geodesic::GeodesicField;
use super::geometry::{Pose2, Vec2};
use super::image::{ImageData, depth_to_u16, write_png};
use super::occupancy::OccupancyGrid;
use super::render::Renderer;
use super::robot::{self, Command, DiscreteAction, NoiseConfig, RobotConfig};
use super::scene::Scene;
use super::scenes;
use super::topdown::{self, Overlay};
use super::tum::TumWriter;
use crate::{Error, Result};
use clap::{Args, Subcommand, ValueEnum};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// `actinf world`: simulated indoor worlds.
#[derive(Args, Debug, Clone)]
pub struct WorldArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: WorldCommand,
}

/// The `world` subcommands.
#[derive(Subcommand, Debug, Clone)]
pub enum WorldCommand {
    /// Drive a robot through a scene and write a TUM RGB-D sequence.
    Record(RecordArgs),
    /// Render one view (RGB PNG, optionally depth/semantics and a top-down map).
    Render(RenderArgs),
    /// Write a scene as JSON (the documented scene format).
    ExportScene(ExportArgs),
}

/// How the recording robot is driven.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// Shortest-path expert to a chain of random goals.
    Expert,
    /// Shortest-path expert around a closed loop of waypoints (`--waypoints`; default:
    /// all four aisles in the warehouse, the four corners elsewhere).
    Loop,
    /// Random walk: forward 70 %, turns otherwise, turn after collisions.
    Random,
    /// Action-diverse twist segments (turn in place, arcs, straight; turn after collisions):
    /// [`super::drive::MixedDriver`], for training action-conditioned models.
    Mixed,
}

/// Noise presets.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseLevel {
    /// Noiseless actuation and odometry.
    None,
    /// [`NoiseConfig::moderate`].
    Moderate,
}

/// Command type used by expert and loop policies.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionKind {
    /// Habitat discrete actions.
    Discrete,
    /// Twists (v, ω, dt).
    Twist,
}

/// Goal distance ranges for the expert policy.
#[derive(ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum DifficultyArg {
    /// 1.5–3 m.
    Easy,
    /// 3–5 m.
    Medium,
    /// 5–10 m.
    Hard,
}

/// Camera options shared by the subcommands.
#[derive(Args, Debug, Clone)]
pub struct CameraArgs {
    /// Image width (pixels).
    #[arg(long, default_value_t = 80)]
    pub width: usize,
    /// Image height (pixels).
    #[arg(long, default_value_t = 64)]
    pub height: usize,
    /// Horizontal field of view (degrees).
    #[arg(long, default_value_t = 90.0)]
    pub hfov: f64,
    /// Camera height (m).
    #[arg(long, default_value_t = 0.88)]
    pub camera_height: f64,
}

impl CameraArgs {
    fn config(&self) -> CameraConfig {
        CameraConfig {
            width: self.width,
            height: self.height,
            hfov_deg: self.hfov,
            height_m: self.camera_height,
        }
    }
}

/// `actinf world record`.
#[derive(Args, Debug, Clone)]
pub struct RecordArgs {
    /// Scene name (warehouse, room, apartment-train-N, apartment-test-N) or a .json file.
    #[arg(long)]
    pub scene: String,
    /// Number of frames.
    #[arg(long)]
    pub frames: usize,
    /// Output directory (must not exist; written atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Driving policy.
    #[arg(long, value_enum, default_value_t = Policy::Expert)]
    pub policy: Policy,
    /// Discrete actions or twists (expert and loop policies).
    #[arg(long, value_enum, default_value_t = ActionKind::Discrete)]
    pub actions: ActionKind,
    /// Goal distance range for the expert policy.
    #[arg(long, value_enum, default_value_t = DifficultyArg::Medium)]
    pub difficulty: DifficultyArg,
    /// Actuation and odometry noise.
    #[arg(long, value_enum, default_value_t = NoiseLevel::Moderate)]
    pub noise: NoiseLevel,
    /// Discrete turn angle (degrees).
    #[arg(long, default_value_t = 30.0)]
    pub turn_deg: f64,
    /// Time between frames (s); also the twist duration.
    #[arg(long, default_value_t = 0.1)]
    pub dt: f64,
    /// Random seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also write a top-down map with the trajectory (.svg or .png).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Loop waypoints "x,y;x,y;..." (m) for `--policy loop`.
    #[arg(long, allow_hyphen_values = true)]
    pub waypoints: Option<String>,
    /// Camera.
    #[command(flatten)]
    pub camera: CameraArgs,
}

/// `actinf world render`.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Scene name or .json file.
    #[arg(long)]
    pub scene: String,
    /// Output RGB PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Pose "x,y,theta" (m, m, rad); a random free pose if omitted.
    #[arg(long, allow_hyphen_values = true)]
    pub pose: Option<String>,
    /// Also write depth as 16-bit PNG (5000 = 1 m).
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Also write semantic labels as 8-bit PNG.
    #[arg(long)]
    pub semantic: Option<PathBuf>,
    /// Also write a top-down map (.svg or .png) with the pose.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Seed for the random pose.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Camera.
    #[command(flatten)]
    pub camera: CameraArgs,
}

/// `actinf world export-scene`.
#[derive(Args, Debug, Clone)]
pub struct ExportArgs {
    /// Scene name.
    #[arg(long)]
    pub scene: String,
    /// Output JSON file.
    #[arg(long)]
    pub out: PathBuf,
}

/// Resolves a scene name or JSON path.
pub fn load_scene(name: &str) -> Result<Scene> {
    if name.ends_with(".json") {
        Scene::load(name)
    } else {
        scenes::by_name(name)
    }
}

/// Runs a `world` subcommand; returns a one-paragraph report for the user.
pub fn run(args: &WorldArgs) -> Result<String> {
    match &args.command {
        WorldCommand::Record(a) => record(a),
        WorldCommand::Render(a) => render(a),
        WorldCommand::ExportScene(a) => {
            let s = load_scene(&a.scene)?;
            s.save(&a.out)?;
            Ok(format!("wrote scene '{}' to {}", s.name, a.out.display()))
        }
    }
}

fn parse_pose(s: &str) -> Result<Pose2> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| Error::Parse {
            source_name: "--pose".into(),
            message: format!("expected x,y,theta, found '{s}'"),
        })?;
    match v.as_slice() {
        [x, y, t] => Ok(Pose2::new(*x, *y, *t)),
        _ => Err(Error::Parse {
            source_name: "--pose".into(),
            message: format!("expected 3 numbers x,y,theta, found {}", v.len()),
        }),
    }
}

fn render(a: &RenderArgs) -> Result<String> {
    let scene = load_scene(&a.scene)?;
    let robot = RobotConfig::default();
    let pose = match &a.pose {
        Some(p) => {
            let p = parse_pose(p)?;
            scene.check_pose(&p, robot.radius)?;
            p
        }
        None => {
            let g = OccupancyGrid::from_scene(&scene, 0.05, robot.radius)?;
            sample_free_pose(
                &scene,
                &g,
                robot.radius,
                &mut ChaCha8Rng::seed_from_u64(a.seed),
            )?
        }
    };
    let r = Renderer::new(&scene, a.camera.config())?;
    let f = r.render(&pose);
    write_png(&a.out, f.width, f.height, &ImageData::Rgb8(f.rgb.clone()))?;
    if let Some(p) = &a.depth {
        write_png(
            p,
            f.width,
            f.height,
            &ImageData::Gray16(depth_to_u16(&f.depth, 5000.0)),
        )?;
    }
    if let Some(p) = &a.semantic {
        write_png(p, f.width, f.height, &ImageData::Gray8(f.semantic.clone()))?;
    }
    if let Some(p) = &a.map {
        let ov = Overlay {
            start: Some(pose.position()),
            ..Overlay::default()
        };
        topdown::save(&scene, &ov, p)?;
    }
    Ok(format!(
        "rendered '{}' at ({:.2}, {:.2}, {:.2}) to {}",
        scene.name,
        pose.x,
        pose.y,
        pose.theta,
        a.out.display()
    ))
}

fn parse_waypoints(s: &str) -> Result<Vec<Vec2>> {
    s.split(';')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let v: Vec<f64> = p
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| Error::Parse {
                    source_name: "--waypoints".into(),
                    message: format!("expected x,y, found '{p}'"),
                })?;
            match v.as_slice() {
                [x, y] => Ok(Vec2::new(*x, *y)),
                _ => Err(Error::Parse {
                    source_name: "--waypoints".into(),
                    message: format!("expected 2 numbers x,y, found '{p}'"),
                }),
            }
        })
        .collect()
}

/// Waypoints of the scripted loop, each snapped to the nearest free cell: the given
/// ones, else the warehouse's [`scenes::AISLE_LOOP`], else points 1.2 m inside the
/// four corners of the bounds, counter-clockwise.
fn loop_waypoints(scene: &Scene, grid: &OccupancyGrid, given: Option<&str>) -> Result<Vec<Vec2>> {
    let [x0, y0, x1, y1] = scene.bounds;
    let m = 1.2;
    let targets: Vec<Vec2> = match given {
        Some(s) => parse_waypoints(s)?,
        None if scene.name == "warehouse" => scenes::AISLE_LOOP
            .iter()
            .map(|&(x, y)| Vec2::new(x, y))
            .collect(),
        None => vec![
            Vec2::new(x0 + m, y0 + m),
            Vec2::new(x1 - m, y0 + m),
            Vec2::new(x1 - m, y1 - m),
            Vec2::new(x0 + m, y1 - m),
        ],
    };
    Ok(targets
        .iter()
        .filter_map(|&c| {
            (0..grid.occupied.len())
                .filter(|&i| !grid.occupied[i])
                .map(|i| grid.center(i / grid.cols, i % grid.cols))
                .min_by(|a, b| a.dist(c).total_cmp(&b.dist(c)))
        })
        .collect())
}

fn record(a: &RecordArgs) -> Result<String> {
    let scene = load_scene(&a.scene)?;
    let cam = a.camera.config();
    let renderer = Renderer::new(&scene, cam)?;
    if a.frames == 0 {
        return Err(Error::InvalidValue {
            what: "--frames".into(),
            index: "-".into(),
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    if !(a.dt.is_finite() && a.dt > 0.0) {
        return Err(Error::InvalidValue {
            what: "--dt".into(),
            index: "-".into(),
            value: format!("{}", a.dt),
            reason: "must be finite and > 0".into(),
        });
    }
    let robot_cfg = RobotConfig {
        turn_deg: a.turn_deg,
        noise: match a.noise {
            NoiseLevel::None => NoiseConfig::default(),
            NoiseLevel::Moderate => NoiseConfig::moderate(),
        },
        ..RobotConfig::default()
    };
    let grid = OccupancyGrid::from_scene(&scene, 0.05, robot_cfg.radius)?;
    let mut rng = ChaCha8Rng::seed_from_u64(a.seed);
    let range = match a.difficulty {
        DifficultyArg::Easy => Difficulty::Easy,
        DifficultyArg::Medium => Difficulty::Medium,
        DifficultyArg::Hard => Difficulty::Hard,
    }
    .range();
    let mut pose = sample_free_pose(&scene, &grid, robot_cfg.radius, &mut rng)?;
    let start = pose;
    let mut odo = pose;
    let waypoints = loop_waypoints(&scene, &grid, a.waypoints.as_deref())?;
    let mut wp_index = 0usize;
    let mut goals_reached = 0usize;
    let mut expert: Option<ShortestPathExpert> = None;
    let new_expert = |target: Vec2| -> Result<ShortestPathExpert> {
        let f = GeodesicField::new(&grid, target, FmmOrder::Second)?;
        Ok(ShortestPathExpert::new(&scene, f, robot_cfg, 0.5))
    };
    let mut writer = TumWriter::create(&a.out, cam.height_m)?;
    let mut traj = Vec::with_capacity(a.frames);
    let mut collided = false;
    let mut frame = renderer.render(&pose);
    let mut mixed = MixedDriver::default();
    for k in 0..a.frames {
        renderer.render_into(&pose, &mut frame);
        traj.push(pose.position());
        // Choose the command.
        let cmd = match a.policy {
            Policy::Random => {
                let u: f64 = rng.random();
                let act = if collided || u > 0.7 {
                    if rng.random_bool(0.5) {
                        DiscreteAction::TurnLeft
                    } else {
                        DiscreteAction::TurnRight
                    }
                } else {
                    DiscreteAction::MoveForward
                };
                Command::Discrete(act)
            }
            Policy::Mixed => Command::Twist(mixed.next_twist(collided, a.dt, &mut rng)),
            Policy::Expert | Policy::Loop => {
                let mut cmd = None;
                for _ in 0..3 {
                    if expert.is_none() {
                        let target = if a.policy == Policy::Expert {
                            sample_goal_from(
                                &scene,
                                &grid,
                                robot_cfg.radius,
                                pose,
                                range,
                                &mut rng,
                            )?
                            .goal
                            .map(|g| g.position())
                            .unwrap_or(pose.position())
                        } else {
                            if waypoints.is_empty() {
                                return Err(Error::Config(
                                    "scene has no free space for loop waypoints".into(),
                                ));
                            }
                            wp_index = (wp_index + 1) % waypoints.len();
                            waypoints[wp_index]
                        };
                        expert = Some(new_expert(target)?);
                    }
                    let ex = expert.as_ref().expect("set above");
                    let c = match a.actions {
                        ActionKind::Discrete => match ex.action(&pose) {
                            DiscreteAction::Stop => None,
                            act => Some(Command::Discrete(act)),
                        },
                        ActionKind::Twist => ex.twist(&pose, a.dt).map(Command::Twist),
                    };
                    match c {
                        Some(c) => {
                            cmd = Some(c);
                            break;
                        }
                        None => {
                            goals_reached += 1;
                            expert = None;
                        }
                    }
                }
                cmd.unwrap_or(Command::Discrete(DiscreteAction::TurnLeft))
            }
        };
        writer.push(
            k as f64 * a.dt,
            &frame,
            &pose,
            &odo,
            Some((
                &cmd,
                robot_cfg.forward_step,
                robot_cfg.turn_deg.to_radians(),
            )),
        )?;
        let m = robot::apply(&scene, &robot_cfg, &pose, &cmd, &mut rng);
        pose = m.pose;
        odo = odo.compose(&m.odometry);
        collided = m.collided;
    }
    let n = writer.len();
    let out = writer.finish()?;
    if let Some(p) = &a.map {
        let ov = Overlay {
            trajectory: traj.clone(),
            start: Some(start.position()),
            goal: None,
            goal_radius: 0.0,
        };
        topdown::save(&scene, &ov, p)?;
    }
    let length: f64 = traj.windows(2).map(|w| w[0].dist(w[1])).sum();
    Ok(format!(
        "recorded {n} frames of '{}' ({}x{}) to {}: path {:.1} m, {} goals reached, odometry drift {:.2} m",
        scene.name,
        cam.height,
        cam.width,
        out.display(),
        length,
        goals_reached,
        odo.position().dist(pose.position())
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Top {
        #[command(subcommand)]
        cmd: Top2,
    }
    #[derive(Subcommand)]
    enum Top2 {
        World(WorldArgs),
    }

    fn parse(args: &[&str]) -> WorldArgs {
        let Top2::World(w) = Top::try_parse_from(args).unwrap().cmd;
        w
    }

    #[test]
    fn record_loop_and_render_end_to_end() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("seq");
        let map = tmp.path().join("map.svg");
        let w = parse(&[
            "x",
            "world",
            "record",
            "--scene",
            "warehouse",
            "--frames",
            "25",
            "--out",
            out.to_str().unwrap(),
            "--policy",
            "loop",
            "--seed",
            "3",
            "--map",
            map.to_str().unwrap(),
        ]);
        let report = run(&w).unwrap();
        assert!(report.contains("25 frames"), "{report}");
        let seq = crate::world::tum::TumSequence::open(&out, 0.02).unwrap();
        assert_eq!(seq.len(), 25);
        assert!(std::fs::read_to_string(&map).unwrap().contains("<polyline"));
        // Same seed twice: identical ground truth.
        let out2 = tmp.path().join("seq2");
        let mut w2 = w.clone();
        if let WorldCommand::Record(r) = &mut w2.command {
            r.out = out2.clone();
            r.map = None;
        }
        run(&w2).unwrap();
        assert_eq!(
            std::fs::read_to_string(out.join("groundtruth.txt")).unwrap(),
            std::fs::read_to_string(out2.join("groundtruth.txt")).unwrap()
        );
        // Render.
        let png = tmp.path().join("v.png");
        let w = parse(&[
            "x",
            "world",
            "render",
            "--scene",
            "room",
            "--out",
            png.to_str().unwrap(),
            "--pose",
            "3,3,-1.2",
        ]);
        run(&w).unwrap();
        let img = crate::world::image::read_png(&png).unwrap();
        assert_eq!((img.width, img.height), (80, 64));
        // Custom loop waypoints; malformed ones are a typed error, nothing written.
        let out3 = tmp.path().join("seq3");
        let w = parse(&[
            "x",
            "world",
            "record",
            "--scene",
            "room",
            "--frames",
            "10",
            "--out",
            out3.to_str().unwrap(),
            "--policy",
            "loop",
            "--waypoints",
            "1,1;6,6",
        ]);
        assert!(run(&w).unwrap().contains("10 frames"));
        let out4 = tmp.path().join("seq4");
        let w = parse(&[
            "x",
            "world",
            "record",
            "--scene",
            "room",
            "--frames",
            "10",
            "--out",
            out4.to_str().unwrap(),
            "--policy",
            "loop",
            "--waypoints",
            "1,1;6",
        ]);
        assert!(matches!(run(&w), Err(Error::Parse { .. })));
        assert!(!out4.exists());
        // A pose inside an obstacle is refused.
        let w = parse(&[
            "x",
            "world",
            "render",
            "--scene",
            "room",
            "--out",
            png.to_str().unwrap(),
            "--pose",
            "2,2,0",
        ]);
        assert!(run(&w).is_err());
    }

    #[test]
    fn record_expert_twists_and_random_walk() {
        let tmp = tempfile::tempdir().unwrap();
        for (i, (policy, actions)) in [
            ("expert", "twist"),
            ("random", "discrete"),
            ("expert", "discrete"),
            ("mixed", "twist"),
        ]
        .iter()
        .enumerate()
        {
            let out = tmp.path().join(format!("s{i}"));
            let w = parse(&[
                "x",
                "world",
                "record",
                "--scene",
                "room",
                "--frames",
                "40",
                "--out",
                out.to_str().unwrap(),
                "--policy",
                policy,
                "--actions",
                actions,
                "--difficulty",
                "easy",
                "--noise",
                "none",
            ]);
            let report = run(&w).unwrap();
            assert!(report.contains("40 frames"), "{report}");
            if *policy == "expert" && *actions == "discrete" {
                // Noiseless: integrated odometry equals the ground truth.
                assert!(report.ends_with("drift 0.00 m"), "{report}");
            }
        }
    }
}
