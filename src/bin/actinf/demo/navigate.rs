//! Goal-directed navigation on the built map: image goals, chained episodes.

use super::drive::robot_config;
use super::map_frame::MapFrame;
use super::mapping::{MapRun, pose_cell_config};
use actinf::generative::location::{ExperienceMap, LocationModel};
use actinf::generative::neural::ssm::DeepSsm;
use actinf::generative::pose::{LikelihoodField, Scan};
use actinf::generative::with_pose::WithPose;
use actinf::geometry::Pose2;
use actinf::planning::Planner;
use actinf::planning::g_low::{GLow, StatePreference};
use actinf::planning::hierarchical::{
    HierarchicalAgent, NavigatorConfig, ObstacleAware, PoseGoalEvaluator,
};
use actinf::planning::policies::ActionPlan;
use actinf::planning::route::RouteConfig;
use actinf::world::metrics::NavMetrics;
use actinf::{Error, Result};
use serde::Serialize;

pub use super::episodes::run;

/// Arrival radius (m) at a route node in the map frame: a high-level step
/// ends when the map-frame pose estimate comes this close to the next node.
pub const REACH: f64 = 0.5;

/// Final approach (m): at the goal location, the robot keeps heading for the
/// goal node's map pose until it is this close (at most 40 steps).
pub const APPROACH: f64 = 0.35;

/// Scan points (a subsample of the horizon row) weighed per particle.
pub const MCL_SCAN_POINTS: usize = 16;

/// The likelihood field of the scans stored at the nodes, placed at the nodes'
/// relaxed map poses: 10 cm cells, σ 15 cm, floor 0.05 (a return the map does
/// not explain). Errors on a map built without scans.
pub fn node_scan_field(map: &ExperienceMap, scans: &[Scan]) -> Result<LikelihoodField> {
    let mut points = Vec::new();
    for (i, scan) in scans.iter().enumerate().take(map.len()) {
        let at = map.node(i)?.map_pose;
        for p in scan.points() {
            let q = at.compose(&Pose2::new(p[0], p[1], 0.0));
            points.push([q.x, q.y]);
        }
    }
    LikelihoodField::new(&points, 0.1, 0.15, 0.05, 1.0)
}

/// Lookahead (m) of the next-node rule ([`NavigatorConfig::lookahead`]).
pub const LOOKAHEAD: f64 = 2.0;

/// Parameters of the navigation phase.
#[derive(Debug, Clone, Copy)]
pub struct NavSettings {
    /// Goal episodes with image goals.
    pub episodes: usize,
    /// Further episodes with the goal location given (paper 003 §5.3.3's
    /// setting): the goal node is the one created nearest the goal pose.
    pub location_episodes: usize,
    /// Step limit per episode.
    pub max_steps: usize,
    /// Control period (s).
    pub dt: f64,
    /// `G_low` trajectories per policy.
    pub samples: usize,
    /// Policy horizon (steps).
    pub horizon: usize,
    /// Seed.
    pub seed: u64,
    /// Weight of the state (latent) term of `G_low`; 0 plans on the pose term alone.
    pub state_weight: f64,
    /// How the map-frame pose is kept.
    pub localisation: Localisation,
    /// Hand `G_low` a waypoint on the free path to the next node
    /// ([`FreeSpace`]) where the straight line is blocked.
    pub free_space: bool,
}

/// How the navigator knows its pose in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Localisation {
    /// As the mapping drive did ([`ExperienceMap::track`]): re-localised to
    /// the node the pose cells and the view match, with the heading offset,
    /// refined by aligning the scan with the node's.
    Tracking,
    /// Dead-reckoned from where the drive ended (the ablation).
    DeadReckoning,
    /// Evaluation only, an upper bound: each step the pose is the true pose
    /// relative to where the node created nearest it was created, composed
    /// onto that node's map pose — perfect localisation on the map as built,
    /// so what still fails is the map or the planner, not the pose estimate.
    Oracle,
    /// Monte-Carlo localisation in the map frame ([`PoseParticleFilter`]): the
    /// odometry moves the particles, the horizon scan weighs them against
    /// the scans stored at the nodes, placed at their relaxed map poses
    /// ([`LikelihoodField`]). Several hypotheses survive along an aisle until its end or
    /// a cross aisle tells them apart.
    Particles,
}

impl Localisation {
    /// One sentence for the report on how the map-frame pose is kept.
    pub fn describe(&self) -> &'static str {
        match self {
            Self::Particles => {
                "The map-frame pose comes from Monte-Carlo localisation on the frozen map (300 particles moved by the odometry and weighed by 16 points of the horizon scan against the scans stored at the nodes)."
            }
            Self::Tracking => {
                "The map-frame pose is kept on the frozen map by the drive's rule (re-localised when the pose cells and the view match a node, offsets refined by scan alignment)."
            }
            Self::DeadReckoning => {
                "The map-frame pose is dead-reckoned from where the drive ended (the ablation)."
            }
            Self::Oracle => {
                "The map-frame pose is the true pose relative to the node created nearest it (evaluation only, an upper bound)."
            }
        }
    }

    /// Parses `particles`, `tracking`, `dead-reckoning` or `oracle`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "tracking" => Ok(Self::Tracking),
            "dead-reckoning" => Ok(Self::DeadReckoning),
            "oracle" => Ok(Self::Oracle),
            "particles" => Ok(Self::Particles),
            other => Err(Error::InvalidValue {
                what: "--localisation".into(),
                index: String::new(),
                value: other.into(),
                reason: "must be particles, tracking, dead-reckoning or oracle".into(),
            }),
        }
    }
}

/// One goal episode.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeResult {
    /// True for an image goal, false when the goal location was given.
    pub image_goal: bool,
    /// Start position (m).
    pub start: [f64; 2],
    /// Goal position (m), where the goal image was taken.
    pub goal: [f64; 2],
    /// The node the goal image was recognised as.
    pub goal_node: usize,
    /// Distance (m) from the goal to where that node was created (recognition error).
    pub goal_node_error: f64,
    /// Steps taken.
    pub steps: usize,
    /// High-level steps completed (next nodes reached).
    pub high_level_steps: usize,
    /// Route re-plans.
    pub replans: usize,
    /// Collisions (bump-sensor events, each followed by a 2-step back-off reflex).
    pub bumps: usize,
    /// Steps at which `G_low` was handed a free-path waypoint instead of the next node.
    pub detours: usize,
    /// Habitat metrics (success within 1 m on STOP, SPL, …).
    pub metrics: NavMetrics,
    /// True trajectory (m).
    #[serde(skip)]
    pub trajectory: Vec<[f64; 2]>,
    /// The first planned route (node numbers).
    #[serde(skip)]
    pub first_route: Vec<usize>,
    /// One row per step (written to `navigation_trace.csv`).
    #[serde(skip)]
    pub trace: Vec<TraceRow>,
}

impl EpisodeResult {
    /// Mean distance (m) between the true position and the map-frame
    /// estimate mapped to the world by the map's similarity alignment, over
    /// the episode's steps (0 without steps): how far off the robot believed
    /// itself, map distortion included.
    pub fn mean_pose_error(&self) -> f64 {
        let n = self.trace.len().max(1) as f64;
        self.trace
            .iter()
            .map(|r| (r.est_world[0] - r.true_pose[0]).hypot(r.est_world[1] - r.true_pose[1]))
            .sum::<f64>()
            / n
    }

    /// Turns on the spot (`v = 0`, `ω ≠ 0`) and all steps that moved (the
    /// final stop excluded).
    pub fn turn_steps(&self) -> (usize, usize) {
        let acting = self.trace.iter().filter(|r| r.action != [0.0, 0.0]);
        let turns = acting.clone().filter(|r| r.action[0] == 0.0).count();
        (turns, acting.count())
    }
}

/// What the navigator believed and did at one step (for diagnosis and teaching).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TraceRow {
    /// Step within the episode.
    pub step: usize,
    /// True pose `(x, y, θ)` (m, rad).
    pub true_pose: [f64; 3],
    /// The map-frame pose estimate.
    pub est_pose: [f64; 3],
    /// That estimate's position mapped to the world by the map's best
    /// similarity alignment (evaluation only: how far off the robot thinks it is).
    pub est_world: [f64; 2],
    /// Mode of `Q(l)`.
    pub location: usize,
    /// Its probability.
    pub location_prob: f64,
    /// The location the lower level heads for (`usize::MAX` at the goal).
    pub next: usize,
    /// Cosine distance of the current latent to the localised node's.
    pub state_distance: f64,
    /// The executed twist `(v, ω)`.
    pub action: [f64; 2],
    /// True when this step's command collided.
    pub collided: bool,
}

/// The trace rows of all episodes as CSV (`episode,goal_node,step,x,y,θ,est_x,…`).
pub fn trace_csv(episodes: &[EpisodeResult]) -> String {
    let mut s = String::from(
        "episode,goal_node,step,x,y,theta,est_x,est_y,est_theta,est_world_x,est_world_y,location,location_prob,next,state_distance,v,omega,collided\n",
    );
    for (k, e) in episodes.iter().enumerate() {
        for r in &e.trace {
            let next = if r.next == usize::MAX {
                -1
            } else {
                r.next as i64
            };
            s.push_str(&format!(
                "{k},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{:.4},{next},{:.4},{:.3},{:.3},{}\n",
                e.goal_node,
                r.step,
                r.true_pose[0],
                r.true_pose[1],
                r.true_pose[2],
                r.est_pose[0],
                r.est_pose[1],
                r.est_pose[2],
                r.est_world[0],
                r.est_world[1],
                r.location,
                r.location_prob,
                r.state_distance,
                r.action[0],
                r.action[1],
                u8::from(r.collided)
            ));
        }
    }
    s
}

/// Timings of the navigation phase (seconds, summed over steps).
#[derive(Debug, Clone, Default, Serialize)]
pub struct NavTimings {
    /// Steps in all.
    pub steps: usize,
    /// Rendering.
    pub render_s: f64,
    /// Encoder + posterior + prior memory.
    pub ssm_s: f64,
    /// Pose cells and views.
    pub pose_s: f64,
    /// Localisation + route + `G_low` planning.
    pub plan_s: f64,
    /// Goal recognition (goal-image latent and node search).
    pub goal_s: f64,
}

/// The lower-level policies over `horizon` steps: straight on, and turning on
/// the spot left or right for one step or ¼, ½ or ¾ of the horizon before going straight
/// (turn-then-go sequences let `G_low` see what a turn is for).
pub fn policies(horizon: usize) -> Result<Vec<ActionPlan<[f64; 2]>>> {
    let (go, left, right) = ([super::drive::SPEED, 0.0], [0.0, 1.5], [0.0, -1.5]);
    let mut out = vec![ActionPlan::repeat(go, horizon)?];
    for turn in [left, right] {
        for k in [1, horizon / 4, horizon / 2, 3 * horizon / 4] {
            let k = k.max(1).min(horizon);
            let mut a = vec![turn; k];
            a.extend(std::iter::repeat_n(go, horizon - k));
            out.push(ActionPlan::sequence(a)?);
        }
    }
    Ok(out)
}

pub(super) fn node_state_variance(map: &ExperienceMap) -> Result<Vec<f64>> {
    let n = map.len() as f64;
    let d = map.node(0)?.state.len();
    let mut m = vec![0.0; d];
    let mut v = vec![0.0; d];
    for i in 0..map.len() {
        for (k, x) in map.node(i)?.state.iter().enumerate() {
            m[k] += x / n;
        }
    }
    for i in 0..map.len() {
        for (k, x) in map.node(i)?.state.iter().enumerate() {
            v[k] += (x - m[k]).powi(2) / n;
        }
    }
    Ok(v.into_iter().map(|x| x.max(1e-6)).collect())
}

/// The lower-level planner of the demo: eq. 12 with the pose term and the bump outcome.
pub(super) type NavEvaluator = ObstacleAware<PoseGoalEvaluator<GLow>>;
/// The demo's hierarchical agent.
pub(super) type NavAgent = HierarchicalAgent<WithPose<DeepSsm>, MapFrame, NavEvaluator>;

/// The hierarchical agent on the frozen map, with its lower level (the state-space model
/// with eq. 14's pose model in the map frame) and the navigator settings.
pub(super) fn build_agent(
    model: DeepSsm,
    built: &MapRun,
    s: &NavSettings,
) -> Result<(NavAgent, NavigatorConfig)> {
    let map = built.map.clone();
    let robot = robot_config();
    let pc = pose_cell_config();
    // Navigation runs in the relaxed map frame (metres, radians; see `MapFrame`),
    // so eq. 14's pose model works in those units: unit "cells" of 1 m, a heading
    // period of 2π and no wrap on x, y. The process noise is the pose cells'
    // (0.02 cells² on x, y and 0.05 θ-cells² per step) converted to m² and rad².
    let theta_cell = std::f64::consts::TAU / pc.dims[2] as f64;
    let low = WithPose::new(
        model,
        s.dt,
        1.0,
        std::f64::consts::TAU,
        [
            0.02 * pc.cell_size * pc.cell_size,
            0.02 * pc.cell_size * pc.cell_size,
            0.05 * theta_cell * theta_cell,
        ],
    );
    let var = node_state_variance(&map)?;
    let d = var.len();
    let glow = GLow {
        samples: s.samples,
        seed: s.seed,
        preference: StatePreference {
            mean: vec![0.0; d],
            var,
        },
    };
    let mut pose_eval = PoseGoalEvaluator::new(glow, 0.5);
    pose_eval.state_weight = s.state_weight;
    pose_eval.common_noise = true;
    // bumps: the robot radius plus 5 cm of clearance, 50 nats per predicted bump step
    let eval = ObstacleAware::new(pose_eval, robot.radius + 0.05, 50.0);
    let nav_cfg = NavigatorConfig {
        seed: s.seed,
        // route hysteresis: nearby nodes seen from other headings otherwise
        // send the agent alternately both ways round a loop
        keep_route: 0.25,
        // the next node from the map-frame pose: the least G_high
        // cost-to-go within 2 m (less than the 3.3 m between aisles)
        lookahead: LOOKAHEAD,
        // G_high accrued per metre: the map is dense along the aisles, so a
        // per-step sum prefers detours through a few long links
        route: RouteConfig {
            per_metre: true,
            ..RouteConfig::default()
        },
        ..NavigatorConfig::default()
    };
    let frame_map = MapFrame {
        map,
        metres: 1.0,
        reach: REACH,
        blocked: Vec::new(),
    };
    let agent = HierarchicalAgent::new(
        low,
        frame_map,
        Planner::new(eval),
        policies(s.horizon)?,
        nav_cfg,
    )?;
    Ok((agent, nav_cfg))
}
