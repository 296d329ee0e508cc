//! The navigation environment: a scene, a renderer, a robot and a task behind the
//! [`Environment`] trait.
//!
//! Observations carry only what a robot could sense: the egocentric frame, noisy
//! odometry, a bump flag and (image-goal) the goal image. The true pose, geodesic
//! distance and coverage travel in [`NavInfo`].

use super::camera::{CameraConfig, Frame};
use super::env::{Environment, StepResult};
use super::episode::{Episode, TaskConfig, check_episode, sample_episode};
use super::explored::ExploredMap;
use super::fmm::FmmOrder;
use super::geodesic::GeodesicField;
use super::metrics::{self, Coverage, EpisodeLog, NavMetrics};
use super::occupancy::OccupancyGrid;
use super::render::Renderer;
use super::robot::{self, Command, DiscreteAction, RobotConfig};
use super::scene::Scene;
use crate::geometry::Pose2;
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Everything that configures a [`NavEnv`].
#[derive(Clone, Debug)]
pub struct NavConfig {
    /// Camera.
    pub camera: CameraConfig,
    /// Robot (radius, steps, noise).
    pub robot: RobotConfig,
    /// Task.
    pub task: TaskConfig,
    /// Occupancy resolution for geodesics and coverage (m), 0.05 by default.
    pub grid_resolution: f64,
    /// Vision range for coverage (m), 3.2 by default.
    pub vision_range: f64,
}

impl NavConfig {
    /// Defaults for `task`.
    pub fn new(task: TaskConfig) -> Self {
        Self {
            camera: CameraConfig::default(),
            robot: RobotConfig::default(),
            task,
            grid_resolution: 0.05,
            vision_range: 3.2,
        }
    }
}

/// What the agent perceives at each step.
#[derive(Clone, Debug)]
pub struct NavObservation {
    /// The egocentric frame (RGB, depth, semantics).
    pub frame: Frame,
    /// Noisy body-frame odometry increment since the previous step (zero at reset).
    pub odometry: Pose2,
    /// Bump sensor: the last motion was stopped by a collision.
    pub collided: bool,
    /// The goal image (image-goal tasks).
    pub goal_image: Option<Arc<Frame>>,
}

/// Ground truth for logging and metrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavInfo {
    /// True pose.
    pub pose: Pose2,
    /// Geodesic distance to the goal (image-goal), `None` otherwise.
    pub geodesic_to_goal: Option<f64>,
    /// Steps taken so far.
    pub step: usize,
    /// Explored area so far.
    pub coverage: Coverage,
}

/// The environment.
#[derive(Clone, Debug)]
pub struct NavEnv {
    scene: Scene,
    cfg: NavConfig,
    renderer: Renderer,
    robot_grid: OccupancyGrid,
    explorable: Vec<bool>,
    rng: ChaCha8Rng,
    episode: Option<Episode>,
    field: Option<GeodesicField>,
    goal_image: Option<Arc<Frame>>,
    explored: ExploredMap,
    pose: Pose2,
    positions: Vec<crate::geometry::Vec2>,
    step: usize,
    called_stop: bool,
    done: bool,
    fixed: Option<Episode>,
}

impl NavEnv {
    /// Builds the environment (renderer, inflated grid); errors on invalid configuration.
    pub fn new(scene: Scene, cfg: NavConfig) -> Result<Self> {
        let renderer = Renderer::new(&scene, cfg.camera)?;
        let robot_grid = OccupancyGrid::from_scene(&scene, cfg.grid_resolution, cfg.robot.radius)?;
        let free_grid = OccupancyGrid::from_scene(&scene, cfg.grid_resolution, 0.0)?;
        let explored = ExploredMap::new(&free_grid, cfg.vision_range);
        Ok(Self {
            scene,
            renderer,
            robot_grid,
            explorable: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(0),
            episode: None,
            field: None,
            goal_image: None,
            explored,
            pose: Pose2::default(),
            positions: Vec::new(),
            step: 0,
            called_stop: false,
            done: true,
            fixed: None,
            cfg,
        })
    }

    /// Uses `start` (and `goal`) for every following reset instead of sampling;
    /// errors if a pose is in collision or the goal is unreachable.
    pub fn set_episode(&mut self, start: Pose2, goal: Option<Pose2>) -> Result<Episode> {
        let ep = check_episode(
            &self.scene,
            &self.robot_grid,
            self.cfg.robot.radius,
            start,
            goal,
        )?;
        self.fixed = Some(ep);
        Ok(ep)
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The configuration.
    pub fn config(&self) -> &NavConfig {
        &self.cfg
    }
    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }
    /// The robot's inflated occupancy grid.
    pub fn robot_grid(&self) -> &OccupancyGrid {
        &self.robot_grid
    }
    /// The current episode.
    pub fn episode(&self) -> Option<&Episode> {
        self.episode.as_ref()
    }
    /// The geodesic field to the goal (image-goal episodes).
    pub fn goal_field(&self) -> Option<&GeodesicField> {
        self.field.as_ref()
    }
    /// True trajectory so far (ground truth, for logs and maps).
    pub fn trajectory(&self) -> &[crate::geometry::Vec2] {
        &self.positions
    }

    /// The episode log for metrics (image-goal episodes).
    pub fn episode_log(&self) -> Option<EpisodeLog> {
        let (
            TaskConfig::ImageGoal {
                success_distance, ..
            },
            Some(ep),
            Some(f),
        ) = (self.cfg.task, self.episode.as_ref(), self.field.as_ref())
        else {
            return None;
        };
        Some(EpisodeLog {
            positions: self.positions.clone(),
            called_stop: self.called_stop,
            start_distance: ep.geodesic,
            final_distance: f.at(self.pose.position()).unwrap_or(f64::INFINITY),
            success_distance,
        })
    }

    /// Navigation metrics of the current episode (image-goal).
    pub fn nav_metrics(&self) -> Option<Result<NavMetrics>> {
        self.episode_log().map(|l| metrics::nav_metrics(&l))
    }

    /// Coverage so far.
    pub fn coverage(&self) -> Coverage {
        let g = self.explored.grid();
        metrics::coverage(&self.explored.seen, &self.explorable, g.cell_area())
            .expect("masks share the grid layout")
    }

    /// The explorable area of the current episode (m²): the free space connected to the
    /// start, what coverage fractions are taken of (0 before the first reset).
    pub fn explorable_area_m2(&self) -> f64 {
        self.explorable.iter().filter(|b| **b).count() as f64 * self.explored.grid().cell_area()
    }

    fn observe(&mut self, odometry: Pose2, collided: bool) -> NavObservation {
        let frame = self.renderer.render(&self.pose);
        self.explored.observe(&self.pose, &self.cfg.camera, &frame);
        NavObservation {
            frame,
            odometry,
            collided,
            goal_image: self.goal_image.clone(),
        }
    }

    fn info(&self) -> NavInfo {
        NavInfo {
            pose: self.pose,
            geodesic_to_goal: self.field.as_ref().and_then(|f| f.at(self.pose.position())),
            step: self.step,
            coverage: self.coverage(),
        }
    }

    /// Ground truth of the current state (for observers; never give it to the agent).
    pub fn current_info(&self) -> NavInfo {
        self.info()
    }
}

impl Environment for NavEnv {
    type Observation = NavObservation;
    type Action = Command;
    type Info = NavInfo;

    fn reset(&mut self, seed: u64) -> Result<NavObservation> {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        let ep = match self.fixed {
            Some(ep) => ep,
            None => sample_episode(
                &self.scene,
                &self.robot_grid,
                self.cfg.robot.radius,
                &self.cfg.task,
                &mut self.rng,
            )?,
        };
        self.field = match ep.goal {
            Some(g) => Some(GeodesicField::new(
                &self.robot_grid,
                g.position(),
                FmmOrder::Second,
            )?),
            None => None,
        };
        self.goal_image = ep.goal.map(|g| Arc::new(self.renderer.render(&g)));
        let free = self.explored.grid().clone();
        self.explorable = free.component(ep.start.position());
        self.explored = ExploredMap::new(&free, self.cfg.vision_range);
        self.episode = Some(ep);
        self.pose = ep.start;
        self.positions = vec![ep.start.position()];
        self.step = 0;
        self.called_stop = false;
        self.done = false;
        Ok(self.observe(Pose2::default(), false))
    }

    fn step(&mut self, action: &Command) -> Result<StepResult<NavObservation, NavInfo>> {
        if self.done {
            return Err(Error::Config(
                "step() called on a finished episode: call reset()".into(),
            ));
        }
        let is_stop = matches!(action, Command::Discrete(DiscreteAction::Stop));
        let image_goal = matches!(self.cfg.task, TaskConfig::ImageGoal { .. });
        let (odometry, collided) = if is_stop {
            (Pose2::default(), false)
        } else {
            let m = robot::apply(
                &self.scene,
                &self.cfg.robot,
                &self.pose,
                action,
                &mut self.rng,
            );
            self.pose = m.pose;
            (m.odometry, m.collided)
        };
        self.step += 1;
        self.positions.push(self.pose.position());
        if is_stop && image_goal {
            self.called_stop = true;
        }
        self.done = self.called_stop || self.step >= self.cfg.task.max_steps();
        let observation = self.observe(odometry, collided);
        Ok(StepResult {
            observation,
            done: self.done,
            info: self.info(),
        })
    }
}
