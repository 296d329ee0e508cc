//! The exploring agent (paper `002`, Active Neural SLAM's modular structure with an
//! exchangeable global policy): dead-reckoned pose from odometry, geometric mapper, a global
//! policy choosing a long-term goal every `goal_every` steps, Fast-Marching planner to a
//! short-term goal 0.25 m along the path, analytic local policy, and ANS's collision map (a
//! bump marks the cells in front of the robot as blocked).

use super::mapper::{GeometricMapper, MapperConfig};
use crate::Result;
use crate::agent::metric_map::camera_intrinsics;
use crate::agent::odometry_source::{OdometryEstimator, OdometrySource};
use crate::generative::map::ProjectedGrid;
use crate::generative::pose::ScanMatchConfig;
use crate::geometry::Pose2;
use crate::planning::exploration::{
    GlobalPolicy, GoalChoice, GoalContext, LocalAction, PlanningGrid, TurnThenGo, ViewModel,
};
use crate::world::{CameraConfig, DiscreteAction, NavObservation};

/// Where the explorer's pose increments come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OdometryKind {
    /// The wheel odometry as the robot reports it (dead reckoning).
    Wheel,
    /// The wheel increment refined by point-to-line ICP of consecutive horizon scans from
    /// depth (a geometric pose estimator; the wheel increment where the match is refused).
    Scan,
}

/// Settings of the exploring agent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplorerConfig {
    /// The mapper.
    pub mapper: MapperConfig,
    /// A new long-term goal every this many steps (ANS: 25), or sooner when it is reached or
    /// unreachable.
    pub goal_every: usize,
    /// Path length to the short-term goal (m; ANS: 0.25).
    pub short_term: f64,
    /// Obstacle inflation of the planner (m).
    pub planner_radius: f64,
    /// A goal within this distance counts as reached (m).
    pub goal_reached: f64,
    /// Unknown margin around the known map that goals may lie in (m).
    pub margin: f64,
    /// Ray stride of the candidate views' information gain.
    pub view_stride: usize,
    /// The local policy.
    pub local: TurnThenGo,
    /// The robot's radius (m), where bump marks are put.
    pub robot_radius: f64,
    /// The pose increments.
    pub odometry: OdometryKind,
}

impl Default for ExplorerConfig {
    /// The default mapper; ANS's 25-step goals and 0.25 m short-term goals; 0.2 m inflation;
    /// goals reached within 0.3 m; 1 m unknown margin; views cast every 8th pixel's ray; ANS's
    /// 15° turn threshold; a 0.18 m robot; wheel odometry.
    fn default() -> Self {
        Self {
            mapper: MapperConfig::default(),
            goal_every: 25,
            short_term: 0.25,
            planner_radius: 0.2,
            goal_reached: 0.3,
            margin: 1.0,
            view_stride: 8,
            local: TurnThenGo::default(),
            robot_radius: 0.18,
            odometry: OdometryKind::Wheel,
        }
    }
}

/// One long-term goal the agent chose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalRecord {
    /// Step at which it was chosen.
    pub step: usize,
    /// The choice.
    pub choice: GoalChoice,
}

/// An exploring agent with global policy `P`.
pub struct Explorer<P: GlobalPolicy> {
    cfg: ExplorerConfig,
    camera: CameraConfig,
    mapper: GeometricMapper,
    odometry: OdometryEstimator,
    policy: P,
    pose: Pose2,
    bumps: Vec<[f64; 2]>,
    goal: Option<[f64; 2]>,
    since_goal: usize,
    last: Option<DiscreteAction>,
    step: usize,
    /// The goals chosen so far.
    pub goals: Vec<GoalRecord>,
}

impl<P: GlobalPolicy> Explorer<P> {
    /// An agent that starts believing it is at `start` (the map's frame is anchored there).
    ///
    /// # Errors
    /// An invalid mapper configuration.
    pub fn new(policy: P, camera: CameraConfig, cfg: ExplorerConfig, start: Pose2) -> Result<Self> {
        let source = match cfg.odometry {
            OdometryKind::Wheel => OdometrySource::Wheel,
            OdometryKind::Scan => OdometrySource::Scan(ScanMatchConfig::default()),
        };
        Ok(Self {
            mapper: GeometricMapper::new(camera, cfg.mapper)?,
            odometry: OdometryEstimator::new(source, camera)?,
            cfg,
            camera,
            policy,
            pose: start,
            bumps: Vec::new(),
            goal: None,
            since_goal: 0,
            last: None,
            step: 0,
            goals: Vec::new(),
        })
    }

    /// The pose estimate.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The mapper.
    pub fn mapper(&self) -> &GeometricMapper {
        &self.mapper
    }

    /// The bump marks so far (metric points the planner blocks).
    pub fn bumps(&self) -> &[[f64; 2]] {
        &self.bumps
    }

    /// The current long-term goal.
    pub fn goal(&self) -> Option<[f64; 2]> {
        self.goal
    }

    /// The global policy.
    pub fn policy(&self) -> &P {
        &self.policy
    }

    /// The belief map as the planner sees it now.
    ///
    /// # Errors
    /// An invalid band.
    pub fn belief(&self) -> Result<Option<ProjectedGrid>> {
        self.mapper.belief(self.cfg.margin)
    }

    /// One perception–action cycle: integrate the odometry increment, mark a bump, map the frame, choose a
    /// goal when due, plan to the short-term goal and act.
    ///
    /// # Errors
    /// A frame of the wrong size, a failing map query.
    pub fn step(&mut self, obs: &NavObservation) -> Result<DiscreteAction> {
        let increment = self.odometry.increment(obs)?;
        self.pose = self.pose.compose(&increment);
        if obs.collided && self.last == Some(DiscreteAction::MoveForward) {
            self.mark_bump();
        }
        self.mapper.insert(&obs.frame, &self.pose)?;
        self.step += 1;
        self.since_goal += 1;
        let action = match self.mapper.belief(self.cfg.margin)? {
            Some(belief) => self.act(&belief)?,
            None => DiscreteAction::TurnLeft,
        };
        self.last = Some(action);
        Ok(action)
    }

    /// ANS's collision map: three cells across, just beyond the robot's front.
    fn mark_bump(&mut self) {
        let f = self.pose.forward();
        let ahead = self.cfg.robot_radius + 0.05;
        for lateral in [-0.1, -0.05, 0.0, 0.05, 0.1] {
            self.bumps.push([
                self.pose.x + f.x * ahead - f.y * lateral,
                self.pose.y + f.y * ahead + f.x * lateral,
            ]);
        }
    }

    fn choose_goal(&mut self, planning: &PlanningGrid) -> Result<bool> {
        self.since_goal = 0;
        let here = [self.pose.x, self.pose.y];
        let Some(reach) = planning.distance_from(here)? else {
            self.goal = None;
            return Ok(false);
        };
        let view = ViewModel {
            intrinsics: camera_intrinsics(&self.camera),
            height: self.camera.height_m,
            stride: self.cfg.view_stride,
            max_range: self.cfg.mapper.max_range,
            unknown_occupancy: self.mapper.tree().empirical_occupancy(),
        };
        let ctx = GoalContext {
            planning,
            reach: &reach,
            pose: self.pose,
            map: self.mapper.tree(),
            view,
        };
        let choice = self.policy.choose(&ctx)?;
        self.goal = choice.map(|c| c.point);
        if let Some(choice) = choice {
            self.goals.push(GoalRecord {
                step: self.step,
                choice,
            });
        }
        Ok(choice.is_some())
    }

    /// Plans and acts. The planner first inflates obstacles by `planner_radius`; when that
    /// leaves no goal or no path (a robot that drove into a pocket narrower than the margin
    /// before it was seen), it relaxes the margin to the robot's radius and then to half of it.
    fn act(&mut self, belief: &ProjectedGrid) -> Result<DiscreteAction> {
        let here = [self.pose.x, self.pose.y];
        let reached = self
            .goal
            .is_some_and(|g| (g[0] - here[0]).hypot(g[1] - here[1]) <= self.cfg.goal_reached);
        let due = self.goal.is_none() || reached || self.since_goal >= self.cfg.goal_every;
        let r = self.cfg.robot_radius;
        for (k, radius) in [self.cfg.planner_radius, r, 0.5 * r]
            .into_iter()
            .enumerate()
        {
            let mut planning = PlanningGrid::new(belief, radius, &self.bumps)?;
            planning.open_around(here, radius + 0.05);
            if k == 0
                && !due
                && let Some(a) = self.towards_goal(&planning)?
            {
                return Ok(a);
            }
            if self.choose_goal(&planning)?
                && let Some(a) = self.towards_goal(&planning)?
            {
                return Ok(a);
            }
        }
        // Boxed in on the map as seen: turn to see more.
        Ok(DiscreteAction::TurnLeft)
    }

    /// The local policy's action towards the short-term goal on the way to the current goal;
    /// `None` without a goal or a path.
    fn towards_goal(&self, planning: &PlanningGrid) -> Result<Option<DiscreteAction>> {
        let here = [self.pose.x, self.pose.y];
        let Some(goal) = self.goal else {
            return Ok(None);
        };
        let Some(field) = planning.distance_from(goal)? else {
            return Ok(None);
        };
        let Some(start) = planning.nearest_open(here, 0.5) else {
            return Ok(None);
        };
        if field.values[start].is_none() {
            return Ok(None);
        }
        let stg = field.center(field.descend(start, self.cfg.short_term)?);
        Ok(Some(match self.cfg.local.action(&self.pose, stg) {
            LocalAction::Forward => DiscreteAction::MoveForward,
            LocalAction::TurnLeft => DiscreteAction::TurnLeft,
            LocalAction::TurnRight => DiscreteAction::TurnRight,
        }))
    }
}
