//! Recording TUM-layout sequences from a simulated drive: a robot driven by an expert,
//! a scripted loop, a random walk or action-diverse twist segments, rendered at every
//! step and written atomically with its true pose, noisy odometry and commands
//! (`actinf world record` is the command-line face of [`record`]).
//!
//! ```
//! use actinf::world::record::{DrivePolicy, RecordConfig, record};
//! use actinf::world::{CameraConfig, scenes};
//! let dir = tempfile::tempdir()?;
//! let cfg = RecordConfig {
//!     frames: 5,
//!     policy: DrivePolicy::Random,
//!     camera: CameraConfig { width: 16, height: 12, ..CameraConfig::default() },
//!     ..RecordConfig::default()
//! };
//! let summary = record(&scenes::room(), &cfg, &dir.path().join("seq"))?;
//! assert_eq!(summary.frames, 5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use super::camera::CameraConfig;
use super::drive::MixedDriver;
use super::episode::{Difficulty, sample_free_pose, sample_goal_from};
use super::expert::ShortestPathExpert;
use super::fmm::FmmOrder;
use super::geodesic::GeodesicField;
use super::occupancy::OccupancyGrid;
use super::render::Renderer;
use super::robot::{self, Command, DiscreteAction, NoiseConfig, RobotConfig};
use super::scene::Scene;
use super::scenes;
use super::topdown::{self, Overlay};
use super::tum_writer::TumWriter;
use crate::geometry::{Pose2, Vec2};
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// How the recording robot is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DrivePolicy {
    /// Shortest-path expert to a chain of random goals.
    #[default]
    Expert,
    /// Shortest-path expert around a closed loop of waypoints ([`RecordConfig::waypoints`];
    /// default: all four aisles in the warehouse, the four corners elsewhere).
    Loop,
    /// Random walk: forward 70 %, turns otherwise, turn after collisions.
    Random,
    /// Action-diverse twist segments (turn in place, arcs, straight; turn after
    /// collisions): [`MixedDriver`], for training action-conditioned models.
    Mixed,
}

/// The command type the expert and loop policies send.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActionKind {
    /// Habitat discrete actions.
    #[default]
    Discrete,
    /// Twists (v, ω, dt).
    Twist,
}

/// What to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordConfig {
    /// Number of frames (≥ 1).
    pub frames: usize,
    /// Driving policy.
    pub policy: DrivePolicy,
    /// Discrete actions or twists (expert and loop policies).
    pub actions: ActionKind,
    /// Goal distance range of the expert policy.
    pub difficulty: Difficulty,
    /// Actuation and odometry noise.
    pub noise: NoiseConfig,
    /// Discrete turn angle (degrees).
    pub turn_deg: f64,
    /// Time between frames (s); also the twist duration. Finite and > 0.
    pub dt: f64,
    /// Random seed.
    pub seed: u64,
    /// Loop waypoints (m) for [`DrivePolicy::Loop`]; `None` for the scene's default loop.
    pub waypoints: Option<Vec<Vec2>>,
    /// Also write a top-down map with the trajectory (.svg or .png).
    pub map: Option<PathBuf>,
    /// Camera.
    pub camera: CameraConfig,
}

impl Default for RecordConfig {
    /// The command line's defaults: expert, discrete actions, medium goals, moderate
    /// noise, 30° turns, 0.1 s per frame, seed 0, the default camera.
    fn default() -> Self {
        Self {
            frames: 100,
            policy: DrivePolicy::Expert,
            actions: ActionKind::Discrete,
            difficulty: Difficulty::Medium,
            noise: NoiseConfig::moderate(),
            turn_deg: 30.0,
            dt: 0.1,
            seed: 0,
            waypoints: None,
            map: None,
            camera: CameraConfig::default(),
        }
    }
}

/// What a recording produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordSummary {
    /// Frames written.
    pub frames: usize,
    /// The sequence directory.
    pub out: PathBuf,
    /// Length of the true path (m).
    pub path_length: f64,
    /// Expert or loop goals reached.
    pub goals_reached: usize,
    /// Distance between the integrated odometry and the true pose at the end (m).
    pub odometry_drift: f64,
}

impl RecordConfig {
    fn validate(&self) -> Result<()> {
        if self.frames == 0 {
            return Err(Error::InvalidValue {
                what: "--frames".into(),
                index: "-".into(),
                value: "0".into(),
                reason: "must be at least 1".into(),
            });
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::InvalidValue {
                what: "--dt".into(),
                index: "-".into(),
                value: format!("{}", self.dt),
                reason: "must be finite and > 0".into(),
            });
        }
        Ok(())
    }
}

/// Waypoints of the scripted loop, each snapped to the nearest free cell: the given
/// ones, else the warehouse's [`scenes::AISLE_LOOP`], else points 1.2 m inside the
/// four corners of the bounds, counter-clockwise.
pub fn loop_waypoints(scene: &Scene, grid: &OccupancyGrid, given: Option<&[Vec2]>) -> Vec<Vec2> {
    let [x0, y0, x1, y1] = scene.bounds;
    let m = 1.2;
    let targets: Vec<Vec2> = match given {
        Some(w) => w.to_vec(),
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
    targets
        .iter()
        .filter_map(|&c| {
            (0..grid.occupied.len())
                .filter(|&i| !grid.occupied[i])
                .map(|i| grid.center(i / grid.cols, i % grid.cols))
                .min_by(|a, b| a.dist(c).total_cmp(&b.dist(c)))
        })
        .collect()
}

/// The driver's state between frames: the policy, its current expert and progress.
struct Driver<'a> {
    scene: &'a Scene,
    grid: OccupancyGrid,
    cfg: &'a RecordConfig,
    robot: RobotConfig,
    waypoints: Vec<Vec2>,
    wp_index: usize,
    goals_reached: usize,
    expert: Option<ShortestPathExpert>,
    mixed: MixedDriver,
}

impl Driver<'_> {
    /// The random walk's command: forward 70 %, a random turn otherwise or after a bump.
    fn random_walk(collided: bool, rng: &mut ChaCha8Rng) -> Command {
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

    /// The next expert or loop target.
    fn next_target(&mut self, pose: Pose2, rng: &mut ChaCha8Rng) -> Result<Vec2> {
        if self.cfg.policy == DrivePolicy::Expert {
            let range = self.cfg.difficulty.range();
            let ep = sample_goal_from(self.scene, &self.grid, self.robot.radius, pose, range, rng)?;
            return Ok(ep.goal.map(|g| g.position()).unwrap_or(pose.position()));
        }
        if self.waypoints.is_empty() {
            return Err(Error::Config(
                "scene has no free space for loop waypoints".into(),
            ));
        }
        self.wp_index = (self.wp_index + 1) % self.waypoints.len();
        Ok(self.waypoints[self.wp_index])
    }

    /// The expert's command towards its target; a reached target makes a new one (three
    /// tries, then a left turn).
    fn expert_command(&mut self, pose: Pose2, rng: &mut ChaCha8Rng) -> Result<Command> {
        for _ in 0..3 {
            if self.expert.is_none() {
                let target = self.next_target(pose, rng)?;
                let f = GeodesicField::new(&self.grid, target, FmmOrder::Second)?;
                self.expert = Some(ShortestPathExpert::new(self.scene, f, self.robot, 0.5));
            }
            let ex = self.expert.as_ref().expect("set above");
            let c = match self.cfg.actions {
                ActionKind::Discrete => match ex.action(&pose) {
                    DiscreteAction::Stop => None,
                    act => Some(Command::Discrete(act)),
                },
                ActionKind::Twist => ex.twist(&pose, self.cfg.dt).map(Command::Twist),
            };
            match c {
                Some(c) => return Ok(c),
                None => {
                    self.goals_reached += 1;
                    self.expert = None;
                }
            }
        }
        Ok(Command::Discrete(DiscreteAction::TurnLeft))
    }

    fn command(&mut self, pose: Pose2, collided: bool, rng: &mut ChaCha8Rng) -> Result<Command> {
        match self.cfg.policy {
            DrivePolicy::Random => Ok(Self::random_walk(collided, rng)),
            DrivePolicy::Mixed => Ok(Command::Twist(self.mixed.next_twist(
                collided,
                self.cfg.dt,
                rng,
            ))),
            DrivePolicy::Expert | DrivePolicy::Loop => self.expert_command(pose, rng),
        }
    }
}

/// Drives the robot through `scene` for `cfg.frames` frames and writes the sequence to
/// `out` (which must not exist; written atomically), with the true trajectory as a
/// top-down map when `cfg.map` is set.
///
/// # Errors
/// [`Error::InvalidValue`] for zero frames or a bad `dt`, [`Error::Config`] when the scene
/// has no free space, and the renderer's, planner's and writer's errors.
pub fn record(scene: &Scene, cfg: &RecordConfig, out: &Path) -> Result<RecordSummary> {
    cfg.validate()?;
    let renderer = Renderer::new(scene, cfg.camera)?;
    let robot_cfg = RobotConfig {
        turn_deg: cfg.turn_deg,
        noise: cfg.noise,
        ..RobotConfig::default()
    };
    let grid = OccupancyGrid::from_scene(scene, 0.05, robot_cfg.radius)?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut pose = sample_free_pose(scene, &grid, robot_cfg.radius, &mut rng)?;
    let start = pose;
    let mut odo = pose;
    let waypoints = loop_waypoints(scene, &grid, cfg.waypoints.as_deref());
    let mut driver = Driver {
        scene,
        grid,
        cfg,
        robot: robot_cfg,
        waypoints,
        wp_index: 0,
        goals_reached: 0,
        expert: None,
        mixed: MixedDriver::default(),
    };
    let c = &cfg.camera;
    let f = c.focal_px();
    let (cx, cy) = (c.width as f64 / 2.0 - 0.5, c.height as f64 / 2.0 - 0.5);
    let mut writer =
        TumWriter::create(out, c.height_m)?.with_intrinsics(f, f, cx, cy, c.width, c.height);
    let mut traj = Vec::with_capacity(cfg.frames);
    let mut collided = false;
    let mut frame = renderer.render(&pose);
    for k in 0..cfg.frames {
        renderer.render_into(&pose, &mut frame);
        traj.push(pose.position());
        let cmd = driver.command(pose, collided, &mut rng)?;
        let nominal = (
            &cmd,
            robot_cfg.forward_step,
            robot_cfg.turn_deg.to_radians(),
        );
        writer.push(k as f64 * cfg.dt, &frame, &pose, &odo, Some(nominal))?;
        let m = robot::apply(scene, &robot_cfg, &pose, &cmd, &mut rng);
        pose = m.pose;
        odo = odo.compose(&m.odometry);
        collided = m.collided;
    }
    let frames = writer.len();
    let out = writer.finish()?;
    if let Some(p) = &cfg.map {
        let ov = Overlay {
            trajectory: traj.clone(),
            start: Some(start.position()),
            goal: None,
            goal_radius: 0.0,
            graph: None,
        };
        topdown::save(scene, &ov, p)?;
    }
    Ok(RecordSummary {
        frames,
        out,
        path_length: traj.windows(2).map(|w| w[0].dist(w[1])).sum(),
        goals_reached: driver.goals_reached,
        odometry_drift: odo.position().dist(pose.position()),
    })
}
