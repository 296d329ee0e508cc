//! Which terms enter the closed-form discrete EFE and in which form (pymdp 1.x's flags).

use crate::planning::EfeTerms;

/// How expected utility is computed from `C`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UtilityForm {
    /// `qo · C` (pymdp 1.x default); the ledger's `log_partition` is `Σ logsumexp C`.
    #[default]
    Raw,
    /// `qo · ln softmax(C)` (normalised log preferences; `log_partition = 0`).
    LogSoftmax,
}

/// Which parameter-information-gain expression to use (see [`super::efe`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParamInfoGainForm {
    /// pymdp 1.0.4: Dirichlet KL weights contracted with the marginals `qo ⊗ qs`.
    #[default]
    Pymdp,
    /// Expected Dirichlet KL under the joint predictive `A[o, s] q(s)`.
    Exact,
}

/// Which terms `G` counts and in which form (defaults equal pymdp 1.x's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EfeOptions {
    /// Count expected utility (default true).
    pub use_utility: bool,
    /// Count state information gain (default true).
    pub use_states_info_gain: bool,
    /// Count parameter information gain (default false; needs `pA` or `pB`).
    pub use_param_info_gain: bool,
    /// Utility form (default raw `qo · C`).
    pub utility: UtilityForm,
    /// Parameter-information-gain form (default pymdp's).
    pub param_info_gain: ParamInfoGainForm,
}

impl Default for EfeOptions {
    fn default() -> Self {
        Self {
            use_utility: true,
            use_states_info_gain: true,
            use_param_info_gain: false,
            utility: UtilityForm::Raw,
            param_info_gain: ParamInfoGainForm::Pymdp,
        }
    }
}

impl EfeOptions {
    /// The `use_*` flags as the counted terms of the generic [`Efe`](crate::planning::Efe).
    pub fn terms(&self) -> EfeTerms {
        EfeTerms {
            utility: self.use_utility,
            state_info_gain: self.use_states_info_gain,
            novelty: self.use_param_info_gain,
        }
    }
}
