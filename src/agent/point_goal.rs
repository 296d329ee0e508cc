//! Paper 001's point-goal navigation in the worlds (§3.4, §4.2): the robot builds the
//! semantic octree online from its depth frames, projects it to a grid for its height band,
//! plans with A* and follows the path with pure pursuit, replanning as the map grows; the
//! shortest-path expert on the true scene is the upper bound. Success: STOP within the
//! success radius (geodesic); SPL as Habitat defines it; collisions counted per step.

use super::metric_map::frame_cloud;
use crate::generative::map::{KeyCoder, OccupancyParams, SemanticOctree};
use crate::geometry::{Pose2, Vec2};
use crate::planning::metric::{GridPath, GridPlanner, PurePursuit};
use crate::world::metrics::{EpisodeLog, NavMetrics, nav_metrics};
use crate::world::robot::{Command, RobotConfig, Twist, apply};
use crate::world::{CameraConfig, Episode, GeodesicField, Renderer, Scene, ShortestPathExpert};
use crate::{Error, Result};
use rand::SeedableRng;

/// Who drives.
#[derive(Clone, Copy, Debug)]
pub enum PointGoalMethod<'a> {
    /// The shortest-path expert on the true scene (upper bound).
    Expert,
    /// A* on the octree built online from depth, pure pursuit, replanning.
    OnlineMap,
    /// Blind goal seeking, the baseline that uses the goal alone: turn towards the goal's
    /// bearing and drive (the expert's twist law on the straight line), no perception; after
    /// a collision the A* method's bump reflex (back off for three steps).
    GoalBearing,
    /// The learned velocity regressor: each frame and the goal in the body frame → `(v, ω)`;
    /// after a collision the A* method's bump reflex (back off for three steps).
    #[cfg(feature = "neural")]
    Regressor(&'a crate::generative::neural::velocity::VelocityRegressor),
    #[doc(hidden)]
    #[cfg(not(feature = "neural"))]
    _Lifetime(std::marker::PhantomData<&'a ()>),
}

impl PointGoalMethod<'_> {
    /// A short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            PointGoalMethod::Expert => "expert",
            PointGoalMethod::OnlineMap => "online-map A*",
            PointGoalMethod::GoalBearing => "goal bearing, blind",
            #[cfg(feature = "neural")]
            PointGoalMethod::Regressor(_) => "velocity regressor",
            #[cfg(not(feature = "neural"))]
            PointGoalMethod::_Lifetime(_) => "",
        }
    }
}

/// Settings of a point-goal episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointGoalConfig {
    /// Octree resolution (m).
    pub resolution: f64,
    /// Sensor range (m).
    pub max_range: f64,
    /// Height band of the projected grid (m): above the floor, below the camera.
    pub band: [f64; 2],
    /// Obstacle inflation of the planner (m).
    pub planner_radius: f64,
    /// Replan every this many steps (and whenever the path is lost).
    pub replan_every: usize,
    /// Step limit.
    pub max_steps: usize,
    /// Control period (s).
    pub dt: f64,
    /// Success radius (m); the robot stops at half of it by its own estimate.
    pub success_distance: f64,
    /// The robot (radius, collision sub-steps, noise).
    pub robot: RobotConfig,
    /// The camera.
    pub camera: CameraConfig,
}

impl Default for PointGoalConfig {
    /// 5 cm voxels, 4 m range, band 0.05–0.7 m, 0.25 m inflation, replanning every 10
    /// steps, 1000 steps of 0.1 s, 0.5 m success radius (paper 001's setting), noiseless
    /// robot of radius 0.18 m, the default camera.
    fn default() -> Self {
        Self {
            resolution: 0.05,
            max_range: 4.0,
            band: [0.05, 0.7],
            planner_radius: 0.25,
            replan_every: 10,
            max_steps: 1000,
            dt: 0.1,
            success_distance: 0.5,
            robot: RobotConfig::default(),
            camera: CameraConfig::default(),
        }
    }
}

/// What one episode did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointGoalOutcome {
    /// Habitat's metrics.
    pub metrics: NavMetrics,
    /// Steps whose motion a collision stopped.
    pub collisions: usize,
    /// Steps taken.
    pub steps: usize,
    /// Plans made (0 for the expert).
    pub plans: usize,
}

/// The online mapper and planner's state.
struct OnlineNavigator {
    tree: SemanticOctree,
    path: Option<GridPath>,
    since_plan: usize,
    plans: usize,
    /// Steps of backing off left after a collision.
    backing: usize,
}

impl OnlineNavigator {
    fn replan(&mut self, cfg: &PointGoalConfig, at: [f64; 2], goal: [f64; 2]) -> Result<()> {
        self.since_plan = 0;
        self.plans += 1;
        let lo = [at[0].min(goal[0]) - 1.0, at[1].min(goal[1]) - 1.0];
        let hi = [at[0].max(goal[0]) + 1.0, at[1].max(goal[1]) + 1.0];
        let grid = self
            .tree
            .project(cfg.band[0], cfg.band[1], |_| None)?
            .covering(lo, hi);
        // Optimistic about unknown space (the goal is usually unseen at first).
        let planner = GridPlanner::new(&grid, cfg.planner_radius, true)?;
        // A robot pushed into an obstacle's margin (or a goal inside one) plans from the
        // nearest free cell.
        self.path = planner.plan_from_nearest_free(at, goal, 1.0)?;
        Ok(())
    }

    /// The online mapper's command at `pose`: insert the frame, back off after a collision,
    /// replan when due, follow the path (or turn to see more when there is none); `None`
    /// at the goal.
    fn step(
        &mut self,
        renderer: &Renderer,
        cfg: &PointGoalConfig,
        pursuit: &PurePursuit,
        pose: &Pose2,
        g: [f64; 2],
    ) -> Result<Option<Twist>> {
        let frame = renderer.render(pose);
        self.tree.insert_cloud(
            &frame_cloud(&frame, &cfg.camera, pose, cfg.max_range, 1)?,
            cfg.max_range,
        )?;
        let here = [pose.x, pose.y];
        if (here[0] - g[0]).hypot(here[1] - g[1]) <= cfg.success_distance / 2.0 {
            return Ok(None);
        }
        if self.backing > 0 {
            // After a collision: back off a little, then plan again.
            self.backing -= 1;
            return Ok(Some(back_off(cfg)));
        }
        if self.path.is_none() || self.since_plan >= cfg.replan_every {
            self.replan(cfg, here, g)?;
        }
        self.since_plan += 1;
        Ok(match &self.path {
            Some(p) => pursuit.command(pose, &p.points).map(|t| Twist {
                v: t.linear,
                omega: t.angular,
                dt: cfg.dt,
            }),
            // No path on the map as seen: turn in place to see more.
            None => Some(Twist {
                v: 0.0,
                omega: pursuit.max_turn_rate,
                dt: cfg.dt,
            }),
        })
    }
}

/// Steps of backing off after a collision.
const BACK_OFF_STEPS: usize = 3;

/// The bump reflex: straight back at 0.1 m/s for one control period.
fn back_off(cfg: &PointGoalConfig) -> Twist {
    Twist {
        v: -0.1,
        omega: 0.0,
        dt: cfg.dt,
    }
}

/// The blind baseline's command: the expert's twist law (`ω = clamp(2e, ±ω_max)`,
/// `v = v_max cos e` for `|e| < 60°`) towards the goal's bearing `e`; `None` within half the
/// success radius.
fn bearing_twist(
    expert: &ShortestPathExpert,
    cfg: &PointGoalConfig,
    pose: &Pose2,
    g: [f64; 2],
) -> Option<Twist> {
    let (dx, dy) = (g[0] - pose.x, g[1] - pose.y);
    if dx.hypot(dy) <= cfg.success_distance / 2.0 {
        return None;
    }
    let e = crate::geometry::wrap_angle(dy.atan2(dx) - pose.theta);
    let v = if e.abs() < 60f64.to_radians() {
        expert.v_max * e.cos()
    } else {
        0.0
    };
    Some(Twist {
        v,
        omega: (2.0 * e).clamp(-expert.omega_max, expert.omega_max),
        dt: cfg.dt,
    })
}

/// The regressor's command at `pose` (`None` within half the success radius of the goal,
/// by the robot's pose, as for the online mapper).
#[cfg(feature = "neural")]
fn regressor_twist(
    net: &crate::generative::neural::velocity::VelocityRegressor,
    renderer: &Renderer,
    cfg: &PointGoalConfig,
    pose: &Pose2,
    g: [f64; 2],
) -> Result<Option<Twist>> {
    use super::velocity_data::{goal_in_body, velocity_view};
    if (pose.x - g[0]).hypot(pose.y - g[1]) <= cfg.success_distance / 2.0 {
        return Ok(None);
    }
    let view = velocity_view(&renderer.render(pose), net.config())?;
    let [v, omega] = net.predict(&[view], &[goal_in_body(pose, g)])?[0];
    Ok(Some(Twist {
        v,
        omega,
        dt: cfg.dt,
    }))
}

/// Runs one point-goal episode (goal = `episode.goal`'s position). `field` is the geodesic
/// field to the goal on the robot's inflated grid of the true scene (for the expert and the
/// metrics).
///
/// # Errors
/// An episode without a goal, renderer or map errors.
pub fn run_point_goal(
    scene: &Scene,
    renderer: &Renderer,
    field: &GeodesicField,
    episode: &Episode,
    method: PointGoalMethod<'_>,
    cfg: &PointGoalConfig,
    seed: u64,
) -> Result<PointGoalOutcome> {
    let goal = episode
        .goal
        .ok_or_else(|| Error::Config("a point-goal episode needs a goal".into()))?;
    let g = [goal.x, goal.y];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let expert =
        ShortestPathExpert::new(scene, field.clone(), cfg.robot, cfg.success_distance / 2.0);
    let mut nav = OnlineNavigator {
        tree: SemanticOctree::new(KeyCoder::new(cfg.resolution)?, OccupancyParams::default()),
        path: None,
        since_plan: usize::MAX,
        plans: 0,
        backing: 0,
    };
    let pursuit = PurePursuit {
        goal_tolerance: cfg.success_distance / 2.0,
        ..PurePursuit::default()
    };
    let mut pose = episode.start;
    let mut positions = vec![Vec2::new(pose.x, pose.y)];
    let (mut collisions, mut called_stop, mut steps) = (0, false, 0);
    // The reactive methods share the A* method's bump reflex: back off, then go on.
    let reactive = !matches!(method, PointGoalMethod::Expert | PointGoalMethod::OnlineMap);
    let mut reflex = 0;
    while steps < cfg.max_steps {
        let twist = match method {
            _ if reactive && reflex > 0 => {
                reflex -= 1;
                Some(back_off(cfg))
            }
            PointGoalMethod::Expert => expert.twist(&pose, cfg.dt),
            PointGoalMethod::OnlineMap => nav.step(renderer, cfg, &pursuit, &pose, g)?,
            PointGoalMethod::GoalBearing => bearing_twist(&expert, cfg, &pose, g),
            #[cfg(feature = "neural")]
            PointGoalMethod::Regressor(net) => regressor_twist(net, renderer, cfg, &pose, g)?,
            #[cfg(not(feature = "neural"))]
            PointGoalMethod::_Lifetime(_) => None,
        };
        let Some(t) = twist else {
            called_stop = true;
            break;
        };
        let m = apply(scene, &cfg.robot, &pose, &Command::Twist(t), &mut rng);
        collisions += usize::from(m.collided);
        if m.collided && matches!(method, PointGoalMethod::OnlineMap) {
            nav.path = None;
            nav.backing = BACK_OFF_STEPS;
        }
        if m.collided && reactive {
            reflex = BACK_OFF_STEPS;
        }
        pose = m.pose;
        positions.push(Vec2::new(pose.x, pose.y));
        steps += 1;
    }
    let final_distance = field.at(Vec2::new(pose.x, pose.y)).unwrap_or(f64::INFINITY);
    let log = EpisodeLog {
        positions,
        called_stop,
        start_distance: episode.geodesic,
        final_distance,
        success_distance: cfg.success_distance,
    };
    Ok(PointGoalOutcome {
        metrics: nav_metrics(&log)?,
        collisions,
        steps,
        plans: nav.plans,
    })
}

/// Mean metrics of one method over a set of episodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointGoalSummary {
    /// The method's name ([`PointGoalMethod::name`]).
    pub method: &'static str,
    /// Episodes.
    pub episodes: usize,
    /// Success rate.
    pub success: f64,
    /// Mean SPL.
    pub spl: f64,
    /// Mean collisions per episode.
    pub collisions: f64,
    /// Mean final geodesic distance (m).
    pub distance_to_goal: f64,
}

/// `episodes` seeded point-goal episodes in `scene` with geodesic start–goal distance in
/// `range`, each run by every method on the same start and goal.
///
/// # Errors
/// A scene without such episodes, renderer or map errors.
pub fn run_point_goal_suite(
    scene: &Scene,
    range: (f64, f64),
    episodes: usize,
    seed: u64,
    methods: &[PointGoalMethod<'_>],
    cfg: &PointGoalConfig,
) -> Result<Vec<PointGoalSummary>> {
    use crate::world::episode::{TaskConfig, sample_episode};
    use crate::world::fmm::FmmOrder;
    let renderer = Renderer::new(scene, cfg.camera)?;
    let grid = crate::world::OccupancyGrid::from_scene(scene, 0.05, cfg.robot.radius)?;
    let task = TaskConfig::ImageGoal {
        range,
        success_distance: cfg.success_distance,
        max_steps: cfg.max_steps,
    };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out: Vec<Vec<PointGoalOutcome>> = vec![Vec::new(); methods.len()];
    for e in 0..episodes {
        let episode = sample_episode(scene, &grid, cfg.robot.radius, &task, &mut rng)?;
        let goal = episode.goal.expect("point-goal episodes have goals");
        let field = GeodesicField::new(&grid, goal.position(), FmmOrder::Second)?;
        for (m, &method) in methods.iter().enumerate() {
            out[m].push(run_point_goal(
                scene,
                &renderer,
                &field,
                &episode,
                method,
                cfg,
                seed ^ e as u64,
            )?);
        }
    }
    Ok(methods
        .iter()
        .zip(out)
        .map(|(method, o)| {
            let n = o.len().max(1) as f64;
            let mean = |f: &dyn Fn(&PointGoalOutcome) -> f64| o.iter().map(f).sum::<f64>() / n;
            PointGoalSummary {
                method: method.name(),
                episodes: o.len(),
                success: mean(&|r| r.metrics.success),
                spl: mean(&|r| r.metrics.spl),
                collisions: mean(&|r| r.collisions as f64),
                distance_to_goal: mean(&|r| r.metrics.distance_to_goal),
            }
        })
        .collect())
}
