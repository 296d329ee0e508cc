//! An agent acting in a world, as a process of the framework's run loop.

use super::{Agent, StepRecord};
use crate::Result;
use crate::generative::GenerativeModel;
use crate::inference::Inference;
use crate::planning::{Policy, PolicyEvaluator};
use crate::run::Iterate;
use crate::world::Environment;

/// One episode of an [`Agent`] in an [`Environment`]: each step the agent perceives the
/// world's last observation, infers, plans and acts, and the world applies the action.
/// The episode ends when the world says `done` (or the runner's step limit).
///
/// ```
/// # use actinf::agent::{Agent, Episode};
/// # use actinf::run::{Recorder, Runner, ObserverMode};
/// # use actinf::world::{Environment, StepResult};
/// # use actinf::belief::Categorical;
/// # use actinf::generative::GenerativeModel;
/// # use actinf::inference::{FreeEnergy, Inference, Posterior};
/// # use actinf::planning::{Efe, Planner, Policy, PolicyEvaluator};
/// # struct Coin;
/// # impl GenerativeModel for Coin {
/// #     type State = usize; type Observation = usize; type Action = usize;
/// #     type Belief = Categorical; type ObservationBelief = Categorical;
/// #     fn prior(&self) -> Categorical { Categorical::uniform(2).unwrap() }
/// #     fn predict(&self, q: &Categorical, _: &usize) -> actinf::Result<Categorical> { Ok(q.clone()) }
/// #     fn predict_observation(&self, q: &Categorical) -> actinf::Result<Categorical> { Ok(q.clone()) }
/// # }
/// # struct Exact;
/// # impl Inference<Coin> for Exact {
/// #     fn infer(&self, _: &Coin, _: &Categorical, o: &usize) -> actinf::Result<Posterior<Categorical>> {
/// #         Ok(Posterior { belief: Categorical::one_hot(*o, 2)?, free_energy: FreeEnergy::default(), iterations: 1 })
/// #     }
/// # }
/// # #[derive(Clone)] struct Do(usize);
/// # impl Policy for Do { type Action = usize; fn first_action(&self) -> usize { self.0 } fn horizon(&self) -> usize { 1 } }
/// # struct Flat;
/// # impl PolicyEvaluator<Coin> for Flat {
/// #     type Policy = Do;
/// #     fn evaluate(&self, _: &Coin, _: &Categorical, p: &Do, _: u64) -> actinf::Result<Efe> {
/// #         Ok(Efe::from_terms(p.0 as f64, 0.0, 0.0, 0.0))
/// #     }
/// # }
/// /// A world that echoes the action and ends after three steps.
/// struct Echo(usize);
/// impl Environment for Echo {
///     type Observation = usize; type Action = usize; type Info = ();
///     fn reset(&mut self, _: u64) -> actinf::Result<usize> { self.0 = 0; Ok(0) }
///     fn step(&mut self, a: &usize) -> actinf::Result<StepResult<usize, ()>> {
///         self.0 += 1;
///         Ok(StepResult { observation: *a, done: self.0 == 3, info: () })
///     }
/// }
/// let agent = Agent::new(Coin, Exact, Planner::new(Flat), vec![Do(0), Do(1)], 42);
/// let mut seen = Recorder::default();
/// let out = Runner::new(Episode::start(agent, Echo(0), 1)?)
///     .observe(&mut seen, ObserverMode::Always)
///     .run()?;
/// assert_eq!(out.steps, 3);
/// assert!(seen.records.iter().all(|s| s.action == 1));
/// # Ok::<(), actinf::Error>(())
/// ```
pub struct Episode<M: GenerativeModel, I, V: PolicyEvaluator<M>, E> {
    /// The agent.
    pub agent: Agent<M, I, V>,
    /// The world.
    pub world: E,
    observation: M::Observation,
    done: bool,
}

impl<M, I, V, E> Episode<M, I, V, E>
where
    M: GenerativeModel,
    V: PolicyEvaluator<M>,
    E: Environment<Observation = M::Observation, Action = M::Action>,
{
    /// Resets the world with `seed` and takes its first observation.
    ///
    /// # Errors
    /// The world's reset error.
    pub fn start(agent: Agent<M, I, V>, mut world: E, seed: u64) -> Result<Self> {
        let observation = world.reset(seed)?;
        Ok(Self {
            agent,
            world,
            observation,
            done: false,
        })
    }
}

impl<M, I, V, E> Iterate for Episode<M, I, V, E>
where
    M: GenerativeModel + Sync,
    M::Belief: Sync + Clone,
    M::Action: Clone,
    I: Inference<M>,
    V: PolicyEvaluator<M> + Sync,
    V::Policy: Policy<Action = M::Action>,
    E: Environment<Observation = M::Observation, Action = M::Action>,
{
    type Record = StepRecord<M::Belief, M::Action>;

    fn iterate(&mut self, _t: usize) -> Result<Option<Self::Record>> {
        if self.done {
            return Ok(None);
        }
        let record = self.agent.step(&self.observation)?;
        let result = self.world.step(&record.action)?;
        self.observation = result.observation;
        self.done = result.done;
        Ok(Some(record))
    }
}
