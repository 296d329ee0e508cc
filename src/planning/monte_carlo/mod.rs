//! Generic Monte-Carlo policy evaluation for any [`SampleModel`].
//!
//! For each policy, `N` trajectories of horizon `H` are drawn by ancestral
//! sampling from the current belief through the model's prior dynamics:
//! `x_0 ~ q(x)`, `x_τ ~ p(x_τ | x_{τ−1}, u_{τ−1})`, `o_τ ~ p(o_τ | x_τ)`,
//! τ = 1…H. Two estimators turn the samples into an [`Efe`] ledger, each term
//! summed over the horizon and reported with its standard error
//! ([`super::EfeStdError`]):
//!
//! * [`MomentMatched`] — estimator (a) of the seed paper `003` (eq. 12) and its
//!   predecessor (Çatal et al. 2020): moment-match a Gaussian to the sampled
//!   `(x_τ, o_τ)`; risk is the KL of the matched `q(x_τ)` or `q(o_τ)` to a
//!   preferred Gaussian, `H[q(o_τ)]` the entropy of the matched predicted
//!   observations, ambiguity the entropy of the matched conditional
//!   `q(o_τ | x_τ)`. Needs [`StateVector`] + [`ObservationVector`]; exact in the
//!   limit for linear-Gaussian models. Standard errors by the delete-a-group
//!   jackknife (20 groups).
//! * [`SampleBased`] — estimator (b): no Gaussian assumption. Ambiguity is the
//!   sample mean of the model's closed-form `H[p(o|x_τ)]`
//!   ([`LikelihoodEntropy`]); utility the sample mean of `ln p̃(o_τ)`;
//!   `H[q(o_τ)]` from the leave-one-out mixture density
//!   `q̂(o_i) = 1/(N−1) Σ_{j≠i} p(o_i | x_j)` ([`LogLikelihood`]). Standard
//!   errors from the per-trajectory sums.
//! * [`StateMomentMatched`] — estimator (c), eq. (12) of paper `003` as its
//!   lower level uses it: state trajectories only, drawn through the model's
//!   [`BatchedStateSampling`] (one batch for all policies); risk is the KL of
//!   the diagonal moment-matched `q(x_τ)` to a preferred diagonal Gaussian,
//!   ambiguity the sample mean of [`LikelihoodEntropy`]. For models with
//!   image observations and preferences over latent states. Standard errors by
//!   the leave-one-out jackknife.
//!
//! **Reproducibility.** Each evaluation seeds a ChaCha8 generator with `seed`
//! and selects ChaCha stream `stream` (the policy's index in
//! [`PolicyEvaluator::evaluate_all`]); trajectories are drawn sequentially
//! inside one evaluation, so results are bit-identical for any rayon thread
//! count. With `common_random_numbers` every policy uses stream 0 (lower
//! variance of *differences* between policies).
//!
//! ```
//! use actinf::generative::{GenerativeModel, gaussian::LinearGaussian};
//! use actinf::planning::{PolicyEvaluator, gaussian_efe::GaussianPreference};
//! use actinf::planning::monte_carlo::{MomentMatched, MonteCarloConfig};
//! use actinf::planning::policies::ActionPlan;
//! use actinf::belief::Gaussian;
//! use nalgebra::{dmatrix, dvector};
//! let m = LinearGaussian::new(dmatrix![1.0], dmatrix![1.0], dmatrix![1.0],
//!     dmatrix![0.1], dmatrix![0.5], Gaussian::new(dvector![0.0], dmatrix![1.0])?)?;
//! let goal = Gaussian::new(dvector![1.0], dmatrix![0.2])?;
//! let mc = MomentMatched::new(MonteCarloConfig::new(2000, 7), GaussianPreference::Outcomes(goal));
//! let g = mc.evaluate(&m, &m.prior(), &ActionPlan::repeat(dvector![0.5], 2)?, 0)?;
//! let se = g.std_error.expect("Monte-Carlo ledgers carry standard errors");
//! assert!(se.total > 0.0 && se.total < 0.2);
//! g.check_consistency(1e-9)?;
//! # Ok::<(), actinf::Error>(())
//! ```
//!
//! [`LikelihoodEntropy`]: crate::generative::LikelihoodEntropy
//! [`BatchedStateSampling`]: crate::generative::BatchedStateSampling
//! [`LogLikelihood`]: crate::generative::LogLikelihood
//! [`StateVector`]: crate::generative::StateVector
//! [`ObservationVector`]: crate::generative::ObservationVector
//! [`Efe`]: super::Efe
//! [`PolicyEvaluator::evaluate_all`]: super::PolicyEvaluator::evaluate_all

mod moment_matched;
mod sample_based;
mod state_moments;

pub use moment_matched::{JACKKNIFE_GROUPS, MomentMatched};
pub use sample_based::SampleBased;
pub use state_moments::{StateMomentMatched, StatePreference};

use crate::generative::SampleModel;
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Sample size and seeding of a Monte-Carlo evaluator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct MonteCarloConfig {
    /// Trajectories per policy, `N`.
    pub samples: usize,
    /// Base seed.
    pub seed: u64,
    /// Use the same random stream for every policy (common random numbers).
    pub common_random_numbers: bool,
}

impl MonteCarloConfig {
    /// `N` trajectories per policy from `seed`, one stream per policy.
    pub fn new(samples: usize, seed: u64) -> Self {
        Self {
            samples,
            seed,
            common_random_numbers: false,
        }
    }

    /// Switches common random numbers on or off.
    pub fn with_common_random_numbers(mut self, on: bool) -> Self {
        self.common_random_numbers = on;
        self
    }

    /// The generator for one evaluation: ChaCha8 from `seed`, stream `stream`
    /// (or 0 with common random numbers).
    pub fn rng(&self, stream: u64) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(if self.common_random_numbers {
            0
        } else {
            stream
        });
        rng
    }
}

/// The jackknife standard error of `G` replicates `θ_k` (each leaving out one group, or
/// one trajectory): `√((G − 1)/G · Σ (θ_k − θ̄)²)`.
pub(crate) fn jackknife_se(reps: &[f64]) -> f64 {
    let g = reps.len() as f64;
    let mean = reps.iter().sum::<f64>() / g;
    let ss: f64 = reps.iter().map(|v| (v - mean).powi(2)).sum();
    ((g - 1.0) / g * ss).sqrt()
}

/// `N` sampled trajectories: `states[τ][i]`, `observations[τ][i]` for τ = 1…H.
#[derive(Debug, Clone)]
pub struct Trajectories<S, O> {
    /// Sampled states, indexed by step then trajectory.
    pub states: Vec<Vec<S>>,
    /// Sampled observations, indexed by step then trajectory.
    pub observations: Vec<Vec<O>>,
}

/// Draws `n` trajectories of `actions.len()` steps from `belief` (module docs),
/// validating every action first.
pub fn sample_trajectories<M: SampleModel, R: rand::Rng + ?Sized>(
    model: &M,
    belief: &M::Belief,
    actions: &[M::Action],
    n: usize,
    rng: &mut R,
) -> Result<Trajectories<M::State, M::Observation>>
where
    M::State: Clone,
{
    for a in actions {
        model.check_action(a)?;
    }
    let h = actions.len();
    let mut states: Vec<Vec<M::State>> = (0..h).map(|_| Vec::with_capacity(n)).collect();
    let mut observations: Vec<Vec<M::Observation>> =
        (0..h).map(|_| Vec::with_capacity(n)).collect();
    for _ in 0..n {
        let mut x = model.sample_state(belief, rng);
        for (t, u) in actions.iter().enumerate() {
            x = model.sample_transition(&x, u, rng);
            observations[t].push(model.sample_observation(&x, rng));
            states[t].push(x.clone());
        }
    }
    Ok(Trajectories {
        states,
        observations,
    })
}

fn check_samples(n: usize, min: usize, what: &str) -> Result<()> {
    if n < min {
        return Err(Error::Config(format!(
            "{what} needs at least {min} Monte-Carlo samples, got {n}"
        )));
    }
    Ok(())
}
