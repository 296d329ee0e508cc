//! Lower-level planning with the deep state-space model, eq. (12) of paper 003.
//!
//! `G_low(π) = Σ_τ KL[q(s_τ | π) ‖ p̃(s)] + E_{q(s_τ)} H[p_ξ(o_τ | s_τ)]` (eq. 12 without
//! the pose term) is the generic state-marginal Monte-Carlo evaluator
//! [`StateMomentMatched`] applied to [`DeepSsm`]: its `N` trajectories come from the
//! model's batched prior rollout ([`crate::generative::BatchedStateSampling`], one LSTM
//! call per step for all policies), and the ambiguity is the likelihood's closed-form
//! entropy (constant, since σ is fixed). This module adds the preferences eq. (12) and
//! the sample-based evaluator use with that model.

use crate::Result;
use crate::generative::neural::ssm::{DeepSsm, SsmBelief, SsmImage};
use crate::planning::monte_carlo::StateMomentMatched;
pub use crate::planning::monte_carlo::StatePreference;

/// Eq. (12) of paper `003` for the deep SSM: [`StateMomentMatched`] with `N` = 10
/// trajectories in the paper.
pub type GLow = StateMomentMatched;

impl StatePreference {
    /// The preference `N(μ, diag(exp(log σ²)))` of a belief, e.g. a posterior stored at a
    /// map node or filtered from a goal view (eq. 12's `Q(s_{T+1} | l_T, m_T)`).
    pub fn from_belief(b: &SsmBelief) -> Self {
        Self {
            mean: b.mean.iter().map(|&v| v as f64).collect(),
            var: b.log_var.iter().map(|&v| (v as f64).exp()).collect(),
        }
    }

    /// The posterior of a goal image seen from a fresh start (`s_{−1} = 0`, `a = 0`).
    ///
    /// # Errors
    /// As [`DeepSsm::filter`].
    pub fn from_goal(model: &DeepSsm, goal: &SsmImage) -> Result<Self> {
        Ok(Self::from_belief(&model.filter_posterior(
            None,
            &[0.0, 0.0],
            goal,
        )?))
    }
}

/// A preferred observation `p̃(o) = N(goal, σ_p² I)` over images, for the generic
/// sample-based Monte-Carlo evaluator (preferences over outcomes instead of states).
#[derive(Clone, Debug, PartialEq)]
pub struct ImagePreference {
    /// The goal image.
    pub goal: SsmImage,
    /// Pixel standard deviation `σ_p > 0`.
    pub sigma: f64,
}

impl crate::belief::LogDensity<SsmImage> for ImagePreference {
    /// `ln N(o; goal, σ_p² I)`; `−∞` for an image of another size.
    fn ln_density(&self, o: &SsmImage) -> f64 {
        if o.data().len() != self.goal.data().len() {
            return f64::NEG_INFINITY;
        }
        let s = self.sigma;
        let sq: f64 = o
            .data()
            .iter()
            .zip(self.goal.data())
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum();
        -0.5 * sq / (s * s)
            - o.data().len() as f64 * (s.ln() + 0.5 * (2.0 * std::f64::consts::PI).ln())
    }
}
