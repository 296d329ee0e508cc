//! # actinf — a probabilistic active-inference framework
//!
//! Active inference treats perception, learning and action as one thing: minimising
//! variational free energy `F` over past observations and expected free energy `G` over
//! possible futures. `actinf` expresses that idea as a small set of traits and instantiates
//! them from tabular POMDPs (the pymdp / SPM world) up to hierarchical robot navigation.
//!
//! | module | what it holds |
//! |---|---|
//! | [`belief`] | `Categorical`, `Dirichlet`, `MeanField`, `Gaussian`, `DiagGaussian`; entropy, KL, log density |
//! | [`generative`] | `GenerativeModel`, `SampleModel` and their implementors |
//! | [`inference`] | the free-energy ledger, `Inference` and belief-update schemes |
//! | [`planning`] | the EFE ledger, `PolicyEvaluator`, `Planner`, action selection |
//! | [`agent`] | the perceive → infer → plan → act loop and its observers |
//! | [`math`] | stable softmax / log-sum-exp, special functions |
//!
//! Dependency direction: `belief` ← `generative` ← `inference` ← `planning` ← `agent`.
//! See `ARCHITECTURE.md` for the full map.
#![deny(missing_docs)]

pub mod agent;
pub mod belief;
pub mod error;
pub mod generative;
pub mod geometry;
pub mod inference;
pub mod io;
pub mod math;
pub mod planning;
pub mod prelude;
pub mod pymdp;
pub mod run;

pub use error::{Error, Result};
pub mod world;

/// The README's code blocks, compiled as doctests so the front page stays true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
