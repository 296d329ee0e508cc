//! Convergence of the generic Monte-Carlo EFE estimators to the closed forms:
//! within 3 standard errors, and the error shrinking like 1/√N, on the
//! linear-Gaussian model and on a small categorical model written here.

use actinf::Result;
use actinf::belief::{Categorical, Entropy, Gaussian};
use actinf::generative::gaussian::LinearGaussian;
use actinf::generative::{GenerativeModel, LikelihoodEntropy, LogLikelihood, SampleModel};
use actinf::planning::gaussian_efe::{GaussianEfe, GaussianPreference, HorizonBelief};
use actinf::planning::monte_carlo::{MomentMatched, MonteCarloConfig, SampleBased};
use actinf::planning::policies::{ActionPlan, all_sequences};
use actinf::planning::{Efe, PolicyEvaluator};
use nalgebra::{DMatrix, DVector, dmatrix, dvector};
use rand::Rng;
use rand::distr::Distribution;

fn lg() -> LinearGaussian {
    LinearGaussian::new(
        dmatrix![1.0, 0.3; -0.2, 0.9],
        dmatrix![0.0; 0.4],
        dmatrix![1.0, 0.0; 0.3, 1.0],
        dmatrix![0.05, 0.01; 0.01, 0.04],
        dmatrix![0.2, 0.03; 0.03, 0.1],
        Gaussian::new(dvector![0.2, -0.1], dmatrix![0.5, 0.1; 0.1, 0.3]).unwrap(),
    )
    .unwrap()
}

fn plan() -> ActionPlan<DVector<f64>> {
    ActionPlan::sequence(vec![dvector![1.0], dvector![-0.5], dvector![0.3]]).unwrap()
}

fn terms(e: &Efe) -> [(&'static str, f64); 5] {
    [
        ("G", e.total()),
        ("utility", e.utility),
        ("info gain", e.state_info_gain),
        ("ambiguity", e.ambiguity),
        ("risk", e.risk),
    ]
}

fn ses(e: &Efe) -> [f64; 5] {
    let s = e.std_error.expect("standard errors");
    [s.total, s.utility, s.state_info_gain, s.ambiguity, s.risk]
}

fn assert_within_3se(est: &Efe, exact: &Efe, label: &str) {
    est.check_consistency(1e-9).unwrap();
    for ((name, v), ((_, x), se)) in terms(est).iter().zip(terms(exact).iter().zip(ses(est))) {
        assert!(se >= 0.0 && se.is_finite(), "{label} {name}: se {se}");
        // A term that is constant across samples (the ambiguity of a constant
        // sensor) has a zero standard error: then it must agree to rounding.
        assert!(
            (v - x).abs() < 3.0 * se + 1e-12 * x.abs().max(1.0),
            "{label} {name}: estimate {v} vs closed form {x}, se {se}"
        );
    }
}

#[test]
fn moment_matched_matches_closed_form_on_linear_gaussian() {
    let m = lg();
    let q = m.prior();
    let out_pref = Gaussian::new(dvector![1.0, 0.0], dmatrix![0.3, 0.0; 0.0, 0.6]).unwrap();
    let st_pref = Gaussian::new(dvector![0.5, 0.5], dmatrix![0.4, 0.1; 0.1, 0.4]).unwrap();
    for pref in [
        GaussianPreference::Outcomes(out_pref),
        GaussianPreference::States(st_pref),
    ] {
        let exact = GaussianEfe::new(pref.clone())
            .with_horizon_belief(HorizonBelief::OpenLoop)
            .evaluate(&m, &q, &plan(), 0)
            .unwrap();
        let mc = MomentMatched::new(MonteCarloConfig::new(4000, 1), pref);
        let est = mc.evaluate(&m, &q, &plan(), 3).unwrap();
        assert_within_3se(&est, &exact, "moment-matched");
    }
}

#[test]
fn sample_based_matches_closed_form_on_linear_gaussian() {
    let m = lg();
    let q = m.prior();
    let pref = Gaussian::new(dvector![1.0, 0.0], dmatrix![0.3, 0.0; 0.0, 0.6]).unwrap();
    let exact = GaussianEfe::new(GaussianPreference::Outcomes(pref.clone()))
        .with_horizon_belief(HorizonBelief::OpenLoop)
        .evaluate(&m, &q, &plan(), 0)
        .unwrap();
    let est = SampleBased::new(MonteCarloConfig::new(1500, 2), pref)
        .evaluate(&m, &q, &plan(), 0)
        .unwrap();
    assert_within_3se(&est, &exact, "sample-based");
}

/// RMS error of G over `reps` seeds at sample size `n`, and the mean reported SE.
fn rms_error<E: PolicyEvaluator<M>, M: GenerativeModel>(
    make: impl Fn(usize, u64) -> E,
    model: &M,
    belief: &M::Belief,
    policy: &E::Policy,
    exact: f64,
    n: usize,
    reps: u64,
) -> (f64, f64) {
    let mut sq = 0.0;
    let mut se = 0.0;
    for s in 0..reps {
        let e = make(n, 100 + s).evaluate(model, belief, policy, 0).unwrap();
        sq += (e.total() - exact).powi(2);
        se += e.std_error.unwrap().total;
    }
    ((sq / reps as f64).sqrt(), se / reps as f64)
}

fn assert_root_n(label: &str, small: (f64, f64), large: (f64, f64)) {
    // N grows 4×: the error and the standard error should both shrink ~2×.
    let err_ratio = small.0 / large.0;
    let se_ratio = small.1 / large.1;
    assert!(
        (1.7..2.3).contains(&se_ratio),
        "{label}: SE ratio {se_ratio} ({small:?} → {large:?})"
    );
    assert!(
        (1.3..3.0).contains(&err_ratio),
        "{label}: RMS error ratio {err_ratio} ({small:?} → {large:?})"
    );
    // The reported SE is an honest estimate of the actual error.
    for (rms, se) in [small, large] {
        assert!(
            rms < 1.6 * se && rms > 0.6 * se,
            "{label}: rms {rms} vs se {se}"
        );
    }
}

#[test]
fn linear_gaussian_error_shrinks_like_inverse_root_n() {
    let m = lg();
    let q = m.prior();
    let pref = GaussianPreference::Outcomes(
        Gaussian::new(dvector![1.0, 0.0], dmatrix![0.3, 0.0; 0.0, 0.6]).unwrap(),
    );
    let exact = GaussianEfe::new(pref.clone())
        .with_horizon_belief(HorizonBelief::OpenLoop)
        .evaluate(&m, &q, &plan(), 0)
        .unwrap()
        .total();
    let make = |n, seed| MomentMatched::new(MonteCarloConfig::new(n, seed), pref.clone());
    let small = rms_error(make, &m, &q, &plan(), exact, 400, 40);
    let large = rms_error(make, &m, &q, &plan(), exact, 1600, 40);
    assert_root_n("moment-matched", small, large);
}

// ---------------------------------------------------------------------------
// A tiny categorical model, written here as a user would (the full discrete
// engine lives elsewhere): 3 states, 2 actions, 3 outcomes.

struct Tiny {
    a: [[f64; 3]; 3],      // a[o][s] = p(o | s)
    b: [[[f64; 3]; 3]; 2], // b[u][s'][s] = p(s' | s, u)
}

fn tiny() -> Tiny {
    Tiny {
        a: [[0.8, 0.1, 0.3], [0.15, 0.7, 0.3], [0.05, 0.2, 0.4]],
        b: [
            [[0.9, 0.1, 0.0], [0.1, 0.8, 0.2], [0.0, 0.1, 0.8]],
            [[0.1, 0.0, 0.7], [0.8, 0.2, 0.0], [0.1, 0.8, 0.3]],
        ],
    }
}

impl GenerativeModel for Tiny {
    type State = usize;
    type Observation = usize;
    type Action = usize;
    type Belief = Categorical;
    type ObservationBelief = Categorical;
    fn prior(&self) -> Categorical {
        Categorical::new(vec![0.5, 0.3, 0.2]).unwrap()
    }
    fn predict(&self, q: &Categorical, u: &usize) -> Result<Categorical> {
        let p = q.probs();
        Categorical::new(
            (0..3)
                .map(|s2| (0..3).map(|s| self.b[*u][s2][s] * p[s]).sum())
                .collect(),
        )
    }
    fn predict_observation(&self, q: &Categorical) -> Result<Categorical> {
        let p = q.probs();
        Categorical::new(
            (0..3)
                .map(|o| (0..3).map(|s| self.a[o][s] * p[s]).sum())
                .collect(),
        )
    }
}

impl SampleModel for Tiny {
    fn sample_state<R: Rng + ?Sized>(&self, q: &Categorical, rng: &mut R) -> usize {
        q.sample(rng)
    }
    fn sample_transition<R: Rng + ?Sized>(&self, s: &usize, u: &usize, rng: &mut R) -> usize {
        Categorical::new((0..3).map(|s2| self.b[*u][s2][*s]).collect())
            .unwrap()
            .sample(rng)
    }
    fn sample_observation<R: Rng + ?Sized>(&self, s: &usize, rng: &mut R) -> usize {
        Categorical::new((0..3).map(|o| self.a[o][*s]).collect())
            .unwrap()
            .sample(rng)
    }
    fn check_action(&self, u: &usize) -> Result<()> {
        if *u >= 2 {
            return Err(actinf::Error::OutOfRange {
                what: "action".into(),
                index: *u,
                bound: 2,
            });
        }
        Ok(())
    }
}

impl LikelihoodEntropy for Tiny {
    fn likelihood_entropy(&self, s: &usize) -> f64 {
        Categorical::new((0..3).map(|o| self.a[o][*s]).collect())
            .unwrap()
            .entropy()
    }
}

impl LogLikelihood for Tiny {
    fn ln_likelihood(&self, o: &usize, s: &usize) -> f64 {
        self.a[*o][*s].ln()
    }
}

/// The exact open-loop EFE of a plan, by enumeration.
fn tiny_exact(m: &Tiny, plan: &ActionPlan<usize>, pref: &Categorical) -> Efe {
    let mut q = m.prior();
    let mut total = Efe::default();
    for u in plan.actions() {
        q = m.predict(&q, u).unwrap();
        let qo = m.predict_observation(&q).unwrap();
        let utility: f64 = qo
            .probs()
            .iter()
            .zip(pref.ln_probs())
            .map(|(a, b)| a * b)
            .sum();
        let amb: f64 = (0..3)
            .map(|s| q.probs()[s] * m.likelihood_entropy(&s))
            .sum();
        total.accumulate(&Efe::from_terms(utility, qo.entropy() - amb, 0.0, amb));
    }
    total
}

#[test]
fn sample_based_matches_enumeration_on_a_categorical_model() {
    let m = tiny();
    let pref = Categorical::new(vec![0.7, 0.2, 0.1]).unwrap();
    let q = m.prior();
    for (k, plan) in all_sequences(&[0usize, 1], 2).unwrap().iter().enumerate() {
        let exact = tiny_exact(&m, plan, &pref);
        let est = SampleBased::new(MonteCarloConfig::new(2000, 9), pref.clone())
            .evaluate(&m, &q, plan, k as u64)
            .unwrap();
        assert_within_3se(&est, &exact, &format!("categorical plan {k}"));
    }
    // Bad actions are typed errors, not panics.
    let bad = ActionPlan::repeat(5usize, 2).unwrap();
    assert!(
        SampleBased::new(MonteCarloConfig::new(10, 1), pref)
            .evaluate(&m, &q, &bad, 0)
            .is_err()
    );
}

#[test]
fn categorical_error_shrinks_like_inverse_root_n() {
    let m = tiny();
    let pref = Categorical::new(vec![0.7, 0.2, 0.1]).unwrap();
    let plan = ActionPlan::sequence(vec![1usize, 0, 1]).unwrap();
    let exact = tiny_exact(&m, &plan, &pref).total();
    let make = |n, seed| SampleBased::new(MonteCarloConfig::new(n, seed), pref.clone());
    let q = m.prior();
    let small = rms_error(make, &m, &q, &plan, exact, 150, 40);
    let large = rms_error(make, &m, &q, &plan, exact, 600, 40);
    assert_root_n("sample-based categorical", small, large);
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let m = lg();
    let pref = GaussianPreference::Outcomes(
        Gaussian::new(dvector![1.0, 0.0], DMatrix::identity(2, 2)).unwrap(),
    );
    let plans = actinf::planning::policies::action_grid(&[-1.0], &[1.0], 5, 3).unwrap();
    let mm = MomentMatched::new(MonteCarloConfig::new(200, 5), pref);
    let sb = SampleBased::new(
        MonteCarloConfig::new(100, 5),
        Gaussian::new(dvector![1.0, 0.0], DMatrix::identity(2, 2)).unwrap(),
    );
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                (
                    mm.evaluate_all(&m, &m.prior(), &plans).unwrap(),
                    sb.evaluate_all(&m, &m.prior(), &plans).unwrap(),
                )
            })
    };
    let (a1, b1) = run(1);
    let (a2, b2) = run(2);
    assert_eq!(a1, a2);
    assert_eq!(b1, b2);
    // Different streams give different samples; the same stream repeats exactly.
    assert_ne!(
        a1[0].total(),
        mm.evaluate(&m, &m.prior(), &plans[0], 1).unwrap().total()
    );
    assert_eq!(a1[0], mm.evaluate(&m, &m.prior(), &plans[0], 0).unwrap());
}

#[test]
fn final_step_only_preference_scores_risk_at_the_horizon() {
    let m = lg();
    let q = m.prior();
    let pref = GaussianPreference::States(
        Gaussian::new(dvector![0.5, 0.5], dmatrix![0.4, 0.1; 0.1, 0.4]).unwrap(),
    );
    let trace = GaussianEfe::new(pref.clone())
        .with_horizon_belief(HorizonBelief::OpenLoop)
        .trace(&m, &q, &plan())
        .unwrap();
    let last_risk = trace.last().unwrap().efe.risk;
    let ambiguity: f64 = trace.iter().map(|s| s.efe.ambiguity).sum();
    let info_gain: f64 = trace.iter().map(|s| s.efe.state_info_gain).sum();
    let est = MomentMatched::new(MonteCarloConfig::new(4000, 4), pref)
        .with_final_step_only(true)
        .evaluate(&m, &q, &plan(), 0)
        .unwrap();
    est.check_consistency(1e-9).unwrap();
    let se = est.std_error.unwrap();
    assert!(
        (est.risk - last_risk).abs() < 3.0 * se.risk,
        "{} vs {last_risk}",
        est.risk
    );
    assert!((est.ambiguity - ambiguity).abs() < 3.0 * se.ambiguity);
    assert!((est.state_info_gain - info_gain).abs() < 3.0 * se.state_info_gain);
    assert!((est.total() - (last_risk + ambiguity)).abs() < 3.0 * se.total);
}
