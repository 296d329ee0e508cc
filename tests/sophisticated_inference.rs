//! Sophisticated inference (tree search) against one-step enumeration and against an
//! independent brute-force recursion (exact Bayes, closed-form one-step EFE).

use actinf::generative::discrete::{DiscreteModel, ModelSpec, Tensor};
use actinf::planning::discrete::sophisticated::{
    Aggregation, OutcomeDistribution, SophisticatedOptions, sophisticated_search,
};
use actinf::planning::discrete::{EfeEvaluator, EfeOptions, Policies};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn tmaze() -> DiscreteModel {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/bench/tmaze.json"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    DiscreteModel::from_json_value(&v["model"]).unwrap()
}

fn rand_cat(rng: &mut ChaCha8Rng, shape: Vec<usize>) -> Tensor {
    let n0 = shape[0];
    let n: usize = shape.iter().product();
    let mut d: Vec<f64> = (0..n).map(|_| 0.05 + rng.random::<f64>()).collect();
    let inner = n / n0;
    for j in 0..inner {
        let s: f64 = (0..n0).map(|o| d[o * inner + j]).sum();
        for o in 0..n0 {
            d[o * inner + j] /= s;
        }
    }
    Tensor::new(shape, d).unwrap()
}

/// One factor of 3 states, 2 actions, two modalities (3 and 2 outcomes).
fn small_model(seed: u64) -> DiscreteModel {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let a = vec![
        rand_cat(&mut rng, vec![3, 3]),
        rand_cat(&mut rng, vec![2, 3]),
    ];
    let b = vec![rand_cat(&mut rng, vec![3, 3, 2])];
    let c = vec![
        Tensor::new(vec![3], vec![1.0, -0.5, 0.2]).unwrap(),
        Tensor::new(vec![2], vec![0.0, 0.7]).unwrap(),
    ];
    DiscreteModel::new(ModelSpec {
        a,
        b,
        c: Some(c),
        ..Default::default()
    })
    .unwrap()
}

fn entropy(p: &[f64]) -> f64 {
    -p.iter()
        .filter(|&&x| x > 0.0)
        .map(|x| x * x.ln())
        .sum::<f64>()
}

/// Closed-form one-step G (raw utility, state info gain) for the single-factor model.
fn g1(m: &DiscreteModel, q: &[f64], u: usize) -> (f64, Vec<f64>) {
    let n = m.num_states[0];
    let b = &m.b[0];
    let next: Vec<f64> = (0..n)
        .map(|s2| (0..n).map(|s| b.get(&[s2, s, u]) * q[s]).sum())
        .collect();
    let mut neg = 0.0;
    for (g, a) in m.a.iter().enumerate() {
        let no = m.num_obs[g];
        let qo: Vec<f64> = (0..no)
            .map(|o| (0..n).map(|s| a.get(&[o, s]) * next[s]).sum())
            .collect();
        let amb: f64 = (0..n)
            .map(|s| next[s] * entropy(&(0..no).map(|o| a.get(&[o, s])).collect::<Vec<_>>()))
            .sum();
        let util: f64 = (0..no).map(|o| qo[o] * m.c[g].data()[o]).sum();
        neg += util + entropy(&qo) - amb;
    }
    (-neg, next)
}

/// Brute-force recursion: every outcome, exact posteriors, `next` chooses how the child's
/// action values are aggregated.
fn brute(m: &DiscreteModel, q: &[f64], depth: usize, agg: &dyn Fn(&[f64]) -> f64) -> Vec<f64> {
    let n = m.num_states[0];
    (0..m.num_controls[0])
        .map(|u| {
            let (g, next) = g1(m, q, u);
            if depth == 1 {
                return g;
            }
            let mut fut = 0.0;
            for o0 in 0..m.num_obs[0] {
                for o1 in 0..m.num_obs[1] {
                    let joint: Vec<f64> = (0..n)
                        .map(|s| next[s] * m.a[0].get(&[o0, s]) * m.a[1].get(&[o1, s]))
                        .collect();
                    let p: f64 = joint.iter().sum();
                    let post: Vec<f64> = joint.iter().map(|x| x / p).collect();
                    fut += p * agg(&brute(m, &post, depth - 1, agg));
                }
            }
            g + fut
        })
        .collect()
}

fn min(g: &[f64]) -> f64 {
    g.iter().copied().fold(f64::INFINITY, f64::min)
}

#[test]
fn depth_one_equals_one_step_enumeration() {
    for m in [tmaze(), small_model(3)] {
        let qs = m.d.clone();
        let tree = sophisticated_search(&m, &qs, &SophisticatedOptions::with_depth(1)).unwrap();
        let pol = Policies::enumerate(&m.num_controls, 1).unwrap();
        let ledgers = EfeEvaluator::new(&m, EfeOptions::default())
            .unwrap()
            .evaluate(&qs, &pol)
            .unwrap();
        assert_eq!(tree.nodes, 1);
        for (b, l) in tree.root.branches.iter().zip(&ledgers) {
            assert!((b.efe.total() + l.neg_efe()).abs() < 1e-12);
            assert!((b.efe.risk - l.risk).abs() < 1e-12);
            assert!((b.efe.utility - l.utility).abs() < 1e-12);
            assert!((b.efe.state_info_gain - l.state_info_gain).abs() < 1e-12);
            b.efe.check_consistency(1e-10).unwrap();
        }
    }
}

#[test]
fn matches_brute_force_expectimin() {
    for seed in [1, 2, 7] {
        let m = small_model(seed);
        let q0 = vec![0.2, 0.5, 0.3];
        for depth in 1..=3 {
            let tree = sophisticated_search(
                &m,
                std::slice::from_ref(&q0),
                &SophisticatedOptions::exhaustive(depth, Aggregation::Min),
            )
            .unwrap();
            let want = brute(&m, &q0, depth, &min);
            let got = tree.efe();
            for (a, b) in got.iter().zip(&want) {
                assert!(
                    (a - b).abs() < 1e-10,
                    "seed {seed} depth {depth}: {a} vs {b}"
                );
            }
            // 1 + (2 actions × 6 outcomes) + (2 × 6)² nodes
            let full: usize = (0..depth).map(|k| 12usize.pow(k as u32)).sum();
            assert_eq!(tree.nodes, full);
            assert!(!tree.truncated);
        }
    }
}

#[test]
fn matches_brute_force_softmax_recursion() {
    let gamma = 2.5;
    let soft = move |g: &[f64]| {
        let mx = g
            .iter()
            .map(|v| -gamma * v)
            .fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = g.iter().map(|v| (-gamma * v - mx).exp()).collect();
        let z: f64 = w.iter().sum();
        w.iter().zip(g).map(|(w, v)| w / z * v).sum()
    };
    let m = small_model(11);
    let q0 = vec![1.0 / 3.0; 3];
    let tree = sophisticated_search(
        &m,
        std::slice::from_ref(&q0),
        &SophisticatedOptions::exhaustive(3, Aggregation::Softmax { gamma }),
    )
    .unwrap();
    let want = brute(&m, &q0, 3, &soft);
    for (a, b) in tree.efe().iter().zip(&want) {
        assert!((a - b).abs() < 1e-10, "{a} vs {b}");
    }
    // every ledger in the tree keeps both decompositions consistent
    fn walk(n: &actinf::planning::discrete::sophisticated::SiNode) {
        n.expected.check_consistency(1e-9).unwrap();
        for b in &n.branches {
            b.efe.check_consistency(1e-9).unwrap();
            b.outcomes.iter().for_each(|o| walk(&o.node));
        }
    }
    walk(&tree.root);
}

#[test]
fn product_of_marginals_differs_only_with_several_modalities() {
    let m = small_model(5);
    let q0 = vec![vec![0.6, 0.3, 0.1]];
    let mut o = SophisticatedOptions::exhaustive(2, Aggregation::Min);
    let joint = sophisticated_search(&m, &q0, &o).unwrap().efe();
    o.outcomes = OutcomeDistribution::ProductOfMarginals;
    let prod = sophisticated_search(&m, &q0, &o).unwrap().efe();
    assert!(joint.iter().zip(&prod).any(|(a, b)| (a - b).abs() > 1e-6));
}

#[test]
fn tmaze_goes_to_the_cue_first_and_pruning_keeps_the_choice() {
    let m = tmaze();
    let qs = m.d.clone();
    let full = sophisticated_search(
        &m,
        &qs,
        &SophisticatedOptions::exhaustive(3, Aggregation::Softmax { gamma: 16.0 }),
    )
    .unwrap();
    assert_eq!(full.best_action(), &[3, 0]);
    let pruned = sophisticated_search(&m, &qs, &SophisticatedOptions::with_depth(3)).unwrap();
    assert_eq!(pruned.best_action(), &[3, 0]);
    assert!(
        pruned.nodes < full.nodes,
        "{} vs {}",
        pruned.nodes,
        full.nodes
    );
    // Closed form at depth 3: the cue reveals the context (ln 2 nats), then the rewarded
    // arm is visited twice with utility 0.98·3 − 0.02·3 each and no ambiguity left.
    let g = full.efe();
    let want = -(2f64.ln() + 2.0 * (0.98 * 3.0 - 0.02 * 3.0));
    assert!((g[3] - want).abs() < 1e-9, "{} vs {want}", g[3]);
    // Looking ahead, the cue is worth far more than staying put: at depth 1 the gap is
    // its information gain alone; at depth 3 it includes the reward the cue enables.
    let d1 = sophisticated_search(&m, &qs, &SophisticatedOptions::with_depth(1)).unwrap();
    let gap = |g: Vec<f64>| g[0] - g[3];
    assert!((gap(d1.efe()) - 2f64.ln()).abs() < 1e-12);
    assert!(gap(full.efe()) > 2.0);
    // a node budget truncates deterministically
    let mut o = SophisticatedOptions::with_depth(3);
    o.max_nodes = 5;
    let t = sophisticated_search(&m, &qs, &o).unwrap();
    assert!(t.truncated && t.nodes <= 5);
    let t2 = sophisticated_search(&m, &qs, &o).unwrap();
    assert_eq!(t, t2);
}

#[test]
fn bad_options_are_typed_errors() {
    let m = tmaze();
    let qs = m.d.clone();
    let mut o = SophisticatedOptions::with_depth(0);
    assert!(sophisticated_search(&m, &qs, &o).is_err());
    o.depth = 2;
    o.outcome_threshold = f64::NAN;
    assert!(sophisticated_search(&m, &qs, &o).is_err());
    let o = SophisticatedOptions::with_depth(2);
    assert!(sophisticated_search(&m, &[vec![1.0]], &o).is_err());
}
