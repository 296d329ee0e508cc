//! Estimator (c): moment-matched diagonal state marginals, eq. (12) of paper `003`.

use super::jackknife_se;
use crate::generative::{BatchedStateSampling, LikelihoodEntropy, StateVector};
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, EfeStdError, PolicyEvaluator};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A preferred state `p̃(x) = N(mean, diag(var))` (eq. 12's short-term goal).
#[derive(Clone, Debug, PartialEq)]
pub struct StatePreference {
    /// Mean.
    pub mean: Vec<f64>,
    /// Variances (> 0).
    pub var: Vec<f64>,
}

/// Monte-Carlo EFE over state marginals (estimator (c)):
/// `G(π) = Σ_τ KL[q(x_τ | π) ‖ p̃(x)] + Σ_τ E_{q(x_τ)} H[p(o_τ | x_τ)]`.
///
/// `N` state trajectories per policy come from the model's
/// [`BatchedStateSampling`] (all policies of equal length in one batch);
/// `q(x_τ | π)` is the diagonal Gaussian with the samples' mean and unbiased
/// variance (floored at `1e-12` so coinciding samples keep the KL finite); the
/// ambiguity is the sample mean of the model's closed-form
/// [`LikelihoodEntropy`]. Unlike [`super::MomentMatched`] no observation is
/// sampled, so it suits models with high-dimensional observations (images)
/// whose preference is over latent states. The ledger has
/// `utility = −(risk + ambiguity)` and no separate information gain (eq. 12
/// has exactly the two terms). Standard errors of `G` and the risk: the
/// leave-one-out jackknife over the `N` trajectories. Policy `i` of
/// [`PolicyEvaluator::evaluate_all`] uses ChaCha stream `i` of `seed`.
#[derive(Clone, Debug, PartialEq)]
pub struct StateMomentMatched {
    /// Trajectories per policy `N ≥ 2` (paper `003`: 10).
    pub samples: usize,
    /// Seed; policy `i` uses ChaCha stream `i`.
    pub seed: u64,
    /// Preferred state.
    pub preference: StatePreference,
}

/// KL between diagonal Gaussians `N(m, v) ‖ N(pm, pv)`.
fn kl_diag(m: &[f64], v: &[f64], pm: &[f64], pv: &[f64]) -> f64 {
    m.iter()
        .zip(v)
        .zip(pm.iter().zip(pv))
        .map(|((m, v), (pm, pv))| 0.5 * ((pv / v).ln() + (v + (m - pm).powi(2)) / pv - 1.0))
        .sum()
}

/// Mean and unbiased variance per dimension of `rows` (skipping row `skip`),
/// variances floored at `1e-12`.
fn moments(rows: &[Vec<f64>], skip: Option<usize>) -> (Vec<f64>, Vec<f64>) {
    let d = rows[0].len();
    let keep: Vec<&Vec<f64>> = rows
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(_, r)| r)
        .collect();
    let n = keep.len() as f64;
    let mut m = vec![0.0; d];
    for r in &keep {
        for k in 0..d {
            m[k] += r[k] / n;
        }
    }
    let mut v = vec![0.0; d];
    for r in &keep {
        for k in 0..d {
            v[k] += (r[k] - m[k]).powi(2) / (n - 1.0);
        }
    }
    for x in &mut v {
        *x = x.max(1e-12);
    }
    (m, v)
}

impl StateMomentMatched {
    fn check_config(&self) -> Result<()> {
        if self.samples < 2 {
            return Err(Error::Config(format!(
                "state moment matching needs at least 2 samples, got {}",
                self.samples
            )));
        }
        let pref = &self.preference;
        if pref.mean.len() != pref.var.len() {
            return Err(Error::Shape {
                what: "state preference variances".into(),
                expected: format!("one per mean component ({})", pref.mean.len()),
                found: pref.var.len().to_string(),
            });
        }
        if let Some(i) = pref.var.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(Error::InvalidValue {
                what: "state preference variance".into(),
                index: format!("[{i}]"),
                value: pref.var[i].to_string(),
                reason: "must be finite and > 0".into(),
            });
        }
        Ok(())
    }

    /// The generator of policy stream `stream`.
    fn rng(&self, stream: u64) -> ChaCha8Rng {
        let mut r = ChaCha8Rng::seed_from_u64(self.seed);
        r.set_stream(stream);
        r
    }

    /// State vectors `[step][sample]` of one policy's sampled trajectories,
    /// checked finite and of the preference's dimension.
    fn vectors<M: StateVector>(
        &self,
        model: &M,
        states: &[Vec<M::State>],
    ) -> Result<Vec<Vec<Vec<f64>>>> {
        let d = self.preference.mean.len();
        states
            .iter()
            .map(|step| {
                step.iter()
                    .map(|x| {
                        let v: Vec<f64> = model.state_vector(x).iter().copied().collect();
                        if v.len() != d {
                            return Err(Error::Shape {
                                what: "state preference".into(),
                                expected: format!("dimension {}", v.len()),
                                found: d.to_string(),
                            });
                        }
                        if v.iter().any(|x| !x.is_finite()) {
                            return Err(Error::Numerical(
                                "non-finite sampled state in a state moment-matched rollout".into(),
                            ));
                        }
                        Ok(v)
                    })
                    .collect()
            })
            .collect()
    }

    /// The ledger of one policy from its sampled states `[step][sample]`.
    fn ledger<M>(&self, model: &M, states: &[Vec<M::State>]) -> Result<Efe>
    where
        M: StateVector + LikelihoodEntropy,
    {
        let per_step = self.vectors(model, states)?;
        let n = self.samples;
        let pref = &self.preference;
        let risk_of = |skip: Option<usize>| -> f64 {
            per_step
                .iter()
                .map(|rows| {
                    let (m, v) = moments(rows, skip);
                    kl_diag(&m, &v, &pref.mean, &pref.var)
                })
                .sum()
        };
        let risk = risk_of(None);
        // Σ_τ mean_i H[p(o | x_τi)], summed as deviations from the first sample's entropy
        // so that a constant entropy (a fixed-σ likelihood) is exactly `H · horizon`.
        let h_ref = states
            .first()
            .and_then(|s| s.first())
            .map_or(0.0, |x| model.likelihood_entropy(x));
        let dev: Vec<Vec<f64>> = states
            .iter()
            .map(|step| {
                step.iter()
                    .map(|x| model.likelihood_entropy(x) - h_ref)
                    .collect()
            })
            .collect();
        let ambiguity_of = |skip: Option<usize>| -> f64 {
            let d: f64 = dev
                .iter()
                .map(|step| {
                    let keep = step.len() - usize::from(skip.is_some());
                    step.iter()
                        .enumerate()
                        .filter(|(i, _)| Some(*i) != skip)
                        .map(|(_, v)| v)
                        .sum::<f64>()
                        / keep as f64
                })
                .sum();
            h_ref * dev.len() as f64 + d
        };
        let ambiguity = ambiguity_of(None);
        let risk_reps: Vec<f64> = (0..n).map(|i| risk_of(Some(i))).collect();
        let amb_reps: Vec<f64> = (0..n).map(|i| ambiguity_of(Some(i))).collect();
        let total_reps: Vec<f64> = risk_reps
            .iter()
            .zip(&amb_reps)
            .map(|(r, a)| r + a)
            .collect();
        let se_risk = jackknife_se(&risk_reps);
        let se_amb = jackknife_se(&amb_reps);
        let se_total = jackknife_se(&total_reps);
        let mut efe = Efe::from_terms(-(risk + ambiguity), 0.0, 0.0, ambiguity);
        efe.std_error = Some(EfeStdError {
            total: se_total,
            utility: se_total,
            state_info_gain: 0.0,
            risk: se_risk,
            ambiguity: se_amb,
        });
        Ok(efe)
    }
}

impl<M> PolicyEvaluator<M> for StateMomentMatched
where
    M: BatchedStateSampling<Action: Clone + Sync, State: Clone> + StateVector + LikelihoodEntropy,
{
    type Policy = ActionPlan<M::Action>;

    /// The class docs' ledger of one policy, from ChaCha stream `stream`.
    fn evaluate(
        &self,
        model: &M,
        belief: &M::Belief,
        policy: &Self::Policy,
        stream: u64,
    ) -> Result<Efe> {
        self.check_config()?;
        let mut rngs = [self.rng(stream)];
        let batch =
            model.sample_state_batches(belief, &[policy.actions()], self.samples, &mut rngs)?;
        self.ledger(model, &batch[0])
    }

    /// All policies in one batch when they have the same length (else one by
    /// one); element `i` uses stream `i` and equals `evaluate(.., i)` up to the
    /// model's floating-point summation order on a batch.
    fn evaluate_all(
        &self,
        model: &M,
        belief: &M::Belief,
        policies: &[Self::Policy],
    ) -> Result<Vec<Efe>> {
        if policies.is_empty() {
            return Ok(Vec::new());
        }
        self.check_config()?;
        if policies.iter().any(|p| p.len() != policies[0].len()) {
            return policies
                .iter()
                .enumerate()
                .map(|(i, p)| self.evaluate(model, belief, p, i as u64))
                .collect();
        }
        let plans: Vec<&[M::Action]> = policies.iter().map(|p| p.actions()).collect();
        let mut rngs: Vec<ChaCha8Rng> = (0..policies.len() as u64).map(|i| self.rng(i)).collect();
        let batch = model.sample_state_batches(belief, &plans, self.samples, &mut rngs)?;
        batch
            .iter()
            .map(|states| self.ledger(model, states))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::Gaussian;
    use crate::generative::GenerativeModel;
    use crate::generative::gaussian::LinearGaussian;
    use nalgebra::{DVector, dmatrix, dvector};
    use std::f64::consts::{E, PI};

    /// A 2-D model with diagonal dynamics, so the exact state marginals are
    /// diagonal Gaussians and eq. (12)'s risk has a closed form.
    fn model() -> LinearGaussian {
        LinearGaussian::new(
            dmatrix![0.9, 0.0; 0.0, 0.5],
            dmatrix![1.0, 0.0; 0.0, 2.0],
            dmatrix![1.0, 0.0; 0.0, 1.0],
            dmatrix![0.2, 0.0; 0.0, 0.05],
            dmatrix![0.3, 0.0; 0.0, 0.7],
            Gaussian::new(dvector![0.5, -1.0], dmatrix![0.4, 0.0; 0.0, 0.1]).unwrap(),
        )
        .unwrap()
    }

    fn evaluator(samples: usize, seed: u64) -> StateMomentMatched {
        StateMomentMatched {
            samples,
            seed,
            preference: StatePreference {
                mean: vec![1.0, 0.5],
                var: vec![0.5, 0.25],
            },
        }
    }

    /// `Σ_τ KL[N(m_τ, diag v_τ) ‖ p̃]` from the Kalman prediction, written out
    /// independently of the estimator.
    fn exact_risk(m: &LinearGaussian, plan: &ActionPlan<DVector<f64>>, p: &StatePreference) -> f64 {
        let mut b = m.prior();
        let mut risk = 0.0;
        for u in plan.actions() {
            b = m.predict(&b, u).unwrap();
            for k in 0..2 {
                let (mu, v) = (b.mean()[k], b.cov()[(k, k)]);
                let (pm, pv) = (p.mean[k], p.var[k]);
                risk += 0.5 * ((pv / v).ln() + (v + (mu - pm) * (mu - pm)) / pv - 1.0);
            }
        }
        risk
    }

    #[test]
    fn risk_and_ambiguity_match_the_closed_form() {
        let m = model();
        let plan = ActionPlan::repeat(dvector![0.3, 0.2], 3).unwrap();
        let ev = evaluator(20_000, 5);
        let g = ev.evaluate(&m, &m.prior(), &plan, 0).unwrap();
        let exact = exact_risk(&m, &plan, &ev.preference);
        let se = g.std_error.unwrap().risk;
        assert!(se > 0.0 && se < 0.05, "risk SE {se}");
        assert!(
            (g.risk - exact).abs() < 4.0 * se + 1e-3,
            "risk {} vs exact {exact} (SE {se})",
            g.risk
        );
        // H[N(Cx, R)] = ½(m ln 2πe + ln det R), constant: three steps of it.
        let h = 0.5 * (2.0 * (2.0 * PI * E).ln() + (0.3f64 * 0.7).ln());
        assert!(
            (g.ambiguity - 3.0 * h).abs() < 1e-12,
            "ambiguity {}",
            g.ambiguity
        );
        assert!((g.total() - (g.risk + g.ambiguity)).abs() < 1e-9);
    }

    #[test]
    fn a_state_dependent_entropy_is_averaged_over_the_samples() {
        use crate::generative::gaussian::ObservationNoise;
        use rand_distr::Distribution;
        let base = model();
        let noise = ObservationNoise::beacon_quadratic_diag(
            dvector![0.1, 0.2],
            dvector![0.5, 0.3],
            dvector![1.0, 0.0],
            2,
            2,
        )
        .unwrap();
        let m = LinearGaussian::with_noise(
            base.a().clone(),
            base.b().clone(),
            base.c().clone(),
            base.q().clone(),
            noise,
            base.prior(),
        )
        .unwrap();
        let plan = ActionPlan::repeat(dvector![0.3, 0.2], 2).unwrap();
        let g = evaluator(4000, 3)
            .evaluate(&m, &m.prior(), &plan, 0)
            .unwrap();
        let se = g.std_error.unwrap().ambiguity;
        assert!(se > 0.0, "a state-dependent entropy has sampling error");
        // independent reference: the exact Kalman marginals, sampled directly, and
        // H = ½ Σ_k ln(2πe (base_k + scale_k ‖x − beacon‖²)) written out
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        let mut b = m.prior();
        let mut reference = 0.0;
        for u in plan.actions() {
            b = m.predict(&b, u).unwrap();
            let n = 200_000;
            let mean_h: f64 = (0..n)
                .map(|_| {
                    let x = b.sample(&mut rng);
                    let d2 = (x[0] - 1.0).powi(2) + x[1].powi(2);
                    0.5 * ((2.0 * PI * E * (0.1 + 0.5 * d2)).ln()
                        + (2.0 * PI * E * (0.2 + 0.3 * d2)).ln())
                })
                .sum::<f64>()
                / n as f64;
            reference += mean_h;
        }
        assert!(
            (g.ambiguity - reference).abs() < 4.0 * se + 2e-3,
            "ambiguity {} vs reference {reference} (SE {se})",
            g.ambiguity
        );
    }

    #[test]
    fn jackknife_standard_error_tracks_the_spread_over_seeds() {
        let m = model();
        let plan = ActionPlan::repeat(dvector![0.3, 0.2], 2).unwrap();
        let runs: Vec<Efe> = (0..40)
            .map(|s| {
                evaluator(60, 100 + s)
                    .evaluate(&m, &m.prior(), &plan, 0)
                    .unwrap()
            })
            .collect();
        let mean = runs.iter().map(|g| g.risk).sum::<f64>() / 40.0;
        let spread = (runs.iter().map(|g| (g.risk - mean).powi(2)).sum::<f64>() / 39.0).sqrt();
        let se = runs.iter().map(|g| g.std_error.unwrap().risk).sum::<f64>() / 40.0;
        assert!(
            se > 0.5 * spread && se < 2.0 * spread,
            "mean SE {se} vs spread {spread}"
        );
    }

    #[test]
    fn batching_does_not_change_a_policys_estimate() {
        let m = model();
        let plans = vec![
            ActionPlan::repeat(dvector![0.3, 0.2], 3).unwrap(),
            ActionPlan::repeat(dvector![-0.5, 0.0], 3).unwrap(),
            ActionPlan::repeat(dvector![0.0, 1.0], 3).unwrap(),
        ];
        let ev = evaluator(50, 9);
        let all = ev.evaluate_all(&m, &m.prior(), &plans).unwrap();
        for (i, p) in plans.iter().enumerate() {
            assert_eq!(all[i], ev.evaluate(&m, &m.prior(), p, i as u64).unwrap());
        }
        assert_ne!(all[0].risk, all[1].risk);
    }

    #[test]
    fn bad_configurations_are_typed_errors() {
        let m = model();
        let plan = ActionPlan::repeat(dvector![0.3, 0.2], 2).unwrap();
        let b = m.prior();
        let e = evaluator(1, 0).evaluate(&m, &b, &plan, 0).unwrap_err();
        assert!(matches!(e, Error::Config(_)), "{e}");
        let mut ev = evaluator(10, 0);
        ev.preference.var[1] = 0.0;
        assert!(matches!(
            ev.evaluate(&m, &b, &plan, 0).unwrap_err(),
            Error::InvalidValue { .. }
        ));
        let mut ev = evaluator(10, 0);
        ev.preference = StatePreference {
            mean: vec![0.0; 3],
            var: vec![1.0; 3],
        };
        assert!(matches!(
            ev.evaluate(&m, &b, &plan, 0).unwrap_err(),
            Error::Shape { .. }
        ));
        let bad = ActionPlan::repeat(dvector![0.3], 2).unwrap();
        assert!(evaluator(10, 0).evaluate(&m, &b, &bad, 0).is_err());
        let mut rngs: Vec<ChaCha8Rng> = vec![];
        let e = m
            .sample_state_batches(&b, &[plan.actions()], 4, &mut rngs)
            .unwrap_err();
        assert!(matches!(e, Error::Shape { .. }), "{e}");
    }
}
