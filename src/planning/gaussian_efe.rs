//! Closed-form expected free energy for the linear-Gaussian model.
//!
//! For a plan `u_0 … u_{H−1}` from the current belief `q(x) = N(μ, Σ)`, each
//! step τ predicts
//! `μ⁺ = A μ + B u_τ`, `Σ⁺ = A Σ Aᵀ + Q`, `R = R(μ⁺)`, `S = C Σ⁺ Cᵀ + R`,
//! `q(o_τ) = N(C μ⁺, S)`, and scores
//!
//! * ambiguity `E_q[H p(o|x)] = ½ (m ln 2πe + ln det R)`,
//! * state information gain `I(x; o) = H[q(o)] − ambiguity = ½ (ln det S − ln det R)`,
//! * risk: over **outcomes** `KL[q(o_τ) ‖ p̃(o)]` (cpomdp's convention) or over
//!   **states** `KL[q(x_τ) ‖ p̃(x)]` (paper `003`, eq. 12);
//! * utility `= −risk − H[q(o)]`: for outcome preferences this is the expected
//!   log preference `E_{q(o)}[ln p̃(o)]`; for state preferences it is the value
//!   that keeps both ledger decompositions equal (`G = risk + ambiguity`).
//!
//! Terms are summed over the horizon (no discount). Between steps the belief is
//! carried either **open loop** (`Σ ← Σ⁺`, no future observations: what a
//! Monte-Carlo rollout through the prior dynamics estimates) or with the
//! **anticipated** observation update `Σ ← Σ⁺ − Σ⁺ Cᵀ S⁻¹ C Σ⁺` (mean unchanged;
//! cpomdp 0.5.0's `policy_efe`), so that looking now lowers later risk.
//!
//! State-dependent sensors use the plug-in `R(μ⁺)`; `H[q(o)]` is then that of
//! the moment-matched Gaussian (an upper bound on the entropy of the true
//! scale mixture, by maximum entropy). With constant `R` everything is exact.
//!
//! Relation to cpomdp: `pragmatic = −utility − ½(m ln 2π − ln det Λ)`,
//! `epistemic = state_info_gain`, `g = G − ½(m ln 2π − ln det Λ)` per step.
//!
//! ```
//! use actinf::generative::{GenerativeModel, gaussian::LinearGaussian};
//! use actinf::planning::{PolicyEvaluator, gaussian_efe::{GaussianEfe, GaussianPreference}};
//! use actinf::planning::policies::ActionPlan;
//! use actinf::belief::Gaussian;
//! use nalgebra::{dmatrix, dvector};
//! let m = LinearGaussian::new(dmatrix![1.0], dmatrix![1.0], dmatrix![1.0],
//!     dmatrix![0.1], dmatrix![0.5], Gaussian::new(dvector![0.0], dmatrix![1.0])?)?;
//! let goal = Gaussian::new(dvector![1.0], dmatrix![0.2])?;
//! let efe = GaussianEfe::new(GaussianPreference::Outcomes(goal));
//! let toward = efe.evaluate(&m, &m.prior(), &ActionPlan::repeat(dvector![1.0], 2)?, 0)?;
//! let away = efe.evaluate(&m, &m.prior(), &ActionPlan::repeat(dvector![-1.0], 2)?, 0)?;
//! assert!(toward.total() < away.total());
//! toward.check_consistency(1e-12)?;
//! # Ok::<(), actinf::Error>(())
//! ```

use super::policies::ActionPlan;
use super::{Efe, PolicyEvaluator};
use crate::belief::gaussian::cholesky_lower;
use crate::belief::{Entropy, Gaussian, KlDivergence};
use crate::generative::SampleModel;
use crate::generative::gaussian::LinearGaussian;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::{E, PI};

/// A Gaussian preference `p̃`, over outcomes or over states.
#[derive(Debug, Clone, PartialEq)]
pub enum GaussianPreference {
    /// Preferred observations `p̃(o) = N(o*, Λ⁻¹)`.
    Outcomes(Gaussian),
    /// Preferred states `p̃(x)` (e.g. set by a higher level, paper `003` eq. 12).
    States(Gaussian),
}

/// How the belief is carried between steps of the horizon (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HorizonBelief {
    /// `Σ ← Σ⁺`: no anticipated observations.
    OpenLoop,
    /// `Σ ← Σ⁺ − Σ⁺ Cᵀ S⁻¹ C Σ⁺` (cpomdp's rollout).
    Anticipated,
}

/// The closed-form linear-Gaussian EFE evaluator.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianEfe {
    /// The preference `p̃`.
    pub preference: GaussianPreference,
    /// How beliefs are carried over the horizon (default: anticipated).
    pub horizon_belief: HorizonBelief,
}

/// Everything computed at one step of [`GaussianEfe::trace`].
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianEfeStep {
    /// The step's EFE ledger.
    pub efe: Efe,
    /// `q(x_τ) = N(μ⁺, Σ⁺)`.
    pub predicted_state: Gaussian,
    /// `q(o_τ) = N(C μ⁺, S)`.
    pub predicted_observation: Gaussian,
    /// `R(μ⁺)`.
    pub observation_noise: DMatrix<f64>,
    /// The covariance carried to the next step.
    pub carried_cov: DMatrix<f64>,
}

impl GaussianEfe {
    /// An evaluator with anticipated updates (cpomdp's convention).
    pub fn new(preference: GaussianPreference) -> Self {
        Self {
            preference,
            horizon_belief: HorizonBelief::Anticipated,
        }
    }

    /// Sets how beliefs are carried over the horizon.
    pub fn with_horizon_belief(mut self, h: HorizonBelief) -> Self {
        self.horizon_belief = h;
        self
    }

    /// The per-step ledgers and predictions of `plan` from `belief`.
    pub fn trace(
        &self,
        model: &LinearGaussian,
        belief: &Gaussian,
        plan: &ActionPlan<DVector<f64>>,
    ) -> Result<Vec<GaussianEfeStep>> {
        model.check_belief(belief)?;
        let (n, m) = (model.state_dim(), model.obs_dim());
        match &self.preference {
            GaussianPreference::Outcomes(p) if p.dim() != m => {
                return Err(Error::Shape {
                    what: "outcome preference".into(),
                    expected: format!("dimension {m}"),
                    found: p.dim().to_string(),
                });
            }
            GaussianPreference::States(p) if p.dim() != n => {
                return Err(Error::Shape {
                    what: "state preference".into(),
                    expected: format!("dimension {n}"),
                    found: p.dim().to_string(),
                });
            }
            _ => {}
        }
        let c = model.c();
        let mut mean = belief.mean().clone();
        let mut cov = belief.cov().clone();
        let mut out = Vec::with_capacity(plan.len());
        for u in plan.actions() {
            model.check_action(u)?;
            let mu = model.mean_step(&mean, u);
            let sp = model.a() * &cov * model.a().transpose() + model.q();
            let sp = (&sp + sp.transpose()) * 0.5;
            let r = model.noise().at(&mu);
            let s = c * &sp * c.transpose() + &r;
            let s = (&s + s.transpose()) * 0.5;
            let x_pred = Gaussian::new(mu.clone(), sp.clone())?;
            let o_pred = Gaussian::new(c * &mu, s.clone())?;
            let ln_det_r = model.noise().ln_det_at(&mu);
            let ambiguity = 0.5 * (m as f64 * (2.0 * PI * E).ln() + ln_det_r);
            let h_o = o_pred.entropy();
            let info_gain = h_o - ambiguity;
            let utility = match &self.preference {
                GaussianPreference::Outcomes(p) => -o_pred.cross_entropy(p)?,
                GaussianPreference::States(p) => -x_pred.kl_divergence(p)? - h_o,
            };
            let efe = Efe::from_terms(utility, info_gain, 0.0, ambiguity);
            let carried = match self.horizon_belief {
                HorizonBelief::OpenLoop => sp.clone(),
                HorizonBelief::Anticipated => {
                    let sl = cholesky_lower(&s, "predicted observation covariance S")?;
                    let csp = c * &sp;
                    let k = nalgebra::Cholesky::pack_dirty(sl).solve(&csp);
                    let post = &sp - csp.transpose() * k;
                    (&post + post.transpose()) * 0.5
                }
            };
            out.push(GaussianEfeStep {
                efe,
                predicted_state: x_pred,
                predicted_observation: o_pred,
                observation_noise: r,
                carried_cov: carried.clone(),
            });
            mean = mu;
            cov = carried;
        }
        Ok(out)
    }
}

impl PolicyEvaluator<LinearGaussian> for GaussianEfe {
    type Policy = ActionPlan<DVector<f64>>;

    /// The summed closed-form ledger (deterministic; `stream` is ignored).
    fn evaluate(
        &self,
        model: &LinearGaussian,
        belief: &Gaussian,
        policy: &Self::Policy,
        _stream: u64,
    ) -> Result<Efe> {
        let mut total = Efe::default();
        for step in self.trace(model, belief, policy)? {
            total.accumulate(&step.efe);
        }
        Ok(total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::GenerativeModel;
    use crate::generative::gaussian::ObservationNoise;
    use nalgebra::dvector;

    fn beacon_model() -> LinearGaussian {
        let noise = ObservationNoise::beacon_quadratic_diag(
            dvector![0.05, 0.05],
            dvector![1.0, 1.0],
            dvector![2.0, 0.0],
            2,
            2,
        )
        .unwrap();
        LinearGaussian::with_noise(
            DMatrix::identity(2, 2),
            DMatrix::identity(2, 2),
            DMatrix::identity(2, 2),
            DMatrix::identity(2, 2) * 0.01,
            noise,
            Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2)).unwrap(),
        )
        .unwrap()
    }

    #[test]
    fn ledger_is_consistent_and_risk_is_outcome_kl() {
        let m = beacon_model();
        let pref = Gaussian::new(dvector![0.0, 2.0], DMatrix::identity(2, 2) * 0.5).unwrap();
        let ev = GaussianEfe::new(GaussianPreference::Outcomes(pref.clone()));
        let plan = ActionPlan::sequence(vec![dvector![1.0, 0.0], dvector![0.0, 1.0]]).unwrap();
        let tr = ev.trace(&m, &m.prior(), &plan).unwrap();
        for s in &tr {
            s.efe.check_consistency(1e-12).unwrap();
            let kl = s.predicted_observation.kl_divergence(&pref).unwrap();
            assert!((s.efe.risk - kl).abs() < 1e-12);
            assert!(s.efe.state_info_gain > 0.0);
        }
        let g = ev.evaluate(&m, &m.prior(), &plan, 7).unwrap();
        assert!((g.total() - tr.iter().map(|s| s.efe.total()).sum::<f64>()).abs() < 1e-12);
        // State preferences: G = KL over states + ambiguity.
        let sp = Gaussian::new(dvector![1.0, 1.0], DMatrix::identity(2, 2)).unwrap();
        let ev = GaussianEfe::new(GaussianPreference::States(sp.clone()));
        let tr = ev.trace(&m, &m.prior(), &plan).unwrap();
        let kl = tr[0].predicted_state.kl_divergence(&sp).unwrap();
        assert!((tr[0].efe.total() - (kl + tr[0].efe.ambiguity)).abs() < 1e-12);
        assert!(
            ev.trace(
                &m,
                &m.prior(),
                &ActionPlan::repeat(dvector![1.0], 1).unwrap()
            )
            .is_err()
        );
    }

    #[test]
    fn epistemic_value_prefers_the_beacon() {
        // Moving toward the beacon (sharp sensor) gains more information.
        let m = beacon_model();
        let pref = Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2) * 100.0).unwrap();
        let ev = GaussianEfe::new(GaussianPreference::Outcomes(pref));
        let to = ev
            .evaluate(
                &m,
                &m.prior(),
                &ActionPlan::repeat(dvector![1.0, 0.0], 2).unwrap(),
                0,
            )
            .unwrap();
        let away = ev
            .evaluate(
                &m,
                &m.prior(),
                &ActionPlan::repeat(dvector![-1.0, 0.0], 2).unwrap(),
                0,
            )
            .unwrap();
        assert!(to.state_info_gain > away.state_info_gain + 0.5);
        assert!(to.ambiguity < away.ambiguity);
    }

    #[test]
    fn open_loop_matches_repeated_predict() {
        let m = beacon_model();
        let pref = Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2)).unwrap();
        let ev = GaussianEfe::new(GaussianPreference::Outcomes(pref))
            .with_horizon_belief(HorizonBelief::OpenLoop);
        let plan = ActionPlan::repeat(dvector![0.5, 0.5], 3).unwrap();
        let tr = ev.trace(&m, &m.prior(), &plan).unwrap();
        let mut q = m.prior();
        for s in &tr {
            q = m.predict(&q, &plan.actions()[0]).unwrap();
            assert!((s.predicted_state.cov() - q.cov()).amax() < 1e-14);
            let qo = m.predict_observation(&q).unwrap();
            assert!((s.predicted_observation.cov() - qo.cov()).amax() < 1e-14);
        }
    }

    fn spd(v: &[f64], jitter: f64) -> DMatrix<f64> {
        let m = DMatrix::from_row_slice(2, 2, v);
        &m * m.transpose() + DMatrix::identity(2, 2) * jitter
    }

    proptest::proptest! {
        #[test]
        fn identities_hold_on_random_models(
            a in proptest::collection::vec(-1.2f64..1.2, 4),
            c in proptest::collection::vec(-2.0f64..2.0, 4),
            q in proptest::collection::vec(-1.0f64..1.0, 4),
            r in proptest::collection::vec(-1.0f64..1.0, 4),
            mu in proptest::collection::vec(-2.0f64..2.0, 4),
            u in -1.0f64..1.0,
        ) {
            let m = LinearGaussian::new(
                DMatrix::from_row_slice(2, 2, &a),
                DMatrix::from_row_slice(2, 1, &[0.5, 1.0]),
                DMatrix::from_row_slice(2, 2, &c),
                spd(&q, 0.05),
                spd(&r, 0.1),
                Gaussian::new(DVector::from_row_slice(&mu[..2]), DMatrix::identity(2, 2)).unwrap(),
            ).unwrap();
            let pref = Gaussian::new(DVector::from_row_slice(&mu[2..]), spd(&r, 0.3)).unwrap();
            let plan = ActionPlan::sequence(vec![dvector![u], dvector![-u], dvector![0.5 * u]]).unwrap();
            for hb in [HorizonBelief::OpenLoop, HorizonBelief::Anticipated] {
                let ev = GaussianEfe::new(GaussianPreference::Outcomes(pref.clone())).with_horizon_belief(hb);
                for s in ev.trace(&m, &m.prior(), &plan).unwrap() {
                    s.efe.check_consistency(1e-9).unwrap();
                    let kl = s.predicted_observation.kl_divergence(&pref).unwrap();
                    proptest::prop_assert!((s.efe.risk - kl).abs() < 1e-9 * kl.max(1.0));
                    proptest::prop_assert!(s.efe.state_info_gain >= -1e-12);
                    // Anticipating an observation never increases uncertainty.
                    let d = s.predicted_state.cov() - &s.carried_cov;
                    proptest::prop_assert!(d.symmetric_eigenvalues().min() >= -1e-10);
                }
            }
        }
    }
}
