//! The navigation run of the demo: chained goal episodes on the frozen map, each step
//! perceive (render, filter) → localise in the map frame → plan (`G_high` route, `G_low`
//! action) → act.

use super::drive::{Recording, robot_config};
use super::latent;
use super::map_frame::MapEvidence;
use super::mapping::MapRun;
use super::navigate::{
    APPROACH, EpisodeResult, Localisation, MCL_SCAN_POINTS, NavAgent, NavSettings, NavTimings,
    TraceRow, build_agent, node_scan_field,
};
use actinf::generative::location::{LocationModel, StatePose};
use actinf::generative::neural::ssm::{DeepSsm, SsmBelief};
use actinf::generative::pose::{
    LikelihoodField, Scan, ScanMatchConfig, cosine_distance, match_scans,
};
use actinf::generative::with_pose::{PoseGaussian, StatePoseBelief};
use actinf::geometry::{Pose2, Vec2};
use actinf::inference::path_integration::PathIntegrator;
use actinf::inference::pose_particles::{ParticleConfig, PoseParticleFilter};
use actinf::planning::hierarchical::{FreeSpace, NavStep, NavigatorConfig};
use actinf::planning::route::plan_route;
use actinf::run::{Iterate, ObserverMode, Recorder, Runner};
use actinf::world::fmm::FmmOrder;
use actinf::world::metrics::{EpisodeLog, nav_metrics};
use actinf::world::robot::{self, Command, Twist};
use actinf::world::{GeodesicField, OccupancyGrid, Renderer, Scene};
use actinf::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// A goal of one episode.
struct Goal {
    pose: Pose2,
    field: GeodesicField,
    start_distance: f64,
    node: usize,
    node_error: f64,
}

/// What one episode accumulates step by step.
#[derive(Default)]
struct EpisodeState {
    positions: Vec<Vec2>,
    called_stop: bool,
    steps: usize,
    high_level_steps: usize,
    replans: usize,
    first_route: Vec<usize>,
    approach: usize,
    backoff: usize,
    turn_queue: Vec<[f64; 2]>,
    detours: usize,
    bumps: usize,
}

/// One goal episode as a process of the framework's run loop: each step is
/// [`Navigation::step`]; it ends when the agent stops at the goal or after `max_steps`
/// moves. Its records are the trace rows.
struct GoalRun<'n, 'a> {
    nav: &'n mut Navigation<'a>,
    e: EpisodeState,
    goal_node: usize,
    goal_cell: [f64; 3],
    stopped: bool,
}

impl Iterate for GoalRun<'_, '_> {
    type Record = TraceRow;

    fn iterate(&mut self, _t: usize) -> Result<Option<TraceRow>> {
        if self.stopped || self.e.steps >= self.nav.s.max_steps {
            return Ok(None);
        }
        let (row, stopped) = self.nav.step(&mut self.e, self.goal_node, self.goal_cell)?;
        self.stopped = stopped;
        Ok(Some(row))
    }
}

/// The navigation run: the world, the agent, its perception state and the timings.
struct Navigation<'a> {
    scene: &'a Scene,
    renderer: &'a Renderer,
    grid: &'a OccupancyGrid,
    rec: &'a Recording,
    built: &'a MapRun,
    s: &'a NavSettings,
    agent: NavAgent,
    nav_cfg: NavigatorConfig,
    robot: actinf::world::RobotConfig,
    focal: f64,
    scan_cfg: ScanMatchConfig,
    free: FreeSpace,
    scan_field: Option<LikelihoodField>,
    mcl: Option<PoseParticleFilter>,
    anchor: usize,
    rel: Pose2,
    integ: PathIntegrator,
    rng: ChaCha8Rng,
    pose: Pose2,
    odo: Pose2,
    action: [f64; 2],
    belief: Option<SsmBelief>,
    frame: actinf::world::Frame,
    tm: NavTimings,
}

/// Navigates `s.episodes` image-goal episodes and then `s.location_episodes`
/// given-location episodes, chained (each starts where the last one ended), on the frozen
/// map of `built`. Returns the episodes, the timings and the model back.
///
/// # Errors
/// An empty map, no reachable goal, and the errors of perception and planning.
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
    if built.map.is_empty() {
        return Err(Error::Config("cannot navigate on an empty map".into()));
    }
    let robot = robot_config();
    let focal = renderer.camera().focal_px();
    // the last ~40 scans, on a 6 × 6 m grid of 10 cm cells
    let free = FreeSpace::new(40 * 64, 0.1, 3.0, robot.radius + 0.05)?;
    let scan_field = match s.localisation {
        Localisation::Particles => Some(node_scan_field(&built.map, &built.node_scans)?),
        _ => None,
    };
    let anchor = built
        .map
        .current()
        .ok_or_else(|| Error::Config("the map has no current node".into()))?;
    let rel = built.map.odometry_since_current();
    let (agent, nav_cfg) = build_agent(model, built, s)?;
    let mut nav = Navigation {
        scene,
        renderer,
        grid,
        rec,
        built,
        s,
        agent,
        nav_cfg,
        robot,
        focal,
        scan_cfg: ScanMatchConfig::default(),
        free,
        scan_field,
        mcl: None,
        anchor,
        rel,
        integ: built.integrator.clone(),
        rng: ChaCha8Rng::seed_from_u64(s.seed ^ 0x6e61_7669),
        pose: rec.end_pose,
        odo: rec.end_odometry,
        action: rec.end_action,
        belief: rec.last_belief.clone(),
        frame: renderer.render(&rec.end_pose),
        tm: NavTimings::default(),
    };
    let mut out = Vec::with_capacity(s.episodes);
    for ep in 0..s.episodes + s.location_episodes {
        out.push(nav.episode(ep < s.episodes)?);
    }
    Ok((out, nav.tm, nav.agent.into_low().inner))
}

impl Navigation<'_> {
    /// A goal: a pose the mapping drive passed through, 3–14 m (geodesic) away, and its
    /// node (recognised from the goal image, or the nearest by truth for given locations).
    fn choose_goal(&mut self, image_goal: bool) -> Result<Goal> {
        let mut chosen = None;
        for _ in 0..200 {
            let k = self.rng.random_range(0..self.rec.true_poses.len());
            let g = self.rec.true_poses[k];
            let field = GeodesicField::new(self.grid, g.position(), FmmOrder::Second)?;
            if let Some(dist) = field.at(self.pose.position())
                && (3.0..14.0).contains(&dist)
            {
                chosen = Some((g, field, dist));
                break;
            }
        }
        let Some((goal, field, start_distance)) = chosen else {
            return Err(Error::Config("no reachable goal 3–14 m away".into()));
        };
        let truth = &self.built.node_truth;
        let node = if image_goal {
            let model = &self.agent.low().inner;
            let goal_img = latent::frame_image(model, &self.renderer.render(&goal))?;
            let gl = latent::goal_latent(model, &goal_img, 5)?;
            let q = self.agent.high().recognise(&latent::to_f64(&gl.mean))?;
            actinf::math::argmax_first(q.probs())
                .ok_or_else(|| Error::Numerical("goal recognition is empty or NaN".into()))?
        } else {
            // evaluation-side choice of the goal location (no image)
            (0..truth.len())
                .min_by(|&a, &b| {
                    let d = |i: usize| (truth[i][0] - goal.x).hypot(truth[i][1] - goal.y);
                    d(a).total_cmp(&d(b))
                })
                .expect("a non-empty map")
        };
        let nt = truth[node];
        Ok(Goal {
            pose: goal,
            field,
            start_distance,
            node,
            node_error: (nt[0] - goal.x).hypot(nt[1] - goal.y),
        })
    }

    /// One episode towards a new goal.
    fn episode(&mut self, image_goal: bool) -> Result<EpisodeResult> {
        let t0 = Instant::now();
        let goal = self.choose_goal(image_goal)?;
        self.agent.high_mut().blocked.clear();
        self.agent.set_goal(goal.node)?;
        self.tm.goal_s += t0.elapsed().as_secs_f64();
        let start = self.pose;
        let e = EpisodeState {
            positions: vec![self.pose.position()],
            ..EpisodeState::default()
        };
        self.free.clear();
        let goal_cell = self.agent.high().expected_evidence(goal.node)?.pose;
        let mut trace = Recorder::default();
        let run = GoalRun {
            nav: self,
            e,
            goal_node: goal.node,
            goal_cell,
            stopped: false,
        };
        let e = Runner::new(run)
            .observe(&mut trace, ObserverMode::Always)
            .run()?
            .process
            .e;
        let final_distance = goal.field.at(self.pose.position()).unwrap_or(f64::INFINITY);
        let log = EpisodeLog {
            positions: e.positions.clone(),
            called_stop: e.called_stop,
            start_distance: goal.start_distance,
            final_distance: if final_distance.is_finite() {
                final_distance
            } else {
                1e3
            },
            success_distance: 1.0,
        };
        Ok(EpisodeResult {
            image_goal,
            start: [start.x, start.y],
            goal: [goal.pose.x, goal.pose.y],
            goal_node: goal.node,
            goal_node_error: goal.node_error,
            steps: e.steps,
            high_level_steps: e.high_level_steps,
            replans: e.replans,
            bumps: e.bumps,
            detours: e.detours,
            metrics: nav_metrics(&log)?,
            trajectory: e.positions.iter().map(|p: &Vec2| [p.x, p.y]).collect(),
            first_route: e.first_route,
            trace: trace.records,
        })
    }

    /// One perceive → localise → plan → act step: its trace row, and true when the agent
    /// stopped at the goal.
    fn step(
        &mut self,
        e: &mut EpisodeState,
        goal_node: usize,
        goal_cell: [f64; 3],
    ) -> Result<(TraceRow, bool)> {
        let t0 = Instant::now();
        self.renderer.render_into(&self.pose, &mut self.frame);
        let frame = &self.frame;
        // the depth row just above the horizon as a laser scan for the bump term
        let row = frame.height / 2 - 1;
        self.agent.planner_mut().evaluator.set_scan(
            &frame.depth[row * frame.width..(row + 1) * frame.width],
            self.focal,
        );
        let scan = super::drive::horizon_scan(frame, self.focal)?;
        let img = latent::frame_image(&self.agent.low().inner, frame)?;
        self.tm.render_s += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let f = latent::encode(&self.agent.low().inner, &[&img])?;
        let b = latent::filter_features(
            &self.agent.low().inner,
            self.belief.as_ref(),
            self.action,
            &f,
            0,
        )?;
        self.tm.ssm_s += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let fe = self.integ.frame(&latent::to_f64(&b.mean), &self.odo)?;
        let est = self.localise(&fe.evidence, &scan)?;
        self.tm.pose_s += t0.elapsed().as_secs_f64();
        let ev = MapEvidence {
            state: fe.evidence.state.clone(),
            pose: [est.x, est.y, est.theta],
        };
        let t0 = Instant::now();
        let sb = StatePoseBelief {
            state: b.clone(),
            pose: PoseGaussian::new(ev.pose, [0.05, 0.05, 0.05])?,
        };
        let st = self.plan(e, &sb, &ev, est, goal_node, goal_cell)?;
        let state_distance =
            cosine_distance(&ev.state, &self.agent.high().map.node(st.location)?.state)?;
        self.tm.plan_s += t0.elapsed().as_secs_f64();
        self.belief = Some(b);
        self.tm.steps += 1;
        e.high_level_steps += usize::from(st.reached_next);
        e.replans += usize::from(st.replanned);
        if e.first_route.is_empty()
            && let Some(r) = &st.route
        {
            e.first_route = r.locations.clone();
        }
        let mut row = TraceRow {
            step: e.steps,
            true_pose: [self.pose.x, self.pose.y, self.pose.theta],
            est_pose: ev.pose,
            est_world: self.built.align.apply([ev.pose[0], ev.pose[1]]),
            location: st.location,
            location_prob: st.location_prob,
            next: st.next.unwrap_or(usize::MAX),
            state_distance,
            action: [0.0, 0.0],
            collided: false,
        };
        if st.at_goal {
            e.called_stop = true;
            self.odo = Pose2::default();
            self.action = [0.0, 0.0];
            return Ok((row, true));
        }
        let (a, collided) = self.act(e, &st, goal_node)?;
        row.action = a;
        row.collided = collided;
        e.positions.push(self.pose.position());
        e.steps += 1;
        Ok((row, false))
    }

    /// The map-frame pose estimate: the odometry since the anchor node, corrected as the
    /// localisation mode says (true pose on the map, re-localisation by tracking, or
    /// Monte-Carlo localisation against the node scans); feeds the free-space memory.
    fn localise(&mut self, evidence: &StatePose, scan: &Scan) -> Result<Pose2> {
        let odo = self.odo;
        let predicted = self
            .agent
            .high()
            .map
            .node(self.anchor)?
            .map_pose
            .compose(&self.rel)
            .compose(&odo);
        self.rel = self.rel.compose(&odo);
        if self.s.localisation == Localisation::Oracle {
            let pose = self.pose;
            let (i, t) = (0..self.built.node_truth.len())
                .map(|i| (i, self.built.node_truth[i]))
                .min_by(|a, b| {
                    let d = |t: [f64; 3]| (t[0] - pose.x).hypot(t[1] - pose.y);
                    d(a.1).total_cmp(&d(b.1))
                })
                .ok_or_else(|| Error::Config("no node truth for the oracle".into()))?;
            self.anchor = i;
            self.rel =
                Pose2::new(pose.x, pose.y, pose.theta).relative_to(&Pose2::new(t[0], t[1], t[2]));
        } else if self.s.localisation == Localisation::Tracking {
            // the robot's pose relative to node `i` from the scan stored
            // there (maps built without scans keep the guess)
            let (built, scan_cfg) = (self.built, &self.scan_cfg);
            let refine = |i: usize, guess: Pose2| {
                built
                    .node_scans
                    .get(i)
                    .and_then(|ns| match_scans(scan, ns, guess, scan_cfg))
                    .map_or(guess, |m| m.pose)
            };
            if let Some((m, phi)) = self.agent.high().map.track(evidence, self.anchor)? {
                // re-localised (the mapping drive's rule, on the frozen map)
                self.anchor = m;
                self.rel = refine(m, Pose2::new(0.0, 0.0, phi));
            }
        }
        let mut est = self
            .agent
            .high()
            .map
            .node(self.anchor)?
            .map_pose
            .compose(&self.rel);
        if let Some(lf) = &self.scan_field {
            // Monte-Carlo localisation in the map frame: odometry moves
            // the particles, the scan weighs them against the node scans
            let f = match self.mcl.as_mut() {
                Some(f) => {
                    f.predict(&odo)?;
                    f
                }
                None => self.mcl.insert(PoseParticleFilter::new(
                    ParticleConfig {
                        seed: self.s.seed ^ 0x6d63_6c00,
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
            self.rel = est.relative_to(&self.agent.high().map.node(self.anchor)?.map_pose);
        }
        if self.s.free_space {
            // points seen under an estimate that has since jumped no longer line up
            if predicted.distance(&est) > 0.3 {
                self.free.clear();
            }
            self.free.add_scan(&est, scan);
        }
        Ok(est)
    }

    /// The hierarchical agent's step, then the final approach at the goal and the detour
    /// along the free path when the straight line to the next node is blocked.
    fn plan(
        &mut self,
        e: &mut EpisodeState,
        sb: &StatePoseBelief<SsmBelief>,
        ev: &MapEvidence,
        est: Pose2,
        goal_node: usize,
        goal_cell: [f64; 3],
    ) -> Result<NavStep<[f64; 2]>> {
        let mut st = self.agent.step(sb, ev)?;
        if st.at_goal {
            // final approach: towards the goal node's own pose until the
            // map-frame pose is within APPROACH of it (or 40 steps)
            let near = PoseGaussian::new(goal_cell, [1.0; 3])?;
            let gap = (est.x - near.mean[0]).hypot(est.y - near.mean[1]);
            if gap > APPROACH && e.approach < 40 {
                e.approach += 1;
                let (_, a) = self.agent.act_towards(sb, goal_node)?;
                st.at_goal = false;
                st.action = Some(a);
            }
        }
        // the free path: hand down a waypoint a metre along it when the
        // straight line to the next node is blocked by what was seen
        if self.s.free_space
            && !st.at_goal
            && let Some(next) = st.next
        {
            let node = self.agent.high().map.node(next)?;
            let goal_xy = [node.map_pose.x, node.map_pose.y];
            if let Some(wp) = self.free.waypoint([est.x, est.y], goal_xy, 1.0)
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
                    let (post, a) = self.agent.act_for(sb, &g)?;
                    st.action = Some(a);
                    st.q_pi = post.q_pi;
                    e.detours += 1;
                }
            }
        }
        Ok(st)
    }

    /// Carries out the step's action (the committed turn phase, the bump reflex) in the
    /// world; a bump blocks the link being followed. Returns the action and whether the
    /// robot collided.
    fn act(
        &mut self,
        e: &mut EpisodeState,
        st: &NavStep<[f64; 2]>,
        goal_node: usize,
    ) -> Result<([f64; 2], bool)> {
        let mut a = st.action.expect("an action away from the goal");
        // policy commitment: the turn phase of a turn-then-go policy is
        // carried out before G_low is consulted again (one-step receding
        // horizon alternated left/right between two headings)
        if let Some(q) = e.turn_queue.pop() {
            a = q;
        } else if a[0] == 0.0
            && let Some(i) = actinf::math::argmax_first(&st.q_pi)
        {
            let acts = self.agent.policies()[i].actions();
            let k = acts.iter().take_while(|x| x[0] == 0.0).count();
            e.turn_queue = acts[1..k].iter().rev().copied().collect();
        }
        let reflex = e.backoff > 0;
        if reflex {
            // bump reflex (outside G_low): back off after a collision
            e.backoff -= 1;
            a = [-0.15, 0.0];
        }
        let tw = Twist {
            v: a[0],
            omega: a[1],
            dt: self.s.dt,
        };
        let m = robot::apply(
            self.scene,
            &self.robot,
            &self.pose,
            &Command::Twist(tw),
            &mut self.rng,
        );
        self.pose = m.pose;
        self.odo = Pose2::new(m.odometry.x, m.odometry.y, m.odometry.theta);
        self.action = a;
        if m.collided && reflex {
            // backing off is blocked too: leave it to G_low (turns on the spot are free)
            e.backoff = 0;
        } else if m.collided {
            e.backoff = 2;
            e.bumps += 1;
            // the link being followed is impassable here: block it and
            // let G_high route around it
            // (unless that would cut the goal off)
            if let (Some(next), Some(from)) = (st.next, route_from(st)) {
                self.agent.high_mut().block(from, next);
                let rc = self.nav_cfg.route;
                if plan_route(self.agent.high(), from, goal_node, &rc).is_err() {
                    self.agent.high_mut().blocked.pop();
                }
            }
        }
        Ok((a, m.collided))
    }
}

/// The route node before `next` (the start of the link being followed).
fn route_from<A>(st: &NavStep<A>) -> Option<usize> {
    let r = st.route.as_ref()?;
    let n = st.next?;
    let i = r.locations.iter().position(|&l| l == n)?;
    (i > 0).then(|| r.locations[i - 1])
}
