//! The `Environment` trait: the only door between an agent and a world.

use crate::Result;

/// What a world returns after one action.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult<O, I> {
    /// What the agent perceives.
    pub observation: O,
    /// True when the episode is over (STOP called, step limit reached).
    pub done: bool,
    /// Ground truth for logging and metrics only (true pose, geodesic distance, …);
    /// an agent must never read it.
    pub info: I,
}

/// A simulated world an agent interacts with.
///
/// The agent sees only `Observation`s; ground truth travels in `Info`, which is meant
/// for observers and metrics.
pub trait Environment {
    /// What the agent perceives.
    type Observation;
    /// What the agent can do.
    type Action;
    /// Ground truth attached to each step.
    type Info;

    /// Starts a new episode; the same seed gives the same episode.
    fn reset(&mut self, seed: u64) -> Result<Self::Observation>;

    /// Applies one action.
    fn step(&mut self, action: &Self::Action) -> Result<StepResult<Self::Observation, Self::Info>>;
}
