//! The "look before you move" point mass, shared by the example and its test.
#![allow(dead_code)]

use actinf::Result;
use actinf::agent::Agent;
use actinf::belief::Gaussian;
use actinf::generative::gaussian::{LinearGaussian, ObservationNoise};
use actinf::generative::{GenerativeModel, SampleModel};
use actinf::inference::kalman::ExpectedNoiseKalman;
use actinf::planning::gaussian_efe::{GaussianEfe, GaussianPreference, HorizonBelief};
use actinf::planning::policies::ActionPlan;
use actinf::planning::{Efe, Planner, PolicyEvaluator};
use nalgebra::{DMatrix, DVector, dvector};
use rand::SeedableRng;

pub const BEACON: [f64; 2] = [2.0, 1.5];
pub const GOAL: [f64; 2] = [4.0, 0.0];
pub const STEPS: usize = 24;
pub const HORIZON: usize = 6;
pub const SENSOR_BASE_VAR: f64 = 0.01;
pub const SENSOR_FAR_VAR: f64 = 1.0;
pub const SENSOR_RANGE: f64 = 0.7;
pub const PREF_VAR: f64 = 3.0;

/// The full-EFE evaluator with the information gain dropped: `G = −utility`.
pub struct PragmaticOnly(pub GaussianEfe);

impl PolicyEvaluator<LinearGaussian> for PragmaticOnly {
    type Policy = ActionPlan<DVector<f64>>;
    fn evaluate(&self, m: &LinearGaussian, b: &Gaussian, p: &Self::Policy, s: u64) -> Result<Efe> {
        let e = self.0.evaluate(m, b, p, s)?;
        // risk + ambiguity view: risk' = −utility − ambiguity keeps the ledger consistent.
        Ok(Efe::from_terms(e.utility, 0.0, 0.0, e.ambiguity))
    }
}

pub fn model() -> Result<LinearGaussian> {
    let noise = ObservationNoise::beacon_saturating_diag(
        dvector![SENSOR_BASE_VAR, SENSOR_BASE_VAR],
        dvector![SENSOR_FAR_VAR, SENSOR_FAR_VAR],
        dvector![BEACON[0], BEACON[1]],
        SENSOR_RANGE,
        2,
        2,
    )?;
    LinearGaussian::with_noise(
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2) * 1e-3,
        noise,
        Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2))?,
    )
}

/// Two-phase plans over 17 moves (stay + 8 compass directions at speeds 0.5
/// and 0.15): move m₁ for K steps, then m₂ for the rest of the horizon. The
/// slow moves let an agent that knows where it is stop close to the goal.
pub fn policies() -> Vec<ActionPlan<DVector<f64>>> {
    let mut moves = vec![dvector![0.0, 0.0]];
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::FRAC_PI_4;
        moves.push(dvector![0.5 * a.cos(), 0.5 * a.sin()]);
        moves.push(dvector![0.15 * a.cos(), 0.15 * a.sin()]);
    }
    let mut out = Vec::new();
    for m1 in &moves {
        for k in 1..=HORIZON {
            for m2 in &moves {
                if k == HORIZON && m2 != &moves[0] {
                    continue;
                }
                let mut seq = vec![m1.clone(); k];
                seq.resize(HORIZON, m2.clone());
                out.push(ActionPlan::sequence(seq).expect("non-empty"));
            }
        }
    }
    out
}

/// One episode's outcome.
pub struct Episode {
    /// True positions, start included.
    pub path: Vec<[f64; 2]>,
    /// Final distance to the goal.
    pub final_error: f64,
    /// Closest approach to the beacon.
    pub closest_to_beacon: f64,
    /// `√tr Σ` of the last posterior.
    pub belief_sd: f64,
    /// Distance of the final belief mean to the true position.
    pub belief_error: f64,
}

/// The preference: observe yourself at the goal, `N(goal, PREF_VAR·I)`.
pub fn preference() -> Result<Gaussian> {
    Gaussian::new(
        dvector![GOAL[0], GOAL[1]],
        DMatrix::identity(2, 2) * PREF_VAR,
    )
}

/// The full-EFE evaluator of both agents (the pragmatic one wraps it):
/// closed form, with anticipated observation updates over the horizon.
pub fn full_efe() -> Result<GaussianEfe> {
    Ok(
        GaussianEfe::new(GaussianPreference::Outcomes(preference()?))
            .with_horizon_belief(HorizonBelief::Anticipated),
    )
}

pub fn run<V>(evaluator: V, seed: u64) -> Result<Episode>
where
    V: PolicyEvaluator<LinearGaussian, Policy = ActionPlan<DVector<f64>>> + Sync,
{
    let m = model()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // The true start is drawn from the agent's own prior.
    let mut x = m.sample_state(&m.prior(), &mut rng);
    let world = m.clone();
    let mut agent = Agent::new(
        m,
        ExpectedNoiseKalman,
        Planner::new(evaluator),
        policies(),
        seed,
    );
    let mut path = vec![[x[0], x[1]]];
    let mut belief_sd = 0.0;
    for _ in 0..STEPS {
        let o = world.sample_observation(&x, &mut rng);
        let rec = agent.step(&o)?;
        belief_sd = rec.belief.cov().trace().sqrt();
        x = world.sample_transition(&x, &rec.action, &mut rng);
        path.push([x[0], x[1]]);
    }
    let belief_error = (agent.prior().mean() - &x).norm();
    let dist = |p: &[f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    Ok(Episode {
        final_error: dist(path.last().expect("non-empty"), GOAL),
        closest_to_beacon: path
            .iter()
            .map(|p| dist(p, BEACON))
            .fold(f64::INFINITY, f64::min),
        path,
        belief_sd,
        belief_error,
    })
}
