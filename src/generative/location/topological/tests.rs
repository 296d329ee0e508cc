use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn at(state: Vec<f64>, x: f64, y: f64, theta: f64) -> StatePose {
    StatePose {
        state,
        pose: [x, y, theta],
    }
}

/// A unit embedding with a one in slot `i` of 16: distinct views have `s = 0`.
fn view(i: usize) -> Vec<f64> {
    let mut v = vec![0.0; 16];
    v[i] = 1.0;
    v
}

fn map() -> TopologicalMap {
    TopologicalMap::new(TopologicalConfig::default()).unwrap()
}

fn learn(m: &mut TopologicalMap, e: &StatePose) -> MapUpdate {
    m.learn(e, &Pose2::default()).unwrap()
}

/// Fig. 5, aliasing: a view like the first one, seen 3.2 m away along a corridor
/// of distinct views, is not merged into the first node: odometry vetoes it and the
/// frame is placed at the nearest node instead, with no long edge.
#[test]
fn look_alike_places_far_apart_stay_apart() {
    let mut m = map();
    for (i, x) in [0.0, 0.8, 1.6, 2.4].into_iter().enumerate() {
        assert!(learn(&mut m, &at(view(i), x, 0.0, 0.0)).created);
    }
    let up = learn(&mut m, &at(view(0), 3.2, 0.0, 0.0));
    assert_eq!((up.location, up.created, up.linked), (3, false, false));
    assert_eq!(m.node(0).unwrap().pose, [0.0, 0.0, 0.0]);
    assert_eq!(m.node(3).unwrap().embedding, view(0), "h_k' ← h_t");
    assert!(m.edges().all(|(a, b)| m.distance(a, b).unwrap() <= 1.0));
    // without the odometry factor (d_th = ∞) the same frame closes a false loop
    let cfg = TopologicalConfig {
        distance_threshold: f64::INFINITY,
        ..TopologicalConfig::default()
    };
    assert!(TopologicalMap::new(cfg).is_err(), "d_th must be finite");
    // four places in a corridor, then the first view again 3.2 m on: a map that takes
    // it for the first place closes a false loop
    let closes_falsely = |cfg: TopologicalConfig| {
        let mut m = TopologicalMap::new(cfg).unwrap();
        for (i, x) in [0.0, 0.8, 1.6, 2.4].into_iter().enumerate() {
            learn(&mut m, &at(view(i), x, 0.0, 0.0));
        }
        let up = learn(&mut m, &at(view(0), 3.2, 0.0, 0.0));
        assert_eq!((up.location, up.loop_closure), (0, true));
        m
    };
    // without the distance veto (d_th = 100 m) ...
    closes_falsely(TopologicalConfig {
        distance_threshold: 100.0,
        ..TopologicalConfig::default()
    });
    // ... and the similarity-only baseline (no odometry factor), which also keeps every
    // new place: no replacement by odometry neighbourhood
    let mut sim_only = closes_falsely(TopologicalConfig {
        odometry_factor: false,
        ..TopologicalConfig::default()
    });
    for k in 0..6 {
        learn(&mut sim_only, &at(view(10 + k), 0.1 * k as f64, 0.0, 0.0));
    }
    assert_eq!(sim_only.len(), 10);
    assert_eq!(sim_only.replacements(), 0);
    let q = sim_only.localise(&at(view(2), 50.0, 0.0, 0.0)).unwrap();
    let best = (0..q.len()).max_by(|&a, &b| q.probs()[a].total_cmp(&q.probs()[b]));
    assert_eq!(best, Some(2), "no distance gate: the view alone localises");
}

/// Fig. 5, rotation: the same place seen at a right angle with a heading-tolerant
/// embedding (`s = 0.6 ≥ s_th`) stays one node; a view that does not match
/// (`s = 0`) at the same place is a new node.
#[test]
fn one_place_seen_at_two_headings_stays_one_node() {
    let mut m = map();
    learn(&mut m, &at(vec![1.0, 0.0, 0.0], 0.0, 0.0, 0.0));
    let turned = vec![0.6, 0.8, 0.0];
    let up = learn(&mut m, &at(turned.clone(), 0.05, 0.0, 1.57));
    assert_eq!((m.len(), up.location, up.created), (1, 0, false));
    assert_eq!(m.node(0).unwrap().embedding, turned);
    assert_eq!(m.node(0).unwrap().visits, 2);
    assert!((m.ambiguity(0).unwrap() - 0.4f64.powi(2) / 2.0 / 0.36).abs() < 1e-12);
    let up = learn(&mut m, &at(vec![0.0, 0.0, 1.0], 0.05, 0.0, 3.1));
    assert!(up.created && up.linked);
    assert_eq!(m.len(), 2);
}

/// Rule b: with `M = 3` nodes already within `B` of a new place, the new place
/// replaces the earliest created of them, and edges that became longer than `d_th`
/// go.
#[test]
fn a_crowded_neighbourhood_replaces_its_earliest_node() {
    let mut m = map();
    for (i, x) in [0.0, 0.6, 1.2].into_iter().enumerate() {
        learn(&mut m, &at(view(i), x, 0.0, 0.0));
    }
    learn(&mut m, &at(view(3), 2.0, 0.0, 0.0)); // node 3, 0.8 m from node 2
    assert_eq!(m.len(), 4);
    let before: Vec<(usize, usize)> = m.edges().collect();
    assert_eq!(before, vec![(0, 1), (1, 2), (2, 3)]);
    // 0.78, 0.5 and 0.78 m from nodes 0, 1 and 2 (1.49 m from node 3): three within B
    let up = learn(&mut m, &at(view(4), 0.6, 0.5, 0.0));
    assert_eq!((up.location, up.created, m.len()), (0, false, 4));
    assert_eq!((m.replacements(), m.revision()), (1, 1));
    let n0 = m.node(0).unwrap();
    assert_eq!((n0.pose, n0.embedding.clone()), ([0.6, 0.5, 0.0], view(4)));
    assert!(n0.created > m.node(3).unwrap().created);
    // the moved node keeps its 0.5 m edge to node 1 and gains none to node 3
    // (1.5 m > d_th; the previous location was node 3)
    assert_eq!(m.edges().collect::<Vec<_>>(), vec![(0, 1), (1, 2), (2, 3)]);
    assert!(!up.linked);
    // the next crowded new place replaces node 1, now the earliest nearby
    let up = learn(&mut m, &at(view(5), 0.6, -0.4, 0.0));
    assert_eq!(up.location, 1);
}

#[test]
fn soft_localisation_never_collapses_and_favours_both_factors() {
    let mut m = map();
    for (i, x) in [0.0, 0.8, 1.6].into_iter().enumerate() {
        learn(&mut m, &at(view(i), x, 0.0, 0.0));
    }
    // disjoint evidence: an unseen view far from every node
    let q = m.localise(&at(view(7), 50.0, 50.0, 0.0)).unwrap();
    assert!((q.probs().iter().sum::<f64>() - 1.0).abs() < 1e-12);
    assert!(q.probs().iter().all(|p| p.is_finite()));
    // the right view at the right place wins; among nodes whose view does not
    // match, the distance gate favours the one the odometry points at
    let q = m.localise(&at(view(1), 0.8, 0.0, 0.0)).unwrap();
    assert!(q.probs()[1] > 0.99);
    let q = m.localise(&at(view(0), 1.6, 0.0, 0.0)).unwrap();
    assert!(q.probs()[2] > q.probs()[1]);
}

/// Goal recognition uses the similarity factor alone: the node with the view wins
/// wherever the agent is, and a view of the wrong size is an error.
#[test]
fn a_goal_view_is_recognised_without_a_pose() {
    let mut m = map();
    assert!(m.recognise(&view(0)).is_err(), "empty map");
    for (i, x) in [0.0, 0.8, 1.6].into_iter().enumerate() {
        learn(&mut m, &at(view(i), x, 0.0, 0.0));
    }
    let q = m.recognise(&view(2)).unwrap();
    assert!(q.probs()[2] > 0.99, "{:?}", q.probs());
    let mut mixed = vec![0.0; 16];
    (mixed[0], mixed[1]) = (0.6, 0.8);
    let q = m.recognise(&mixed).unwrap();
    assert!(q.probs()[1] > q.probs()[0] && q.probs()[0] > q.probs()[2]);
    assert!(matches!(m.recognise(&[1.0, 0.0]), Err(Error::Shape { .. })));
}

#[test]
fn bad_evidence_and_configurations_are_typed_errors() {
    let mut m = map();
    assert!(m.localise(&at(view(0), 0.0, 0.0, 0.0)).is_err());
    learn(&mut m, &at(view(0), 0.0, 0.0, 0.0));
    let short = at(vec![1.0, 0.0], 0.0, 0.0, 0.0);
    assert!(matches!(
        m.learn(&short, &Pose2::default()),
        Err(Error::Shape { .. })
    ));
    let zero = at(vec![0.0; 16], 0.0, 0.0, 0.0);
    assert!(m.learn(&zero, &Pose2::default()).is_err());
    let nan = at(view(1), f64::NAN, 0.0, 0.0);
    assert!(matches!(
        m.learn(&nan, &Pose2::default()),
        Err(Error::InvalidValue { .. })
    ));
    assert_eq!(m.len(), 1, "a refused frame changes nothing");
    assert!(m.node(5).is_err() && m.moves(5).is_err());
    for bad in [
        TopologicalConfig {
            similarity_threshold: 1.5,
            ..Default::default()
        },
        TopologicalConfig {
            max_nearby: 0,
            ..Default::default()
        },
        TopologicalConfig {
            radius: -1.0,
            ..Default::default()
        },
    ] {
        assert!(matches!(TopologicalMap::new(bad), Err(Error::Config(_))));
    }
}

/// Invariants over random drives: no edge longer than `d_th`, no self-loop, edges
/// between existing nodes, moves symmetric, `Q(l)` a distribution.
#[test]
fn random_drives_keep_the_invariants() {
    for seed in 0..20 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut m = map();
        let (mut x, mut y) = (0.0, 0.0);
        for _ in 0..200 {
            x += rng.random_range(-0.4..0.4);
            y += rng.random_range(-0.4..0.4);
            let h: Vec<f64> = (0..8).map(|_| rng.random_range(-1.0..1.0)).collect();
            let e = at(h, x, y, 0.0);
            learn(&mut m, &e);
            let q = m.localise(&e).unwrap();
            assert!((q.probs().iter().sum::<f64>() - 1.0).abs() < 1e-9);
        }
        for (a, b) in m.edges() {
            assert!(a < b && b < m.len());
            assert!(m.distance(a, b).unwrap() <= 1.0 + 1e-12);
            assert!(m.moves(a).unwrap().iter().any(|mv| mv.to == b));
            assert!(m.moves(b).unwrap().iter().any(|mv| mv.to == a));
        }
    }
}
