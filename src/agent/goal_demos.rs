//! Demonstrations for behaviour cloning (paper 000 §III-D): the shortest-path expert drives
//! image-goal episodes in training apartments while a [`DemoRecorder`] builds the policy's
//! inputs from observations alone ([`GoalInput`], the map built online along the episode as
//! at test time) and labels each step with the expert's action and the distance score
//! `s* = max(1 − dis/d_max, 0)`, `d_max = 3 m` (eq. 11, geodesic `dis`).
//!
//! With probability `perturb` the executed action is a random movement instead of the
//! expert's (the label stays the expert's), so the demonstrations also show how to recover
//! from states the expert alone never visits (DART, Laskey et al. 2017).

use super::goal_input::{GoalInput, action_index, action_of_index};
use super::image_goal::{Driver, ImageGoalSuite, Pupil, run_goal_episode, run_suite_with};
use crate::generative::location::TopologicalConfig;
use crate::generative::neural::goal_net::{GoalDemo, GoalNetConfig};
use crate::generative::neural::place::PlaceEncoder;
use crate::world::NavObservation;
use crate::world::camera::Frame;
use crate::world::robot::DiscreteAction;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// `d_max` of the distance score (m).
pub const SCORE_RANGE: f64 = 3.0;

/// Records demonstrations episode by episode (module docs).
#[derive(Debug)]
pub struct DemoRecorder {
    input: GoalInput,
    perturb: f64,
    rng: ChaCha8Rng,
    current: Option<GoalDemo>,
    done: Vec<GoalDemo>,
}

impl DemoRecorder {
    /// A recorder building inputs with `input`, executing a random movement with
    /// probability `perturb`, drawn from `seed`.
    ///
    /// # Errors
    /// `perturb` outside `[0, 1]`.
    pub fn new(input: GoalInput, perturb: f64, seed: u64) -> Result<Self> {
        if !(0.0..=1.0).contains(&perturb) {
            return Err(Error::Config(format!(
                "perturbation probability {perturb} outside [0, 1]"
            )));
        }
        Ok(Self {
            input,
            perturb,
            rng: ChaCha8Rng::seed_from_u64(seed),
            current: None,
            done: Vec::new(),
        })
    }

    /// Every finished demonstration (the current episode included).
    pub fn into_demos(mut self) -> Vec<GoalDemo> {
        self.done
            .extend(self.current.take().filter(|d| !d.steps.is_empty()));
        self.done
    }
}

impl Pupil for DemoRecorder {
    fn begin(&mut self, goal: &Frame) -> Result<()> {
        self.done
            .extend(self.current.take().filter(|d| !d.steps.is_empty()));
        self.current = Some(GoalDemo {
            goal: self.input.begin(goal)?,
            steps: Vec::new(),
            actions: Vec::new(),
            scores: Vec::new(),
        });
        Ok(())
    }

    fn teach(
        &mut self,
        obs: &NavObservation,
        expert: DiscreteAction,
        geodesic_to_goal: Option<f64>,
    ) -> Result<DiscreteAction> {
        let step = self.input.step(obs)?;
        let demo = self
            .current
            .as_mut()
            .ok_or_else(|| Error::Config("a demonstration step before begin".into()))?;
        let label = action_index(expert).unwrap_or(1);
        let dis = geodesic_to_goal.unwrap_or(f64::INFINITY);
        demo.steps.push(step);
        demo.actions.push(label);
        demo.scores.push((1.0 - dis / SCORE_RANGE).max(0.0) as f32);
        let executed = if self.rng.random_bool(self.perturb) {
            action_of_index(self.rng.random_range(0..3))
        } else {
            expert
        };
        self.input.acted(executed);
        Ok(executed)
    }
}

/// Drives every episode of `suite` with the expert and records demonstrations for a policy
/// of configuration `net` (scenes in parallel, demos scene by scene, each scene's difficulty by difficulty; deterministic for the
/// suite's seed).
///
/// # Errors
/// As [`GoalInput::new`], [`DemoRecorder::new`] and the episodes' errors.
pub fn record_demos(
    suite: &ImageGoalSuite,
    encoder: &Arc<PlaceEncoder>,
    net: &GoalNetConfig,
    map: TopologicalConfig,
    perturb: f64,
) -> Result<Vec<GoalDemo>> {
    let (_, recorders) = run_suite_with(
        suite,
        || {
            let input = GoalInput::new(net.clone(), encoder.clone(), suite.camera, map)?;
            DemoRecorder::new(input, perturb, suite.seed ^ 0xde30)
        },
        |rec, env, ep| run_goal_episode(env, ep, &mut Driver::Teach(rec)),
        DemoRecorder::into_demos,
    )?;
    Ok(recorders.into_iter().flatten().collect())
}
