//! # actinf — a probabilistic active-inference framework
//!
//! Active inference treats perception, learning and action as one thing: minimising
//! variational free energy `F` over past observations and expected free energy `G` over
//! possible futures. `actinf` expresses that idea as a small set of traits and instantiates
//! them from tabular POMDPs (the pymdp / SPM world) up to hierarchical robot navigation.
//!
//! See `ARCHITECTURE.md` for the module map and dependency direction.
#![deny(missing_docs)]

pub mod error;
pub mod generative;

pub use error::{Error, Result};
