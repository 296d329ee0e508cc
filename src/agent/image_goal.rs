//! The image-goal benchmark protocol of paper 000 (§IV): unseen apartments, an RGB-D camera
//! with 90° HFOV, Habitat's actions (forward 0.25 m, turns of 30°), actuation and odometry
//! noise, no STOP action — an episode succeeds as soon as the agent is within the success
//! distance (1 m, geodesic) of the goal and fails after the step limit (300). Episodes are
//! drawn per difficulty (Easy 1.5–3 m, Medium 3–5 m, Hard 5–10 m geodesic) and scene, from a
//! seed. Metrics: SR, SPL (eq. 13), the paper's DTS (eq. 14: the *closest* Euclidean
//! distance during the episode minus the success distance) and Habitat's DTS (final geodesic
//! distance minus the success distance).

use crate::geometry::Vec2;
use crate::world::camera::{CameraConfig, Frame};
use crate::world::episode::{Difficulty, Episode, TaskConfig, sample_episode};
use crate::world::robot::{Command, DiscreteAction, NoiseConfig};
use crate::world::scenes::{Split, apartment};
use crate::world::{Environment, NavConfig, NavEnv, NavObservation, ShortestPathExpert};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The three difficulties in table order.
pub const DIFFICULTIES: [Difficulty; 3] = [Difficulty::Easy, Difficulty::Medium, Difficulty::Hard];

/// Which episodes and under what conditions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageGoalSuite {
    /// Apartment split (the test split for evaluation).
    pub split: Split,
    /// Apartment indices; episode `k` of a difficulty is in `scenes[k % len]`.
    pub scenes: Vec<usize>,
    /// Episodes per difficulty (paper: 210).
    pub episodes_per_difficulty: usize,
    /// Step limit `N_m` (paper: 300).
    pub max_steps: usize,
    /// Success distance (m, geodesic; paper: 1).
    pub success_distance: f64,
    /// Actuation and odometry noise.
    pub noise: NoiseConfig,
    /// The camera.
    pub camera: CameraConfig,
    /// Seed of the episodes and of the noise.
    pub seed: u64,
}

impl ImageGoalSuite {
    /// The paper's protocol on test apartments `0..scenes`: 210 episodes per difficulty,
    /// 300 steps, 1 m, moderate noise, the worlds' default 64×80 camera.
    pub fn paper(scenes: usize, seed: u64) -> Self {
        Self {
            split: Split::Test,
            scenes: (0..scenes).collect(),
            episodes_per_difficulty: 210,
            max_steps: 300,
            success_distance: 1.0,
            noise: NoiseConfig::moderate(),
            camera: CameraConfig::default(),
            seed,
        }
    }

    /// The task of one difficulty; its step budget is `max_steps` moves plus the closing
    /// STOP of a success.
    pub fn task(&self, d: Difficulty) -> TaskConfig {
        TaskConfig::ImageGoal {
            range: d.range(),
            success_distance: self.success_distance,
            // the closing STOP that ends a successful episode is bookkeeping, not a move: it
            // fits after the last of `max_steps` moves
            max_steps: self.max_steps + 1,
        }
    }

    fn nav_config(&self, d: Difficulty) -> NavConfig {
        let mut c = NavConfig::new(self.task(d));
        c.camera = self.camera;
        c.robot.noise = self.noise;
        c
    }

    /// Every episode, difficulty by difficulty, deterministic for the seed.
    ///
    /// # Errors
    /// No scenes, an apartment index outside the split, or a scene without an episode of
    /// some difficulty.
    pub fn episodes(&self) -> Result<Vec<SuiteEpisode>> {
        if self.scenes.is_empty() {
            return Err(Error::Config("image-goal suite without scenes".into()));
        }
        // one scene and grid per apartment (the grid is the same for every difficulty)
        let cfg0 = self.nav_config(DIFFICULTIES[0]);
        let worlds = self
            .scenes
            .iter()
            .map(|&i| {
                let scene = apartment(self.split, i)?;
                let grid = crate::world::OccupancyGrid::from_scene(
                    &scene,
                    cfg0.grid_resolution,
                    cfg0.robot.radius,
                )?;
                Ok((scene, grid))
            })
            .collect::<Result<Vec<_>>>()?;
        let mut out = Vec::new();
        for (di, &d) in DIFFICULTIES.iter().enumerate() {
            let cfg = self.nav_config(d);
            for k in 0..self.episodes_per_difficulty {
                let (scene, grid) = &worlds[k % worlds.len()];
                let s = self.seed ^ ((di as u64) << 40) ^ (k as u64).wrapping_mul(0x9e37_79b9);
                let mut rng = ChaCha8Rng::seed_from_u64(s);
                let episode = sample_episode(scene, grid, cfg.robot.radius, &cfg.task, &mut rng)?;
                out.push(SuiteEpisode {
                    scene: self.scenes[k % self.scenes.len()],
                    difficulty: d,
                    episode,
                    seed: s,
                });
            }
        }
        Ok(out)
    }
}

/// One episode of the suite.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteEpisode {
    /// Apartment index.
    pub scene: usize,
    /// Difficulty.
    pub difficulty: Difficulty,
    /// Start, goal, geodesic distance.
    pub episode: Episode,
    /// Seed of the episode's noise.
    pub seed: u64,
}

/// An agent for image-goal episodes: it sees only observations (frame, odometry, bump,
/// goal image), never the true pose.
pub trait GoalPolicy {
    /// A new episode towards the goal image `goal`.
    ///
    /// # Errors
    /// The policy's own (e.g. a goal image of the wrong size).
    fn begin(&mut self, goal: &Frame) -> Result<()>;

    /// The next action (STOP is never needed: the protocol stops at success).
    ///
    /// # Errors
    /// The policy's own.
    fn act(&mut self, obs: &NavObservation) -> Result<DiscreteAction>;
}

/// A learner shown the expert's action at every step (behaviour cloning, DART-style
/// perturbation): it sees the observation, the expert's action and the true geodesic
/// distance to the goal, and says which action is executed.
pub trait Pupil {
    /// A new episode towards the goal image `goal`.
    ///
    /// # Errors
    /// The pupil's own.
    fn begin(&mut self, goal: &Frame) -> Result<()>;

    /// Records the step and returns the action to execute.
    ///
    /// # Errors
    /// The pupil's own.
    fn teach(
        &mut self,
        obs: &NavObservation,
        expert: DiscreteAction,
        geodesic_to_goal: Option<f64>,
    ) -> Result<DiscreteAction>;
}

/// Who drives an episode.
pub enum Driver<'a> {
    /// A policy that sees observations only.
    Policy(&'a mut dyn GoalPolicy),
    /// The shortest-path expert with the true pose (the upper bound of the table).
    Expert,
    /// The expert teaching a pupil, which chooses the executed action.
    Teach(&'a mut dyn Pupil),
}

fn no_stop(a: DiscreteAction) -> DiscreteAction {
    match a {
        DiscreteAction::Stop => DiscreteAction::TurnLeft,
        a => a,
    }
}

/// The outcome of one episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeOutcome {
    /// The episode.
    pub episode: SuiteEpisode,
    /// Reached the success distance.
    pub success: bool,
    /// SPL (eq. 13).
    pub spl: f64,
    /// Paper 000's DTS (eq. 14): closest Euclidean distance minus the success distance, ≥ 0.
    pub dts: f64,
    /// Habitat's DTS: final geodesic distance minus the success distance, ≥ 0.
    pub dts_habitat: f64,
    /// Steps taken.
    pub steps: usize,
}

/// Runs one episode in `env` (built for its scene and difficulty).
///
/// # Errors
/// Environment or policy errors.
pub fn run_goal_episode(
    env: &mut NavEnv,
    ep: &SuiteEpisode,
    driver: &mut Driver<'_>,
) -> Result<EpisodeOutcome> {
    let goal = ep
        .episode
        .goal
        .ok_or_else(|| Error::Config("image-goal episode without a goal".into()))?;
    env.set_episode(ep.episode.start, Some(goal))?;
    let mut obs = env.reset(ep.seed)?;
    let r = match env.config().task {
        TaskConfig::ImageGoal {
            success_distance, ..
        } => success_distance,
        TaskConfig::Exploration { .. } => {
            return Err(Error::Config(
                "an image-goal episode needs an image-goal task".into(),
            ));
        }
    };
    let goal_image = obs
        .goal_image
        .clone()
        .ok_or_else(|| Error::Config("image-goal observation without a goal image".into()))?;
    let expert = match &mut *driver {
        Driver::Policy(p) => {
            p.begin(&goal_image)?;
            None
        }
        Driver::Expert | Driver::Teach(_) => {
            if let Driver::Teach(p) = &mut *driver {
                p.begin(&goal_image)?;
            }
            let field = env.goal_field().expect("image-goal episode").clone();
            Some(ShortestPathExpert::new(
                env.scene(),
                field,
                env.config().robot,
                0.0,
            ))
        }
    };
    let mut success = false;
    loop {
        let info = env.current_info();
        if info.geodesic_to_goal.is_some_and(|d| d < r) {
            env.step(&Command::Discrete(DiscreteAction::Stop))?;
            success = true;
            break;
        }
        // every step but the closing STOP is a move
        if info.step + 1 >= env.config().task.max_steps() {
            break;
        }
        let action = match (&mut *driver, &expert) {
            (Driver::Expert, Some(x)) => no_stop(x.action(&info.pose)),
            (Driver::Teach(p), Some(x)) => {
                let a = no_stop(x.action_anywhere(&info.pose));
                no_stop(p.teach(&obs, a, info.geodesic_to_goal)?)
            }
            (Driver::Policy(p), _) => no_stop(p.act(&obs)?),
            (_, None) => unreachable!("the expert is built above"),
        };
        obs = env.step(&Command::Discrete(action))?.observation;
    }
    let m = env
        .nav_metrics()
        .ok_or_else(|| Error::Config("no metrics for an image-goal episode".into()))??;
    let closest = env
        .trajectory()
        .iter()
        .map(|p: &Vec2| p.dist(goal.position()))
        .fold(f64::INFINITY, f64::min);
    Ok(EpisodeOutcome {
        episode: *ep,
        success,
        spl: if success { m.spl } else { 0.0 },
        dts: (closest - r).max(0.0),
        dts_habitat: m.dts,
        steps: env.current_info().step,
    })
}

/// Runs every episode of `suite` with policies from `make` (one per worker; `None` runs the
/// expert), scenes in parallel, results in episode order.
///
/// # Errors
/// The first episode's error.
pub fn run_suite<F>(suite: &ImageGoalSuite, make: F) -> Result<Vec<EpisodeOutcome>>
where
    F: Fn() -> Result<Option<Box<dyn GoalPolicy>>> + Sync,
{
    let (outcomes, _) = run_suite_with(
        suite,
        make,
        |policy, env, e| {
            let mut driver = match policy.as_deref_mut() {
                Some(p) => Driver::Policy(p),
                None => Driver::Expert,
            };
            run_goal_episode(env, e, &mut driver)
        },
        |_| (),
    )?;
    Ok(outcomes)
}

/// Runs every episode of `suite` with one worker per scene from `make`, scene by scene in
/// parallel, episode by episode with `run`; returns the outcomes in episode order and what
/// `finish` makes of each scene's worker, in scene order (e.g. what it recorded).
///
/// # Errors
/// The first episode's error.
pub fn run_suite_with<W, T, M, R, F>(
    suite: &ImageGoalSuite,
    make: M,
    run: R,
    finish: F,
) -> Result<(Vec<EpisodeOutcome>, Vec<T>)>
where
    T: Send,
    M: Fn() -> Result<W> + Sync,
    R: Fn(&mut W, &mut NavEnv, &SuiteEpisode) -> Result<EpisodeOutcome> + Sync,
    F: Fn(W) -> T + Sync,
{
    let episodes = suite.episodes()?;
    type SceneResult<T> = Result<(Vec<(usize, EpisodeOutcome)>, T)>;
    let per: Vec<SceneResult<T>> = suite
        .scenes
        .par_iter()
        .map(|&scene_index| {
            let scene = apartment(suite.split, scene_index)?;
            let mut out = Vec::new();
            let mut worker = make()?;
            for &d in &DIFFICULTIES {
                let mine: Vec<(usize, &SuiteEpisode)> = episodes
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| e.scene == scene_index && e.difficulty == d)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                let mut env = NavEnv::new(scene.clone(), suite.nav_config(d))?;
                for (i, e) in mine {
                    out.push((i, run(&mut worker, &mut env, e)?));
                }
            }
            Ok((out, finish(worker)))
        })
        .collect();
    let mut all = Vec::with_capacity(episodes.len());
    let mut workers = Vec::with_capacity(per.len());
    for r in per {
        let (o, w) = r?;
        all.extend(o);
        workers.push(w);
    }
    all.sort_by_key(|(i, _)| *i);
    Ok((all.into_iter().map(|(_, o)| o).collect(), workers))
}
