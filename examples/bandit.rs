//! Explore or exploit? A two-armed bandit with a hint (after Smith, Friston & Whyte 2022,
//! *A step-by-step tutorial on active inference*, the "explore–exploit" task).
//!
//! One arm pays out with probability 0.8, the other with 0.2; which one is the hidden
//! context. Before choosing, the agent may ask for a hint that names the better arm.
//! Asking costs time: an arm chosen at once pays on two steps, an arm chosen after the
//! hint on one. Arms are absorbing (once chosen, the agent stays).
//! Preferences: win = `rs` (the "risk-seeking" stake), loss = −1.
//!
//! The example sweeps `rs` and compares two planners driven by the same generic
//! `actinf::agent::Agent` loop: pymdp-style enumeration of 2-step policies, and
//! sophisticated inference (tree search over actions *and* outcomes, depth 2).
//!
//! Run: `cargo run --example bandit [-- TRIALS]`.

use actinf::agent::Agent;
use actinf::generative::SampleModel;
use actinf::generative::discrete::{DiscreteModel, ModelSpec, Tensor};
use actinf::inference::discrete::Fpi;
use actinf::planning::discrete::sophisticated::{Aggregation, SophisticatedOptions};
use actinf::planning::discrete::{DiscretePolicy, ExactEfe, SophisticatedEvaluator};
use actinf::planning::{ActionSelection, Planner, PolicyEvaluator};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const START: usize = 0;
const HINT: usize = 1;

/// Factors: choice state {start, hint, left arm, right arm} × context {left better, right
/// better}. Modalities: hint {none, says-left, says-right}, reward {none, loss, win},
/// where-am-I (identity of the choice state).
fn bandit(rs: f64, p_win: f64) -> actinf::Result<DiscreteModel> {
    let (ns, nc) = (4, 2);
    let mut a_hint = Tensor::zeros(vec![3, ns, nc]);
    let mut a_rew = Tensor::zeros(vec![3, ns, nc]);
    let mut a_loc = Tensor::zeros(vec![ns, ns]);
    for s in 0..ns {
        a_loc.set(&[s, s], 1.0);
        for c in 0..nc {
            if s == HINT {
                a_hint.set(&[1 + c, s, c], 1.0);
            } else {
                a_hint.set(&[0, s, c], 1.0);
            }
            if s >= 2 {
                let good = s - 2 == c;
                let p = if good { p_win } else { 1.0 - p_win };
                a_rew.set(&[2, s, c], p);
                a_rew.set(&[1, s, c], 1.0 - p);
            } else {
                a_rew.set(&[0, s, c], 1.0);
            }
        }
    }
    // from start or hint, action a goes to state a; arms are absorbing
    let mut b = Tensor::zeros(vec![ns, ns, ns]);
    for s in 0..ns {
        for a in 0..ns {
            let next = if s >= 2 { s } else { a };
            b.set(&[next, s, a], 1.0);
        }
    }
    let b_ctx = Tensor::new(vec![nc, nc, 1], vec![1.0, 0.0, 0.0, 1.0])?;
    DiscreteModel::new(ModelSpec {
        a: vec![a_hint, a_rew, a_loc],
        b: vec![b, b_ctx],
        c: Some(vec![
            Tensor::zeros(vec![3]),
            Tensor::new(vec![3], vec![0.0, -1.0, rs])?,
            Tensor::zeros(vec![ns]),
        ]),
        d: Some(vec![vec![1.0, 0.0, 0.0, 0.0], vec![0.5, 0.5]]),
        a_dependencies: Some(vec![vec![0, 1], vec![0, 1], vec![0]]),
        ..Default::default()
    })
}

#[derive(Default)]
struct Tally {
    hint_first: usize,
    wins: usize,
    trials: usize,
}

fn run<V>(
    model: &DiscreteModel,
    make: &dyn Fn() -> (V, Vec<DiscretePolicy>),
    trials: usize,
) -> actinf::Result<Tally>
where
    V: PolicyEvaluator<DiscreteModel, Policy = DiscretePolicy> + Sync,
{
    let mut tally = Tally::default();
    for k in 0..trials as u64 {
        let mut world = ChaCha8Rng::seed_from_u64(10_000 + k);
        let context = usize::from(rand::Rng::random::<f64>(&mut world) < 0.5);
        let (ev, policies) = make();
        let planner = Planner::new(ev)
            .with_gamma(4.0)
            .with_selection(ActionSelection::Stochastic { alpha: 1.0 });
        let mut agent = Agent::new(model.clone(), Fpi::default(), planner, policies, k);
        let mut state = vec![START, context];
        for t in 0..3 {
            let obs = model.sample_observation(&state, &mut world);
            tally.wins += usize::from(obs[1] == 2);
            if t == 2 {
                break;
            }
            let step = agent.step(&obs)?;
            if t == 0 {
                tally.hint_first += usize::from(step.action[0] == HINT);
            }
            state = model.sample_transition(&state, &step.action, &mut world);
        }
        tally.trials += 1;
    }
    Ok(tally)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let trials: usize = std::env::args().nth(1).map_or(Ok(200), |s| s.parse())?;
    println!("Two-armed bandit with a hint: P(win | better arm) = 0.8, loss = -1, win = rs.");
    println!(
        "{trials} seeded trials per row; gamma = 4, stochastic action selection (alpha = 1).\n"
    );
    println!(
        "{:>5} | {:>22} {:>12} | {:>22} {:>12}",
        "rs", "2-step policies: hint", "wins/trial", "sophisticated: hint", "wins/trial"
    );
    for rs in [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0] {
        let model = bandit(rs, 0.8)?;
        let m = model.clone();
        let std = run(
            &model,
            &|| {
                (
                    ExactEfe::default(),
                    DiscretePolicy::enumerate(&m, 2).unwrap(),
                )
            },
            trials,
        )?;
        let si_opts = SophisticatedOptions {
            aggregation: Aggregation::Softmax { gamma: 4.0 },
            ..SophisticatedOptions::with_depth(2)
        };
        let si = run(
            &model,
            &|| {
                (
                    SophisticatedEvaluator { options: si_opts },
                    DiscretePolicy::enumerate(&m, 1).unwrap(),
                )
            },
            trials,
        )?;
        let pct = |t: &Tally| 100.0 * t.hint_first as f64 / t.trials as f64;
        let wpt = |t: &Tally| t.wins as f64 / t.trials as f64;
        println!(
            "{rs:>5.1} | {:>21.0}% {:>12.2} | {:>21.0}% {:>12.2}",
            pct(&std),
            wpt(&std),
            pct(&si),
            wpt(&si)
        );
    }
    println!(
        "\nWhat to notice:
  * With small stakes (rs < 2) both agents ask for the hint: its information gain (ln 2
    nats) outweighs the reward forgone by waiting one step - exploration.
  * With 2-step policies the hint loses its appeal once rs > 2: a fixed policy cannot
    condition its second move on what the hint says, so the hint's only value is epistemic,
    and the agent gambles at once - exploitation.
  * Sophisticated inference reasons 'if the hint says left, I will then go left', so it
    sees the pragmatic value of information too and keeps asking for the hint at much
    higher stakes (up to rs ~ 6 here).
  * Wins per trial favour the gambler simply because it draws twice; the hinted agent's
    single draw comes from the better arm (p = 0.8), a gamble's first draw is a coin flip.
    Which behaviour is better is not fixed: the preferences C set the exchange rate
    between information and reward.
  * Both planners share everything else: the same model, the same FPI belief updates and
    the same generic Agent loop; only the PolicyEvaluator differs."
    );
    Ok(())
}
