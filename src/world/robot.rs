//! The robot: unicycle kinematics driven by twists or by Habitat's discrete actions,
//! with collision handling against the scene and seeded actuation and odometry noise.
//!
//! # Kinematics
//!
//! A twist `(v, ω, Δt)` is integrated exactly along the unicycle arc:
//! `x' = x + v/ω (sin(θ+ωΔt) − sin θ)`, `y' = y − v/ω (cos(θ+ωΔt) − cos θ)`,
//! `θ' = θ + ωΔt` (straight line when `ω = 0`), in sub-steps of at most
//! `collision_step` metres. A sub-step that would bring the body (a disc of `radius`)
//! into contact with a blocking object is refused: translation stops there, rotation
//! continues (the robot can always turn in place), and the step reports `collided`.
//!
//! Habitat's discrete actions are `MoveForward` (0.25 m), `TurnLeft`/`TurnRight`
//! (10° or 30°) and `Stop`.
//!
//! # Noise
//!
//! Actuation: the executed motion is the command perturbed by zero-mean Gaussians
//! (forward `σ_f`, lateral `σ_l`, heading `σ_θ`; for twists relative noise on `v` and
//! absolute noise on `ω`). Odometry: the reported body-frame increment is the true one
//! plus Gaussians whose deviations grow with the motion (the α₁…α₄ model of
//! Thrun et al., *Probabilistic Robotics* §5.4): `σ_rot = α₁|Δθ| + α₂|Δs|`,
//! `σ_trans = α₃|Δs| + α₄|Δθ|`.

use super::scene::Scene;
use crate::geometry::{Pose2, wrap_angle};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Habitat's discrete action set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiscreteAction {
    /// End the episode (navigation tasks).
    Stop,
    /// Move forward by the configured step.
    MoveForward,
    /// Turn counter-clockwise by the configured angle.
    TurnLeft,
    /// Turn clockwise by the configured angle.
    TurnRight,
}

impl DiscreteAction {
    /// Habitat's integer code (0 STOP, 1 FORWARD, 2 LEFT, 3 RIGHT).
    pub fn code(self) -> u8 {
        match self {
            DiscreteAction::Stop => 0,
            DiscreteAction::MoveForward => 1,
            DiscreteAction::TurnLeft => 2,
            DiscreteAction::TurnRight => 3,
        }
    }
    /// Inverse of [`code`](Self::code).
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0 => DiscreteAction::Stop,
            1 => DiscreteAction::MoveForward,
            2 => DiscreteAction::TurnLeft,
            3 => DiscreteAction::TurnRight,
            _ => return None,
        })
    }
}

/// A velocity command held for `dt` seconds.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub v: f64,
    /// Angular velocity (rad/s).
    pub omega: f64,
    /// Duration (s).
    pub dt: f64,
}

/// A robot command: a discrete Habitat action or a twist.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Command {
    /// A discrete action.
    Discrete(DiscreteAction),
    /// A twist.
    Twist(Twist),
}

/// Actuation and odometry noise parameters (all 0 = noiseless).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct NoiseConfig {
    /// Forward actuation noise σ (m) per discrete forward step.
    pub forward_sigma: f64,
    /// Lateral actuation noise σ (m) per discrete forward step.
    pub lateral_sigma: f64,
    /// Heading actuation noise σ (rad) per discrete step.
    pub heading_sigma: f64,
    /// Relative σ on a twist's linear velocity.
    pub twist_v_rel_sigma: f64,
    /// Absolute σ on a twist's angular velocity (rad/s).
    pub twist_omega_sigma: f64,
    /// Odometry α₁…α₄ (see module docs).
    pub odom_alpha: [f64; 4],
}

impl NoiseConfig {
    /// A moderate default: 2.5 cm / 1.5 cm / 1.5° actuation, α = (0.05, 0.02, 0.05, 0.01).
    pub fn moderate() -> Self {
        Self {
            forward_sigma: 0.025,
            lateral_sigma: 0.015,
            heading_sigma: 1.5f64.to_radians(),
            twist_v_rel_sigma: 0.05,
            twist_omega_sigma: 0.02,
            odom_alpha: [0.05, 0.02, 0.05, 0.01],
        }
    }
}

/// Robot parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotConfig {
    /// Body radius (m).
    pub radius: f64,
    /// Discrete forward step (m).
    pub forward_step: f64,
    /// Discrete turn angle (degrees), 10 or 30 in Habitat.
    pub turn_deg: f64,
    /// Maximum sub-step length for collision checks (m).
    pub collision_step: f64,
    /// Noise.
    pub noise: NoiseConfig,
}

impl Default for RobotConfig {
    /// Radius 0.18 m, 0.25 m forward, 30° turns, 2 cm collision sub-steps, no noise.
    fn default() -> Self {
        Self {
            radius: 0.18,
            forward_step: 0.25,
            turn_deg: 30.0,
            collision_step: 0.02,
            noise: NoiseConfig::default(),
        }
    }
}

/// What one command did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Motion {
    /// True pose after the command.
    pub pose: Pose2,
    /// Noisy odometry: the body-frame increment as the wheel encoders report it.
    pub odometry: Pose2,
    /// True if a collision stopped the translation.
    pub collided: bool,
}

fn normal(sigma: f64) -> Normal<f64> {
    Normal::new(0.0, sigma.max(0.0)).expect("sigma is finite and >= 0")
}

/// Applies `cmd` from `pose` in `scene`, returning the motion. Stochastic only through `rng`.
pub fn apply<R: Rng + ?Sized>(
    scene: &Scene,
    cfg: &RobotConfig,
    pose: &Pose2,
    cmd: &Command,
    rng: &mut R,
) -> Motion {
    let nz = &cfg.noise;
    // Executed motion: (forward, lateral, dtheta) for discrete, twist for continuous.
    let end = match *cmd {
        Command::Discrete(a) => {
            let turn = cfg.turn_deg.to_radians();
            let (f, l, dth) = match a {
                DiscreteAction::Stop => (0.0, 0.0, 0.0),
                DiscreteAction::MoveForward => (
                    cfg.forward_step + normal(nz.forward_sigma).sample(rng),
                    normal(nz.lateral_sigma).sample(rng),
                    normal(nz.heading_sigma).sample(rng),
                ),
                DiscreteAction::TurnLeft => (0.0, 0.0, turn + normal(nz.heading_sigma).sample(rng)),
                DiscreteAction::TurnRight => {
                    (0.0, 0.0, -turn + normal(nz.heading_sigma).sample(rng))
                }
            };
            move_straight(scene, cfg, pose, f, l, dth)
        }
        Command::Twist(t) => {
            let v = t.v * (1.0 + normal(nz.twist_v_rel_sigma).sample(rng));
            let w = t.omega + normal(nz.twist_omega_sigma).sample(rng);
            move_arc(scene, cfg, pose, v, w, t.dt)
        }
    };
    let (new_pose, collided) = end;
    let truth = new_pose.relative_to(pose);
    let ds = truth.x.hypot(truth.y);
    let dr = truth.theta.abs();
    let a = nz.odom_alpha;
    let s_rot = a[0] * dr + a[1] * ds;
    let s_tr = a[2] * ds + a[3] * dr;
    let odometry = Pose2::unwrapped(
        truth.x + normal(s_tr).sample(rng),
        truth.y + normal(s_tr).sample(rng),
        wrap_angle(truth.theta + normal(s_rot).sample(rng)),
    );
    Motion {
        pose: new_pose,
        odometry,
        collided,
    }
}

fn free(scene: &Scene, cfg: &RobotConfig, p: &Pose2) -> bool {
    let [x0, y0, x1, y1] = scene.bounds;
    p.x - cfg.radius >= x0
        && p.x + cfg.radius <= x1
        && p.y - cfg.radius >= y0
        && p.y + cfg.radius <= y1
        && scene.clearance(p.position()).0 >= cfg.radius
}

/// Straight translation by `(f, l)` in the body frame, then rotation by `dth`.
fn move_straight(
    scene: &Scene,
    cfg: &RobotConfig,
    pose: &Pose2,
    f: f64,
    l: f64,
    dth: f64,
) -> (Pose2, bool) {
    let dist = f.hypot(l);
    let n = ((dist / cfg.collision_step).ceil() as usize).max(1);
    let mut cur = *pose;
    let mut collided = false;
    for k in 1..=n {
        let s = k as f64 / n as f64;
        let cand = pose.compose(&Pose2::unwrapped(f * s, l * s, 0.0));
        if dist > 0.0 && !free(scene, cfg, &cand) {
            collided = true;
            break;
        }
        cur = cand;
    }
    cur.theta = wrap_angle(cur.theta + dth);
    (cur, collided)
}

/// Unicycle arc with velocity `v`, turn rate `w` for `dt`.
fn move_arc(
    scene: &Scene,
    cfg: &RobotConfig,
    pose: &Pose2,
    v: f64,
    w: f64,
    dt: f64,
) -> (Pose2, bool) {
    let dist = (v * dt).abs();
    let n = ((dist / cfg.collision_step).ceil() as usize).max(1);
    let h = dt / n as f64;
    let mut cur = *pose;
    let mut collided = false;
    for _ in 0..n {
        let th = cur.theta;
        let dth = w * h;
        let (dx, dy) = if w.abs() > 1e-9 {
            (
                v / w * ((th + dth).sin() - th.sin()),
                -v / w * ((th + dth).cos() - th.cos()),
            )
        } else {
            (v * h * th.cos(), v * h * th.sin())
        };
        let cand = Pose2::unwrapped(cur.x + dx, cur.y + dy, wrap_angle(th + dth));
        if !collided && (dist == 0.0 || free(scene, cfg, &cand)) {
            cur = cand;
        } else {
            collided = true;
            cur.theta = wrap_angle(th + dth);
        }
    }
    (cur, collided)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::scenes;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn unicycle_arc_closed_form() {
        let s = scenes::warehouse();
        let cfg = RobotConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        // Quarter circle of radius 1 m: v = 0.5, ω = 0.5, t = π (ωt = π/2).
        let p = Pose2::unwrapped(1.5, 1.5, 0.0);
        let tw = Twist {
            v: 0.5,
            omega: 0.5,
            dt: std::f64::consts::PI,
        };
        let m = apply(&s, &cfg, &p, &Command::Twist(tw), &mut rng);
        assert!(!m.collided);
        assert!(
            (m.pose.x - 2.5).abs() < 1e-9 && (m.pose.y - 2.5).abs() < 1e-9,
            "{:?}",
            m.pose
        );
        assert!((m.pose.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!((m.odometry.x - 1.0).abs() < 1e-9 && (m.odometry.y - 1.0).abs() < 1e-9);
    }

    #[test]
    fn discrete_actions_and_collisions() {
        let s = scenes::room();
        let cfg = RobotConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let p = Pose2::unwrapped(6.0, 3.0, 0.0);
        let m = apply(
            &s,
            &cfg,
            &p,
            &Command::Discrete(DiscreteAction::MoveForward),
            &mut rng,
        );
        assert!((m.pose.x - 6.25).abs() < 1e-12 && !m.collided);
        let m = apply(
            &s,
            &cfg,
            &p,
            &Command::Discrete(DiscreteAction::TurnLeft),
            &mut rng,
        );
        assert!((m.pose.theta - 30f64.to_radians()).abs() < 1e-12);
        // Drive into the east wall (inner face x = 7.1): stops within one sub-step of contact.
        let mut q = p;
        let mut hit = false;
        for _ in 0..10 {
            let m = apply(
                &s,
                &cfg,
                &q,
                &Command::Discrete(DiscreteAction::MoveForward),
                &mut rng,
            );
            hit |= m.collided;
            q = m.pose;
        }
        assert!(hit);
        assert!(q.x <= 7.1 - cfg.radius + 1e-9 && q.x > 7.1 - cfg.radius - cfg.collision_step);
        assert!(s.check_pose(&q, cfg.radius).is_ok());
    }

    #[test]
    fn noise_is_seeded_and_scaled() {
        let s = scenes::warehouse();
        let cfg = RobotConfig {
            noise: NoiseConfig::moderate(),
            ..RobotConfig::default()
        };
        let p = Pose2::unwrapped(1.5, 1.5, 0.0);
        let cmd = Command::Discrete(DiscreteAction::MoveForward);
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..400)
                .map(|_| apply(&s, &cfg, &p, &cmd, &mut rng))
                .collect::<Vec<_>>()
        };
        let a = run(1);
        assert_eq!(a, run(1));
        assert_ne!(a, run(2));
        let n = a.len() as f64;
        let mean = a.iter().map(|m| m.pose.x - p.x).sum::<f64>() / n;
        let sd = (a
            .iter()
            .map(|m| (m.pose.x - p.x - mean).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        assert!((mean - 0.25).abs() < 0.005, "{mean}");
        assert!((sd - 0.025).abs() < 0.005, "{sd}");
        let odo_err = a
            .iter()
            .map(|m| (m.odometry.x - m.pose.relative_to(&p).x).abs())
            .sum::<f64>()
            / n;
        assert!(odo_err > 0.001 && odo_err < 0.05, "{odo_err}");
    }
}
