//! pymdp compatibility: pymdp 1.0.4's calls, names and conventions over the generic engine.
//!
//! The discrete engine itself ([`inference::discrete`](crate::inference::discrete),
//! [`planning::discrete`](crate::planning::discrete)) works on the generic types
//! ([`FreeEnergy`](crate::inference::FreeEnergy), [`Efe`](crate::planning::Efe),
//! [`PolicyPosterior`](crate::planning::PolicyPosterior),
//! [`ActionSelection`](crate::planning::ActionSelection)). This module adds what talking
//! to pymdp needs:
//!
//! - [`infer_policies`] / [`infer_policies_with`]: pymdp's `Agent.infer_policies`,
//!   `q_π = softmax(γ · neg_efe + ln max(E, ε))` (= `σ(−γ G + ln E)`, with pymdp's
//!   `ln(1/N)` for a flat `E`), and [`neg_efe`], pymdp's score `−G` per policy;
//! - [`sample_action`] with [`SamplingMode`]: pymdp's `Agent.sample_action`, full or
//!   marginal, through the generic [`select_policy`](crate::planning::select_policy);
//! - [`action_marginals`], [`precision_weighted`], [`first_argmax`]: the quantities pymdp
//!   reports about the action choice;
//! - [`replay`]: the `actinf pomdp replay` protocol ([`replay::replay_value`]) behind the
//!   conformance fixtures;
//! - [`bench`](mod@bench): the pymdp-shaped bench fixtures (`tests/fixtures/bench`).
//!
//! **Sign convention.** actinf's `G` is the expected free energy (lower is better);
//! pymdp's `neg_efe` (which pymdp's docs also call "G") is `−G`.
//!
//! ```
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::planning::discrete::{EfeOptions, Policies};
//! use actinf::pymdp::{infer_policies, neg_efe};
//! // two states, the agent sees where it is; action 1 moves to state 1, which it prefers
//! let m = DiscreteModel::from_json_str(r#"{
//!   "A": [[[1.0, 0.0], [0.0, 1.0]]],
//!   "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]],
//!   "C": [[0.0, 2.0]]}"#).unwrap();
//! let pol = Policies::enumerate(&m.num_controls, 1).unwrap();
//! let post = infer_policies(&m, &[vec![1.0, 0.0]], &pol, EfeOptions::default(), 1.0).unwrap();
//! assert!((neg_efe(&post)[1] - 2.0).abs() < 1e-12); // utility qo·C, no ambiguity
//! assert!(post.q_pi[1] > post.q_pi[0]);
//! assert!((post.efe[1].total() + 2.0).abs() < 1e-12); // G = -neg_efe
//! ```

pub mod bench;
mod control;
mod params;
pub mod replay;

pub use bench::{BENCH_MODELS, BenchCase};
pub use control::{
    SamplingMode, action_marginals, first_argmax, infer_policies, infer_policies_with,
    ln_policy_prior, neg_efe, precision_weighted, sample_action,
};
pub use replay::{Algo, ReplayParams, replay_value};
