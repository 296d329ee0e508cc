//! End to end: the generic agent loop with the linear-Gaussian model, the
//! Kalman filter and either the closed-form or the Monte-Carlo EFE planner
//! steers a noisy 1-D point mass to its preferred observation.

use actinf::agent::{Agent, StepRecord};
use actinf::belief::Gaussian;
use actinf::generative::gaussian::LinearGaussian;
use actinf::generative::{GenerativeModel, SampleModel};
use actinf::inference::kalman::Kalman;
use actinf::planning::gaussian_efe::{GaussianEfe, GaussianPreference};
use actinf::planning::monte_carlo::{MomentMatched, MonteCarloConfig};
use actinf::planning::policies::action_grid;
use actinf::planning::{Planner, PolicyEvaluator};
use nalgebra::{DVector, dmatrix, dvector};
use rand::SeedableRng;

fn model() -> LinearGaussian {
    LinearGaussian::new(
        dmatrix![1.0],
        dmatrix![1.0],
        dmatrix![1.0],
        dmatrix![0.01],
        dmatrix![0.1],
        Gaussian::new(dvector![0.0], dmatrix![1.0]).unwrap(),
    )
    .unwrap()
}

fn drive<V>(evaluator: V) -> (f64, Vec<StepRecord<Gaussian, DVector<f64>>>)
where
    V: PolicyEvaluator<
            LinearGaussian,
            Policy = actinf::planning::policies::ActionPlan<DVector<f64>>,
        > + Sync,
{
    let m = model();
    let world = m.clone();
    let plans = action_grid(&[-1.0], &[1.0], 9, 3).unwrap();
    let mut agent = Agent::new(m, Kalman, Planner::new(evaluator), plans, 1);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let mut x = dvector![0.3];
    let mut rec = Vec::new();
    for _ in 0..15 {
        let o = world.sample_observation(&x, &mut rng);
        let step = agent.step(&o).unwrap();
        rec.push(step.clone());
        x = world.sample_transition(&x, &step.action, &mut rng);
    }
    (x[0], rec)
}

#[test]
fn closed_form_and_monte_carlo_agents_reach_the_goal() {
    let goal = Gaussian::new(dvector![3.0], dmatrix![0.1]).unwrap();
    let exact = GaussianEfe::new(GaussianPreference::Outcomes(goal.clone()));
    let mc = MomentMatched::new(
        MonteCarloConfig::new(200, 3).with_common_random_numbers(true),
        GaussianPreference::Outcomes(goal),
    );
    for (label, (x, rec)) in [("closed form", drive(exact)), ("Monte Carlo", drive(mc))] {
        assert!((x - 3.0).abs() < 0.6, "{label}: final position {x}");
        assert_eq!(rec.len(), 15);
        // Every step's complexity is KL[q(x_t) ‖ prior], the prior being the
        // model's at t = 0 and the prediction from the last belief and action
        // after, by the 1-D Gaussian formula.
        let m = model();
        let mut prior = m.prior();
        for s in &rec {
            let (mq, vq) = (s.belief.mean()[0], s.belief.cov()[(0, 0)]);
            let (mp, vp) = (prior.mean()[0], prior.cov()[(0, 0)]);
            let kl = 0.5 * ((vp / vq).ln() + (vq + (mq - mp).powi(2)) / vp - 1.0);
            let c = s.free_energy.complexity;
            assert!(
                kl > 1e-3 && (c - kl).abs() < 1e-10,
                "{label} t={}: complexity {c}, KL {kl}",
                s.t
            );
            assert!(s.free_energy.total().is_finite());
            prior = m.predict(&s.belief, &s.action).unwrap();
        }
        // Early on the agent pushes toward the goal at full speed.
        assert_eq!(rec[0].action[0], 1.0, "{label}");
    }
}

#[test]
fn model_prior_is_the_first_prior() {
    let m = model();
    let agent = Agent::new(
        m.clone(),
        Kalman,
        Planner::new(GaussianEfe::new(GaussianPreference::Outcomes(
            Gaussian::new(dvector![0.0], dmatrix![1.0]).unwrap(),
        ))),
        action_grid(&[-1.0], &[1.0], 3, 1).unwrap(),
        0,
    );
    assert_eq!(agent.prior(), &m.prior());
}
