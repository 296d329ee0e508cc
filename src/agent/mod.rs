//! The perception–action loop: perceive → infer → plan → act.
//!
//! An [`Agent`] owns a generative model, an inference scheme, a planner, the
//! set of policies it considers, its current predictive prior and a seeded
//! RNG. Each call of [`Agent::step`] takes an observation, updates the belief
//! (variational free energy minimisation), scores policies (expected free
//! energy), selects an action and propagates the belief through the model's
//! dynamics to form the next prior. An [`Episode`] runs the agent against a
//! [`world::Environment`](crate::world::Environment) in the framework's one run loop
//! ([`crate::run::Runner`]), where observers see every step for logging, progress
//! reporting and recording. A [`NavEpisode`] does the same for the two-level
//! [`HierarchicalAgent`](crate::planning::hierarchical::HierarchicalAgent) of paper 003,
//! with a [`NavPerception`] that turns observations into its belief and location evidence.
//!
//! ```
//! use actinf::agent::Agent;
//! # use actinf::belief::Categorical;
//! # use actinf::generative::GenerativeModel;
//! # use actinf::inference::{FreeEnergy, Inference, Posterior};
//! # use actinf::planning::{Efe, Planner, Policy, PolicyEvaluator};
//! # struct Coin;
//! # impl GenerativeModel for Coin {
//! #     type State = usize; type Observation = usize; type Action = usize;
//! #     type Belief = Categorical; type ObservationBelief = Categorical;
//! #     fn prior(&self) -> Categorical { Categorical::uniform(2).unwrap() }
//! #     fn predict(&self, q: &Categorical, _: &usize) -> actinf::Result<Categorical> { Ok(q.clone()) }
//! #     fn predict_observation(&self, q: &Categorical) -> actinf::Result<Categorical> { Ok(q.clone()) }
//! # }
//! # struct Exact;
//! # impl Inference<Coin> for Exact {
//! #     fn infer(&self, _: &Coin, _: &Categorical, o: &usize) -> actinf::Result<Posterior<Categorical>> {
//! #         Ok(Posterior { belief: Categorical::one_hot(*o, 2)?, free_energy: FreeEnergy::default(), iterations: 1 })
//! #     }
//! # }
//! # #[derive(Clone)] struct Do(usize);
//! # impl Policy for Do { type Action = usize; fn first_action(&self) -> usize { self.0 } fn horizon(&self) -> usize { 1 } }
//! # struct Flat;
//! # impl PolicyEvaluator<Coin> for Flat {
//! #     type Policy = Do;
//! #     fn evaluate(&self, _: &Coin, _: &Categorical, p: &Do, _: u64) -> actinf::Result<Efe> {
//! #         Ok(Efe::from_terms(p.0 as f64, 0.0, 0.0, 0.0))
//! #     }
//! # }
//! let mut agent = Agent::new(Coin, Exact, Planner::new(Flat), vec![Do(0), Do(1)], 42);
//! let step = agent.step(&1)?;
//! assert_eq!(step.action, 1); // the policy with the highest utility
//! assert_eq!(agent.time(), 1);
//! # Ok::<(), actinf::Error>(())
//! ```

#[cfg(feature = "neural")]
pub mod ans_data;
mod episode;
pub mod explore;
pub mod free_space;
#[cfg(feature = "neural")]
pub mod goal_demos;
#[cfg(feature = "neural")]
pub mod goal_input;
pub mod image_goal;
pub mod image_goal_table;
pub mod map_audit;
#[cfg(feature = "neural")]
pub mod map_drive;
pub mod metric_map;
mod navigation;
#[cfg(feature = "neural")]
pub mod net_nav;
mod observer;
pub mod odometry_source;
#[cfg(feature = "neural")]
pub mod place_data;
pub mod point_goal;
#[cfg(feature = "neural")]
pub mod segment_data;
#[cfg(feature = "neural")]
pub mod topo_nav;
#[cfg(feature = "neural")]
pub mod velocity_data;
#[cfg(feature = "neural")]
pub mod vo_data;

pub use episode::Episode;
pub use navigation::{NavEpisode, NavPerception};
pub use observer::LogObserver;

use crate::Result;
use crate::generative::GenerativeModel;
use crate::inference::{FreeEnergy, Inference};
use crate::planning::{Planner, Policy, PolicyEvaluator};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What happened in one step of the loop.
#[derive(Debug, Clone)]
pub struct StepRecord<B, A> {
    /// Time index (0-based).
    pub t: usize,
    /// Posterior after the observation.
    pub belief: B,
    /// Free-energy ledger of the belief update.
    pub free_energy: FreeEnergy,
    /// `G(π)` of every policy (EFE, lower is better).
    pub efe: Vec<f64>,
    /// Policy posterior.
    pub q_pi: Vec<f64>,
    /// Index of the chosen policy.
    pub policy: usize,
    /// The action sent to the world.
    pub action: A,
}

/// An active-inference agent.
pub struct Agent<M: GenerativeModel, I, V: PolicyEvaluator<M>> {
    /// The generative model.
    pub model: M,
    /// The belief-update scheme.
    pub inference: I,
    /// The planner (evaluator, γ, habits, action selection).
    pub planner: Planner<V>,
    /// The policies considered at each step.
    pub policies: Vec<V::Policy>,
    prior: M::Belief,
    t: usize,
    rng: ChaCha8Rng,
}

impl<M, I, V> Agent<M, I, V>
where
    M: GenerativeModel + Sync,
    M::Belief: Sync + Clone,
    M::Action: Clone,
    I: Inference<M>,
    V: PolicyEvaluator<M> + Sync,
    V::Policy: Policy<Action = M::Action>,
{
    /// A new agent whose first prior is the model's `p(s_0)`; `seed` fixes every
    /// stochastic choice the agent makes.
    pub fn new(
        model: M,
        inference: I,
        planner: Planner<V>,
        policies: Vec<V::Policy>,
        seed: u64,
    ) -> Self {
        let prior = model.prior();
        Self {
            model,
            inference,
            planner,
            policies,
            prior,
            t: 0,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The current predictive prior (the belief before the next observation).
    pub fn prior(&self) -> &M::Belief {
        &self.prior
    }

    /// Steps taken so far.
    pub fn time(&self) -> usize {
        self.t
    }

    /// Perceive `observation`, infer, plan, act; returns the record and advances
    /// the prior to `predict(posterior, action)`. To run whole episodes against a world
    /// with observers, see [`Episode`].
    ///
    /// # Errors
    /// The inference scheme's, the planner's and the model's errors.
    pub fn step(
        &mut self,
        observation: &M::Observation,
    ) -> Result<StepRecord<M::Belief, M::Action>> {
        let post = self
            .inference
            .infer(&self.model, &self.prior, observation)?;
        let (pp, policy, action) =
            self.planner
                .act(&self.model, &post.belief, &self.policies, &mut self.rng)?;
        self.prior = self.model.predict(&post.belief, &action)?;
        let rec = StepRecord {
            t: self.t,
            belief: post.belief,
            free_energy: post.free_energy,
            efe: pp.efe.iter().map(|e| e.total()).collect(),
            q_pi: pp.q_pi,
            policy,
            action,
        };
        self.t += 1;
        Ok(rec)
    }
}
