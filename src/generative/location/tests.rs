//! Tests of the experience map.

use super::*;
use crate::generative::pose::cosine_distance;
use crate::geometry::Pose2;
use petgraph::visit::EdgeRef;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::FRAC_PI_2;

fn ev(state: Vec<f64>, pose: [f64; 3]) -> StatePose {
    StatePose { state, pose }
}

/// A unit vector at cosine distance `d` from `e_0` in the (e_0, e_1) plane.
fn at_distance(d: f64) -> Vec<f64> {
    let c = 1.0 - d;
    vec![c, (1.0 - c * c).sqrt(), 0.0, 0.0]
}

#[test]
fn node_creation_follows_both_thresholds() {
    let base = ev(vec![1.0, 0.0, 0.0, 0.0], [30.0, 30.0, 10.0]);
    let step = Pose2::new(0.1, 0.0, 0.0);
    let mut map = ExperienceMap::new(ExperienceConfig::default()).unwrap();
    assert!(map.learn(&base, &step).unwrap().created);
    // within δ_s = 0.04 and δ_p = 6: the same location
    let near = ev(at_distance(0.03), [33.0, 32.0, 11.0]);
    assert!((cosine_distance(&near.state, &base.state).unwrap() - 0.03).abs() < 1e-12);
    let u = map.learn(&near, &step).unwrap();
    assert!(!u.created && u.location == 0 && map.len() == 1);
    // state too different
    let u = map
        .learn(&ev(at_distance(0.05), [30.0, 30.0, 10.0]), &step)
        .unwrap();
    assert!(u.created && u.location == 1);
    // back to the first state and pose: matches node 0 again (loop closure)
    let u = map.learn(&base, &step).unwrap();
    assert!(
        !u.created && u.location == 0 && !u.linked,
        "revisit along the existing link"
    );
    // same state, pose 7 cells away: a new location
    let u = map
        .learn(&ev(base.state.clone(), [37.0, 30.0, 10.0]), &step)
        .unwrap();
    assert!(u.created && u.location == 2);
    // pose-cell coordinates wrap: 60.5 is 1 cell from 0.5 on a 61-cell axis
    let mut m2 = ExperienceMap::new(ExperienceConfig::default()).unwrap();
    m2.learn(&ev(base.state.clone(), [0.5, 3.0, 0.0]), &step)
        .unwrap();
    assert!(
        !m2.learn(&ev(base.state.clone(), [60.5, 3.0, 35.5]), &step)
            .unwrap()
            .created
    );
    // thresholds are configurable
    let cfg = ExperienceConfig {
        state_threshold: 0.1,
        pose_threshold: 2.0,
        ..ExperienceConfig::default()
    };
    let mut m3 = ExperienceMap::new(cfg).unwrap();
    m3.learn(&base, &step).unwrap();
    assert!(
        !m3.learn(&ev(at_distance(0.05), [31.0, 30.0, 10.0]), &step)
            .unwrap()
            .created
    );
    assert!(
        m3.learn(&ev(at_distance(0.05), [33.0, 30.0, 10.0]), &step)
            .unwrap()
            .created
    );
    assert!(
        ExperienceMap::new(ExperienceConfig {
            state_threshold: -1.0,
            ..ExperienceConfig::default()
        })
        .is_err()
    );
}

/// Drives `laps` laps of a 10 m square in 1 m steps with drifting odometry
/// (heading bias per step, scale error). Every step sees a distinct random
/// latent state; the start is re-recognised at the end of each lap. Returns
/// the map, the true node positions, and the node positions as first created
/// (raw odometry).
fn drive_square(laps: usize) -> (ExperienceMap, Vec<[f64; 2]>, Vec<[f64; 2]>) {
    drive_square_with(laps, RelaxationSchedule::GaussSeidel)
}

/// [`drive_square`] with the given relaxation schedule.
fn drive_square_with(
    laps: usize,
    relax_schedule: RelaxationSchedule,
) -> (ExperienceMap, Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let states: Vec<Vec<f64>> = (0..40)
        .map(|_| (0..16).map(|_| StandardNormal.sample(&mut rng)).collect())
        .collect();
    let cfg = ExperienceConfig {
        pose_periods: [None; 3],
        relax_schedule,
        ..ExperienceConfig::default()
    };
    let mut map = ExperienceMap::new(cfg).unwrap();
    let mut truth = Vec::new();
    let mut raw = Vec::new();
    let mut pose = Pose2::default();
    for lap in 0..laps {
        for (k, state) in states.iter().enumerate() {
            // true motion into waypoint k: 1 m forward, turning 90° after each side
            let turn = if k % 10 == 0 && (lap > 0 || k > 0) {
                FRAC_PI_2
            } else {
                0.0
            };
            let true_step = Pose2::new(turn.cos(), turn.sin(), turn);
            if lap > 0 || k > 0 {
                pose = pose.compose(&true_step);
            }
            // odometry: 4% long and 1.5° of heading bias per step
            let odo = Pose2::new(
                1.04 * true_step.x,
                1.04 * true_step.y,
                true_step.theta + 0.026,
            );
            let e = ev(state.clone(), [10.0 * k as f64, 0.0, 0.0]);
            let u = map.learn(&e, &odo).unwrap();
            assert_eq!(u.location, k);
            if lap == 0 {
                truth.push([pose.x, pose.y]);
                raw.push([
                    map.node(k).unwrap().map_pose.x,
                    map.node(k).unwrap().map_pose.y,
                ]);
            }
        }
    }
    (map, truth, raw)
}

#[test]
fn relaxation_closes_a_drifted_square_loop() {
    let (open, truth, raw) = drive_square(1);
    assert_eq!(open.len(), 40);
    assert_eq!(open.link_count(), 39);
    assert!(open.link_residual() < 1e-9, "a tree is already consistent");
    assert_eq!(
        open.revision(),
        0,
        "relaxing a consistent tree moves no node"
    );
    let before = align_similarity(&raw, &truth, false).unwrap().rms;
    // close the loop: the start is seen again and the laps repeat
    let (map, _, _) = drive_square(3);
    assert_eq!(map.len(), 40, "revisits must not create nodes");
    assert_eq!(map.link_count(), 40, "exactly one loop-closure link");
    assert!(map.revision() > 0, "the loop closure moved nodes");
    let loaded = ExperienceMap::from_json(&map.to_json().unwrap(), "m").unwrap();
    assert_eq!(loaded.revision(), 0, "the count is not saved");
    let relaxed: Vec<[f64; 2]> = (0..40)
        .map(|k| {
            let p = map.node(k).unwrap().map_pose;
            [p.x, p.y]
        })
        .collect();
    let after = align_similarity(&relaxed, &truth, false).unwrap().rms;
    // measured: before 1.64 m, after 0.23 m (the 4% scale error remains)
    assert!(before > 1.5, "drift too small to test: {before}");
    assert!(after < 0.2 * before, "rms {before} → {after}");
    // the remaining error is the odometric scale error, which a similarity
    // removes: the uniform heading bias is spread evenly round the loop and the
    // relaxed map is the true square up to scale (measured rms 8e-15 m)
    let sim = align_similarity(&relaxed, &truth, true).unwrap();
    assert!(
        sim.rms < 1e-6 && (sim.scale - 1.0 / 1.04).abs() < 1e-6,
        "{sim:?}"
    );
    assert!(map.relaxation_movement() < map.config().relax_tolerance);
    assert!(
        map.link_residual() > 0.01,
        "the drifted links cannot all hold"
    );
}

#[test]
fn all_at_once_relaxation_also_closes_the_drifted_square_loop() {
    let (_, truth, raw) = drive_square(1);
    let before = align_similarity(&raw, &truth, false).unwrap().rms;
    let (map, _, _) = drive_square_with(3, RelaxationSchedule::Jacobi);
    assert_eq!((map.len(), map.link_count()), (40, 40));
    let relaxed: Vec<[f64; 2]> = (0..40)
        .map(|k| {
            let p = map.node(k).unwrap().map_pose;
            [p.x, p.y]
        })
        .collect();
    let after = align_similarity(&relaxed, &truth, false).unwrap().rms;
    let sim = align_similarity(&relaxed, &truth, true).unwrap();
    // measured: after 0.231 m (as Gauss–Seidel); the all-at-once passes
    // spread a correction round the loop more slowly, so 3 laps leave it
    // still settling (similarity rms 3.6e-5 m, movement 6e-7 per pass, where
    // Gauss–Seidel has settled to 8e-15 m), but its worst link is half as far
    // off (0.026 vs 0.052: the least-squares share of the disagreement)
    assert!(
        sim.rms < 1e-4 && (sim.scale - 1.0 / 1.04).abs() < 1e-4,
        "{sim:?}"
    );
    let (gs, _, _) = drive_square(3);
    assert!(
        map.link_residual() < 0.6 * gs.link_residual(),
        "{} vs {}",
        map.link_residual(),
        gs.link_residual()
    );
    assert!(after < 0.2 * before, "rms {before} → {after}");
}

#[test]
fn localisation_is_inversely_proportional_to_distance() {
    let mut map = ExperienceMap::new(ExperienceConfig::default()).unwrap();
    let s = [
        vec![1.0, 0.0, 0.0],
        vec![0.0, 1.0, 0.0],
        vec![1.0, 1.0, 1.0],
    ];
    let p = [[0.0, 0.0, 0.0], [20.0, 0.0, 0.0], [40.0, 0.0, 0.0]];
    for k in 0..3 {
        map.learn(&ev(s[k].clone(), p[k]), &Pose2::new(1.0, 0.0, 0.0))
            .unwrap();
    }
    let e = ev(vec![1.0, 0.2, 0.0], [3.0, 4.0, 0.0]);
    let q = map.localise(&e).unwrap();
    let cfg = map.config().clone();
    let d: Vec<f64> = (0..3)
        .map(|k| {
            cosine_distance(&e.state, &s[k]).unwrap() / cfg.state_threshold
                + cfg.pose_distance(&e.pose, &p[k]) / cfg.pose_threshold
                + cfg.distance_floor
        })
        .collect();
    let z: f64 = d.iter().map(|v| 1.0 / v).sum();
    for (qk, dk) in q.probs().iter().zip(&d) {
        assert!((qk - 1.0 / dk / z).abs() < 1e-12);
    }
    assert!(q.probs()[0] > q.probs()[2] && q.probs()[2] > q.probs()[1]);
    // the dynamics from the adjacency of the chain 0 – 1 – 2
    let t = map.transition(1, None).unwrap();
    assert_eq!(t.probs(), &[1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0]);
    let t = map.transition(0, None).unwrap();
    assert_eq!(t.probs(), &[0.5, 0.5, 0.0]);
    let mv = map.moves(1).unwrap();
    assert_eq!(mv.len(), 2);
    assert_eq!(
        map.transition(1, Some(&mv[1])).unwrap().probs(),
        &[0.0, 0.0, 1.0]
    );
    let bad = Move {
        from: 0,
        to: 2,
        length: 1.0,
    };
    assert!(map.transition(0, Some(&bad)).is_err());
    // posterior with that prior moves mass off the unreachable location
    let post = map
        .posterior(&e, &map.transition(0, None).unwrap())
        .unwrap();
    assert_eq!(post.probs()[2], 0.0);
    // bad evidence
    assert!(map.localise(&ev(vec![0.0; 3], [0.0; 3])).is_err());
    assert!(map.localise(&ev(vec![1.0; 4], [0.0; 3])).is_err());
    assert!(
        map.localise(&ev(vec![1.0; 3], [f64::NAN, 0.0, 0.0]))
            .is_err()
    );
    assert!(map.moves(3).is_err());
}

fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("actinf-location-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn save_load_round_trip() {
    let (mut map, _, _) = drive_square(2);
    let path = temp_path("square.json");
    map.save(&path).unwrap();
    let mut back = ExperienceMap::load(&path).unwrap();
    assert_eq!(back.len(), map.len());
    assert_eq!(back.link_count(), map.link_count());
    assert_eq!(back.current(), map.current());
    assert_eq!(back.robot_pose(), map.robot_pose());
    for k in 0..map.len() {
        let (a, b) = (map.node(k).unwrap(), back.node(k).unwrap());
        assert_eq!(a, b);
        assert_eq!(map.moves(k).unwrap(), back.moves(k).unwrap());
    }
    // the reloaded map continues exactly like the original
    let e = map.expected_evidence(5).unwrap();
    let step = Pose2::new(0.5, 0.1, 0.02);
    assert_eq!(
        map.learn(&e, &step).unwrap(),
        back.learn(&e, &step).unwrap()
    );
    for k in 0..map.len() {
        assert_eq!(
            map.node(k).unwrap().map_pose,
            back.node(k).unwrap().map_pose
        );
    }
    // no temporary file is left behind
    let left: Vec<_> = std::fs::read_dir(path.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(left.is_empty());
    let per_node = map.memory_per_node();
    assert!(per_node > 16.0 * 8.0 && per_node < 1024.0, "{per_node}");
}

#[test]
fn corrupt_files_are_refused_with_typed_errors() {
    let (map, _, _) = drive_square(1);
    let json = map.to_json().unwrap();
    let path = temp_path("corrupt.json");
    std::fs::write(&path, &json[..json.len() / 2]).unwrap();
    match ExperienceMap::load(&path) {
        Err(crate::Error::Parse { source_name, .. }) => {
            assert!(source_name.contains("corrupt.json"))
        }
        other => panic!("truncated file: {other:?}"),
    }
    let wrong = json.replace("actinf-experience-map", "something-else");
    assert!(matches!(
        ExperienceMap::from_json(&wrong, "x"),
        Err(crate::Error::Parse { .. })
    ));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let mut bad_link = v.clone();
    bad_link["links"][0]["to"] = serde_json::json!(4000);
    assert!(matches!(
        ExperienceMap::from_json(&bad_link.to_string(), "x"),
        Err(crate::Error::OutOfRange { index: 4000, .. })
    ));
    let mut zero = v.clone();
    zero["nodes"][3]["state"] = serde_json::json!(vec![0.0; 16]);
    assert!(matches!(
        ExperienceMap::from_json(&zero.to_string(), "x"),
        Err(crate::Error::InvalidValue { .. })
    ));
    let mut short = v.clone();
    short["nodes"][2]["state"] = serde_json::json!([1.0, 2.0]);
    assert!(matches!(
        ExperienceMap::from_json(&short.to_string(), "x"),
        Err(crate::Error::Shape { .. })
    ));
    let mut cfg = v;
    cfg["config"]["correction"] = serde_json::json!(3.0);
    assert!(ExperienceMap::from_json(&cfg.to_string(), "x").is_err());
    assert!(matches!(
        ExperienceMap::load(temp_path("missing.json")),
        Err(crate::Error::Io { .. })
    ));
}

/// Learns places A (state `at_distance(0)`, pose cells (30, 30, 0)), B one
/// metre on and C one metre to the side, each a new node; returns A's state.
fn three_places(m: &mut ExperienceMap) -> Vec<f64> {
    let a = at_distance(0.0);
    m.learn(&ev(a.clone(), [30.0, 30.0, 0.0]), &Pose2::default())
        .unwrap();
    m.learn(
        &ev(at_distance(0.9), [40.0, 30.0, 0.0]),
        &Pose2::new(1.0, 0.0, 0.0),
    )
    .unwrap();
    m.learn(
        &ev(at_distance(0.5), [40.0, 40.0, 0.0]),
        &Pose2::new(0.0, 1.0, 0.0),
    )
    .unwrap();
    assert_eq!(m.len(), 3);
    a
}

/// [`three_places`], then the robot comes back to A with its pose cells 3
/// heading cells (30°) further round.
fn relocalise_with_heading_offset(relative_heading: bool) -> ExperienceMap {
    let cfg = ExperienceConfig {
        relative_heading,
        ..ExperienceConfig::default()
    };
    let mut m = ExperienceMap::new(cfg).unwrap();
    let a = three_places(&mut m);
    // back at A, having turned by 30° on the way
    let up = m
        .learn(
            &ev(a, [30.5, 30.0, 3.0]),
            &Pose2::new(-1.0, -1.0, 30f64.to_radians()),
        )
        .unwrap();
    assert!(up.loop_closure && up.location == 0);
    m
}

#[test]
fn relocalisation_keeps_the_pose_cell_heading_offset() {
    let m = relocalise_with_heading_offset(true);
    // the robot faces A's heading plus 3 of 36 cells = 30°
    let rel = m.odometry_since_current();
    assert!((rel.theta - 30f64.to_radians()).abs() < 1e-12, "{rel:?}");
    assert_eq!((rel.x, rel.y), (0.0, 0.0));
    // the closure link C → A says A faces C's heading (30° turned minus the 30° offset)
    let link = m
        .graph()
        .edge_references()
        .find(|e| e.source().index() == 2 && e.target().index() == 0)
        .unwrap();
    assert!(link.weight().transform.theta.abs() < 1e-12);
    // RatSLAM's assumption without it: the robot faces A's heading exactly,
    // and the link claims A is turned by the full 30°
    let old = relocalise_with_heading_offset(false);
    assert_eq!(old.odometry_since_current().theta, 0.0);
}

#[test]
fn refined_relocalisation_uses_the_supplied_offset() {
    let mut m = ExperienceMap::new(ExperienceConfig::default()).unwrap();
    let a = three_places(&mut m);
    let offset = Pose2::new(0.4, -0.1, 0.05);
    let mut asked = Vec::new();
    let motion = Pose2::new(-0.6, -0.1, 0.05);
    m.learn_refined(&ev(a.clone(), [30.5, 30.0, 0.0]), &motion, |node, guess| {
        asked.push((node, guess));
        offset
    })
    .unwrap();
    assert_eq!(asked, vec![(0, Pose2::new(0.0, 0.0, 0.0))]);
    assert_eq!(m.odometry_since_current(), offset);
    // link C → A: A = C ⊕ motion ⊕ offset⁻¹
    let link = m
        .graph()
        .edge_references()
        .find(|e| e.source().index() == 2 && e.target().index() == 0)
        .unwrap();
    let expect = motion.compose(&Pose2::default().relative_to(&offset));
    let t = link.weight().transform;
    assert!((t.x - expect.x).abs() < 1e-12 && (t.y - expect.y).abs() < 1e-12);
    assert!((t.theta - expect.theta).abs() < 1e-12);
    // tracking on the frozen map names the same node and offset heading
    let tr = m.track(&ev(a, [30.2, 30.0, 2.0]), 2).unwrap();
    assert_eq!(tr.map(|t| t.0), Some(0));
    assert!((tr.unwrap().1 - 20f64.to_radians()).abs() < 1e-12);
    assert!(
        m.track(&ev(at_distance(0.0), [30.0, 30.0, 0.0]), 0)
            .unwrap()
            .is_none()
    );
    assert!(
        m.track(&ev(at_distance(0.0), [30.0, 30.0, 0.0]), 9)
            .is_err()
    );
}

mod corrupted_files {
    use super::*;
    use proptest::prelude::*;

    /// A small saved map (the square drive) as JSON text.
    fn saved() -> &'static str {
        static JSON: std::sync::OnceLock<String> = std::sync::OnceLock::new();
        JSON.get_or_init(|| drive_square(1).0.to_json().unwrap())
    }

    /// Byte offsets of the numeric literals in `json`.
    fn numbers(json: &str) -> Vec<(usize, usize)> {
        let b = json.as_bytes();
        let mut out = Vec::new();
        let mut i = 0;
        while i < b.len() {
            let starts = b[i] == b'-' || b[i].is_ascii_digit();
            if starts && (i == 0 || matches!(b[i - 1], b':' | b',' | b'[')) {
                let j = (i + 1..b.len())
                    .find(|&j| {
                        !(b[j].is_ascii_digit() || matches!(b[j], b'.' | b'e' | b'E' | b'-' | b'+'))
                    })
                    .unwrap_or(b.len());
                out.push((i, j));
                i = j;
            } else {
                i += 1;
            }
        }
        out
    }

    /// Whatever loads must be usable: localising, learning, relaxing,
    /// planning moves and saving again return values or typed errors.
    fn exercise(map: &mut ExperienceMap) {
        let d = map.node(0).map(|n| n.state.len()).unwrap_or(16);
        let e = ev(vec![1.0; d], [30.0, 30.0, 0.0]);
        if let Ok(q) = map.localise(&e) {
            assert!(q.probs().iter().all(|p| p.is_finite()));
        }
        for l in 0..map.len() {
            let _ = map.moves(l);
            let _ = map.expected_evidence(l);
            let _ = map.ambiguity(l);
        }
        let _ = map.relax(3);
        let _ = map.learn(&e, &Pose2::new(0.5, 0.0, 0.1));
        let _ = map.to_json();
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]

        /// A numeric literal replaced by an extreme or wrong value is refused
        /// with a typed error or loads into a usable map; never a panic.
        #[test]
        fn an_altered_number_never_panics(pick in any::<prop::sample::Index>(), v in prop::sample::select(vec![
            "0", "-1", "-0.0", "1e308", "-1e308", "1e-320", "3", "4000", "18446744073709551615", "0.5", "2.5e9",
        ])) {
            let json = saved();
            let spans = numbers(json);
            let (a, b) = spans[pick.index(spans.len())];
            let text = format!("{}{}{}", &json[..a], v, &json[b..]);
            if let Ok(mut map) = ExperienceMap::from_json(&text, "mutated") {
                exercise(&mut map);
            }
        }

        /// Truncated or byte-flipped text is a typed error or a usable map.
        #[test]
        fn a_flipped_or_cut_file_never_panics(cut in any::<prop::sample::Index>(), flip in any::<prop::sample::Index>(), byte in 32u8..127) {
            let mut bytes = saved().as_bytes().to_vec();
            let n = bytes.len();
            bytes[flip.index(n)] = byte;
            bytes.truncate(cut.index(n + 1).max(n / 2));
            let text = String::from_utf8(bytes).unwrap();
            if let Ok(mut map) = ExperienceMap::from_json(&text, "mutated") {
                exercise(&mut map);
            }
        }
    }
}

#[test]
fn shortcut_links_join_near_unlinked_nodes_the_check_accepts() {
    // a square driven once: 0 (0, 0) → 1 (2, 0) → 2 (2, 2) → 3 (0.3, 0.2),
    // every state different, so 3 is a new node linked only to 2
    let cfg = ExperienceConfig {
        pose_periods: [None, None, None],
        ..ExperienceConfig::default()
    };
    let mut map = ExperienceMap::new(cfg).unwrap();
    let one_hot = |i: usize| {
        let mut s = vec![0.0; 4];
        s[i] = 1.0;
        s
    };
    let path = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.3, 0.2]];
    let mut prev = Pose2::default();
    for (i, p) in path.iter().enumerate() {
        let here = Pose2::new(p[0], p[1], 0.0);
        // pose-cell poses 10 apart: nothing matches on the pose either
        map.learn(
            &ev(one_hot(i), [10.0 * i as f64, 0.0, 0.0]),
            &here.relative_to(&prev),
        )
        .unwrap();
        prev = here;
    }
    assert_eq!((map.len(), map.link_count()), (4, 3));
    let poses: Vec<Pose2> = (0..4).map(|i| map.node(i).unwrap().map_pose).collect();
    // a check that refuses everything adds nothing
    assert_eq!(map.link_nearby(0.5, |_, _, _| false).unwrap(), 0);
    // within 0.5 m only 0 and 3 (0.36 m apart); the check sees their transform
    let mut seen = Vec::new();
    let added = map
        .link_nearby(0.5, |i, j, t| {
            seen.push((i, j, *t));
            true
        })
        .unwrap();
    assert_eq!(added, 1);
    assert_eq!(seen.len(), 1);
    let (i, j, t) = seen[0];
    assert_eq!((i, j), (0, 3));
    assert!(
        (t.x - 0.3).abs() < 1e-12 && (t.y - 0.2).abs() < 1e-12,
        "{t:?}"
    );
    assert!(map.moves(0).unwrap().iter().any(|m| m.to == 3));
    // already linked: not offered again
    assert_eq!(map.link_nearby(0.5, |_, _, _| true).unwrap(), 0);
    // the link agrees with the relaxed poses: relaxing moves nothing
    map.relax(20);
    for (k, p) in poses.iter().enumerate() {
        assert!(map.node(k).unwrap().map_pose.distance(p) < 1e-12);
    }
    assert!(map.link_nearby(f64::NAN, |_, _, _| true).is_err());
    assert!(map.link_nearby(-1.0, |_, _, _| true).is_err());
}
