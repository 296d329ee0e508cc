//! The generic `Agent` loop driving a `DiscreteModel` through the generic traits
//! (`Fpi`, `ExactEfe`, `Planner`) reproduces pymdp 1.0.4 closed-loop runs to 1e-10:
//! posteriors, free energy, `G = −neg_efe`, `q_π`, and the agent's own deterministic
//! actions equal the fixture's.

use actinf::agent::Agent;
use actinf::generative::discrete::DiscreteModel;
use actinf::inference::discrete::{Fpi, FpiOptions};
use actinf::planning::Planner;
use actinf::planning::discrete::{DiscretePolicy, ExactEfe};
use serde_json::Value;

const TOL: f64 = 1e-10;

fn load(name: &str) -> Value {
    let path = format!(
        "{}/tests/fixtures/pymdp/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn nums(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn idx(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

fn close(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: length");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= TOL, "{what}[{i}]: ours {x} pymdp {y}");
    }
}

fn replay_closed_loop(name: &str) {
    let fx = load(name);
    let model = DiscreteModel::from_json_value(&fx["model"]).unwrap();
    let p = &fx["params"];
    assert_eq!(p["inference"]["algo"], "fpi");
    let policies =
        DiscretePolicy::enumerate(&model, p["policy_len"].as_u64().unwrap() as usize).unwrap();
    let planner = Planner::new(ExactEfe::default()).with_gamma(p["gamma"].as_f64().unwrap());
    let inference = Fpi {
        options: FpiOptions {
            num_iter: p["inference"]["num_iter"].as_u64().unwrap() as usize,
            df_tol: None,
        },
    };
    let mut agent = Agent::new(model, inference, planner, policies, 0);
    let mut rec = Vec::new();
    let actions = fx["actions"].as_array().unwrap();
    for (t, step) in fx["expected"]["steps"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
    {
        let o = idx(&fx["observations"][t]);
        let s = agent.step(&o).unwrap();
        rec.push(s.clone());
        for (f, q) in s.belief.factors().iter().enumerate() {
            close(
                &format!("{name} t{t} qs[{f}]"),
                q.probs(),
                &nums(&step["qs"][f]),
            );
        }
        let fe = step["free_energy"].as_f64().unwrap();
        assert!((s.free_energy.total() - fe).abs() <= TOL, "{name} t{t} F");
        let g: Vec<f64> = nums(&step["neg_efe"]).iter().map(|x| -x).collect();
        close(&format!("{name} t{t} G"), &s.efe, &g);
        close(&format!("{name} t{t} q_pi"), &s.q_pi, &nums(&step["q_pi"]));
        assert_eq!(s.action, idx(&step["selected_action_full"]), "{name} t{t}");
        if let Some(a) = actions.get(t) {
            assert_eq!(s.action, idx(a), "{name} t{t}: the fixture's action");
        }
    }
    assert_eq!(rec.len(), fx["expected"]["steps"].as_array().unwrap().len());
}

#[test]
fn tmaze_closed_loop_through_the_agent() {
    replay_closed_loop("tmaze_epistemic");
}

#[test]
fn grid_closed_loop_through_the_agent() {
    replay_closed_loop("grid_5x5_preferences");
}
