//! The mountain-car agent (examples/mountain_car.rs) reaches the goal and
//! stays there, instead of stalling on the crest where full throttle only
//! balances gravity (x ≈ 0.42).

#[path = "../examples/common/mountain_car.rs"]
mod mountain_car;

use actinf::agent::Agent;
use actinf::belief::Gaussian;
use actinf::planning::Planner;
use actinf::planning::gaussian_efe::GaussianPreference;
use actinf::planning::monte_carlo::{MomentMatched, MonteCarloConfig};
use mountain_car::{Ekf, GOAL, physics, policies, standard_model};
use nalgebra::{DMatrix, dvector};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

/// Runs the example's agent from the true state `start` (the agent's prior is
/// centred there) for `steps` steps; returns the true positions.
///
/// The example's evaluator, with 2 jackknife groups instead of 10: the groups
/// only set the standard errors, which the planner does not read (G itself is
/// computed from all samples); both tests below drive bit-identical
/// trajectories with 2 or 10 groups (measured), in under half the time.
fn drive(start: [f64; 2], steps: usize) -> Vec<f64> {
    let mut model = standard_model();
    model.prior = Gaussian::new(dvector![start[0], start[1]], model.prior.cov().clone()).unwrap();
    let r = model.r.clone();
    let goal = Gaussian::new(
        dvector![GOAL[0], GOAL[1]],
        DMatrix::from_diagonal(&dvector![1e-2, 1.0]),
    )
    .unwrap();
    let evaluator = MomentMatched::new(
        MonteCarloConfig::new(20, 1).with_common_random_numbers(true),
        GaussianPreference::States(goal),
    )
    .with_jackknife_groups(2);
    let mut agent = Agent::new(model, Ekf, Planner::new(evaluator), policies(30), 7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut x = start;
    let mut ys = vec![x[0]];
    for _ in 0..steps {
        let (z0, z1): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        let o = dvector![x[0] + r[(0, 0)].sqrt() * z0, x[1] + r[(1, 1)].sqrt() * z1];
        let rec = agent.step(&o).unwrap();
        let (y, v) = physics(x[0], x[1], rec.action[0]);
        x = [y, v];
        ys.push(y);
    }
    ys
}

fn assert_reaches_and_holds(ys: &[f64], hold: usize) {
    let first = ys.iter().position(|y| (y - GOAL[0]).abs() < 0.02);
    assert!(
        first.is_some(),
        "never within 0.02 of the goal; max position {:.3}, final {:.3}",
        ys.iter().cloned().fold(f64::MIN, f64::max),
        ys[ys.len() - 1]
    );
    let tail = &ys[ys.len() - hold..];
    let worst = tail.iter().map(|y| (y - GOAL[0]).abs()).fold(0.0, f64::max);
    assert!(
        worst < 0.03,
        "does not stay at the goal: worst |x − 0.5| = {worst:.3} over the last {hold} steps"
    );
}

/// The car on its way up the right-hand hill after its swing (the state the
/// example's agent passes through at t ≈ 50): with push-then-hold plans only
/// it stalled at x ≈ 0.42; it must reach 0.5 and hold it.
#[test]
fn climbs_past_the_crest_and_holds_the_goal() {
    let ys = drive([-0.41, 0.0987], 36);
    assert_reaches_and_holds(&ys, 8);
}

/// The whole episode from rest in the valley (swing, climb, hold): the car
/// first comes within 0.02 of the goal at t = 71 and must hold it over the last 20 steps.
/// About 20 s in the dev profile (45 s with the example's 10 jackknife groups).
#[test]
fn full_episode_from_the_valley_reaches_the_goal() {
    let ys = drive([-0.5, 0.0], 100);
    assert!(
        ys.iter().cloned().fold(f64::MAX, f64::min) < -0.55,
        "no swing"
    );
    assert_reaches_and_holds(&ys, 20);
}
