//! Planning for [`DiscreteModel`](crate::generative::discrete::DiscreteModel)s, numerically
//! equal to pymdp 1.0.4.
//!
//! - [`Policies`]: enumeration in pymdp's order, explicit lists;
//! - [`EfeEvaluator`]: every policy's [`EfeLedger`] (utility, state and parameter
//!   information gain, risk, ambiguity; pymdp's `neg_efe` = −G);
//! - [`infer_policies`]: the generic [`PolicyPosterior`] over [`EfeLedger`]s with
//!   `q_π = softmax(γ·neg_efe + ln E)` (= `softmax(−γ G + ln E)`, the generic
//!   [`policy_posterior_g`](crate::planning::policy_posterior_g));
//! - [`select_action`]: deterministic / stochastic, full / marginal;
//! - [`replay`]: the `actinf pomdp replay` protocol ([`replay::run_replay`]).
//!
//! ```
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::planning::discrete::{infer_policies, EfeOptions, Policies};
//! // two states, the agent sees where it is; action 1 moves to state 1, which it prefers
//! let m = DiscreteModel::from_json_str(r#"{
//!   "A": [[[1.0, 0.0], [0.0, 1.0]]],
//!   "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]],
//!   "C": [[0.0, 2.0]]}"#).unwrap();
//! let pol = Policies::enumerate(&m.num_controls, 1).unwrap();
//! let post = infer_policies(&m, &[vec![1.0, 0.0]], &pol, EfeOptions::default(), 1.0).unwrap();
//! assert!((post.neg_efe()[1] - 2.0).abs() < 1e-12); // utility qo·C, no ambiguity
//! assert!(post.q_pi[1] > post.q_pi[0]);
//! assert!((post.efe[1].efe() + 2.0).abs() < 1e-12); // G = -neg_efe
//! ```

pub mod adapter;
pub mod bench;
pub mod dirichlet;
pub mod efe;
pub mod policies;
pub mod posterior;
pub mod replay;
pub mod sophisticated;
mod tables;

/// The generic planner's types, shared by the discrete engine (one concept, one name).
pub use crate::planning::{ActionSelection, PolicyPosterior};
pub use efe::{EfeEvaluator, EfeLedger, EfeOptions, ParamInfoGainForm, UtilityForm};
pub use policies::Policies;
pub use posterior::{
    SamplingMode, action_marginals, first_argmax, infer_policies, ln_policy_prior,
    precision_weighted, select_action,
};
