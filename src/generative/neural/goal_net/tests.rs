use super::*;
use crate::generative::neural::layers::normalized_adjacency;
use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const D: usize = 8;

fn random_vec(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
}

fn step(rng: &mut ChaCha8Rng, cfg: &GoalNetConfig, nodes: usize) -> GoalStep {
    GoalStep {
        embedding: random_vec(rng, D),
        depth: (0..cfg.depth_bins)
            .map(|_| rng.random_range(0.0..1.0))
            .collect(),
        prev_action: rng.random_range(0..4),
        bumped: rng.random_bool(0.2),
        nodes: random_vec(rng, nodes * D),
        edges: (1..nodes as u32).map(|i| (i - 1, i)).collect(),
    }
}

fn logits(net: &GoalNet, goal: &[f32], steps: &[GoalStep]) -> Vec<Vec<f32>> {
    let b = GoalBatch::new(net.config(), &[(goal, steps)]).unwrap();
    net.forward(&b, None)
        .unwrap()
        .logits
        .get(0)
        .unwrap()
        .to_vec2()
        .unwrap()
}

fn close(a: &[Vec<f32>], b: &[Vec<f32>]) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| (x - y).abs() < 1e-5)
}

#[test]
fn every_kind_gives_logits_per_step() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for kind in [
        MemoryKind::Reactive,
        MemoryKind::Recurrent,
        MemoryKind::Tmft,
    ] {
        let cfg = GoalNetConfig::tiny(kind, D);
        let net = GoalNet::new(cfg.clone(), 2).unwrap();
        let steps: Vec<GoalStep> = (1..5).map(|n| step(&mut rng, &cfg, n)).collect();
        let goal = random_vec(&mut rng, D);
        let b = GoalBatch::new(&cfg, &[(&goal, &steps)]).unwrap();
        let out = net.forward(&b, None).unwrap();
        assert_eq!(out.logits.dims(), &[1, 4, 3]);
        assert_eq!(out.score.is_some(), kind == MemoryKind::Tmft);
        assert_eq!(out.state.is_some(), kind != MemoryKind::Reactive);
    }
}

#[test]
fn batch_adjacency_equals_the_layer_normalisation() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cfg = GoalNetConfig::tiny(MemoryKind::Tmft, D);
    let mut s = step(&mut rng, &cfg, 4);
    s.edges = vec![(0, 1), (1, 2), (0, 3)];
    let goal = random_vec(&mut rng, D);
    let b = GoalBatch::new(&cfg, &[(&goal, std::slice::from_ref(&s))]).unwrap();
    let mut a = vec![0f32; 16];
    for &(i, j) in &s.edges {
        a[i as usize * 4 + j as usize] = 1.0;
        a[j as usize * 4 + i as usize] = 1.0;
    }
    let a = Tensor::from_vec(a, (4, 4), &Device::Cpu).unwrap();
    let want: Vec<Vec<f32>> = normalized_adjacency(&a, true).unwrap().to_vec2().unwrap();
    let got: Vec<Vec<f32>> = b.adjacency.unwrap().get(0).unwrap().to_vec2().unwrap();
    assert!(close(&want, &got), "{want:?} vs {got:?}");
}

#[test]
fn padding_does_not_leak_into_real_steps_or_nodes() {
    // one episode alone, then beside a longer episode with a larger map
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for kind in [MemoryKind::Recurrent, MemoryKind::Tmft] {
        let cfg = GoalNetConfig::tiny(kind, D);
        let net = GoalNet::new(cfg.clone(), 5).unwrap();
        let short: Vec<GoalStep> = (1..4).map(|n| step(&mut rng, &cfg, n)).collect();
        let long: Vec<GoalStep> = (1..8).map(|n| step(&mut rng, &cfg, 2 * n)).collect();
        let (g1, g2) = (random_vec(&mut rng, D), random_vec(&mut rng, D));
        let alone = logits(&net, &g1, &short);
        let b = GoalBatch::new(&cfg, &[(&g2, &long), (&g1, &short)]).unwrap();
        let out = net.forward(&b, None).unwrap().logits;
        let beside: Vec<Vec<f32>> = out.get(1).unwrap().to_vec2().unwrap();
        assert!(
            close(&alone, &beside[..3]),
            "{kind:?}: {alone:?} vs {beside:?}"
        );
    }
}

#[test]
fn tmft_is_invariant_to_the_order_of_nodes() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let cfg = GoalNetConfig::tiny(MemoryKind::Tmft, D);
    let net = GoalNet::new(cfg.clone(), 7).unwrap();
    let s = step(&mut rng, &cfg, 5);
    let perm = [3usize, 0, 4, 1, 2]; // new index of old node i
    let mut p = s.clone();
    for (old, &new) in perm.iter().enumerate() {
        p.nodes[new * D..(new + 1) * D].copy_from_slice(&s.nodes[old * D..(old + 1) * D]);
    }
    p.edges = s
        .edges
        .iter()
        .map(|&(i, j)| (perm[i as usize] as u32, perm[j as usize] as u32))
        .collect();
    let goal = random_vec(&mut rng, D);
    let a = logits(&net, &goal, std::slice::from_ref(&s));
    let b = logits(&net, &goal, std::slice::from_ref(&p));
    assert!(close(&a, &b), "{a:?} vs {b:?}");
    // a different graph on the same nodes changes the output (the GCN is used)
    let mut q = s.clone();
    q.edges = vec![(0, 4), (1, 3)];
    assert!(!close(&a, &logits(&net, &goal, &[q])));
}

#[test]
fn stepping_with_the_state_equals_the_sequence() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let cfg = GoalNetConfig::tiny(MemoryKind::Tmft, D);
    let net = GoalNet::new(cfg.clone(), 9).unwrap();
    let steps: Vec<GoalStep> = (1..6).map(|n| step(&mut rng, &cfg, n)).collect();
    let goal = random_vec(&mut rng, D);
    let whole = logits(&net, &goal, &steps);
    let mut state = net.zero_state(1).unwrap();
    for (t, s) in steps.iter().enumerate() {
        let b = GoalBatch::new(&cfg, &[(&goal, std::slice::from_ref(s))]).unwrap();
        let out = net.forward(&b, state.as_ref()).unwrap();
        state = out.state;
        let row: Vec<Vec<f32>> = out.logits.get(0).unwrap().to_vec2().unwrap();
        assert!(close(&row, &whole[t..t + 1]), "step {t}");
    }
}

/// Demos whose expert action is 0 when a node of the map equals the goal and 1 otherwise:
/// only the map tells.
fn memory_task(n: usize, seed: u64, cfg: &GoalNetConfig) -> Vec<GoalDemo> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let goal = random_vec(&mut rng, D);
            let mut steps = Vec::new();
            let mut actions = Vec::new();
            for _ in 0..6 {
                let n = rng.random_range(2..6);
                let mut s = step(&mut rng, cfg, n);
                let seen = rng.random_bool(0.5);
                if seen {
                    let k = rng.random_range(0..s.node_count(D));
                    s.nodes[k * D..(k + 1) * D].copy_from_slice(&goal);
                }
                actions.push(if seen { 0 } else { 1 });
                steps.push(s);
            }
            GoalDemo {
                goal,
                scores: vec![0.0; steps.len()],
                steps,
                actions,
            }
        })
        .collect()
}

#[test]
fn tmft_learns_what_only_the_map_shows_and_the_reactive_policy_cannot() {
    let train_cfg = GoalTrainConfig {
        steps: 400,
        batch: 16,
        lr: 3e-3,
        aux_weight: 0.0,
        ..GoalTrainConfig::default()
    };
    let mut acc = Vec::new();
    for kind in [MemoryKind::Reactive, MemoryKind::Tmft] {
        let cfg = GoalNetConfig::tiny(kind, D);
        let net = GoalNet::new(cfg.clone(), 11).unwrap();
        let train = memory_task(600, 12, &cfg);
        let test = memory_task(50, 13, &cfg);
        let report = train_goal_net(&net, &train, &train_cfg).unwrap();
        assert!(report.final_loss.is_finite());
        acc.push(evaluate_goal_net(&net, &test).unwrap().accuracy);
    }
    // 300 held-out steps, chance 0.5 (σ ≈ 0.03): the reactive policy stays at chance, TMFT
    // reads the answer from the map (0.70 at these sizes; equality is hard to learn through
    // softmax attention, which averages)
    assert!(
        acc[0] < 0.6,
        "the reactive policy cannot see the map: {:.3}",
        acc[0]
    );
    assert!(acc[1] > 0.65, "TMFT held-out accuracy {:.3}", acc[1]);
}

#[test]
fn bad_steps_and_bundles_are_refused() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let cfg = GoalNetConfig::tiny(MemoryKind::Tmft, D);
    let good = step(&mut rng, &cfg, 3);
    good.check(&cfg).unwrap();
    let mut s = good.clone();
    s.embedding.pop();
    assert!(matches!(s.check(&cfg), Err(crate::Error::Shape { .. })));
    let mut s = good.clone();
    s.nodes[2] = f32::NAN;
    assert!(matches!(s.check(&cfg), Err(crate::Error::Numerical(_))));
    let mut s = good.clone();
    s.edges.push((0, 9));
    assert!(s.check(&cfg).is_err());
    let mut s = good.clone();
    s.nodes.clear();
    assert!(s.check(&cfg).is_err(), "TMFT needs a map");

    let net = GoalNet::new(cfg.clone(), 15).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("tmft.safetensors");
    net.save_bundle(&p).unwrap();
    let back = GoalNet::load_bundle(&p, Some(&cfg)).unwrap();
    let goal = random_vec(&mut rng, D);
    let steps = [good];
    assert_eq!(logits(&net, &goal, &steps), logits(&back, &goal, &steps));
    let other = GoalNetConfig::tiny(MemoryKind::Recurrent, D);
    assert!(matches!(
        GoalNet::load_bundle(&p, Some(&other)),
        Err(crate::Error::Config(_))
    ));
    let bytes = std::fs::read(&p).unwrap();
    assert!(GoalNet::from_bytes_named(&bytes[..bytes.len() / 2], None, "cut").is_err());
    assert!(matches!(
        GoalNet::load_bundle(&tmp.path().join("none"), None),
        Err(crate::Error::Io { .. })
    ));
}

#[test]
fn the_shipped_policies_load() {
    for kind in [
        MemoryKind::Reactive,
        MemoryKind::Recurrent,
        MemoryKind::Tmft,
    ] {
        let net = shipped::apartments(kind).unwrap();
        assert_eq!(net.config(), &GoalNetConfig::cpu(kind, 128));
    }
}
