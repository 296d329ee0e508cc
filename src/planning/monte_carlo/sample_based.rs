//! Estimator (b): sample averages with no Gaussian assumption.

use super::{MonteCarloConfig, check_samples, sample_trajectories};
use crate::belief::LogDensity;
use crate::generative::{LikelihoodEntropy, LogLikelihood, SampleModel};
use crate::math::{ln_sum_exp, mean_and_std_error};
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, EfeStdError, PolicyEvaluator};
use crate::{Error, Result};

/// Monte-Carlo EFE from sample averages (estimator (b)), for preferences over
/// outcomes `p̃(o)` given as any [`LogDensity`] of the model's observations
/// (a `Gaussian` for vectors, a `Categorical` for discrete outcomes).
///
/// For trajectory `i` and step τ (states `x_i`, observations `o_i`):
/// * ambiguity term `H[p(o | x_i)]` ([`LikelihoodEntropy`], exact per sample),
/// * utility term `ln p̃(o_i)`,
/// * predictive surprisal `−ln q̂(o_i)`, `q̂(o_i) = 1/(N−1) Σ_{j≠i} p(o_i | x_j)`
///   (leave-one-out mixture over the other trajectories at the same step,
///   [`LogLikelihood`]; consistent, with an `O(1/N)` bias),
///
/// so that `H[q(o)] ≈ mean(−ln q̂)`, state information gain `= H[q(o)] − ambiguity`,
/// risk `= −utility − H[q(o)]`. Per-trajectory sums over the horizon give the
/// estimates and their standard errors (`s/√N`; for the terms that involve
/// `q̂` this treats the leave-one-out terms as independent, an approximation).
/// Cost `O(N² H)` likelihood evaluations per policy.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleBased<P> {
    /// Sample size and seeding.
    pub config: MonteCarloConfig,
    /// Log preferences over outcomes, `ln p̃(o)`.
    pub preference: P,
}

impl<P> SampleBased<P> {
    /// A sample-based evaluator.
    pub fn new(config: MonteCarloConfig, preference: P) -> Self {
        Self { config, preference }
    }
}

impl<M, P> PolicyEvaluator<M> for SampleBased<P>
where
    M: SampleModel<Action: Clone + Sync, State: Clone> + LikelihoodEntropy + LogLikelihood,
    P: LogDensity<M::Observation>,
{
    type Policy = ActionPlan<M::Action>;

    fn evaluate(
        &self,
        model: &M,
        belief: &M::Belief,
        policy: &Self::Policy,
        stream: u64,
    ) -> Result<Efe> {
        let n = self.config.samples;
        check_samples(n, 3, "the sample-based estimator")?;
        let mut rng = self.config.rng(stream);
        let tr = sample_trajectories(model, belief, policy.actions(), n, &mut rng)?;
        let mut util = vec![0.0; n];
        let mut amb = vec![0.0; n];
        let mut surprisal = vec![0.0; n];
        let ln_nm1 = ((n - 1) as f64).ln();
        let mut row = vec![0.0; n - 1];
        for (t, (xs, os)) in tr.states.iter().zip(&tr.observations).enumerate() {
            for i in 0..n {
                let lp = self.preference.ln_density(&os[i]);
                let h = model.likelihood_entropy(&xs[i]);
                let mut k = 0;
                for (j, x) in xs.iter().enumerate() {
                    if j != i {
                        row[k] = model.ln_likelihood(&os[i], x);
                        k += 1;
                    }
                }
                let lq = ln_sum_exp(&row) - ln_nm1;
                if !(lp.is_finite() || lp == f64::NEG_INFINITY) || !h.is_finite() || lq.is_nan() {
                    return Err(Error::Numerical(format!(
                        "sample-based EFE at step {t}, trajectory {i}: ln p̃ = {lp}, H = {h}, ln q̂ = {lq}"
                    )));
                }
                util[i] += lp;
                amb[i] += h;
                surprisal[i] -= lq;
            }
        }
        let ig: Vec<f64> = surprisal.iter().zip(&amb).map(|(s, a)| s - a).collect();
        let risk: Vec<f64> = util.iter().zip(&surprisal).map(|(u, s)| -u - s).collect();
        let g: Vec<f64> = util.iter().zip(&ig).map(|(u, i)| -u - i).collect();
        let (mu, su) = mean_and_std_error(&util);
        let (mi, si) = mean_and_std_error(&ig);
        let (ma, sa) = mean_and_std_error(&amb);
        let (_, sr) = mean_and_std_error(&risk);
        let (_, sg) = mean_and_std_error(&g);
        let mut efe = Efe::from_terms(mu, mi, 0.0, ma);
        efe.std_error = Some(EfeStdError {
            total: sg,
            utility: su,
            state_info_gain: si,
            risk: sr,
            ambiguity: sa,
        });
        Ok(efe)
    }
}
