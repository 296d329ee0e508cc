//! Lower-level planning with the deep state-space model, eq. (12) of paper 003.
//!
//! [`GLow`] evaluates `G_low(π) = Σ_τ KL[q(s_τ | π) ‖ p̃(s)] + E_{q(s_τ)} H[p_ξ(o_τ | s_τ)]`
//! (eq. 12 without the pose term) for repeated-action policies: `N` trajectories are drawn
//! through the prior as in the generic Monte-Carlo evaluator (batched: all `N` in one LSTM
//! call per step), `q(s_τ | π)` is the moment-matched diagonal Gaussian of the samples, and
//! the ambiguity is the likelihood's closed-form entropy (constant, since σ is fixed).

use crate::generative::neural::layers::standard_normal;
use crate::generative::neural::ssm::dynamics::{check_twist, vec_tensor};
use crate::generative::neural::ssm::{DeepSsm, SsmBelief, SsmImage, terr};
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, EfeStdError, PolicyEvaluator};
use crate::{Error, Result};
use candle_core::{DType, Device, Tensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A preferred latent state `p̃(s) = N(mean, diag(var))` (eq. 12's short-term goal).
#[derive(Clone, Debug, PartialEq)]
pub struct StatePreference {
    /// Mean.
    pub mean: Vec<f64>,
    /// Variances (> 0).
    pub var: Vec<f64>,
}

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

/// Eq. (12) by batched Monte-Carlo rollouts of the prior (module docs). `samples ≥ 2`.
#[derive(Clone, Debug, PartialEq)]
pub struct GLow {
    /// Trajectories per policy `N` (paper: 10).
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

/// Mean and unbiased variance per dimension of `rows` (skipping row `skip`).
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
    // A floor keeps the KL finite when samples coincide (deterministic prior components).
    for x in &mut v {
        *x = x.max(1e-12);
    }
    (m, v)
}

impl GLow {
    fn check(&self, model: &DeepSsm, policies: &[&ActionPlan<[f64; 2]>]) -> Result<()> {
        let d = model.config().state_dim;
        if self.samples < 2 {
            return Err(Error::Config(format!(
                "G_low needs at least 2 samples, got {}",
                self.samples
            )));
        }
        if self.preference.mean.len() != d || self.preference.var.len() != d {
            return Err(Error::Shape {
                what: "state preference".into(),
                expected: format!("dimension {d}"),
                found: format!(
                    "{} / {}",
                    self.preference.mean.len(),
                    self.preference.var.len()
                ),
            });
        }
        if let Some(i) = self
            .preference
            .var
            .iter()
            .position(|v| !(v.is_finite() && *v > 0.0))
        {
            return Err(Error::InvalidValue {
                what: "state preference variance".into(),
                index: format!("[{i}]"),
                value: self.preference.var[i].to_string(),
                reason: "must be finite and > 0".into(),
            });
        }
        for p in policies {
            for a in p.actions() {
                check_twist(a)?;
            }
        }
        Ok(())
    }

    /// Batched prior rollouts of equal-length policies: `N` trajectories per policy, all
    /// policies stacked in one `(P·N, d)` batch so each step is one LSTM call. Policy `i`
    /// draws its noise from ChaCha stream `streams[i]` in the same order as a rollout of it
    /// alone, so batching does not change the estimate. Returns `[policy][step][sample]`.
    fn rollouts(
        &self,
        model: &DeepSsm,
        belief: &SsmBelief,
        policies: &[&ActionPlan<[f64; 2]>],
        streams: &[u64],
    ) -> Result<Vec<Vec<Vec<Vec<f64>>>>> {
        let d = model.config().state_dim;
        let (n, np) = (self.samples, policies.len());
        let horizon = policies[0].len();
        let mut rngs: Vec<ChaCha8Rng> = streams
            .iter()
            .map(|&st| {
                let mut r = ChaCha8Rng::seed_from_u64(self.seed);
                r.set_stream(st);
                r
            })
            .collect();
        let _g = crate::generative::neural::ops::no_grad();
        let e = terr("G_low rollout");
        let noise = |rngs: &mut [ChaCha8Rng]| -> candle_core::Result<Tensor> {
            let parts = rngs
                .iter_mut()
                .map(|r| standard_normal(&[n, d], DType::F32, r))
                .collect::<candle_core::Result<Vec<_>>>()?;
            Tensor::cat(&parts, 0)
        };
        let mean = vec_tensor(&belief.mean, 1).map_err(&e)?;
        let std = vec_tensor(&belief.log_var, 1)
            .and_then(|t| (t * 0.5)?.exp())
            .map_err(&e)?;
        let mut s = noise(&mut rngs)
            .and_then(|eps| eps.broadcast_mul(&std)?.broadcast_add(&mean))
            .map_err(&e)?;
        let rows = np * n;
        let h: Vec<f32> = (0..rows).flat_map(|_| belief.h.iter().copied()).collect();
        let c: Vec<f32> = (0..rows).flat_map(|_| belief.c.iter().copied()).collect();
        let mut mem = DeepSsm::mem_of(&h, &c, rows).map_err(&e)?;
        let mut out = vec![Vec::with_capacity(horizon); np];
        for k in 0..horizon {
            let act: Vec<f32> = policies
                .iter()
                .flat_map(|p| {
                    let a = p.actions()[k];
                    (0..n).flat_map(move |_| [a[0] as f32, a[1] as f32])
                })
                .collect();
            let a = Tensor::from_vec(act, (rows, 2), &Device::Cpu).map_err(&e)?;
            let (p, m) = model.transition(&s, &a, &mem).map_err(&e)?;
            s = noise(&mut rngs)
                .and_then(|eps| p.mean.add(&(&p.log_var * 0.5)?.exp()?.mul(&eps)?))
                .map_err(&e)?;
            mem = m;
            let v = s
                .to_dtype(DType::F64)
                .and_then(|t| t.to_vec2::<f64>())
                .map_err(&e)?;
            if v.iter().flatten().any(|x| !x.is_finite()) {
                return Err(Error::Numerical(
                    "non-finite sampled state in G_low rollout".into(),
                ));
            }
            for (i, chunk) in v.chunks(n).enumerate() {
                out[i].push(chunk.to_vec());
            }
        }
        Ok(out)
    }

    /// The ledger of one policy from its sampled states `[step][sample]`.
    fn ledger(&self, model: &DeepSsm, per_step: &[Vec<Vec<f64>>]) -> Efe {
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
        let reps: Vec<f64> = (0..n).map(|i| risk_of(Some(i))).collect();
        let rm = reps.iter().sum::<f64>() / n as f64;
        let se = ((n as f64 - 1.0) / n as f64 * reps.iter().map(|r| (r - rm).powi(2)).sum::<f64>())
            .sqrt();
        let ambiguity = DeepSsm::likelihood_entropy(model) * per_step.len() as f64;
        let mut efe = Efe::from_terms(-(risk + ambiguity), 0.0, 0.0, ambiguity);
        efe.std_error = Some(EfeStdError {
            total: se,
            utility: se,
            state_info_gain: 0.0,
            risk: se,
            ambiguity: 0.0,
        });
        efe
    }
}

impl PolicyEvaluator<DeepSsm> for GLow {
    type Policy = ActionPlan<[f64; 2]>;

    /// Risk = Σ_τ KL of the moment-matched `q(s_τ|π)` to the preference, ambiguity =
    /// `H · horizon`. Eq. (12) has exactly these two terms (no separate epistemic term:
    /// its preference is over states, and the ambiguity of a fixed-σ Gaussian likelihood
    /// is the same for every state), so the ledger's epistemic split is not estimated
    /// (`state_info_gain = 0`, `utility = −(risk + ambiguity)`) and `G` is eq. (12)'s
    /// estimate. The standard error of `G` (and of the risk) is the leave-one-out
    /// jackknife over the `N` trajectories.
    fn evaluate(
        &self,
        model: &DeepSsm,
        belief: &SsmBelief,
        policy: &Self::Policy,
        stream: u64,
    ) -> Result<Efe> {
        self.check(model, &[policy])?;
        let r = self.rollouts(model, belief, &[policy], &[stream])?;
        Ok(self.ledger(model, &r[0]))
    }

    /// All policies in one batched rollout when they have the same length (else one by
    /// one); element `i` uses stream `i`, as the default, and equals `evaluate(.., i)` up
    /// to floating-point summation order in the batched matrix products.
    fn evaluate_all(
        &self,
        model: &DeepSsm,
        belief: &SsmBelief,
        policies: &[Self::Policy],
    ) -> Result<Vec<Efe>> {
        if policies.is_empty() {
            return Ok(Vec::new());
        }
        let refs: Vec<&ActionPlan<[f64; 2]>> = policies.iter().collect();
        self.check(model, &refs)?;
        if policies.iter().any(|p| p.len() != policies[0].len()) {
            return policies
                .iter()
                .enumerate()
                .map(|(i, p)| self.evaluate(model, belief, p, i as u64))
                .collect();
        }
        let streams: Vec<u64> = (0..policies.len() as u64).collect();
        let r = self.rollouts(model, belief, &refs, &streams)?;
        Ok(r.iter().map(|ps| self.ledger(model, ps)).collect())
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
