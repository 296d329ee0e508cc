//! Learning the transition model `B` of a grid world by curiosity (parameter
//! information gain, "novelty"), then using it to reach a goal.
//!
//! The agent always knows where it is (`A` = identity) but starts with no idea what its
//! five actions (up, down, left, right, stay) do: Dirichlet counts `pB = 0.01` everywhere,
//! so `B = E[pB]` is uniform. After every move it updates `pB ← pB + q_t ⊗ q_{t−1} ⊗ u`
//! (pymdp's `update_state_likelihood_dirichlet`) and `B ← E[pB]`.
//!
//! Two explorers get the same budget of moves: a *curious* agent that picks actions by
//! expected free energy with novelty (pymdp's `use_param_info_gain`), and a *random* one.
//! Then each learned `B` is handed to a goal-seeking agent (preferences `C` = minus the
//! distance to the far corner).
//!
//! Run: `cargo run --example gridworld_learning [-- STEPS]`.

use actinf::agent::Agent;
use actinf::generative::discrete::{DiscreteModel, ModelSpec, Tensor};
use actinf::inference::discrete::Fpi;
use actinf::inference::discrete::learning::{Experience, LearningOptions, learn};
use actinf::inference::discrete::one_hot;
use actinf::planning::Planner;
use actinf::planning::discrete::{DiscretePolicy, EfeOptions, ExactEfe};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 4;
const MOVES: [(isize, isize, &str); 5] = [
    (-1, 0, "up"),
    (1, 0, "down"),
    (0, -1, "left"),
    (0, 1, "right"),
    (0, 0, "stay"),
];

fn true_next(s: usize, a: usize) -> usize {
    let (r, c) = ((s / N) as isize, (s % N) as isize);
    let (dr, dc, _) = MOVES[a];
    let r2 = (r + dr).clamp(0, N as isize - 1) as usize;
    let c2 = (c + dc).clamp(0, N as isize - 1) as usize;
    r2 * N + c2
}

/// A naive grid model: known `A`, uniform `B` from flat Dirichlet counts.
fn naive_model(goal_pref: bool) -> actinf::Result<DiscreteModel> {
    let ns = N * N;
    let mut a = Tensor::zeros(vec![ns, ns]);
    for s in 0..ns {
        a.set(&[s, s], 1.0);
    }
    let pb = Tensor::filled(vec![ns, ns, MOVES.len()], 0.01);
    let b = Tensor::filled(vec![ns, ns, MOVES.len()], 1.0 / ns as f64);
    let c = if goal_pref {
        (0..ns)
            .map(|s| -(((N - 1 - s / N) + (N - 1 - s % N)) as f64))
            .collect()
    } else {
        vec![0.0; ns]
    };
    let mut d = vec![0.0; ns];
    d[0] = 1.0;
    DiscreteModel::new(ModelSpec {
        a: vec![a],
        b: vec![b],
        c: Some(vec![Tensor::new(vec![ns], c)?]),
        d: Some(vec![d]),
        pb: Some(vec![pb]),
        ..Default::default()
    })
}

/// Columns `(s, a)` whose most likely next state is the true one, and the mean total
/// variation distance to the true `B`.
fn b_quality(b: &Tensor) -> (usize, f64) {
    let ns = N * N;
    let (mut right, mut tv) = (0, 0.0);
    for s in 0..ns {
        for a in 0..MOVES.len() {
            let col: Vec<f64> = (0..ns).map(|x| b.get(&[x, s, a])).collect();
            let best = (0..ns).fold(0, |k, x| if col[x] > col[k] { x } else { k });
            right += usize::from(best == true_next(s, a) && col[best] > 1.5 / ns as f64);
            tv += 0.5
                * (0..ns)
                    .map(|x| (col[x] - if x == true_next(s, a) { 1.0 } else { 0.0 }).abs())
                    .sum::<f64>();
        }
    }
    (right, tv / (ns * MOVES.len()) as f64)
}

fn learn_step(model: &mut DiscreteModel, s_prev: usize, s: usize, a: usize) -> actinf::Result<()> {
    let ns = N * N;
    let oh = |i: usize| {
        let mut v = vec![0.0; ns];
        v[i] = 1.0;
        vec![v]
    };
    let qs = [oh(s_prev), oh(s)];
    let obs = [one_hot(model, &[s_prev])?, one_hot(model, &[s])?];
    learn(
        model,
        Experience {
            qs: &qs,
            obs: &obs,
            actions: &[vec![a]],
        },
        &LearningOptions::default(),
    )
}

/// Explores for `steps` moves; returns the model with its learned `B` and a progress log.
fn explore(
    curious: bool,
    steps: usize,
    seed: u64,
) -> actinf::Result<(DiscreteModel, Vec<(usize, usize)>)> {
    let opts = EfeOptions {
        use_utility: false,
        use_param_info_gain: true,
        ..EfeOptions::default()
    };
    let model = naive_model(false)?;
    let policies = DiscretePolicy::enumerate(&model, 1)?;
    let planner = Planner::new(ExactEfe::new(opts)).with_gamma(16.0);
    // the agent's model is learned in place between steps (B changes as it learns)
    let mut agent = Agent::new(model, Fpi::default(), planner, policies, seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = 0;
    let mut log = Vec::new();
    for t in 0..steps {
        let a = if curious {
            agent.step(&vec![s])?.action[0]
        } else {
            rng.random_range(0..MOVES.len())
        };
        let s2 = true_next(s, a);
        learn_step(&mut agent.model, s, s2, a)?;
        s = s2;
        if (t + 1) % 20 == 0 {
            log.push((t + 1, b_quality(&agent.model.b[0]).0));
        }
    }
    Ok((agent.model, log))
}

/// Goal seeking from a given `B` (still learning): moves until the far corner or `max_steps`.
fn seek_goal(b: &Tensor, pb: &Tensor, max_steps: usize) -> actinf::Result<Option<usize>> {
    let mut model = naive_model(true)?;
    model.b = vec![b.clone()];
    model.pb = Some(vec![pb.clone()]);
    let policies = DiscretePolicy::enumerate(&model, 2)?;
    let planner = Planner::new(ExactEfe::default()).with_gamma(16.0);
    let mut agent = Agent::new(model, Fpi::default(), planner, policies, 1);
    let goal = N * N - 1;
    let mut s = 0;
    for t in 0..max_steps {
        if s == goal {
            return Ok(Some(t));
        }
        let step = agent.step(&vec![s])?;
        let s2 = true_next(s, step.action[0]);
        // it keeps learning while it seeks the goal
        learn_step(&mut agent.model, s, s2, step.action[0])?;
        s = s2;
    }
    Ok((s == goal).then_some(max_steps))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps: usize = std::env::args().nth(1).map_or(Ok(120), |x| x.parse())?;
    let cols = N * N * MOVES.len();
    println!(
        "{N}x{N} grid, 5 actions: {cols} (state, action) columns of B to learn from {steps} moves.\n"
    );
    let (curious, log_c) = explore(true, steps, 3)?;
    let (random, log_r) = explore(false, steps, 3)?;
    println!(
        "{:>6} | {:>22} | {:>22}",
        "moves", "curious: columns right", "random: columns right"
    );
    for ((t, c), (_, r)) in log_c.iter().zip(&log_r) {
        println!("{t:>6} | {c:>22} | {r:>22}");
    }
    let (qc, tvc) = b_quality(&curious.b[0]);
    let (qr, tvr) = b_quality(&random.b[0]);
    println!(
        "\nafter {steps} moves: curious {qc}/{cols} columns right (mean TV distance {tvc:.3}),"
    );
    println!("                   random  {qr}/{cols} columns right (mean TV distance {tvr:.3})");

    println!(
        "\nGoal seeking (far corner, C = -distance), 2-step policies, learning on the way, at most 60 moves:"
    );
    let naive = naive_model(false)?;
    for (name, m) in [
        ("naive B", &naive),
        ("random explorer's B", &random),
        ("curious explorer's B", &curious),
    ] {
        let pb = &m.pb.as_ref().expect("pB")[0];
        let r = seek_goal(&m.b[0], pb, 60)?;
        println!(
            "  {name:<22} {}",
            r.map_or("did not reach the goal".to_string(), |t| format!(
                "reached the goal in {t} moves"
            ))
        );
    }
    println!("  (the shortest path takes {} moves)", 2 * (N - 1));
    println!(
        "\nWhat to notice:
  * Novelty (parameter information gain) is highest for (state, action) pairs the agent
    has rarely tried, so the curious agent systematically tries new moves and learns many
    more columns of B than a random walker with the same budget.
  * Each observed transition adds one count to pB; B = E[pB] sharpens from uniform towards
    the true deterministic move. Nothing is learned about moves never tried.
  * A goal-directed agent is only as good as its model. Moves it has never tried still
    have a uniform B, which promises high state information gain (ln 16 nats) - far more
    than one step of progress towards the goal is worth - so it tries them first and learns
    on the way ('optimism under uncertainty'). The better the explored B, the fewer such
    detours before it walks to the goal."
    );
    Ok(())
}
