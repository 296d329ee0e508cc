//! The names most programs need, in one `use`:
//!
//! ```
//! use actinf::prelude::*;
//! let q = Categorical::new(vec![0.25, 0.75])?;
//! assert!(q.entropy() > 0.0);
//! # Ok::<(), actinf::Error>(())
//! ```
//!
//! It holds the core traits (generative models, inference, policy evaluation, the run
//! loop), the beliefs, the ledgers, the agent and its episode, the standard evaluators
//! (closed-form discrete EFE, Monte-Carlo), the inference schemes that need no model of
//! their own (fixed-point iteration for discrete models, particle filtering) and the
//! shared geometry. Everything else is reached by its module path.

pub use crate::agent::{Agent, Episode, LogObserver, StepRecord};
pub use crate::belief::{
    Categorical, DiagGaussian, Dirichlet, Entropy, Gaussian, KlDivergence, LogDensity, MeanField,
};
pub use crate::error::{Error, Result};
pub use crate::generative::discrete::DiscreteModel;
pub use crate::generative::{GenerativeModel, LikelihoodEntropy, LogLikelihood, SampleModel};
pub use crate::geometry::{Pose2, Twist};
pub use crate::inference::discrete::Fpi;
pub use crate::inference::particles::{FromSamples, ParticleFilter, ParticleInference};
pub use crate::inference::{FreeEnergy, Inference, Posterior};
pub use crate::planning::discrete::{DiscretePolicy, ExactEfe};
pub use crate::planning::monte_carlo::{MomentMatched, MonteCarloConfig, SampleBased};
pub use crate::planning::policies::ActionPlan;
pub use crate::planning::{
    ActionSelection, Efe, Planner, Policy, PolicyEvaluator, PolicyPosterior,
};
pub use crate::run::{Checkpoint, Iterate, Observer, ObserverMode, Recorder, Runner};
pub use crate::world::{Environment, StepResult};
