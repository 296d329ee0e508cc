//! Mountain car, planned by Monte-Carlo expected free energy.
//!
//! Physics as in RxInfer's active-inference mountain-car example: engine force
//! `0.04·tanh(a)`, friction `−0.1·v`, and the published gravity profile
//! (`0.05(−2y − 1)` left of 0, a flattening hill to the right). The engine is
//! weaker than the slope: pushing right at full throttle stalls near y ≈ −0.1.
//! The agent holds a Gaussian belief over (position, velocity), updates it with
//! an extended Kalman filter and scores two-phase plans ("push a₁ for K steps,
//! then a₂") by the moment-matched Monte-Carlo EFE of paper 003, eq. 12
//! (KL of predicted states to the goal N([0.5, 0], ·) + observation ambiguity).
//!
//! Run: `cargo run --release --example mountain_car [out.svg]`
//! (default `out/mountain_car.svg`).

#[path = "common/svg.rs"]
mod svg;

use actinf::agent::Agent;
use actinf::belief::{Gaussian, KlDivergence};
use actinf::generative::{GenerativeModel, ObservationVector, SampleModel, StateVector};
use actinf::inference::{FreeEnergy, Inference, Posterior};
use actinf::planning::Planner;
use actinf::planning::gaussian_efe::GaussianPreference;
use actinf::planning::monte_carlo::{MomentMatched, MonteCarloConfig};
use actinf::planning::policies::ActionPlan;
use actinf::{Error, Result};
use nalgebra::{DMatrix, DVector, dvector};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

const ENGINE_FORCE_LIMIT: f64 = 0.04;
const FRICTION: f64 = 0.1;
const GOAL: [f64; 2] = [0.5, 0.0];
const SAMPLES: usize = 40;

/// Horizontal gravity component (RxInfer's `Fg`).
fn gravity(y: f64) -> f64 {
    if y < 0.0 {
        0.05 * (-2.0 * y - 1.0)
    } else {
        let q = 1.0 + 5.0 * y * y;
        0.05 * (-q.powf(-0.5) - y * y * q.powf(-1.5) - y.powi(4) / 16.0)
    }
}

/// One step: `v' = v + Fg(y) − 0.1 v + 0.04 tanh(a)`, `y' = y + v'`.
fn physics(y: f64, v: f64, a: f64) -> (f64, f64) {
    let v2 = v + gravity(y) - FRICTION * v + ENGINE_FORCE_LIMIT * a.tanh();
    (y + v2, v2)
}

/// The agent's model: the physics plus small Gaussian process noise, and a
/// noisy sensor `o = x + v`.
struct MountainCar {
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    prior: Gaussian,
}

impl GenerativeModel for MountainCar {
    type State = DVector<f64>;
    type Observation = DVector<f64>;
    type Action = DVector<f64>;
    type Belief = Gaussian;
    type ObservationBelief = Gaussian;

    fn prior(&self) -> Gaussian {
        self.prior.clone()
    }

    /// Extended-Kalman prediction: the mean through the physics, the
    /// covariance through its Jacobian (gravity slope by central difference).
    fn predict(&self, b: &Gaussian, u: &DVector<f64>) -> Result<Gaussian> {
        self.check_action(u)?;
        let (y, v) = (b.mean()[0], b.mean()[1]);
        let (y2, v2) = physics(y, v, u[0]);
        let h = 1e-6;
        let dg = (gravity(y + h) - gravity(y - h)) / (2.0 * h);
        let dv_dy = dg;
        let dv_dv = 1.0 - FRICTION;
        let j = DMatrix::from_row_slice(2, 2, &[1.0 + dv_dy, dv_dv, dv_dy, dv_dv]);
        let cov = &j * b.cov() * j.transpose() + &self.q;
        Gaussian::new(dvector![y2, v2], (&cov + cov.transpose()) * 0.5)
    }

    fn predict_observation(&self, b: &Gaussian) -> Result<Gaussian> {
        Gaussian::new(b.mean().clone(), b.cov() + &self.r)
    }
}

impl SampleModel for MountainCar {
    fn sample_state<R: Rng + ?Sized>(&self, b: &Gaussian, rng: &mut R) -> DVector<f64> {
        use rand::distr::Distribution;
        b.sample(rng)
    }
    fn sample_transition<R: Rng + ?Sized>(
        &self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        rng: &mut R,
    ) -> DVector<f64> {
        let (y, v) = physics(x[0], x[1], u[0]);
        let (z0, z1): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        dvector![y + self.q[(0, 0)].sqrt() * z0, v + self.q[(1, 1)].sqrt() * z1]
    }
    fn sample_observation<R: Rng + ?Sized>(&self, x: &DVector<f64>, rng: &mut R) -> DVector<f64> {
        let (z0, z1): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        dvector![x[0] + self.r[(0, 0)].sqrt() * z0, x[1] + self.r[(1, 1)].sqrt() * z1]
    }
    fn check_action(&self, u: &DVector<f64>) -> Result<()> {
        if u.len() != 1 || !u[0].is_finite() {
            return Err(Error::InvalidValue {
                what: "mountain-car action".into(),
                index: "[0]".into(),
                value: format!("{u:?}"),
                reason: "one finite engine command".into(),
            });
        }
        Ok(())
    }
}

impl StateVector for MountainCar {
    fn state_vector(&self, s: &DVector<f64>) -> DVector<f64> {
        s.clone()
    }
}
impl ObservationVector for MountainCar {
    fn observation_vector(&self, o: &DVector<f64>) -> DVector<f64> {
        o.clone()
    }
}

/// Kalman update for the identity sensor `o = x + v`, with its free-energy ledger.
struct Ekf;

impl Inference<MountainCar> for Ekf {
    fn infer(&self, m: &MountainCar, prior: &Gaussian, o: &DVector<f64>) -> Result<Posterior<Gaussian>> {
        let s = prior.cov() + &m.r;
        let k = prior.cov() * s.clone().try_inverse().ok_or(Error::Numerical("S".into()))?;
        let mean = prior.mean() + &k * (o - prior.mean());
        let cov = (DMatrix::identity(2, 2) - &k) * prior.cov();
        let post = Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)?;
        let noise = Gaussian::new(o.clone(), m.r.clone())?;
        let complexity = post.kl_divergence(prior)?;
        // E_q ln N(o; x, R) = −cross-entropy of q against N(o, R).
        let accuracy = -post.cross_entropy(&noise)?;
        Ok(Posterior { belief: post, free_energy: FreeEnergy { complexity, accuracy }, iterations: 1 })
    }
}

/// Two-phase plans: engine level l₁ for K steps, then l₂ for the rest of the
/// horizon (levels are `tanh(a)`; the executed action is the first one, so l₁
/// comes from a fine grid that lets the car hold position on the slope).
fn policies(horizon: usize) -> Vec<ActionPlan<DVector<f64>>> {
    let action = |l: f64| dvector![(l.clamp(-0.995, 0.995)).atanh()];
    let mut out = Vec::new();
    for l1 in [-1.0, -0.5, 0.0, 0.5, 0.8, 0.9, 0.93, 0.95, 1.0] {
        for k in [1, 2, 4, 8, 16] {
            for l2 in [-1.0, 0.0, 0.93, 1.0] {
                let mut seq = vec![action(l1); k];
                seq.resize(horizon, action(l2));
                out.push(ActionPlan::sequence(seq).expect("non-empty"));
            }
        }
    }
    out
}

fn main() -> Result<()> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "out/mountain_car.svg".into());
    let steps = 100;
    let horizon = 30;
    let r = DMatrix::from_diagonal(&dvector![1e-4, 1e-6]);
    let start = dvector![-0.5, 0.0];
    let model = MountainCar {
        q: DMatrix::from_diagonal(&dvector![1e-6, 1e-7]),
        r: r.clone(),
        prior: Gaussian::new(start.clone(), DMatrix::from_diagonal(&dvector![1e-4, 1e-6]))?,
    };
    // Preferred states: position 0.5 ± 0.1, velocity loosely around 0.
    let goal = Gaussian::new(dvector![GOAL[0], GOAL[1]], DMatrix::from_diagonal(&dvector![1e-2, 1.0]))?;
    let evaluator = MomentMatched::new(
        MonteCarloConfig::new(SAMPLES, 1).with_common_random_numbers(true),
        GaussianPreference::States(goal),
    )
    .with_jackknife_groups(10);
    let plans = policies(horizon);
    let mut agent = Agent::new(model, Ekf, Planner::new(evaluator), plans.clone(), 7);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let sense = |x: &[f64; 2], rng: &mut rand_chacha::ChaCha8Rng| {
        let (z0, z1): (f64, f64) = (rng.sample(StandardNormal), rng.sample(StandardNormal));
        dvector![x[0] + r[(0, 0)].sqrt() * z0, x[1] + r[(1, 1)].sqrt() * z1]
    };

    // Naive: full throttle to the right.
    let mut x = [start[0], start[1]];
    let (mut naive_y, mut naive_v) = (vec![x[0]], vec![x[1]]);
    for _ in 0..steps {
        let (y, v) = physics(x[0], x[1], 100.0);
        x = [y, v];
        naive_y.push(y);
        naive_v.push(v);
    }

    // Active inference.
    let mut x = [start[0], start[1]];
    let (mut ai_y, mut ai_v, mut ai_a) = (vec![x[0]], vec![x[1]], Vec::new());
    let mut first_g = None;
    let mut reached = None;
    let t0 = std::time::Instant::now();
    for t in 0..steps {
        let o = sense(&x, &mut rng);
        let rec = agent.step(&o, &mut [])?;
        if t == 0 {
            first_g = Some(rec.efe.clone());
        }
        let a = rec.action[0];
        let (y, v) = physics(x[0], x[1], a);
        x = [y, v];
        ai_y.push(y);
        ai_v.push(v);
        ai_a.push(ENGINE_FORCE_LIMIT * a.tanh());
        if reached.is_none() && (y - GOAL[0]).abs() < 0.1 {
            reached = Some(t + 1);
        }
    }
    let elapsed = t0.elapsed().as_secs_f64();

    println!("Mountain car (RxInfer physics: engine 0.04·tanh(a), friction 0.1, gravity profile of the example)");
    println!("start (-0.5, 0), goal position {} — {} plans × {SAMPLES} trajectories × horizon {horizon}", GOAL[0], plans.len());
    println!();
    let naive_max = naive_y.iter().cloned().fold(f64::MIN, f64::max);
    println!("naive full throttle : max position {naive_max:.3}, final {:.3}  → {}", naive_y[steps],
        if naive_max >= GOAL[0] - 0.05 { "reached" } else { "FAILS (engine weaker than the slope)" });
    match reached {
        Some(t) => println!("MC-EFE agent        : within 0.1 of the goal at t = {t}, final position {:.3}, velocity {:.4}", ai_y[steps], ai_v[steps]),
        None => println!("MC-EFE agent        : did not reach the goal (final {:.3})", ai_y[steps]),
    }
    let min_y = ai_y.iter().cloned().fold(f64::MAX, f64::min);
    println!("                      first swung back to {min_y:.3} (away from the goal) to gain momentum");
    if let Some(g) = first_g {
        let best_right = (0..plans.len()).filter(|i| plans[*i].actions()[0][0] > 0.0 && plans[*i].actions().iter().all(|a| a[0] > 0.0))
            .map(|i| g[i]).fold(f64::INFINITY, f64::min);
        let best = g.iter().cloned().fold(f64::INFINITY, f64::min);
        println!();
        println!("At t = 0: best G over all plans = {best:.1} nats; best plan that only pushes right: {best_right:.1} nats.");
    }
    println!("planning time {elapsed:.2} s for {steps} steps ({:.0} sampled transitions/s)",
        (steps * plans.len() * SAMPLES * horizon) as f64 / elapsed);
    svg::write_panels(&out, &[
        svg::Panel { title: "position", series: vec![
            svg::Series { label: "naive full throttle", colour: "#d62728", values: &naive_y },
            svg::Series { label: "MC-EFE agent", colour: "#1f77b4", values: &ai_y }],
            hlines: vec![(GOAL[0], "goal"), (-0.5, "start")] },
        svg::Panel { title: "velocity", series: vec![
            svg::Series { label: "naive full throttle", colour: "#d62728", values: &naive_v },
            svg::Series { label: "MC-EFE agent", colour: "#1f77b4", values: &ai_v }],
            hlines: vec![(0.0, "0")] },
        svg::Panel { title: "engine force of the agent", series: vec![
            svg::Series { label: "0.04·tanh(a)", colour: "#2ca02c", values: &ai_a }],
            hlines: vec![(0.0, "0")] },
    ]).map_err(|e| Error::io(&out, e))?;
    println!("traces written to {out}");
    println!();
    println!("What to notice: the pushing-right plans look best for the first few steps (they move");
    println!("toward the goal), but summed over the horizon the plans that first back up the left hill");
    println!("reach the goal state and stay there, so their expected free energy is lower. Planning");
    println!("through sampled futures — no linearisation of the physics — finds the swing.");
    Ok(())
}
