//! The `actinf world …` command line: record TUM-layout sequences, render views and
//! maps, export scenes. [`WorldArgs`] is the clap `Args` struct mounted as a subcommand;
//! [`run`] executes it and returns a short report.

use actinf::geometry::{Pose2, Vec2};
use actinf::io::image::{ImageData, depth_to_u16, write_png};
use actinf::world::episode::{Difficulty, sample_free_pose};
use actinf::world::record::{self, DrivePolicy, RecordConfig};
use actinf::world::robot::{NoiseConfig, RobotConfig};
use actinf::world::topdown::{self, Overlay};
use actinf::world::{CameraConfig, OccupancyGrid, Renderer, Scene, scenes};
use actinf::{Error, Result};
use clap::{Args, Subcommand, ValueEnum};
use rand::SeedableRng;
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
    /// `actinf::world::drive::MixedDriver`, for training action-conditioned models.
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
        [x, y, t] => Ok(Pose2::unwrapped(*x, *y, *t)),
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

impl RecordArgs {
    /// The library's recording configuration for these arguments.
    fn config(&self) -> Result<RecordConfig> {
        Ok(RecordConfig {
            frames: self.frames,
            policy: match self.policy {
                Policy::Expert => DrivePolicy::Expert,
                Policy::Loop => DrivePolicy::Loop,
                Policy::Random => DrivePolicy::Random,
                Policy::Mixed => DrivePolicy::Mixed,
            },
            actions: match self.actions {
                ActionKind::Discrete => record::ActionKind::Discrete,
                ActionKind::Twist => record::ActionKind::Twist,
            },
            difficulty: match self.difficulty {
                DifficultyArg::Easy => Difficulty::Easy,
                DifficultyArg::Medium => Difficulty::Medium,
                DifficultyArg::Hard => Difficulty::Hard,
            },
            noise: match self.noise {
                NoiseLevel::None => NoiseConfig::default(),
                NoiseLevel::Moderate => NoiseConfig::moderate(),
            },
            turn_deg: self.turn_deg,
            dt: self.dt,
            seed: self.seed,
            waypoints: self.waypoints.as_deref().map(parse_waypoints).transpose()?,
            map: self.map.clone(),
            camera: self.camera.config(),
        })
    }
}

fn record(a: &RecordArgs) -> Result<String> {
    let scene = load_scene(&a.scene)?;
    let cfg = a.config()?;
    let s = record::record(&scene, &cfg, &a.out)?;
    Ok(format!(
        "recorded {} frames of '{}' ({}x{}) to {}: path {:.1} m, {} goals reached, odometry drift {:.2} m",
        s.frames,
        scene.name,
        cfg.camera.height,
        cfg.camera.width,
        s.out.display(),
        s.path_length,
        s.goals_reached,
        s.odometry_drift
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
        let seq = actinf::io::tum::TumSequence::open(&out, 0.02).unwrap();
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
        let img = actinf::io::image::read_png(&png).unwrap();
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
