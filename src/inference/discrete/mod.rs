//! State inference for [`DiscreteModel`](crate::generative::discrete::DiscreteModel)s, numerically equal to pymdp 1.0.4.
//!
//! - [`fpi()`]: fixed-point iteration (parallel mean-field sweeps), pymdp's `fpi`/`exact`,
//!   and [`Fpi`], the same update as the generic [`Inference`](crate::inference::Inference)
//!   scheme of the [`Agent`](crate::agent::Agent) loop;
//! - [`mmp()`]: marginal message passing over a window of observations;
//! - [`hmm`]: the exact single-factor HMM filter and smoother (forward–backward);
//! - [`learning`]: Dirichlet learning of `A`, `B`, `D`, habits and the policy precision.
//!
//! Every update reports the generic [`FreeEnergy`](crate::inference::FreeEnergy) ledger
//! `F = complexity − accuracy` (pymdp's `calc_vfe`): for one step
//! `complexity = Σ_f Σ q ln q − Σ_f q · ln max(prior, ε) = KL[q ‖ prior]` (up to the ε
//! guard) and `accuracy = Σ_m E_q[ln A_m(o_m)]`; on a sequence slot τ ≥ 1 the prior term is
//! the transition cross-entropy `−Σ_f E_{q_τ,f Π q_{τ−1}}[ln max(B_{τ−1}[f], ε)]`.
//!
//! Numerical guards follow pymdp: `ln_stable(x) = ln max(x, ε)` with ε = `f64::EPSILON`,
//! `0 · ln 0 = 0` in entropies and expected log-likelihoods.
//! Observations are distributions over outcomes per modality ([`one_hot`] builds them from
//! indices); the log-likelihood of a soft observation is the expectation
//! `Σ_o o[o] ln A[o, s…]` (E[ln A], as pymdp).
//!
//! ```
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::inference::discrete::{fpi, one_hot, FpiOptions};
//! let m = DiscreteModel::from_json_str(
//!     r#"{"A": [[[0.9, 0.2], [0.1, 0.8]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]]}"#).unwrap();
//! let o = one_hot(&m, &[0]).unwrap();
//! let post = fpi(&m, &o, &m.d, &FpiOptions::default()).unwrap();
//! // exact Bayes: p(s=0 | o=0) = 0.9 / (0.9 + 0.2)
//! assert!((post.belief[0][0] - 0.9 / 1.1).abs() < 1e-12);
//! // F = -ln p(o) at the exact posterior
//! assert!((post.free_energy.total() + (0.5f64 * 1.1).ln()).abs() < 1e-12);
//! ```

pub mod fpi;
pub mod hmm;
pub mod learning;
pub mod likelihood;
pub mod mmp;

pub use fpi::{Fpi, FpiOptions, fpi};
pub use hmm::{HmmFilter, HmmSmoother, hmm_filter, hmm_smoother, smooth_filtered};
pub use likelihood::{
    EPS, entropy, ln_stable, log_likelihoods, one_hot, softmax_in_place, validate_observation,
};
pub use mmp::{SequencePosterior, mmp};
