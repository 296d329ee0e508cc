//! Expert drives for paper 001's velocity regressor
//! ([`generative::neural::velocity`](crate::generative::neural::velocity)), §3.3.1: point-goal
//! episodes driven by the shortest-path expert, each frame stored with the goal in the
//! robot's body frame and the expert's twist `(v, ω)` there.
//!
//! The paper drove the robot by hand; the expert plays the driver. Behaviour cloning only
//! sees states on the driver's own paths, so (as DART does) the executed command is the
//! expert's with its turn rate perturbed and, now and then, replaced by a random twist,
//! while the label stays the expert's command at the state actually reached: the data then
//! also show how to come back to the path.

use crate::Result;
use crate::generative::neural::ssm::SsmImage;
use crate::generative::neural::velocity::{VelocityConfig, VelocitySample};
use crate::geometry::Pose2;
use crate::world::camera::Frame;
use crate::world::episode::{TaskConfig, sample_episode};
use crate::world::expert::ShortestPathExpert;
use crate::world::fmm::FmmOrder;
use crate::world::robot::{Command, RobotConfig, Twist, apply};
use crate::world::{CameraConfig, GeodesicField, OccupancyGrid, Renderer, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The regressor's input for `frame`: RGB in `[0, 1]` and z-depth / `max_depth` clamped to
/// `[0, 1]` (0 where nothing was hit), resized (nearest neighbour) to the network's input
/// when the camera renders another size.
///
/// # Errors
/// [`Error::Shape`] for a frame whose buffers do not match its size.
pub fn velocity_view(frame: &Frame, cfg: &VelocityConfig) -> Result<SsmImage> {
    let view = super::place_data::rgbd_image(frame, cfg.max_depth)?;
    Ok(if (frame.height, frame.width) == (cfg.height, cfg.width) {
        view
    } else {
        view.resized(cfg.height, cfg.width)
    })
}

/// The goal's `(x, y)` in the body frame of `pose` (x forward, y left).
pub fn goal_in_body(pose: &Pose2, goal: [f64; 2]) -> [f64; 2] {
    let g = Pose2::new(goal[0], goal[1], 0.0).relative_to(pose);
    [g.x, g.y]
}

/// How the expert drives are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityDataConfig {
    /// Episodes (one goal each).
    pub episodes: usize,
    /// Geodesic start–goal range (m).
    pub range: (f64, f64),
    /// Step limit per episode.
    pub max_steps: usize,
    /// Control period (s).
    pub dt: f64,
    /// The expert stops within half of this distance of the goal (m).
    pub success_distance: f64,
    /// Standard deviation of the executed turn rate's perturbation (rad/s).
    pub omega_noise: f64,
    /// Probability that a step executes a uniformly random twist instead.
    pub random_prob: f64,
    /// The robot.
    pub robot: RobotConfig,
    /// The camera (the regressor's input is resized from it when sizes differ).
    pub camera: CameraConfig,
    /// Seed; episode `e` draws from `(seed, e)`.
    pub seed: u64,
}

impl Default for VelocityDataConfig {
    /// 100 episodes of 1.5–5 m (the point-goal benchmark's range), 400 steps of 0.1 s,
    /// 0.5 m success radius, turn-rate noise 0.3 rad/s, 5 % random twists, the default robot
    /// and camera, seed 0.
    fn default() -> Self {
        Self {
            episodes: 100,
            range: (1.5, 5.0),
            max_steps: 400,
            dt: 0.1,
            success_distance: 0.5,
            omega_noise: 0.3,
            random_prob: 0.05,
            robot: RobotConfig::default(),
            camera: CameraConfig::default(),
            seed: 0,
        }
    }
}

/// One expert drive.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityDrive {
    /// Its frames, in order.
    pub samples: Vec<VelocitySample>,
    /// Whether the expert stopped at the goal.
    pub reached: bool,
}

fn perturbed(
    label: Twist,
    cfg: &VelocityDataConfig,
    v_max: f64,
    w_max: f64,
    rng: &mut ChaCha8Rng,
) -> Twist {
    if rng.random::<f64>() < cfg.random_prob {
        return Twist {
            v: rng.random_range(0.0..=v_max),
            omega: rng.random_range(-w_max..=w_max),
            dt: label.dt,
        };
    }
    let noise = Normal::new(0.0, cfg.omega_noise.max(0.0))
        .map(|n| n.sample(rng))
        .unwrap_or(0.0);
    Twist {
        omega: (label.omega + noise).clamp(-w_max, w_max),
        ..label
    }
}

fn drive(
    scene: &Scene,
    grid: &OccupancyGrid,
    renderer: &Renderer,
    net: &VelocityConfig,
    cfg: &VelocityDataConfig,
    e: usize,
) -> Result<VelocityDrive> {
    let mut rng =
        ChaCha8Rng::seed_from_u64(cfg.seed ^ (e as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let task = TaskConfig::ImageGoal {
        range: cfg.range,
        success_distance: cfg.success_distance,
        max_steps: cfg.max_steps,
    };
    let episode = sample_episode(scene, grid, cfg.robot.radius, &task, &mut rng)?;
    let goal = episode.goal.expect("point-goal episodes have goals");
    let field = GeodesicField::new(grid, goal.position(), FmmOrder::Second)?;
    let expert = ShortestPathExpert::new(scene, field, cfg.robot, cfg.success_distance / 2.0);
    let (v_max, w_max) = (expert.v_max, expert.omega_max);
    let mut pose = episode.start;
    let mut out = VelocityDrive {
        samples: Vec::new(),
        reached: false,
    };
    for _ in 0..cfg.max_steps {
        let Some(label) = expert.twist(&pose, cfg.dt) else {
            out.reached = expert
                .distance(&pose)
                .is_some_and(|d| d < cfg.success_distance / 2.0);
            break;
        };
        out.samples.push(VelocitySample {
            view: velocity_view(&renderer.render(&pose), net)?,
            goal: goal_in_body(&pose, [goal.x, goal.y]),
            twist: [label.v, label.omega],
        });
        let executed = perturbed(label, cfg, v_max, w_max, &mut rng);
        pose = apply(
            scene,
            &cfg.robot,
            &pose,
            &Command::Twist(executed),
            &mut rng,
        )
        .pose;
    }
    Ok(out)
}

/// `cfg.episodes` expert drives in `scene`, in parallel and deterministic (episode `e`
/// depends only on `(cfg.seed, e)`).
///
/// # Errors
/// A scene without point-goal episodes in `cfg.range`, an invalid camera, or rendering
/// errors.
pub fn velocity_drives(
    scene: &Scene,
    net: &VelocityConfig,
    cfg: &VelocityDataConfig,
) -> Result<Vec<VelocityDrive>> {
    net.check()?;
    let renderer = Renderer::new(scene, cfg.camera)?;
    let grid = OccupancyGrid::from_scene(scene, 0.05, cfg.robot.radius)?;
    (0..cfg.episodes)
        .into_par_iter()
        .map(|e| drive(scene, &grid, &renderer, net, cfg, e))
        .collect()
}

/// Turn-rate errors on two kinds of frames: where the expert turns as the blind goal-bearing
/// law would (`|ω_expert − clamp(2ψ, ±1)| ≤ 0.3` rad/s, ψ the goal's bearing) and where it
/// does not — the frames on which only the image can tell the network that an obstacle is in
/// the way.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AvoidanceErrors {
    /// Frames where the expert departs from the blind law.
    pub avoidance_frames: usize,
    /// Mean |ω| error of the network on those frames (rad/s).
    pub avoidance_net: f64,
    /// Mean |ω| error of the blind law on those frames (rad/s).
    pub avoidance_blind: f64,
    /// The other frames.
    pub direct_frames: usize,
    /// Mean |ω| error of the network on them (rad/s).
    pub direct_net: f64,
    /// Mean |ω| error of the blind law on them (rad/s).
    pub direct_blind: f64,
}

/// [`AvoidanceErrors`] of `net` on `samples` (the blind law with the expert's gains:
/// `ω = clamp(2ψ, ±1 rad/s)`).
///
/// # Errors
/// As [`VelocityRegressor::predict`](crate::generative::neural::velocity::VelocityRegressor::predict).
pub fn avoidance_errors(
    net: &crate::generative::neural::velocity::VelocityRegressor,
    samples: &[VelocitySample],
) -> Result<AvoidanceErrors> {
    let views: Vec<SsmImage> = samples.iter().map(|s| s.view.clone()).collect();
    let goals: Vec<[f64; 2]> = samples.iter().map(|s| s.goal).collect();
    let pred = net.predict(&views, &goals)?;
    let mut acc = [[0.0f64; 3]; 2];
    for (s, p) in samples.iter().zip(&pred) {
        let blind = (2.0 * s.goal[1].atan2(s.goal[0])).clamp(-1.0, 1.0);
        let k = usize::from((s.twist[1] - blind).abs() > 0.3);
        acc[k][0] += 1.0;
        acc[k][1] += (p[1] - s.twist[1]).abs();
        acc[k][2] += (blind - s.twist[1]).abs();
    }
    let mean = |a: [f64; 3], i: usize| if a[0] > 0.0 { a[i] / a[0] } else { f64::NAN };
    Ok(AvoidanceErrors {
        avoidance_frames: acc[1][0] as usize,
        avoidance_net: mean(acc[1], 1),
        avoidance_blind: mean(acc[1], 2),
        direct_frames: acc[0][0] as usize,
        direct_net: mean(acc[0], 1),
        direct_blind: mean(acc[0], 2),
    })
}
