//! One exploration episode in a world (paper `002`'s task): the agent explores for a fixed
//! number of steps with actuation and odometry noise; the world measures coverage (free area
//! seen within the vision range, [`crate::world::ExploredMap`](crate::world::explored)) and the
//! agent's belief is scored against the reference map built from the same frames at the true
//! poses.

use super::explorer::{Explorer, ExplorerConfig};
use super::mapper::{GeometricMapper, MapIou, map_iou};
use crate::Result;
use crate::planning::exploration::GlobalPolicy;
use crate::world::metrics::Coverage;
use crate::world::{
    Command, Environment, NavConfig, NavEnv, NoiseConfig, RobotConfig, Scene, TaskConfig,
};
use std::time::Instant;

/// Settings of the episode (the world's side).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExploreSettings {
    /// Steps per episode (ANS: 1000).
    pub steps: usize,
    /// The robot: discrete actions, noise.
    pub robot: RobotConfig,
    /// Record the coverage every this many steps.
    pub curve_every: usize,
    /// Build the reference map at the true poses and report map IoU.
    pub reference_map: bool,
}

impl Default for ExploreSettings {
    /// 1000 steps; 0.25 m forward and 10° turns (ANS's action space) with the moderate
    /// actuation and odometry noise; coverage every 10 steps; map IoU on.
    fn default() -> Self {
        Self {
            steps: 1000,
            robot: RobotConfig {
                turn_deg: 10.0,
                noise: NoiseConfig::moderate(),
                ..RobotConfig::default()
            },
            curve_every: 10,
            reference_map: true,
        }
    }
}

/// What one episode did.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExplorationOutcome {
    /// `(step, coverage)` every `curve_every` steps, from step 0 to the last.
    pub curve: Vec<(usize, Coverage)>,
    /// Coverage at the end.
    pub coverage: Coverage,
    /// Explorable area of the episode (m²).
    pub explorable_m2: f64,
    /// The belief against the reference map, when built.
    pub map_iou: Option<MapIou>,
    /// Distance between the dead-reckoned and the true position at the end (m).
    pub pose_error_m: f64,
    /// Steps whose motion a collision stopped.
    pub collisions: usize,
    /// Long-term goals chosen.
    pub goals: usize,
    /// Seconds the agent spent deciding (mapping, planning, acting), summed.
    pub agent_seconds: f64,
    /// Steps taken.
    pub steps: usize,
    /// The true positions, one per step from the start.
    pub trajectory: Vec<[f64; 2]>,
}

impl ExplorationOutcome {
    /// Agent decisions per second.
    pub fn steps_per_second(&self) -> f64 {
        self.steps as f64 / self.agent_seconds.max(1e-12)
    }
}

/// Runs one episode of `policy` in `scene` from the start that `seed` draws (the same seed
/// gives every method the same start and noise stream); returns the outcome and the agent.
///
/// # Errors
/// A scene without free space, an invalid configuration.
pub fn explore_episode<P: GlobalPolicy>(
    scene: &Scene,
    policy: P,
    settings: &ExploreSettings,
    cfg: ExplorerConfig,
    seed: u64,
) -> Result<(ExplorationOutcome, Explorer<P>)> {
    let nav = NavConfig {
        robot: settings.robot,
        ..NavConfig::new(TaskConfig::Exploration {
            max_steps: settings.steps,
        })
    };
    let camera = nav.camera;
    let mut env = NavEnv::new(scene.clone(), nav)?;
    let mut obs = env.reset(seed)?;
    let start = env.current_info().pose;
    let mut agent = Explorer::new(policy, camera, cfg, start)?;
    let mut reference = if settings.reference_map {
        let mut m = GeometricMapper::new(camera, cfg.mapper)?;
        m.insert(&obs.frame, &start)?;
        Some(m)
    } else {
        None
    };
    let every = settings.curve_every.max(1);
    let mut curve = vec![(0, env.coverage())];
    let (mut collisions, mut seconds) = (0, 0.0);
    let mut trajectory = vec![[start.x, start.y]];
    for step in 1..=settings.steps {
        let t0 = Instant::now();
        let action = agent.step(&obs)?;
        seconds += t0.elapsed().as_secs_f64();
        let r = env.step(&Command::Discrete(action))?;
        obs = r.observation;
        collisions += usize::from(obs.collided);
        trajectory.push([r.info.pose.x, r.info.pose.y]);
        if let Some(m) = reference.as_mut() {
            m.insert(&obs.frame, &r.info.pose)?;
        }
        if step % every == 0 || step == settings.steps {
            curve.push((step, r.info.coverage));
        }
        if r.done {
            break;
        }
    }
    let truth = env.current_info().pose;
    let map_iou = match (&reference, agent.belief()?) {
        (Some(m), Some(belief)) => m.belief(0.0)?.map(|r| map_iou(&belief, &r)),
        _ => None,
    };
    let outcome = ExplorationOutcome {
        coverage: env.coverage(),
        explorable_m2: env.explorable_area_m2(),
        map_iou,
        pose_error_m: (truth.x - agent.pose().x).hypot(truth.y - agent.pose().y),
        collisions,
        goals: agent.goals.len(),
        agent_seconds: seconds,
        steps: trajectory.len() - 1,
        curve,
        trajectory,
    };
    Ok((outcome, agent))
}
