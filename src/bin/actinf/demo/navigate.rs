//! Goal-directed navigation on the built map: image goals, chained episodes.

use super::drive::{Recording, robot_config};
use super::latent;
use super::map_frame::{MapEvidence, MapFrame};
use super::mapping::{MapRun, pose_cell_config};
use actinf::generative::location::{ExperienceMap, LocationModel};
use actinf::generative::neural::ssm::DeepSsm;
use actinf::generative::neural::ssm::SsmBelief;
use actinf::generative::pose::{
    LikelihoodField, Scan, ScanMatchConfig, cosine_distance, match_scans,
};
use actinf::generative::with_pose::{PoseGaussian, StatePoseBelief, WithPose};
use actinf::geometry::{Pose2, Vec2};
use actinf::inference::path_integration::PathIntegrator;
use actinf::inference::pose_particles::{ParticleConfig, PoseParticleFilter};
use actinf::planning::Planner;
use actinf::planning::g_low::{GLow, StatePreference};
use actinf::planning::hierarchical::{
    FreeSpace, HierarchicalAgent, NavigatorConfig, ObstacleAware, PoseGoalEvaluator,
};
use actinf::planning::policies::ActionPlan;
use actinf::planning::route::{RouteConfig, plan_route};
use actinf::world::fmm::FmmOrder;
use actinf::world::metrics::{EpisodeLog, NavMetrics, nav_metrics};
use actinf::world::robot::{self, Command, Twist};
use actinf::world::{GeodesicField, OccupancyGrid, Renderer, Scene};
use actinf::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::time::Instant;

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

fn node_state_variance(map: &ExperienceMap) -> Result<Vec<f64>> {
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

/// The node whose latent state is closest (cosine) to the goal image's.
fn recognise(map: &ExperienceMap, goal: &[f64]) -> Result<usize> {
    let mut best = (0, f64::INFINITY);
    for i in 0..map.len() {
        let d = cosine_distance(goal, &map.node(i)?.state)?;
        if d < best.1 {
            best = (i, d);
        }
    }
    Ok(best.0)
}

/// Runs chained goal episodes from where the mapping drive ended; hands the
/// state-space model back with the episodes and timings.
#[allow(clippy::too_many_arguments)]
pub fn run(
    scene: &Scene,
    renderer: &Renderer,
    grid: &OccupancyGrid,
    model: DeepSsm,
    rec: &Recording,
    built: &MapRun,
    s: &NavSettings,
) -> Result<(Vec<EpisodeResult>, NavTimings, DeepSsm)> {
    let map = built.map.clone();
    if map.is_empty() {
        return Err(Error::Config("cannot navigate on an empty map".into()));
    }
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
    let focal = renderer.camera().focal_px();
    let scan_cfg = ScanMatchConfig::default();
    // the last ~40 scans, on a 6 × 6 m grid of 10 cm cells
    let mut free = FreeSpace::new(40 * 64, 0.1, 3.0, robot.radius + 0.05)?;
    let scan_field = match s.localisation {
        Localisation::Particles => Some(node_scan_field(&map, &built.node_scans)?),
        _ => None,
    };
    let mut mcl: Option<PoseParticleFilter> = None;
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
    let mut anchor = map
        .current()
        .ok_or_else(|| Error::Config("the map has no current node".into()))?;
    let mut rel = map.odometry_since_current();
    let frame_map = MapFrame {
        map,
        metres: 1.0,
        reach: REACH,
        blocked: Vec::new(),
    };
    let mut agent = HierarchicalAgent::new(
        low,
        frame_map,
        Planner::new(eval),
        policies(s.horizon)?,
        nav_cfg,
    )?;
    let mut integ: PathIntegrator = built.integrator.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x6e61_7669);
    let mut pose = rec.end_pose;
    let mut odo: Pose2 = rec.end_odometry;
    let mut action = rec.end_action;
    let mut belief: Option<SsmBelief> = rec.last_belief.clone();
    let mut frame = renderer.render(&pose);
    let mut out = Vec::with_capacity(s.episodes);
    let mut tm = NavTimings::default();
    for ep in 0..s.episodes + s.location_episodes {
        let image_goal = ep < s.episodes;
        // a goal: a pose the mapping drive passed through, 3–14 m (geodesic) away
        let t0 = Instant::now();
        let mut chosen = None;
        for _ in 0..200 {
            let k = rng.random_range(0..rec.true_poses.len());
            let g = rec.true_poses[k];
            let field = GeodesicField::new(grid, g.position(), FmmOrder::Second)?;
            if let Some(dist) = field.at(pose.position())
                && (3.0..14.0).contains(&dist)
            {
                chosen = Some((g, field, dist));
                break;
            }
        }
        let Some((goal, field, start_distance)) = chosen else {
            return Err(Error::Config("no reachable goal 3–14 m away".into()));
        };
        let goal_node = if image_goal {
            let goal_img = latent::frame_image(&agent.low().inner, &renderer.render(&goal))?;
            let gl = latent::goal_latent(&agent.low().inner, &goal_img, 5)?;
            recognise(&agent.high().map, &latent::to_f64(&gl.mean))?
        } else {
            // evaluation-side choice of the goal location (no image)
            (0..built.node_truth.len())
                .min_by(|&a, &b| {
                    let d = |i: usize| {
                        (built.node_truth[i][0] - goal.x).hypot(built.node_truth[i][1] - goal.y)
                    };
                    d(a).total_cmp(&d(b))
                })
                .expect("a non-empty map")
        };
        let nt = built.node_truth[goal_node];
        let goal_node_error = (nt[0] - goal.x).hypot(nt[1] - goal.y);
        agent.high_mut().blocked.clear();
        agent.set_goal(goal_node)?;
        tm.goal_s += t0.elapsed().as_secs_f64();
        let start = pose;
        let mut positions = vec![pose.position()];
        let (mut called_stop, mut steps, mut hl, mut replans) = (false, 0, 0, 0);
        let mut first_route = Vec::new();
        let mut approach = 0usize;
        let mut backoff = 0usize;
        let mut turn_queue: Vec<[f64; 2]> = Vec::new();
        let mut detours = 0usize;
        free.clear();
        let mut bumps = 0usize;
        let mut trace = Vec::new();
        let goal_cell = agent.high().expected_evidence(goal_node)?.pose;
        while steps < s.max_steps {
            let t0 = Instant::now();
            renderer.render_into(&pose, &mut frame);
            // the depth row just above the horizon as a laser scan for the bump term
            let row = frame.height / 2 - 1;
            agent.planner_mut().evaluator.set_scan(
                &frame.depth[row * frame.width..(row + 1) * frame.width],
                focal,
            );
            let scan = super::drive::horizon_scan(&frame, focal)?;
            let img = latent::frame_image(&agent.low().inner, &frame)?;
            tm.render_s += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let f = latent::encode(&agent.low().inner, &[&img])?;
            let b = latent::filter_features(&agent.low().inner, belief.as_ref(), action, &f, 0)?;
            tm.ssm_s += t0.elapsed().as_secs_f64();
            let t0 = Instant::now();
            let fe = integ.frame(&latent::to_f64(&b.mean), &odo)?;
            let predicted = agent
                .high()
                .map
                .node(anchor)?
                .map_pose
                .compose(&rel)
                .compose(&odo);
            rel = rel.compose(&odo);
            if s.localisation == Localisation::Oracle {
                let (i, t) = (0..built.node_truth.len())
                    .map(|i| (i, built.node_truth[i]))
                    .min_by(|a, b| {
                        let d = |t: [f64; 3]| (t[0] - pose.x).hypot(t[1] - pose.y);
                        d(a.1).total_cmp(&d(b.1))
                    })
                    .ok_or_else(|| Error::Config("no node truth for the oracle".into()))?;
                anchor = i;
                rel = Pose2::new(pose.x, pose.y, pose.theta)
                    .relative_to(&Pose2::new(t[0], t[1], t[2]));
            } else if s.localisation == Localisation::Tracking {
                // the robot's pose relative to node `i` from the scan stored
                // there (maps built without scans keep the guess)
                let refine = |i: usize, guess: Pose2| {
                    built
                        .node_scans
                        .get(i)
                        .and_then(|ns| match_scans(&scan, ns, guess, &scan_cfg))
                        .map_or(guess, |m| m.pose)
                };
                if let Some((m, phi)) = agent.high().map.track(&fe.evidence, anchor)? {
                    // re-localised (the mapping drive's rule, on the frozen map)
                    anchor = m;
                    rel = refine(m, Pose2::new(0.0, 0.0, phi));
                }
            }
            let mut est = agent.high().map.node(anchor)?.map_pose.compose(&rel);
            if let Some(lf) = &scan_field {
                // Monte-Carlo localisation in the map frame: odometry moves
                // the particles, the scan weighs them against the node scans
                let f = match mcl.as_mut() {
                    Some(f) => {
                        f.predict(&odo)?;
                        f
                    }
                    None => mcl.insert(PoseParticleFilter::new(
                        ParticleConfig {
                            seed: s.seed ^ 0x6d63_6c00,
                            ..ParticleConfig::default()
                        },
                        est,
                    )?),
                };
                let pts = scan.points();
                let sub: Vec<[f64; 2]> = pts
                    .iter()
                    .step_by((pts.len() / MCL_SCAN_POINTS).max(1))
                    .copied()
                    .collect();
                est = f.update(|p| lf.scan_log_likelihood(p, &sub))?;
                rel = est.relative_to(&agent.high().map.node(anchor)?.map_pose);
            }
            if s.free_space {
                // points seen under an estimate that has since jumped no longer line up
                if predicted.distance(&est) > 0.3 {
                    free.clear();
                }
                free.add_scan(&est, &scan);
            }
            tm.pose_s += t0.elapsed().as_secs_f64();
            let ev = MapEvidence {
                state: fe.evidence.state.clone(),
                pose: [est.x, est.y, est.theta],
            };
            let t0 = Instant::now();
            let sb = StatePoseBelief {
                state: b.clone(),
                pose: PoseGaussian::new(ev.pose, [0.05, 0.05, 0.05])?,
            };
            let mut st = agent.step(&sb, &ev)?;
            let est_before = [est.x, est.y, est.theta];
            let state_distance =
                cosine_distance(&ev.state, &agent.high().map.node(st.location)?.state)?;
            if st.at_goal {
                // final approach: towards the goal node's own pose until the
                // map-frame pose is within APPROACH of it (or 40 steps)
                let near = PoseGaussian::new(goal_cell, [1.0; 3])?;
                let gap = (est.x - near.mean[0]).hypot(est.y - near.mean[1]);
                if gap > APPROACH && approach < 40 {
                    approach += 1;
                    let (_, a) = agent.act_towards(&sb, goal_node)?;
                    st.at_goal = false;
                    st.action = Some(a);
                }
            }
            // the free path: hand down a waypoint a metre along it when the
            // straight line to the next node is blocked by what was seen
            if s.free_space
                && !st.at_goal
                && let Some(next) = st.next
            {
                let node = agent.high().map.node(next)?;
                let goal_xy = [node.map_pose.x, node.map_pose.y];
                if let Some(wp) = free.waypoint([est.x, est.y], goal_xy, 1.0)
                    && (wp[0] - goal_xy[0]).hypot(wp[1] - goal_xy[1]) > 0.05
                {
                    let straight = (goal_xy[0] - est.x).hypot(goal_xy[1] - est.y);
                    let towards = {
                        let t = (1.0 / straight.max(1e-9)).min(1.0);
                        [
                            est.x + t * (goal_xy[0] - est.x),
                            est.y + t * (goal_xy[1] - est.y),
                        ]
                    };
                    // only when the path bends away from the straight line
                    if (wp[0] - towards[0]).hypot(wp[1] - towards[1]) > 0.3 {
                        let g = MapEvidence {
                            state: node.state.clone(),
                            pose: [wp[0], wp[1], node.map_pose.theta],
                        };
                        let (post, a) = agent.act_for(&sb, &g)?;
                        st.action = Some(a);
                        st.q_pi = post.q_pi;
                        detours += 1;
                    }
                }
            }
            tm.plan_s += t0.elapsed().as_secs_f64();
            belief = Some(b);
            tm.steps += 1;
            hl += usize::from(st.reached_next);
            replans += usize::from(st.replanned);
            if first_route.is_empty()
                && let Some(r) = &st.route
            {
                first_route = r.locations.clone();
            }
            let mut row = TraceRow {
                step: steps,
                true_pose: [pose.x, pose.y, pose.theta],
                est_pose: est_before,
                est_world: built.align.apply([est_before[0], est_before[1]]),
                location: st.location,
                location_prob: st.location_prob,
                next: st.next.unwrap_or(usize::MAX),
                state_distance,
                action: [0.0, 0.0],
                collided: false,
            };
            if st.at_goal {
                trace.push(row);
                called_stop = true;
                odo = Pose2::default();
                action = [0.0, 0.0];
                break;
            }
            let mut a = st.action.expect("an action away from the goal");
            // policy commitment: the turn phase of a turn-then-go policy is
            // carried out before G_low is consulted again (one-step receding
            // horizon alternated left/right between two headings)
            if let Some(q) = turn_queue.pop() {
                a = q;
            } else if a[0] == 0.0
                && let Some(i) = actinf::math::argmax_first(&st.q_pi)
            {
                let acts = agent.policies()[i].actions();
                let k = acts.iter().take_while(|x| x[0] == 0.0).count();
                turn_queue = acts[1..k].iter().rev().copied().collect();
            }
            let reflex = backoff > 0;
            if reflex {
                // bump reflex (outside G_low): back off after a collision
                backoff -= 1;
                a = [-0.15, 0.0];
            }
            let tw = Twist {
                v: a[0],
                omega: a[1],
                dt: s.dt,
            };
            let m = robot::apply(scene, &robot, &pose, &Command::Twist(tw), &mut rng);
            pose = m.pose;
            odo = Pose2::new(m.odometry.x, m.odometry.y, m.odometry.theta);
            action = a;
            row.action = a;
            row.collided = m.collided;
            trace.push(row);
            if m.collided && reflex {
                // backing off is blocked too: leave it to G_low (turns on the spot are free)
                backoff = 0;
            } else if m.collided {
                backoff = 2;
                bumps += 1;
                // the link being followed is impassable here: block it and
                // let G_high route around it
                // (unless that would cut the goal off)
                if let (Some(next), Some(from)) = (st.next, route_from(&st)) {
                    agent.high_mut().block(from, next);
                    let rc = nav_cfg.route;
                    if plan_route(agent.high(), from, goal_node, &rc).is_err() {
                        agent.high_mut().blocked.pop();
                    }
                }
            }
            positions.push(pose.position());
            steps += 1;
        }
        let final_distance = field.at(pose.position()).unwrap_or(f64::INFINITY);
        let log = EpisodeLog {
            positions: positions.clone(),
            called_stop,
            start_distance,
            final_distance: if final_distance.is_finite() {
                final_distance
            } else {
                1e3
            },
            success_distance: 1.0,
        };
        out.push(EpisodeResult {
            image_goal,
            start: [start.x, start.y],
            goal: [goal.x, goal.y],
            goal_node,
            goal_node_error,
            steps,
            high_level_steps: hl,
            replans,
            bumps,
            detours,
            metrics: nav_metrics(&log)?,
            trajectory: positions.iter().map(|p: &Vec2| [p.x, p.y]).collect(),
            first_route,
            trace,
        });
    }
    Ok((out, tm, agent.into_low().inner))
}

/// The route node before `next` (the start of the link being followed).
fn route_from<A>(st: &actinf::planning::hierarchical::NavStep<A>) -> Option<usize> {
    let r = st.route.as_ref()?;
    let n = st.next?;
    let i = r.locations.iter().position(|&l| l == n)?;
    (i > 0).then(|| r.locations[i - 1])
}
