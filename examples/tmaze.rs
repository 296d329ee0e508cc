//! The classic epistemic T-maze (Friston et al. 2015, *Active inference and epistemic
//! value*; pymdp's T-maze demo), run through the generic `actinf::agent::Agent` loop.
//!
//! A rat starts in the centre of a T-shaped maze. One arm (left or right — the hidden
//! *context*) holds a reward with probability 0.98; the other punishes with the same
//! probability. A cue at the bottom of the T reveals the context. The rat prefers reward
//! (`C = +3`) and dislikes punishment (`C = −3`).
//!
//! Run: `cargo run --example tmaze [-- SEED]` — prints the belief trajectory and writes
//! `out/tmaze.svg`.

use actinf::agent::Agent;
use actinf::generative::SampleModel;
use actinf::generative::discrete::{DiscreteModel, ModelSpec, Tensor};
use actinf::inference::discrete::Fpi;
use actinf::planning::Planner;
use actinf::planning::discrete::sophisticated::{SophisticatedOptions, sophisticated_search};
use actinf::planning::discrete::{DiscretePolicy, ExactEfe};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const LOC: [&str; 4] = ["centre", "left", "right", "cue"];
const REW: [&str; 3] = ["none", "reward", "punish"];
const CUE: [&str; 2] = ["says-left", "says-right"];

/// Locations {centre, left arm, right arm, cue} × contexts {left rewarded, right rewarded}.
/// Modalities: location (identity), reward (none / reward / punish), cue (left / right).
fn tmaze_model(p_reward: f64, c_reward: f64) -> actinf::Result<DiscreteModel> {
    let (nl, nc) = (4, 2);
    let mut a_loc = Tensor::zeros(vec![nl, nl]);
    for l in 0..nl {
        a_loc.set(&[l, l], 1.0);
    }
    let mut a_rew = Tensor::zeros(vec![3, nl, nc]);
    let mut a_cue = Tensor::filled(vec![2, nl, nc], 0.5);
    for c in 0..nc {
        a_rew.set(&[0, 0, c], 1.0);
        a_rew.set(&[0, 3, c], 1.0);
        for arm in [1, 2] {
            let good = arm == 1 + c; // context 0: left (1) rewarded; context 1: right (2)
            let p = if good { p_reward } else { 1.0 - p_reward };
            a_rew.set(&[1, arm, c], p);
            a_rew.set(&[2, arm, c], 1.0 - p);
        }
        a_cue.set(&[c, 3, c], 1.0);
        a_cue.set(&[1 - c, 3, c], 0.0);
    }
    // action a moves to location a from anywhere; the context never changes
    let mut b_loc = Tensor::zeros(vec![nl, nl, nl]);
    for a in 0..nl {
        for l in 0..nl {
            b_loc.set(&[a, l, a], 1.0);
        }
    }
    let b_ctx = Tensor::new(vec![nc, nc, 1], vec![1.0, 0.0, 0.0, 1.0])?;
    DiscreteModel::new(ModelSpec {
        a: vec![a_loc, a_rew, a_cue],
        b: vec![b_loc, b_ctx],
        c: Some(vec![
            Tensor::zeros(vec![4]),
            Tensor::new(vec![3], vec![0.0, c_reward, -c_reward])?,
            Tensor::zeros(vec![2]),
        ]),
        d: Some(vec![vec![1.0, 0.0, 0.0, 0.0], vec![0.5, 0.5]]),
        a_dependencies: Some(vec![vec![0], vec![0, 1], vec![0, 1]]),
        ..Default::default()
    })
}

/// One step of a trial.
struct Row {
    t: usize,
    /// True location.
    at: usize,
    /// Observation (location, reward, cue).
    obs: Vec<usize>,
    /// q(context = left rewarded).
    q_left: f64,
    /// Posterior over location.
    q_loc: Vec<f64>,
    /// Chosen move (target location).
    action: usize,
    /// Variational free energy of the belief update.
    f: f64,
    /// Largest policy probability.
    best_q: f64,
}

struct Trial {
    rows: Vec<Row>,
    context: usize,
}

fn run_trial(model: &DiscreteModel, seed: u64, steps: usize) -> actinf::Result<Trial> {
    let mut world_rng = ChaCha8Rng::seed_from_u64(seed);
    let context = if rand::Rng::random::<f64>(&mut world_rng) < 0.5 {
        0
    } else {
        1
    };
    let mut state = vec![0, context];
    let planner = Planner::new(ExactEfe::default()).with_gamma(16.0);
    let policies = DiscretePolicy::enumerate(model, 2)?;
    let mut agent = Agent::new(model.clone(), Fpi::default(), planner, policies, seed);
    let mut rows = Vec::new();
    for t in 0..steps {
        let obs = model.sample_observation(&state, &mut world_rng);
        let step = agent.step(&obs)?;
        let q = step.belief.factors();
        let best_q = step.q_pi.iter().copied().fold(0.0, f64::max);
        rows.push(Row {
            t,
            at: state[0],
            obs,
            q_left: q[1].probs()[0],
            q_loc: q[0].probs().to_vec(),
            action: step.action[0],
            f: step.free_energy.total(),
            best_q,
        });
        state = model.sample_transition(&state, &step.action, &mut world_rng);
    }
    Ok(Trial { rows, context })
}

/// Hand-written SVG: q(context = left) over time and the location posterior as a heat map.
fn write_svg(path: &std::path::Path, trial: &Trial) -> std::io::Result<()> {
    let (w, h) = (640.0, 360.0);
    let (x0, x1, y0, y1) = (70.0, 600.0, 40.0, 200.0);
    let n = trial.rows.len();
    let xs = |t: usize| x0 + (x1 - x0) * t as f64 / (n.max(2) - 1) as f64;
    let ys = |p: f64| y1 - (y1 - y0) * p;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    s += &format!(
        "<text x=\"{x0}\" y=\"22\" font-size=\"14\">T-maze: belief that the LEFT arm is rewarded (true: {})</text>\n",
        if trial.context == 0 { "left" } else { "right" }
    );
    s += &format!("<line x1=\"{x0}\" y1=\"{y1}\" x2=\"{x1}\" y2=\"{y1}\" stroke=\"black\"/>\n");
    s += &format!("<line x1=\"{x0}\" y1=\"{y0}\" x2=\"{x0}\" y2=\"{y1}\" stroke=\"black\"/>\n");
    for p in [0.0, 0.5, 1.0] {
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{p:.1}</text>\n",
            x0 - 6.0,
            ys(p) + 4.0
        );
    }
    let pts: Vec<String> = trial
        .rows
        .iter()
        .map(|r| format!("{:.1},{:.1}", xs(r.t), ys(r.q_left)))
        .collect();
    s += &format!(
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"2.5\"/>\n",
        pts.join(" ")
    );
    for r in &trial.rows {
        s += &format!(
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"#1f77b4\"/>\n<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">t={} go {}</text>\n",
            xs(r.t),
            ys(r.q_left),
            xs(r.t),
            y1 + 18.0,
            r.t,
            LOC[r.action]
        );
    }
    // heat map of q(location) after each observation
    let (hy, cell) = (245.0, 22.0);
    s += &format!(
        "<text x=\"{x0}\" y=\"{}\">posterior over location</text>\n",
        hy - 8.0
    );
    for (l, name) in LOC.iter().enumerate() {
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{name}</text>\n",
            x0 - 6.0,
            hy + cell * l as f64 + 15.0
        );
        for r in &trial.rows {
            let v = r.q_loc[l];
            let shade = (255.0 * (1.0 - v)).round() as u8;
            s += &format!(
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"40\" height=\"{}\" fill=\"rgb({shade},{shade},255)\" stroke=\"#ccc\"/>\n",
                xs(r.t) - 20.0,
                hy + cell * l as f64,
                cell - 2.0
            );
        }
    }
    s += "</svg>\n";
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = path.with_extension("svg.tmp");
    std::fs::write(&tmp, s)?;
    std::fs::rename(&tmp, path)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seed: u64 = std::env::args().nth(1).map_or(Ok(7), |s| s.parse())?;
    let model = tmaze_model(0.98, 3.0)?;
    let trial = run_trial(&model, seed, 4)?;
    println!(
        "Epistemic T-maze (seed {seed}); the rewarded arm is {}.",
        LOC[1 + trial.context]
    );
    println!("Policies: every pair of moves (16), gamma = 16, deterministic action selection.\n");
    println!(
        "{:>2}  {:<7} {:<28} {:>14} {:>8} {:>9} {:>7}",
        "t", "at", "observation (loc, rew, cue)", "q(left rewd)", "max q_pi", "F", "action"
    );
    for r in &trial.rows {
        // the cue modality is a coin flip away from the cue location: show it only there
        let cue = if r.obs[0] == 3 {
            CUE[r.obs[2]]
        } else {
            "(noise)"
        };
        let o = format!("{}, {}, {}", LOC[r.obs[0]], REW[r.obs[1]], cue);
        println!(
            "{:>2}  {:<7} {:<28} {:>14.4} {:>8.3} {:>9.4} {:>7}",
            r.t, LOC[r.at], o, r.q_left, r.best_q, r.f, LOC[r.action]
        );
    }
    let path = std::path::Path::new("out/tmaze.svg");
    write_svg(path, &trial)?;
    println!("\nwrote {}", path.display());

    // many trials: how often does the agent check the cue first, and get rewarded?
    let n = 200;
    let (mut cue_first, mut rewarded) = (0, 0);
    for k in 0..n {
        let tr = run_trial(&model, 1000 + k, 3)?;
        cue_first += usize::from(tr.rows[0].action == 3);
        rewarded += usize::from(tr.rows[2].obs[1] == 1);
    }
    println!(
        "\nover {n} seeded trials: cue visited first in {cue_first}, reward at t=2 in {rewarded}"
    );
    let tree = sophisticated_search(&model, &model.d, &SophisticatedOptions::with_depth(3))?;
    let g = tree.efe();
    println!(
        "sophisticated inference (depth 3, {} nodes) at t=0: G(centre, left, right, cue) = {:.2}, {:.2}, {:.2}, {:.2} -> go {}",
        tree.nodes,
        g[0],
        g[1],
        g[2],
        g[3],
        LOC[tree.best_action()[0]]
    );
    println!(
        "\nWhat to notice:
  * At t=0 the reward is equally likely to be left or right: going to an arm is a gamble
    (expected utility 0). The cue has no reward value, yet the agent goes there first:
    its expected free energy is lowest because it resolves uncertainty about the context
    (epistemic value, about ln 2 nats).
  * At t=1 the cue collapses q(left rewarded) to ~0 or ~1 - the jump in the plot.
  * From then on the agent is certain, and pragmatic value (C = +3 for reward) takes it to
    the rewarded arm, where it stays.
  * F is the surprise -ln p(o) of each observation (exact Bayes, one state per factor
    given the location). It stays near ln 2 because away from the cue the cue modality is
    a coin flip; in the rewarded arm the reward adds only -ln 0.98.
  * Sophisticated inference looks further ahead ('if I see the cue, then I will ...'), so it
    values the cue even more than the fixed 2-step policies do."
    );
    Ok(())
}
