//! A learned image-goal policy as a [`GoalPolicy`]: the [`GoalNet`] (TMFT, LSTM or
//! reactive) on inputs built from observations ([`GoalInput`], the map online for TMFT),
//! the recurrent state carried across steps, the most likely action taken.

use super::goal_input::{GoalInput, action_of_index};
use super::image_goal::GoalPolicy;
use crate::generative::location::TopologicalConfig;
use crate::generative::neural::goal_net::{GoalBatch, GoalNet};
use crate::generative::neural::layers::LstmState;
use crate::generative::neural::place::PlaceEncoder;
use crate::world::NavObservation;
use crate::world::camera::{CameraConfig, Frame};
use crate::world::robot::DiscreteAction;
use crate::{Error, Result};
use std::sync::Arc;

/// The policy (module docs).
#[derive(Debug)]
pub struct NetNavigator {
    net: Arc<GoalNet>,
    input: GoalInput,
    goal: Vec<f32>,
    state: Option<LstmState>,
    last_logits: Vec<f32>,
}

impl NetNavigator {
    /// A navigator running `net` on frames of `camera` embedded by `encoder`, maps built with
    /// `map` (TMFT).
    ///
    /// # Errors
    /// As [`GoalInput::new`].
    pub fn new(
        net: Arc<GoalNet>,
        encoder: Arc<PlaceEncoder>,
        camera: CameraConfig,
        map: TopologicalConfig,
    ) -> Result<Self> {
        Ok(Self {
            input: GoalInput::new(net.config().clone(), encoder, camera, map)?,
            net,
            goal: Vec::new(),
            state: None,
            last_logits: Vec::new(),
        })
    }

    /// The action logits of the last step (the policy prior `ln E` up to a constant).
    pub fn last_logits(&self) -> &[f32] {
        &self.last_logits
    }

    /// The inputs builder (its map).
    pub fn input(&self) -> &GoalInput {
        &self.input
    }
}

impl GoalPolicy for NetNavigator {
    fn begin(&mut self, goal: &Frame) -> Result<()> {
        self.goal = self.input.begin(goal)?;
        self.state = None;
        Ok(())
    }

    fn act(&mut self, obs: &NavObservation) -> Result<DiscreteAction> {
        let step = self.input.step(obs)?;
        let a = self.decide(&step)?;
        self.input.acted(a);
        Ok(a)
    }
}

impl NetNavigator {
    /// The policy prior `ln E(a)` (log-softmax of the logits) for this observation, whose
    /// `F_sim` embedding is given; call [`Self::acted`] with the action taken.
    ///
    /// # Errors
    /// As [`GoalInput::step_embedded`] and backend errors.
    pub fn prior(&mut self, obs: &NavObservation, embedding: &[f64]) -> Result<Vec<f64>> {
        let e = embedding.iter().map(|&x| x as f32).collect();
        let step = self.input.step_embedded(obs, e)?;
        self.run_step(&step)?;
        let l: Vec<f64> = self.last_logits.iter().map(|&x| f64::from(x)).collect();
        let m = l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let z = m + l.iter().map(|x| (x - m).exp()).sum::<f64>().ln();
        Ok(l.iter().map(|x| x - z).collect())
    }

    /// Records the action taken (for the next step's input).
    pub fn acted(&mut self, a: DiscreteAction) {
        self.input.acted(a);
    }

    /// Starts an episode towards a goal whose embedding is given, for [`Self::decide`] on
    /// steps built elsewhere (e.g. by a [`DemoRecorder`](super::goal_demos::DemoRecorder)).
    pub fn begin_embedded(&mut self, goal: Vec<f32>) {
        self.goal = goal;
        self.state = None;
    }

    /// The policy's most likely action for a step built elsewhere (the recurrent state
    /// advances).
    ///
    /// # Errors
    /// As [`GoalStep::check`](crate::generative::neural::goal_net::GoalStep::check) and
    /// backend errors.
    pub fn decide(
        &mut self,
        step: &crate::generative::neural::goal_net::GoalStep,
    ) -> Result<DiscreteAction> {
        self.run_step(step)?;
        let best = (0..self.last_logits.len())
            .max_by(|&i, &j| self.last_logits[i].total_cmp(&self.last_logits[j]))
            .unwrap_or(0);
        Ok(action_of_index(best))
    }

    fn run_step(&mut self, step: &crate::generative::neural::goal_net::GoalStep) -> Result<()> {
        step.check(self.net.config())?;
        let terr = |e: candle_core::Error| Error::Numerical(format!("goal policy step: {e}"));
        let _guard = crate::generative::neural::ops::no_grad();
        let batch = GoalBatch::new(
            self.net.config(),
            &[(&self.goal, std::slice::from_ref(step))],
        )?;
        let out = self
            .net
            .forward(&batch, self.state.as_ref())
            .map_err(terr)?;
        self.state = out.state;
        self.last_logits = out
            .logits
            .flatten_all()
            .and_then(|l| l.to_vec1::<f32>())
            .map_err(terr)?;
        Ok(())
    }
}
