//! "Look before you move": a linear-Gaussian point mass whose epistemic term
//! visibly changes its behaviour.
//!
//! A point in the plane moves by velocity commands (`x' = x + u + w`). It does
//! not know where it starts (prior N(0, I)). Its position sensor is sharp only
//! near a beacon, `R(x) = diag(0.01 + 4(1 − exp(−‖x − beacon‖²/(2·0.7²))))`
//! (standard deviation 0.1 at the beacon, 2 far away). It prefers to *observe*
//! itself at the goal. Two agents plan with the closed-form linear-Gaussian EFE
//! (open-loop rollout: no anticipated observations, so only the
//! epistemic term can value information):
//!
//! * the **full EFE** agent, `G = −utility − information gain`;
//! * a **pragmatic-only** agent, `G = −utility`, with the epistemic term removed.
//!
//! Run: `cargo run --release --example look_before_move [out.svg]`
//! (default `out/look_before_move.svg`).

#[path = "common/svg.rs"]
mod svg;

use actinf::agent::Agent;
use actinf::belief::Gaussian;
use actinf::generative::gaussian::{LinearGaussian, ObservationNoise};
use actinf::generative::{GenerativeModel, SampleModel};
use actinf::inference::kalman::Kalman;
use actinf::planning::gaussian_efe::{GaussianEfe, GaussianPreference, HorizonBelief};
use actinf::planning::policies::ActionPlan;
use actinf::planning::{Efe, Planner, PolicyEvaluator};
use actinf::{Error, Result};
use nalgebra::{DMatrix, DVector, dvector};
use rand::SeedableRng;

const BEACON: [f64; 2] = [2.0, 1.5];
const GOAL: [f64; 2] = [4.0, 0.0];
const STEPS: usize = 24;
const HORIZON: usize = 6;
const SENSOR_BASE_VAR: f64 = 0.01;
const SENSOR_FAR_VAR: f64 = 1.0;
const SENSOR_RANGE: f64 = 0.7;
const PREF_VAR: f64 = 4.0;

/// The full-EFE evaluator with the information gain dropped: `G = −utility`.
struct PragmaticOnly(GaussianEfe);

impl PolicyEvaluator<LinearGaussian> for PragmaticOnly {
    type Policy = ActionPlan<DVector<f64>>;
    fn evaluate(&self, m: &LinearGaussian, b: &Gaussian, p: &Self::Policy, s: u64) -> Result<Efe> {
        let e = self.0.evaluate(m, b, p, s)?;
        // risk + ambiguity view: risk' = −utility − ambiguity keeps the ledger consistent.
        Ok(Efe::from_terms(e.utility, 0.0, 0.0, e.ambiguity))
    }
}

fn model() -> Result<LinearGaussian> {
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

/// Two-phase plans over 9 moves (stay + 8 compass directions, speed 0.5):
/// move m₁ for K steps, then m₂ for the rest of the horizon.
fn policies() -> Vec<ActionPlan<DVector<f64>>> {
    let mut moves = vec![dvector![0.0, 0.0]];
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::FRAC_PI_4;
        moves.push(dvector![0.5 * a.cos(), 0.5 * a.sin()]);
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

struct Episode {
    path: Vec<[f64; 2]>,
    final_error: f64,
    closest_to_beacon: f64,
    belief_sd: f64,
    belief_error: f64,
}

fn run<V>(evaluator: V, seed: u64) -> Result<Episode>
where
    V: PolicyEvaluator<LinearGaussian, Policy = ActionPlan<DVector<f64>>> + Sync,
{
    let m = model()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // The true start is drawn from the agent's own prior.
    let mut x = m.sample_state(&m.prior(), &mut rng);
    let world = m.clone();
    let mut agent = Agent::new(m, Kalman, Planner::new(evaluator), policies(), seed);
    let mut path = vec![[x[0], x[1]]];
    let mut belief_sd = 0.0;
    for _ in 0..STEPS {
        let o = world.sample_observation(&x, &mut rng);
        let rec = agent.step(&o, &mut [])?;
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

fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/look_before_move.svg".into());
    let goal = Gaussian::new(
        dvector![GOAL[0], GOAL[1]],
        DMatrix::identity(2, 2) * PREF_VAR,
    )?;
    let full = || {
        GaussianEfe::new(GaussianPreference::Outcomes(goal.clone()))
            .with_horizon_belief(HorizonBelief::OpenLoop)
    };
    let episodes: u64 = std::env::var("EPISODES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    let mut summary = Vec::new();
    let mut example_paths = Vec::new();
    for (label, epistemic) in [("full EFE", true), ("pragmatic only", false)] {
        let (mut err, mut near, mut sd, mut berr) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for seed in 0..episodes {
            let ep = if epistemic {
                run(full(), seed)?
            } else {
                run(PragmaticOnly(full()), seed)?
            };
            err.push(ep.final_error);
            near.push(ep.closest_to_beacon);
            sd.push(ep.belief_sd);
            berr.push(ep.belief_error);
            if seed == 0 {
                example_paths.push((label, ep.path));
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let (me, se) = actinf::math::mean_and_std_error(&err);
        summary.push((label, me, se, mean(&near), mean(&sd), mean(&berr)));
    }
    println!(
        "Look before you move — point mass, sensor sharp near the beacon at {BEACON:?}, goal {GOAL:?}"
    );
    println!(
        "{episodes} episodes × {STEPS} steps, {} two-phase plans, horizon {HORIZON}",
        policies().len()
    );
    println!();
    println!(
        "{:<16} {:>22} {:>18} {:>16} {:>16}",
        "agent", "final |x − goal| ± se", "closest to beacon", "belief sd", "|belief − x|"
    );
    for (label, me, se, near, sd, be) in &summary {
        println!("{label:<16} {me:>14.3} ± {se:.3} {near:>18.3} {sd:>16.3} {be:>16.3}");
    }
    for (label, path) in &example_paths {
        let pts: Vec<String> = path
            .iter()
            .step_by(2)
            .map(|p| format!("({:.1},{:.1})", p[0], p[1]))
            .collect();
        println!("episode 0, {label:<14}: {}", pts.join(" "));
    }
    println!();
    println!("What to notice: the only difference between the two agents is the information-gain");
    println!(
        "term ½ ln det S − ½ ln det R, yet their paths differ: the full-EFE agent bends toward"
    );
    println!(
        "the beacon (closest approach ~0.3 vs ~1.6) while it is uncertain, because that is where"
    );
    println!(
        "an observation is worth the most, and it ends with a tighter belief. Looking is not free:"
    );
    println!(
        "the detour costs steps, some episodes linger at the beacon (open-loop EFE keeps valuing"
    );
    println!("its sharp sensor), and the Kalman filter's plug-in R(μ) is optimistic near a sharp");
    println!(
        "sensor (|belief − x| above the belief sd), so its final error to the goal is not smaller"
    );
    println!(
        "here. Try SENSOR_FAR_VAR, SENSOR_RANGE, PREF_VAR and HORIZON to see the trade-off move."
    );
    let xs: Vec<Vec<f64>> = example_paths
        .iter()
        .map(|(_, p)| p.iter().map(|q| q[0]).collect())
        .collect();
    let ys: Vec<Vec<f64>> = example_paths
        .iter()
        .map(|(_, p)| p.iter().map(|q| q[1]).collect())
        .collect();
    svg::write_panels(
        &out,
        &[
            svg::Panel {
                title: "x position (episode 0)",
                series: vec![
                    svg::Series {
                        label: example_paths[0].0,
                        colour: "#1f77b4",
                        values: &xs[0],
                    },
                    svg::Series {
                        label: example_paths[1].0,
                        colour: "#d62728",
                        values: &xs[1],
                    },
                ],
                hlines: vec![(GOAL[0], "goal x"), (BEACON[0], "beacon x")],
            },
            svg::Panel {
                title: "y position (episode 0)",
                series: vec![
                    svg::Series {
                        label: example_paths[0].0,
                        colour: "#1f77b4",
                        values: &ys[0],
                    },
                    svg::Series {
                        label: example_paths[1].0,
                        colour: "#d62728",
                        values: &ys[1],
                    },
                ],
                hlines: vec![(GOAL[1], "goal y"), (BEACON[1], "beacon y")],
            },
        ],
    )
    .map_err(|e| Error::io(&out, e))?;
    println!("paths written to {out}");
    Ok(())
}
