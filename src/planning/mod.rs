//! Planning as inference: score policies by expected free energy `G(π)` and
//! turn the scores into a policy posterior
//!
//! `q(π) = σ(−γ G(π) + ln E(π))`,
//!
//! from which actions are selected. Convention used throughout actinf: **`G`
//! is the expected free energy itself (lower is better)**. pymdp's `G` is the
//! *negative* EFE; the [`crate::pymdp`] compatibility module says so explicitly (`neg_efe`).
//!
//! * [`Efe`] — the ledger with every term, in both decompositions.
//! * [`PolicyEvaluator`] — scores one policy; [`PolicyEvaluator::evaluate_all`]
//!   scores many in parallel with results independent of the thread count.
//! * [`Planner`] — evaluator + precision `γ` + habits `E` → [`PolicyPosterior`],
//!   and action selection ([`ActionSelection`]).
//!
//! ```
//! use actinf::planning::{Efe, policy_posterior};
//! let g = [Efe::from_terms(1.0, 0.5, 0.0, 0.0), Efe::from_terms(0.0, 0.0, 0.0, 0.0)];
//! // G = −utility − info gain − novelty: −1.5 and 0.
//! let q = policy_posterior(&g, None, 1.0)?;
//! assert!((q[0] / q[1] - 1.5f64.exp()).abs() < 1e-12);
//! # Ok::<(), actinf::Error>(())
//! ```

mod efe;
mod evaluator;
#[cfg(feature = "neural")]
pub mod g_low;
pub mod gaussian_efe;
pub mod goal_belief;
pub mod monte_carlo;
mod planner;
pub mod policies;

pub use efe::{Efe, EfeStdError, EfeTerms};
pub use evaluator::{Policy, PolicyEvaluator};
pub use planner::{
    ActionSelection, Planner, PolicyPosterior, policy_posterior, policy_posterior_g, select_policy,
};
pub mod discrete;
pub mod exploration;
pub mod hierarchical;
pub mod metric;
pub mod route;
