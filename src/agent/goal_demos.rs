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
use super::net_nav::NetNavigator;
use crate::generative::location::TopologicalConfig;
use crate::generative::neural::goal_net::GoalNet;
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
    learner: Option<(NetNavigator, f64)>,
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
            learner: None,
            perturb,
            rng: ChaCha8Rng::seed_from_u64(seed),
            current: None,
            done: Vec::new(),
        })
    }

    /// The same recorder executing `learner`'s own action with probability `share` (the
    /// expert's, perturbed, otherwise): DAgger's data, the expert labelling the states the
    /// learner visits (Ross et al. 2011).
    ///
    /// # Errors
    /// `share` outside `[0, 1]`.
    pub fn with_learner(mut self, learner: NetNavigator, share: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&share) {
            return Err(Error::Config(format!(
                "learner share {share} outside [0, 1]"
            )));
        }
        self.learner = Some((learner, share));
        Ok(self)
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
        let g = self.input.begin(goal)?;
        if let Some((l, _)) = &mut self.learner {
            l.begin_embedded(g.clone());
        }
        self.current = Some(GoalDemo {
            goal: g,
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
        let learned = match &mut self.learner {
            Some((l, share)) => {
                let a = l.decide(&step)?;
                self.rng.random_bool(*share).then_some(a)
            }
            None => None,
        };
        demo.steps.push(step);
        demo.actions.push(label);
        demo.scores.push((1.0 - dis / SCORE_RANGE).max(0.0) as f32);
        let executed = match learned {
            Some(a) => a,
            None if self.rng.random_bool(self.perturb) => {
                action_of_index(self.rng.random_range(0..3))
            }
            None => expert,
        };
        self.input.acted(executed);
        Ok(executed)
    }
}

/// Who executes the actions of a recording: the expert (perturbed), or a learner.
#[derive(Clone, Debug)]
pub enum Executor {
    /// The expert, a random movement with this probability (DART).
    Expert {
        /// Probability of a random movement.
        perturb: f64,
    },
    /// The learner's own action with probability `share`, the expert's otherwise (DAgger).
    Learner {
        /// The learner.
        net: Arc<GoalNet>,
        /// Probability of the learner's action.
        share: f64,
    },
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
    executor: &Executor,
) -> Result<Vec<GoalDemo>> {
    let (_, recorders) = run_suite_with(
        suite,
        || {
            let input = GoalInput::new(net.clone(), encoder.clone(), suite.camera, map)?;
            match executor {
                Executor::Expert { perturb } => {
                    DemoRecorder::new(input, *perturb, suite.seed ^ 0xde30)
                }
                Executor::Learner { net, share } => {
                    let l = NetNavigator::new(net.clone(), encoder.clone(), suite.camera, map)?;
                    DemoRecorder::new(input, 0.0, suite.seed ^ 0xda66)?.with_learner(l, *share)
                }
            }
        },
        |rec, env, ep| run_goal_episode(env, ep, &mut Driver::Teach(rec)),
        DemoRecorder::into_demos,
    )?;
    Ok(recorders.into_iter().flatten().collect())
}
