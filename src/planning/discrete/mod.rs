//! Planning for [`DiscreteModel`](crate::generative::discrete::DiscreteModel)s, numerically
//! equal to pymdp 1.0.4, on the generic planning types.
//!
//! - [`Policies`] / [`DiscretePolicy`]: enumeration in pymdp's order and explicit lists,
//!   flat for the evaluators and one by one as the generic [`Policy`](crate::planning::Policy);
//! - [`EfeEvaluator`]: every policy's generic [`Efe`](crate::planning::Efe) ledger in closed
//!   form (utility, state and parameter information gain, KL risk, ambiguity, log partition;
//!   pymdp's `use_*` flags as [`Efe::terms`](crate::planning::Efe::terms), so
//!   `G = −neg_efe`), and [`ExactEfe`], the same as a [`PolicyEvaluator`](crate::planning::PolicyEvaluator)
//!   with cached model tables;
//! - [`sophisticated`]: tree search over actions and outcomes, and
//!   [`SophisticatedEvaluator`].
//!
//! The policy posterior and the action choice are the generic
//! [`Planner`](crate::planning::Planner)'s ([`PolicyPosterior`](crate::planning::PolicyPosterior),
//! [`ActionSelection`](crate::planning::ActionSelection)); pymdp-shaped calls
//! (`infer_policies`, marginal action sampling, the replay protocol) are in [`crate::pymdp`].
//!
//! ```
//! use actinf::generative::GenerativeModel;
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::planning::Planner;
//! use actinf::planning::discrete::{DiscretePolicy, ExactEfe};
//! // two states, the agent sees where it is; action 1 moves to state 1, which it prefers
//! let m = DiscreteModel::from_json_str(r#"{
//!   "A": [[[1.0, 0.0], [0.0, 1.0]]],
//!   "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]],
//!   "C": [[0.0, 2.0]]}"#).unwrap();
//! let pols = DiscretePolicy::enumerate(&m, 1).unwrap();
//! let post = Planner::new(ExactEfe::default()).with_gamma(1.0).plan(&m, &m.prior(), &pols).unwrap();
//! assert!((post.efe[1].neg_efe() - 2.0).abs() < 1e-12); // utility qo·C, no ambiguity
//! assert!(post.q_pi[1] > post.q_pi[0]);
//! assert!((post.efe[1].total() + 2.0).abs() < 1e-12); // G = -neg_efe
//! ```

pub mod dirichlet;
pub mod efe;
pub mod options;
pub mod policies;
mod rollout;
pub mod sophisticated;
mod tables;

pub use efe::{EfeEvaluator, ExactEfe};
pub use options::{EfeOptions, ParamInfoGainForm, UtilityForm};
pub use policies::{DiscretePolicy, Policies};
pub use sophisticated::SophisticatedEvaluator;
