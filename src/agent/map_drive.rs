//! Building paper 000's topological memory online from pixels: an agent's drive through a
//! simulated apartment with Habitat's discrete actions (forward 0.25 m, turns of 30°),
//! actuation and odometry noise, every frame embedded by `F_sim` and placed by
//! [`TopologicalMap`]'s Algorithm 1 at the integrated (noisy) odometry pose. The true
//! poses go only to a [`MapTruth`] for the audit of wrong edges.

use super::map_audit::MapTruth;
use super::place_data::{place_camera, place_view};
use crate::generative::location::{
    LocationModel, MapUpdate, StatePose, TopologicalConfig, TopologicalMap,
};
use crate::generative::neural::place::PlaceEncoder;
use crate::geometry::{Pose2, Vec2};
use crate::world::episode::sample_goal_from;
use crate::world::robot::{Command, NoiseConfig};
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
    let mut nav = NavConfig::new(TaskConfig::ImageGoal {
        range: cfg.goal_range,
        success_distance: 0.5,
        max_steps: usize::MAX,
    });
    nav.camera = place_camera(encoder.config());
    nav.robot.noise = cfg.noise;
    let mut env = NavEnv::new(scene.clone(), nav.clone())?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut drive = EmbeddedDrive::default();
    env.reset(cfg.seed)?;
    let mut pose = env.current_info().pose;
    drive.trajectory.push(pose.position());
    let mut odometry = Pose2::default();
    let mut step = 0;
    while step < cfg.steps {
        let r = nav.robot.radius;
        let ep = sample_goal_from(scene, env.robot_grid(), r, pose, cfg.goal_range, &mut rng)?;
        env.set_episode(pose, ep.goal)?;
        let mut obs = env.reset(cfg.seed.wrapping_add(step as u64))?;
        // the leg's first frame repeats the previous leg's last one
        let mut seen = step > 0;
        let field = env
            .goal_field()
            .ok_or_else(|| Error::Config("image-goal episode without a goal field".into()))?
            .clone();
        let expert = ShortestPathExpert::new(scene, field, nav.robot, 0.5);
        loop {
            if !seen {
                let h = encoder.embed(&[place_view(&obs.frame, encoder.config())?])?;
                let h = h.into_iter().next().expect("one view, one embedding");
                drive.embeddings.push(h);
                drive.odometry.push(odometry.compose(&obs.odometry));
                drive.poses.push(pose);
                odometry = Pose2::default();
            }
            seen = false;
            let action = expert.action(&pose);
            if step >= cfg.steps || action == crate::world::DiscreteAction::Stop {
                break;
            }
            let out = env.step(&Command::Discrete(action))?;
            obs = out.observation;
            pose = out.info.pose;
            drive.trajectory.push(pose.position());
            step += 1;
        }
    }
    Ok(drive)
}
