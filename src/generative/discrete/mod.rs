//! Multi-factor categorical POMDPs (the pymdp / SPM world).
//!
//! - [`Tensor`]: a dense row-major N-d array (numpy layout);
//! - [`leading::LeadingOp`]: leading-axis contractions, dense or sparse by density;
//! - [`DiscreteModel`]: `A`, `B`, `C`, `D`, `E`, Dirichlet parameters and sparse
//!   dependencies, validated at construction, with pymdp-compatible JSON I/O ([`json`]);
//! - [`stable`]: pymdp's numerical guards (`ln max(x, ε)`, `0 ln 0 = 0`, entropy).
//!
//! The pymdp-shaped calls (the `actinf pomdp replay` protocol among them) live in
//! [`crate::pymdp`].
//!
//! ```
//! use actinf::generative::discrete::{DiscreteModel, ModelSpec, Tensor};
//! // one factor with two states, one modality that reports the state with 90% accuracy,
//! // two actions: stay or switch
//! let a = Tensor::new(vec![2, 2], vec![0.9, 0.1, 0.1, 0.9]).unwrap();
//! let b = Tensor::new(vec![2, 2, 2], vec![1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0]).unwrap();
//! let m = DiscreteModel::new(ModelSpec { a: vec![a], b: vec![b], ..Default::default() }).unwrap();
//! assert_eq!(m.num_controls, vec![2]);
//! assert_eq!(m.control_factors(), vec![0]);
//! ```

pub mod json;
pub mod leading;
pub mod model;
pub mod stable;
pub mod tensor;
pub mod traits;

pub use model::{DiscreteModel, ModelSpec, NORM_TOL};
pub use tensor::Tensor;
