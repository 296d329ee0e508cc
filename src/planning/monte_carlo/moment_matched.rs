//! Estimator (a): moment-matched Gaussians of sampled states and observations.

use super::{MonteCarloConfig, check_samples, jackknife_se, sample_trajectories};
use crate::belief::gaussian::{cholesky_lower, kl_from_cholesky, ln_det_from_cholesky};
use crate::generative::{ObservationVector, SampleModel, StateVector};
use crate::planning::gaussian_efe::GaussianPreference;
use crate::planning::policies::ActionPlan;
use crate::planning::{Efe, EfeStdError, PolicyEvaluator};
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::{E, PI};

/// Default number of jackknife groups used for the standard errors.
pub const JACKKNIFE_GROUPS: usize = 20;

/// Monte-Carlo EFE with moment-matched Gaussians (estimator (a)).
///
/// Per step τ, the sampled `z = (x_τ, o_τ)` give a mean and an unbiased
/// covariance with blocks `S_xx`, `S_oo`, `S_ox`; then
/// `H[q(o)] = ½(m ln 2πe + ln det S_oo)`,
/// ambiguity `= ½(m ln 2πe + ln det S_{o|x})` with
/// `S_{o|x} = S_oo − S_ox S_xx⁻¹ S_xo`, state information gain
/// `= ½(ln det S_oo − ln det S_{o|x})` (the Gaussian mutual information), and
/// risk `KL[N(m_o, S_oo) ‖ p̃(o)]` or `KL[N(m_x, S_xx) ‖ p̃(x)]`; utility
/// `= −risk − H[q(o)]` (see [`crate::planning::gaussian_efe`]). Needs
/// `N ≥ max(2·G, 2(n + m + 1))` samples. Standard errors: delete-a-group
/// jackknife over `G` groups (default [`JACKKNIFE_GROUPS`]; trajectory `i` in
/// group `i mod G`), which also covers the correlation of the terms across
/// the horizon. Cost per policy: `O(N H (n+m)²)` for the moments plus
/// `O(G H (n+m)³)` for the jackknife replicates.
#[derive(Debug, Clone, PartialEq)]
pub struct MomentMatched {
    /// Sample size and seeding.
    pub config: MonteCarloConfig,
    /// The preferred Gaussian over outcomes or states.
    pub preference: GaussianPreference,
    /// Jackknife groups `G ≥ 2` for the standard errors.
    pub groups: usize,
    /// Score the preference at the last step of the horizon only (RxInfer's
    /// mountain-car goal prior); other steps then contribute ambiguity and
    /// information gain but no risk.
    pub final_step_only: bool,
}

impl MomentMatched {
    /// A moment-matching evaluator.
    pub fn new(config: MonteCarloConfig, preference: GaussianPreference) -> Self {
        Self {
            config,
            preference,
            groups: JACKKNIFE_GROUPS,
            final_step_only: false,
        }
    }

    /// Applies the preference at the final step only (see the field docs).
    pub fn with_final_step_only(mut self, on: bool) -> Self {
        self.final_step_only = on;
        self
    }

    /// Sets the number of jackknife groups (fewer groups: cheaper, noisier SEs).
    pub fn with_jackknife_groups(mut self, groups: usize) -> Self {
        self.groups = groups;
        self
    }
}

/// Shifted sufficient statistics of `z` for one step and one group.
#[derive(Clone)]
struct Stats {
    n: f64,
    sum: DVector<f64>,
    outer: DMatrix<f64>,
}

impl Stats {
    fn zeros(d: usize) -> Self {
        Self {
            n: 0.0,
            sum: DVector::zeros(d),
            outer: DMatrix::zeros(d, d),
        }
    }
    fn add(&mut self, z: &DVector<f64>) {
        self.n += 1.0;
        self.sum += z;
        self.outer.ger(1.0, z, z, 1.0);
    }
    fn minus(&self, o: &Stats) -> Stats {
        Stats {
            n: self.n - o.n,
            sum: &self.sum - &o.sum,
            outer: &self.outer - &o.outer,
        }
    }
    /// Mean (of the shifted data) and unbiased covariance.
    fn moments(&self) -> (DVector<f64>, DMatrix<f64>) {
        let mean = &self.sum / self.n;
        let cov = (&self.outer - &mean * mean.transpose() * self.n) / (self.n - 1.0);
        (mean, (&cov + cov.transpose()) * 0.5)
    }
}

/// `[utility, info gain, ambiguity, risk]` of one step from its statistics.
fn step_terms(
    st: &Stats,
    shift: &DVector<f64>,
    n: usize,
    pref: Option<&GaussianPreference>,
    step: usize,
) -> Result<[f64; 4]> {
    let (mean, cov) = st.moments();
    let mean = mean + shift;
    let d = mean.len();
    let m = d - n;
    let sxx = cov.view((0, 0), (n, n)).clone_owned();
    let soo = cov.view((n, n), (m, m)).clone_owned();
    let sox = cov.view((n, 0), (m, n)).clone_owned();
    let singular = |what: &str| {
        Error::Numerical(format!(
            "moment-matched {what} is singular at step {step} (too few samples or deterministic components)"
        ))
    };
    let lxx = cholesky_lower(&sxx, "S_xx").map_err(|_| singular("state covariance"))?;
    let loo = cholesky_lower(&soo, "S_oo").map_err(|_| singular("observation covariance"))?;
    let w = lxx
        .solve_lower_triangular(&sox.transpose())
        .expect("positive diagonal");
    let cond = &soo - w.transpose() * &w;
    let cond = (&cond + cond.transpose()) * 0.5;
    let lc = cholesky_lower(&cond, "S_o|x")
        .map_err(|_| singular("conditional observation covariance"))?;
    let (ld_oo, ld_c) = (ln_det_from_cholesky(&loo), ln_det_from_cholesky(&lc));
    let k = m as f64 * (2.0 * PI * E).ln();
    let h_o = 0.5 * (k + ld_oo);
    let ambiguity = 0.5 * (k + ld_c);
    let info_gain = 0.5 * (ld_oo - ld_c);
    let risk = match pref {
        Some(GaussianPreference::Outcomes(p)) => {
            kl_from_cholesky(&mean.rows(n, m).clone_owned(), &loo, p)
        }
        Some(GaussianPreference::States(p)) => {
            kl_from_cholesky(&mean.rows(0, n).clone_owned(), &lxx, p)
        }
        None => 0.0,
    };
    Ok([-risk - h_o, info_gain, ambiguity, risk])
}

fn horizon_terms(
    stats: &[Stats],
    shifts: &[DVector<f64>],
    n: usize,
    pref: &GaussianPreference,
    final_step_only: bool,
) -> Result<Efe> {
    let mut total = Efe::default();
    let last = stats.len().saturating_sub(1);
    for (t, (st, sh)) in stats.iter().zip(shifts).enumerate() {
        let p = (!final_step_only || t == last).then_some(pref);
        let [u, ig, amb, _] = step_terms(st, sh, n, p, t)?;
        total.accumulate(&Efe::from_terms(u, ig, 0.0, amb));
    }
    Ok(total)
}

impl<M> PolicyEvaluator<M> for MomentMatched
where
    M: SampleModel<Action: Clone + Sync, State: Clone> + StateVector + ObservationVector,
{
    type Policy = ActionPlan<M::Action>;

    fn evaluate(
        &self,
        model: &M,
        belief: &M::Belief,
        policy: &Self::Policy,
        stream: u64,
    ) -> Result<Efe> {
        let n_samples = self.config.samples;
        let mut rng = self.config.rng(stream);
        let tr = sample_trajectories(model, belief, policy.actions(), n_samples, &mut rng)?;
        let n = model.state_vector(&tr.states[0][0]).len();
        let m = model.observation_vector(&tr.observations[0][0]).len();
        check_preference_dim(&self.preference, n, m)?;
        let g = self.groups;
        if g < 2 {
            return Err(Error::Config(format!(
                "the jackknife needs at least 2 groups, got {g}"
            )));
        }
        check_samples(n_samples, (2 * g).max(2 * (n + m + 1)), "moment matching")?;
        let h = policy.len();
        let mut shifts = Vec::with_capacity(h);
        let mut groups: Vec<Vec<Stats>> = vec![Vec::with_capacity(h); g];
        let mut totals = Vec::with_capacity(h);
        for t in 0..h {
            let (shift, per_group, tot) =
                step_stats(model, &tr.states[t], &tr.observations[t], n, m, g, t)?;
            for (k, s) in per_group.into_iter().enumerate() {
                groups[k].push(s);
            }
            totals.push(tot);
            shifts.push(shift);
        }
        let mut est = horizon_terms(&totals, &shifts, n, &self.preference, self.final_step_only)?;
        // Delete-a-group jackknife.
        let mut reps = Vec::with_capacity(g);
        for grp in &groups {
            let st: Vec<Stats> = totals.iter().zip(grp).map(|(a, b)| a.minus(b)).collect();
            reps.push(horizon_terms(
                &st,
                &shifts,
                n,
                &self.preference,
                self.final_step_only,
            )?);
        }
        est.std_error = Some(jackknife_std_error(&reps));
        Ok(est)
    }
}

/// Errors unless the preference has the dimension of what it scores
/// (outcomes: `m`, states: `n`).
fn check_preference_dim(pref: &GaussianPreference, n: usize, m: usize) -> Result<()> {
    match pref {
        GaussianPreference::Outcomes(p) if p.dim() != m => Err(Error::Shape {
            what: "outcome preference".into(),
            expected: format!("dimension {m}"),
            found: p.dim().to_string(),
        }),
        GaussianPreference::States(p) if p.dim() != n => Err(Error::Shape {
            what: "state preference".into(),
            expected: format!("dimension {n}"),
            found: p.dim().to_string(),
        }),
        _ => Ok(()),
    }
}

/// The statistics of step `t`'s samples `z = (x, o)`, shifted by the first
/// sample: the shift, the statistics of each of the `g` jackknife groups
/// (trajectory `i` in group `i mod g`) and their total. Errors on a
/// non-finite sample.
fn step_stats<M: StateVector + ObservationVector>(
    model: &M,
    states: &[M::State],
    observations: &[M::Observation],
    n: usize,
    m: usize,
    g: usize,
    t: usize,
) -> Result<(DVector<f64>, Vec<Stats>, Stats)> {
    let zs: Vec<DVector<f64>> = states
        .iter()
        .zip(observations)
        .map(|(x, o)| {
            let (xv, ov) = (model.state_vector(x), model.observation_vector(o));
            let mut z = DVector::zeros(n + m);
            z.rows_mut(0, n).copy_from(&xv);
            z.rows_mut(n, m).copy_from(&ov);
            z
        })
        .collect();
    if let Some((i, _)) = zs
        .iter()
        .enumerate()
        .find(|(_, z)| z.iter().any(|v| !v.is_finite()))
    {
        return Err(Error::Numerical(format!(
            "non-finite sampled state/observation at step {t}, trajectory {i}"
        )));
    }
    let shift = zs[0].clone();
    let mut per_group = vec![Stats::zeros(n + m); g];
    for (i, z) in zs.iter().enumerate() {
        per_group[i % g].add(&(z - &shift));
    }
    let mut tot = Stats::zeros(n + m);
    for s in &per_group {
        tot.n += s.n;
        tot.sum += &s.sum;
        tot.outer += &s.outer;
    }
    Ok((shift, per_group, tot))
}

/// Delete-a-group jackknife standard errors from the `G` replicates:
/// `√((G − 1)/G · Σ (θ_k − θ̄)²)` per term.
fn jackknife_std_error(reps: &[Efe]) -> EfeStdError {
    let se = |f: &dyn Fn(&Efe) -> f64| -> f64 {
        jackknife_se(&reps.iter().map(f).collect::<Vec<f64>>())
    };
    EfeStdError {
        total: se(&|e| e.total()),
        utility: se(&|e| e.utility),
        state_info_gain: se(&|e| e.state_info_gain),
        risk: se(&|e| e.risk),
        ambiguity: se(&|e| e.ambiguity),
    }
}
