//! The mapping drive: a long teleop-like route through every aisle of the
//! warehouse with loops, recorded as latent states, noisy odometry and (for
//! evaluation only) the true poses.

use super::latent;
use actinf::generative::neural::ssm::dynamics::SsmBelief;
use actinf::generative::neural::ssm::{DeepSsm, SsmImage};
use actinf::generative::pose::Scan;
use actinf::geometry::{Pose2, Vec2};
use actinf::world::fmm::FmmOrder;
use actinf::world::robot::{self, Command, NoiseConfig, RobotConfig, Twist};
use actinf::world::{Frame, GeodesicField, OccupancyGrid, Renderer, Scene};
use actinf::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

/// The serpentine lap through all four aisles and back along the west cross
/// aisle, then the outer lap (east cross aisle, north aisle, west cross aisle):
/// alternating them closes loops at every junction.
pub const LAPS: [&[(f64, f64)]; 2] = [
    &[
        (16.7, 1.6),
        (16.7, 5.1),
        (1.5, 5.1),
        (1.5, 8.1),
        (16.7, 8.1),
        (16.7, 11.6),
        (1.5, 11.6),
        (1.5, 1.6),
    ],
    &[(16.7, 1.6), (16.7, 11.6), (1.5, 11.6), (1.5, 1.6)],
];

/// The mapping start pose: the south-west corner, facing east along the first aisle.
pub const START: (f64, f64, f64) = (1.5, 1.6, 0.0);

/// The recorded drive.
#[derive(Debug, Clone)]
pub struct Recording {
    /// True pose at each frame (evaluation only).
    pub true_poses: Vec<Pose2>,
    /// Noisy body-frame odometry from the previous frame (zero at frame 0).
    pub odometry: Vec<Pose2>,
    /// The twist `(v, ω)` commanded before each frame (zero at frame 0).
    pub actions: Vec<[f64; 2]>,
    /// Posterior mean latent state at each frame.
    pub latents: Vec<Vec<f64>>,
    /// The depth camera's horizon row as a range scan at each frame ([`horizon_scan`]).
    pub scans: Vec<Scan>,
    /// The filter's belief after the last frame (to continue from).
    pub last_belief: Option<SsmBelief>,
    /// True pose after the last command (where the robot is now).
    pub end_pose: Pose2,
    /// Odometry of the last command (not yet seen by any frame).
    pub end_odometry: Pose2,
    /// The last command.
    pub end_action: [f64; 2],
    /// Seconds spent rendering.
    pub render_s: f64,
    /// Seconds spent in the state-space model (encoder + posterior + prior memory).
    pub ssm_s: f64,
    /// Seconds spent in the driver (geodesic fields, expert, robot).
    pub drive_s: f64,
}

pub use actinf::agent::vo_data::SCAN_RANGE;

/// The depth row just above the image centre (the horizon of the level
/// camera) as a planar range scan, returns beyond [`SCAN_RANGE`] dropped.
pub fn horizon_scan(frame: &Frame, focal_px: f64) -> Result<Scan> {
    Scan::horizon(
        &frame.depth,
        frame.width,
        frame.height,
        focal_px,
        SCAN_RANGE,
    )
}

/// The robot of the demo: default body, moderate actuation and odometry noise.
pub fn robot_config() -> RobotConfig {
    RobotConfig {
        noise: NoiseConfig::moderate(),
        ..RobotConfig::default()
    }
}

/// Teleop-like drivers towards each waypoint of [`LAPS`], built once: each
/// steers towards the lowest geodesic distance to its waypoint seen 0.35 m
/// ahead over 24 headings (a cheap pure-pursuit on the FMM field; the
/// shortest-path expert's collision-checked heading search costs ~10 ms).
pub struct WaypointExperts {
    targets: Vec<Vec2>,
    experts: Vec<GeodesicField>,
}

/// Linear speed of the drive (m/s).
pub const SPEED: f64 = 0.5;

/// The twist towards lower geodesic distance on `field`; `None` within 0.5 m.
pub fn pursue(field: &GeodesicField, pose: &Pose2, dt: f64) -> Option<Twist> {
    let d = field.at(pose.position())?;
    if d < 0.5 {
        return None;
    }
    let mut best: Option<(f64, f64)> = None;
    for k in 0..24 {
        let phi = pose.theta + (k as f64 - 12.0) * std::f64::consts::TAU / 24.0;
        let q = pose.position() + Vec2::new(phi.cos(), phi.sin()).scale(0.35);
        if let Some(dq) = field.at(q)
            && best.is_none_or(|(b, _)| dq < b)
        {
            best = Some((dq, phi));
        }
    }
    let Some((_, phi)) = best else {
        return Some(Twist {
            v: 0.0,
            omega: 1.0,
            dt,
        });
    };
    let e = actinf::geometry::wrap_angle(phi - pose.theta);
    let omega = (2.0 * e).clamp(-1.0, 1.0);
    let v = if e.abs() < 60f64.to_radians() {
        SPEED * e.cos()
    } else {
        0.0
    };
    Some(Twist { v, omega, dt })
}

impl WaypointExperts {
    /// One geodesic field per distinct waypoint on the robot's inflated grid.
    pub fn new(scene: &Scene, grid: &OccupancyGrid, robot: RobotConfig) -> Result<Self> {
        let mut targets: Vec<Vec2> = Vec::new();
        for lap in LAPS {
            for &(x, y) in lap {
                let p = Vec2::new(x, y);
                if !targets.iter().any(|t| t.dist(p) < 1e-9) {
                    targets.push(p);
                }
            }
        }
        let _ = (scene, robot);
        let experts = targets
            .iter()
            .map(|&t| GeodesicField::new(grid, t, FmmOrder::Second))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { targets, experts })
    }

    fn expert(&self, p: (f64, f64)) -> &GeodesicField {
        let q = Vec2::new(p.0, p.1);
        let i = self
            .targets
            .iter()
            .position(|t| t.dist(q) < 1e-9)
            .expect("every lap waypoint has an expert");
        &self.experts[i]
    }
}

impl Recording {
    /// An empty recording with room for `frames` frames, the robot at `pose`.
    fn with_capacity(frames: usize, pose: Pose2) -> Self {
        Self {
            true_poses: Vec::with_capacity(frames),
            odometry: Vec::with_capacity(frames),
            actions: Vec::with_capacity(frames),
            latents: Vec::with_capacity(frames),
            scans: Vec::with_capacity(frames),
            last_belief: None,
            end_pose: pose,
            end_odometry: Pose2::default(),
            end_action: [0.0, 0.0],
            render_s: 0.0,
            ssm_s: 0.0,
            drive_s: 0.0,
        }
    }
}

/// The twist towards waypoint `route[*wp]` ([`pursue`]), moving on to the next waypoints
/// (wrapping) while the current one is reached; turning on the spot at 0.5 rad/s if none
/// gives a twist.
fn next_twist(
    experts: &WaypointExperts,
    route: &[(f64, f64)],
    wp: &mut usize,
    pose: &Pose2,
    dt: f64,
) -> Twist {
    let mut twist = None;
    for _ in 0..route.len() {
        match pursue(experts.expert(route[*wp]), pose, dt) {
            Some(tw) => {
                twist = Some(tw);
                break;
            }
            None => *wp = (*wp + 1) % route.len(),
        }
    }
    twist.unwrap_or(Twist {
        v: 0.0,
        omega: 0.5,
        dt,
    })
}

/// Drives `frames` frames of `dt` seconds along the laps, rendering each frame
/// and filtering it through the model, encoder batched `batch` frames at a time.
#[allow(clippy::too_many_arguments)]
pub fn record(
    scene: &Scene,
    renderer: &Renderer,
    experts: &WaypointExperts,
    model: &DeepSsm,
    frames: usize,
    dt: f64,
    seed: u64,
    batch: usize,
) -> Result<Recording> {
    if frames == 0 {
        return Err(Error::InvalidValue {
            what: "--frames".into(),
            index: String::new(),
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    let robot = robot_config();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pose = Pose2::unwrapped(START.0, START.1, START.2);
    scene.check_pose(&pose, robot.radius)?;
    let route: Vec<(f64, f64)> = LAPS.iter().flat_map(|l| l.iter().copied()).collect();
    let mut wp = 0usize;
    let mut rec = Recording::with_capacity(frames, pose);
    let mut odo = Pose2::default();
    let mut action = [0.0, 0.0];
    let mut pending: Vec<SsmImage> = Vec::with_capacity(batch);
    let mut pending_actions: Vec<[f64; 2]> = Vec::with_capacity(batch);
    let mut belief: Option<SsmBelief> = None;
    let mut frame = renderer.render(&pose);
    let flush = |pending: &mut Vec<SsmImage>,
                 acts: &mut Vec<[f64; 2]>,
                 belief: &mut Option<SsmBelief>,
                 rec: &mut Recording|
     -> Result<()> {
        if pending.is_empty() {
            return Ok(());
        }
        let t = Instant::now();
        let refs: Vec<&SsmImage> = pending.iter().collect();
        let f = latent::encode(model, &refs)?;
        for (i, a) in acts.iter().enumerate() {
            let b = latent::filter_features(model, belief.as_ref(), *a, &f, i)?;
            rec.latents.push(latent::to_f64(&b.mean));
            *belief = Some(b);
        }
        pending.clear();
        acts.clear();
        rec.ssm_s += t.elapsed().as_secs_f64();
        Ok(())
    };
    for _ in 0..frames {
        let t = Instant::now();
        renderer.render_into(&pose, &mut frame);
        let img = latent::frame_image(model, &frame)?;
        rec.render_s += t.elapsed().as_secs_f64();
        rec.scans
            .push(horizon_scan(&frame, renderer.camera().focal_px())?);
        rec.true_poses.push(pose);
        rec.odometry.push(odo);
        rec.actions.push(action);
        pending.push(img);
        pending_actions.push(action);
        if pending.len() == batch.max(1) {
            flush(&mut pending, &mut pending_actions, &mut belief, &mut rec)?;
        }
        let t = Instant::now();
        let tw = next_twist(experts, &route, &mut wp, &pose, dt);
        let m = robot::apply(scene, &robot, &pose, &Command::Twist(tw), &mut rng);
        pose = m.pose;
        odo = Pose2::new(m.odometry.x, m.odometry.y, m.odometry.theta);
        action = [tw.v, tw.omega];
        rec.drive_s += t.elapsed().as_secs_f64();
    }
    flush(&mut pending, &mut pending_actions, &mut belief, &mut rec)?;
    rec.last_belief = belief;
    rec.end_pose = pose;
    rec.end_odometry = odo;
    rec.end_action = action;
    Ok(rec)
}
