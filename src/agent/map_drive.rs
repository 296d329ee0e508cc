//! Building paper 000's topological memory online from pixels: an agent's drive through a
//! simulated apartment with Habitat's discrete actions (forward 0.25 m, turns of 30°),
//! actuation and odometry noise, every frame embedded by `F_sim` and placed by
//! [`TopologicalMap`]'s Algorithm 1 at the integrated (noisy) odometry pose. The true
//! poses go only to a [`MapTruth`] for the audit of wrong edges.

use super::map_audit::MapTruth;
use super::place_data::{embed_frame, place_camera};
use crate::generative::location::{
    LocationModel, MapUpdate, StatePose, TopologicalConfig, TopologicalMap,
};
use crate::generative::neural::place::PlaceEncoder;
use crate::geometry::{Pose2, Vec2};
use crate::world::GeodesicField;
use crate::world::camera::{CameraConfig, Frame};
use crate::world::episode::sample_free_pose;
use crate::world::fmm::FmmOrder;
use crate::world::robot::{Command, DiscreteAction, NoiseConfig};
use crate::world::{Environment, NavConfig, NavEnv, Scene, ShortestPathExpert, TaskConfig};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A topological map fed with embeddings and odometry increments, keeping the integrated
/// odometry pose `l_t` and (for evaluation) the nodes' true positions.
#[derive(Clone, Debug)]
pub struct OnlineTopologicalMap {
    map: TopologicalMap,
    odometry: Pose2,
    truth: MapTruth,
}

impl OnlineTopologicalMap {
    /// An empty map at odometry origin.
    ///
    /// # Errors
    /// An invalid configuration.
    pub fn new(cfg: TopologicalConfig) -> Result<Self> {
        Ok(Self {
            map: TopologicalMap::new(cfg)?,
            odometry: Pose2::default(),
            truth: MapTruth::new(),
        })
    }

    /// One frame: integrate the odometry increment, run Algorithm 1 on `(h_t, l_t)`, record
    /// `true_pose` (when known: evaluation only) for a node just placed. A refused frame
    /// (NaN embedding, wrong size) changes nothing.
    ///
    /// # Errors
    /// The map's errors for invalid evidence.
    pub fn observe(
        &mut self,
        embedding: Vec<f64>,
        odometry_increment: &Pose2,
        true_pose: Option<&Pose2>,
    ) -> Result<MapUpdate> {
        let l = self.odometry.compose(odometry_increment);
        let e = StatePose {
            state: embedding,
            pose: [l.x, l.y, l.theta],
        };
        let up = self.map.learn(&e, odometry_increment)?;
        self.odometry = l;
        if let Some(p) = true_pose {
            self.truth.record(&self.map, &up, p);
        }
        Ok(up)
    }

    /// The map.
    pub fn map(&self) -> &TopologicalMap {
        &self.map
    }

    /// The integrated odometry pose `l_t`.
    pub fn odometry(&self) -> Pose2 {
        self.odometry
    }

    /// The nodes' true positions.
    pub fn truth(&self) -> &MapTruth {
        &self.truth
    }
}

/// A drive of the shortest-path expert between random goals.
#[derive(Clone, Debug)]
pub struct MapDriveConfig {
    /// Discrete steps.
    pub steps: usize,
    /// Actuation and odometry noise.
    pub noise: NoiseConfig,
    /// Goals are drawn this far (geodesic, m) from the current pose.
    pub goal_range: (f64, f64),
    /// Seed of goals and noise.
    pub seed: u64,
}

impl Default for MapDriveConfig {
    /// 600 steps, moderate noise, goals 3–8 m away, seed 0.
    fn default() -> Self {
        Self {
            steps: 600,
            noise: NoiseConfig::moderate(),
            goal_range: (3.0, 8.0),
            seed: 0,
        }
    }
}

/// What a drive sensed, frame by frame: enough to build maps of any configuration from
/// the same drive ([`EmbeddedDrive::build_map`]).
#[derive(Clone, Debug, Default)]
pub struct EmbeddedDrive {
    /// `F_sim` embedding of each frame.
    pub embeddings: Vec<Vec<f64>>,
    /// Noisy odometry increment before each frame (zero for the first).
    pub odometry: Vec<Pose2>,
    /// True pose at each frame (evaluation only).
    pub poses: Vec<Pose2>,
    /// The true trajectory.
    pub trajectory: Vec<Vec2>,
}

impl EmbeddedDrive {
    /// Replays the drive into a new map with thresholds `cfg`.
    ///
    /// # Errors
    /// An invalid configuration or the map's errors.
    pub fn build_map(&self, cfg: TopologicalConfig) -> Result<OnlineTopologicalMap> {
        let mut m = OnlineTopologicalMap::new(cfg)?;
        for ((h, dp), p) in self.embeddings.iter().zip(&self.odometry).zip(&self.poses) {
            m.observe(h.clone(), dp, Some(p))?;
        }
        Ok(m)
    }
}

/// The expert for a leg to a random goal whose geodesic distance from `pose` lies in
/// `range` (the field is marched from the goal, so a pose in a cell the inflated grid calls
/// occupied still gets its distance from the nearest free cell's neighbours).
fn leg_expert(
    scene: &Scene,
    env: &NavEnv,
    nav: &NavConfig,
    pose: Pose2,
    range: (f64, f64),
    rng: &mut ChaCha8Rng,
) -> Result<ShortestPathExpert> {
    let grid = env.robot_grid();
    for _ in 0..100 {
        let goal = sample_free_pose(scene, grid, nav.robot.radius, rng)?;
        let field = GeodesicField::new(grid, goal.position(), FmmOrder::Second)?;
        let near_free = [
            (0.0, 0.0),
            (0.05, 0.0),
            (-0.05, 0.0),
            (0.0, 0.05),
            (0.0, -0.05),
        ]
        .iter()
        .find_map(|(dx, dy)| field.at(pose.position() + Vec2::new(*dx, *dy)));
        if near_free.is_some_and(|d| d >= range.0 && d < range.1) {
            return Ok(ShortestPathExpert::new(scene, field, nav.robot, 0.5));
        }
    }
    Err(Error::Config(format!(
        "no goal {}–{} m from ({:.2}, {:.2}) in scene '{}'",
        range.0, range.1, pose.x, pose.y, scene.name
    )))
}

/// One frame of an expert drive.
#[derive(Clone, Copy, Debug)]
pub struct DriveFrame<'a> {
    /// The rendered frame.
    pub frame: &'a Frame,
    /// Noisy odometry increment since the previous frame (zero for the first).
    pub odometry: Pose2,
    /// True pose (evaluation and training targets only).
    pub pose: Pose2,
}

/// Drives the expert through `scene` for `cfg.steps` steps between random goals, rendering
/// with `camera`, and shows every frame to `visit`; returns the true trajectory.
///
/// # Errors
/// A scene without room for goals in `cfg.goal_range`, or `visit`'s errors.
pub fn expert_drive(
    scene: &Scene,
    camera: CameraConfig,
    cfg: &MapDriveConfig,
    mut visit: impl FnMut(DriveFrame<'_>) -> Result<()>,
) -> Result<Vec<Vec2>> {
    let mut nav = NavConfig::new(TaskConfig::Exploration {
        max_steps: usize::MAX,
    });
    nav.camera = camera;
    nav.robot.noise = cfg.noise;
    let mut env = NavEnv::new(scene.clone(), nav.clone())?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut obs = env.reset(cfg.seed)?;
    let mut pose = env.current_info().pose;
    let mut trajectory = vec![pose.position()];
    let mut odometry = Pose2::default();
    let mut fresh = true;
    let mut step = 0;
    while step < cfg.steps {
        let expert = leg_expert(scene, &env, &nav, pose, cfg.goal_range, &mut rng)?;
        let mut leg_steps = 0;
        loop {
            if fresh {
                visit(DriveFrame {
                    frame: &obs.frame,
                    odometry: odometry.compose(&obs.odometry),
                    pose,
                })?;
                odometry = Pose2::default();
            }
            // the next leg starts on the frame this one ended on
            fresh = false;
            let action = match expert.action(&pose) {
                // a pose the inflated grid calls occupied has no distance: step off it
                DiscreteAction::Stop if leg_steps == 0 && expert.distance(&pose).is_none() => {
                    if step % 2 == 0 {
                        DiscreteAction::MoveForward
                    } else {
                        DiscreteAction::TurnLeft
                    }
                }
                a => a,
            };
            if step >= cfg.steps || action == DiscreteAction::Stop {
                break;
            }
            leg_steps += 1;
            let out = env.step(&Command::Discrete(action))?;
            obs = out.observation;
            pose = out.info.pose;
            trajectory.push(pose.position());
            step += 1;
            fresh = true;
        }
    }
    Ok(trajectory)
}

/// Drives the expert through `scene` for `cfg.steps` steps and embeds every frame with
/// `F_sim` (rendered at the encoder's input size, 90° HFOV).
///
/// # Errors
/// A scene without room for goals in `cfg.goal_range`, or the map's and encoder's errors.
pub fn embedded_drive(
    scene: &Scene,
    encoder: &PlaceEncoder,
    cfg: &MapDriveConfig,
) -> Result<EmbeddedDrive> {
    let mut drive = EmbeddedDrive::default();
    drive.trajectory = expert_drive(scene, place_camera(encoder.config()), cfg, |f| {
        drive.embeddings.push(embed_frame(encoder, f.frame)?);
        drive.odometry.push(f.odometry);
        drive.poses.push(f.pose);
        Ok(())
    })?;
    Ok(drive)
}
