//! "Look before you move": a linear-Gaussian point mass whose epistemic term
//! visibly changes its behaviour.
//!
//! A point in the plane moves by velocity commands (`x' = x + u + w`). It does
//! not know where it starts (prior N(0, I)). Its position sensor is sharp only
//! near a beacon, `R(x) = diag(0.01 + 4(1 − exp(−‖x − beacon‖²/(2·0.7²))))`
//! (standard deviation 0.1 at the beacon, 2 far away). It prefers to *observe*
//! itself at the goal. Both agents filter with the moment-matched Kalman update
//! (`R = E_q[R(x)]`, [`ExpectedNoiseKalman`]) and plan with the closed-form
//! linear-Gaussian EFE, rolling the belief forward with anticipated
//! observations (so a look, once taken in the plan, is not valued again):
//!
//! * the **full EFE** agent, `G = −utility − information gain`;
//! * a **pragmatic-only** agent, `G = −utility`, with the epistemic term removed.
//!
//! Two defects made the epistemic agent end farther from the goal than the
//! pragmatic one (0.62 vs 0.33) before: (1) with open-loop rollouts the
//! belief never absorbs the anticipated readings, so every step spent at the
//! beacon was credited with the same information gain again and some
//! episodes parked there; (2) the plug-in filter read the sensor at the
//! believed position, `R(μ)`, so a belief that was only *probably* near the
//! beacon treated a poor reading as sharp and became over-confident.
//!
//! [`ExpectedNoiseKalman`]: actinf::inference::kalman::ExpectedNoiseKalman
//!
//! Run: `cargo run --release --example look_before_move [out.svg]`
//! (default `out/look_before_move.svg`).

#[path = "common/look_before_move.rs"]
mod look_before_move;
#[path = "common/svg.rs"]
mod svg;

use actinf::{Error, Result};
use look_before_move::{BEACON, GOAL, HORIZON, PragmaticOnly, STEPS, full_efe, policies, run};

fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/look_before_move.svg".into());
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
                run(full_efe()?, seed)?
            } else {
                run(PragmaticOnly(full_efe()?), seed)?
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
        "term ½ ln det S − ½ ln det R. The full-EFE agent bends toward the beacon while it is"
    );
    println!(
        "uncertain, because that is where an observation is worth the most; once a reading is"
    );
    println!("anticipated in the plan, further looks are worth little, so it moves on to the goal");
    println!(
        "with a tighter belief and ends closer to it. Try SENSOR_FAR_VAR, SENSOR_RANGE, PREF_VAR"
    );
    println!("and HORIZON (examples/common/look_before_move.rs) to see the trade-off move.");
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
