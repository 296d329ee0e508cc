//! Mountain car, planned by Monte-Carlo expected free energy.
//!
//! Physics as in RxInfer's active-inference mountain-car example: engine force
//! `0.04·tanh(a)`, friction `−0.1·v`, and the published gravity profile
//! (`0.05(−2y − 1)` left of 0, a flattening hill to the right). The engine is
//! weaker than the slope: pushing right at full throttle stalls near y ≈ −0.1.
//! The agent holds a Gaussian belief over (position, velocity), updates it with
//! an extended Kalman filter and scores "push, brake, hold" plans (engine
//! level l₁ for k₁ steps, then a swing at full throttle, or a braking level
//! for k₂ steps and the level that balances gravity at the goal) by the
//! moment-matched Monte-Carlo EFE of paper 003, eq. 12 (KL of predicted
//! states to the goal N([0.5, 0], ·) + observation ambiguity).
//!
//! Run: `cargo run --release --example mountain_car [out.svg]`
//! (default `out/mountain_car.svg`).

#[path = "common/mountain_car.rs"]
mod mountain_car;
#[path = "common/svg.rs"]
mod svg;

use mountain_car::{ENGINE_FORCE_LIMIT, Ekf, GOAL, physics, policies, standard_model};

use actinf::agent::Agent;
use actinf::belief::Gaussian;
use actinf::planning::Planner;
use actinf::planning::gaussian_efe::GaussianPreference;
use actinf::planning::monte_carlo::{MomentMatched, MonteCarloConfig};
use actinf::{Error, Result};
use nalgebra::{DMatrix, dvector};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

const SAMPLES: usize = 20;

fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/mountain_car.svg".into());
    let steps = 100;
    let horizon = 30;
    let model = standard_model();
    let r = model.r.clone();
    let start = model.prior.mean().clone();
    // Preferred states: position 0.5 ± 0.1, velocity loosely around 0.
    let goal = Gaussian::new(
        dvector![GOAL[0], GOAL[1]],
        DMatrix::from_diagonal(&dvector![1e-2, 1.0]),
    )?;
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
        let rec = agent.step(&o)?;
        if t == 0 {
            first_g = Some(rec.efe.clone());
        }
        let a = rec.action[0];
        let (y, v) = physics(x[0], x[1], a);
        x = [y, v];
        ai_y.push(y);
        ai_v.push(v);
        ai_a.push(ENGINE_FORCE_LIMIT * a.tanh());
        if reached.is_none() && (y - GOAL[0]).abs() < 0.02 {
            reached = Some(t + 1);
        }
    }
    let elapsed = t0.elapsed().as_secs_f64();

    println!(
        "Mountain car (RxInfer physics: engine 0.04·tanh(a), friction 0.1, gravity profile of the example)"
    );
    println!(
        "start (-0.5, 0), goal position {} — {} plans × {SAMPLES} trajectories × horizon {horizon}",
        GOAL[0],
        plans.len()
    );
    println!();
    let naive_max = naive_y.iter().cloned().fold(f64::MIN, f64::max);
    println!(
        "naive full throttle : max position {naive_max:.3}, final {:.3}  → {}",
        naive_y[steps],
        if naive_max >= GOAL[0] - 0.05 {
            "reached"
        } else {
            "FAILS (engine weaker than the slope)"
        }
    );
    match reached {
        Some(t) => println!(
            "MC-EFE agent        : within 0.02 of the goal at t = {t}, final position {:.3}, velocity {:.4}",
            ai_y[steps], ai_v[steps]
        ),
        None => println!(
            "MC-EFE agent        : did not reach the goal (final {:.3})",
            ai_y[steps]
        ),
    }
    let tail = &ai_y[steps - 19..];
    println!(
        "                      mean |x − goal| over the last 20 steps: {:.4}",
        tail.iter().map(|y| (y - GOAL[0]).abs()).sum::<f64>() / tail.len() as f64
    );
    let min_y = ai_y.iter().cloned().fold(f64::MAX, f64::min);
    println!(
        "                      first swung back to {min_y:.3} (away from the goal) to gain momentum"
    );
    if let Some(g) = first_g {
        let best_right = (0..plans.len())
            .filter(|i| {
                plans[*i].actions()[0][0] > 0.0 && plans[*i].actions().iter().all(|a| a[0] > 0.0)
            })
            .map(|i| g[i])
            .fold(f64::INFINITY, f64::min);
        let best = g.iter().cloned().fold(f64::INFINITY, f64::min);
        println!();
        println!(
            "At t = 0: best G over all plans = {best:.1} nats; best plan that only pushes right: {best_right:.1} nats."
        );
    }
    println!(
        "planning time {elapsed:.2} s for {steps} steps ({:.0} sampled transitions/s)",
        (steps * plans.len() * SAMPLES * horizon) as f64 / elapsed
    );
    svg::write_panels(
        &out,
        &[
            svg::Panel {
                title: "position",
                series: vec![
                    svg::Series {
                        label: "naive full throttle",
                        colour: "#d62728",
                        values: &naive_y,
                    },
                    svg::Series {
                        label: "MC-EFE agent",
                        colour: "#1f77b4",
                        values: &ai_y,
                    },
                ],
                hlines: vec![(GOAL[0], "goal"), (-0.5, "start")],
            },
            svg::Panel {
                title: "velocity",
                series: vec![
                    svg::Series {
                        label: "naive full throttle",
                        colour: "#d62728",
                        values: &naive_v,
                    },
                    svg::Series {
                        label: "MC-EFE agent",
                        colour: "#1f77b4",
                        values: &ai_v,
                    },
                ],
                hlines: vec![(0.0, "0")],
            },
            svg::Panel {
                title: "engine force of the agent",
                series: vec![svg::Series {
                    label: "0.04·tanh(a)",
                    colour: "#2ca02c",
                    values: &ai_a,
                }],
                hlines: vec![(0.0, "0")],
            },
        ],
    )
    .map_err(|e| Error::io(&out, e))?;
    println!("traces written to {out}");
    println!();
    println!("What to notice: pushing right looks best over the first few steps (it moves toward");
    println!("the goal), but summed over the horizon the plans that first back up the left hill");
    println!(
        "have a lower expected free energy, so the agent swings. On the right-hand slope every"
    );
    println!("position is an unstable equilibrium of the engine level that balances it, so the");
    println!("plans must be able to brake: with push-then-hold plans only, every plan that pushes");
    println!("now overshoots within the horizon, the agent keeps choosing plans that push later,");
    println!(
        "and it stalls at x ≈ 0.42 where full throttle just balances gravity. The planner never"
    );
    println!("linearised the physics: it only sampled futures from the model.");
    Ok(())
}
