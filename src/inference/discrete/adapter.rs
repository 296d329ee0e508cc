//! Fixed-point iteration behind the generic [`Inference`] trait, for the
//! [`Agent`](crate::agent::Agent) loop.
//!
//! ```
//! use actinf::generative::GenerativeModel;
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::inference::Inference;
//! use actinf::inference::discrete::adapter::Fpi;
//! let m = DiscreteModel::from_json_str(
//!     r#"{"A": [[[0.9, 0.2], [0.1, 0.8]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]]}"#).unwrap();
//! let post = Fpi::default().infer(&m, &m.prior(), &vec![0]).unwrap();
//! assert!((post.belief.factors()[0].probs()[0] - 0.9 / 1.1).abs() < 1e-12);
//! // F = −ln p(o) at the exact posterior
//! assert!((post.free_energy.total() + (0.55f64).ln()).abs() < 1e-12);
//! ```

use super::{FpiOptions, fpi, one_hot};
use crate::Result;
use crate::belief::{Categorical, MeanField};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::{belief_to_vecs, vecs_to_belief};
use crate::inference::{FreeEnergy, Inference, Posterior};

/// pymdp's `fpi` (exact Bayes for one factor) as an [`Inference`] scheme.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Fpi {
    /// Sweeps and optional tolerance.
    pub options: FpiOptions,
}

impl Inference<DiscreteModel> for Fpi {
    /// One filtering step; the ledger is `complexity = Σ q ln q − q·ln prior`,
    /// `accuracy = Σ_m E_q[ln A_m(o_m)]` (pymdp's `calc_vfe`).
    fn infer(
        &self,
        model: &DiscreteModel,
        prior: &MeanField<Categorical>,
        observation: &Vec<usize>,
    ) -> Result<Posterior<MeanField<Categorical>>> {
        let obs = one_hot(model, observation)?;
        let post = fpi(model, &obs, &belief_to_vecs(prior), &self.options)?;
        Ok(Posterior {
            belief: vecs_to_belief(&post.qs)?,
            free_energy: FreeEnergy {
                complexity: post.free_energy.complexity(),
                accuracy: post.free_energy.accuracy,
            },
            iterations: post.iterations,
        })
    }
}
