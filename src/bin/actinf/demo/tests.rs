use super::*;
use actinf::generative::neural::ssm::SsmConfig;
use actinf::geometry::Pose2;

fn short_args(out: &Path) -> DemoArgs {
    DemoArgs {
        frames: 160,
        episodes: 1,
        location_episodes: 1,
        out: out.to_path_buf(),
        seed: 3,
        model: None,
        max_steps: 15,
        state_weight: 1.0,
        nav_map: "full".into(),
        localisation: "particles".into(),
        shortcut_radius: mapping::SHORTCUT_RADIUS,
        no_free_space: false,
    }
}

fn tiny() -> DeepSsm {
    DeepSsm::new(SsmConfig::tiny(), 5).unwrap()
}

#[test]
fn same_seed_same_map_and_a_complete_report() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let src = ModelSource::Untrained(5);
    let ra = run_with(&short_args(&a), tiny(), &src).unwrap();
    let rb = run_with(&short_args(&b), tiny(), &src).unwrap();
    let ja = std::fs::read_to_string(a.join("map.json")).unwrap();
    let jb = std::fs::read_to_string(b.join("map.json")).unwrap();
    assert_eq!(ja, jb, "same seed, same map");
    assert_eq!(ra.maps.len(), 4);
    let full = &ra.maps[0];
    assert!(full.nodes >= 2 && full.map_rmse.is_finite());
    // The memory figure is the full map's, recomputed from the saved map's own
    // sizes: per node its f64 latent state (the model's dimension), the node
    // record and petgraph's two u32 edge-list heads; per link the link record
    // and petgraph's two u32 next pointers and two u32 endpoints; plus the map.
    use actinf::generative::location::{Experience, Link};
    let saved = ExperienceMap::load(a.join("map.json")).unwrap();
    assert_eq!((saved.len(), saved.link_count()), (full.nodes, full.links));
    let dim = SsmConfig::tiny().state_dim;
    assert!(saved.graph().node_weights().all(|e| e.state.len() == dim));
    let per_node = dim * size_of::<f64>() + size_of::<Experience>() + 2 * size_of::<u32>();
    let per_link = size_of::<Link>() + 4 * size_of::<u32>();
    let expected = full.nodes * per_node + full.links * per_link + size_of::<ExperienceMap>();
    assert_eq!(full.memory_bytes, expected, "{full:?}");
    assert!((full.bytes_per_node * full.nodes as f64 - expected as f64).abs() < 1e-6);
    assert_eq!(ra.episodes.len(), 2);
    // the upper-bound run with the true pose, as many episodes
    assert_eq!(ra.oracle_episodes.len(), 2);
    assert!(ra.markdown.contains("| images, true pose on the map | 1 |"));
    assert!(navigate::Localisation::parse("gps").is_err());
    assert_eq!(
        ra.episodes.iter().map(|e| e.steps).collect::<Vec<_>>(),
        rb.episodes.iter().map(|e| e.steps).collect::<Vec<_>>()
    );
    for f in [
        "report.md",
        "map_full.svg",
        "map_full.png",
        "map_odometry_only.png",
        "map_latent_only.svg",
        "map_no_scan.png",
        "navigation.svg",
        "navigation.png",
        "navigation_trace.csv",
        "map_nodes.csv",
    ] {
        assert!(a.join(f).metadata().unwrap().len() > 100, "{f}");
    }
    assert!(ra.markdown.contains("| full model"));
    // a different seed drives a different (noisy) route
    let c = dir.path().join("c");
    let mut args = short_args(&c);
    args.seed = 4;
    run_with(&args, tiny(), &src).unwrap();
    assert_ne!(ja, std::fs::read_to_string(c.join("map.json")).unwrap());
}

#[test]
fn corrupt_saved_map_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a");
    let mut args = short_args(&a);
    args.episodes = 0;
    args.location_episodes = 0;
    run_with(&args, tiny(), &ModelSource::Untrained(5)).unwrap();
    let p = a.join("map.json");
    let good = std::fs::read_to_string(&p).unwrap();
    assert!(ExperienceMap::load(&p).is_ok());
    std::fs::write(&p, &good[..good.len() / 2]).unwrap();
    let e = ExperienceMap::load(&p).unwrap_err().to_string();
    assert!(e.contains("map.json"), "{e}");
    std::fs::write(&p, good.replacen("\"visits\":", "\"visits\":-", 1)).unwrap();
    assert!(ExperienceMap::load(&p).is_err());
}

#[test]
fn bad_arguments_are_typed_errors() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = short_args(dir.path());
    args.frames = 0;
    assert!(run_with(&args, tiny(), &ModelSource::Untrained(5)).is_err());
    let mut args = short_args(dir.path());
    args.nav_map = "nope".into();
    args.frames = 40;
    assert!(matches!(
        run_with(&args, tiny(), &ModelSource::Untrained(5)),
        Err(Error::InvalidValue { .. })
    ));
}

#[test]
fn map_frame_arrival_and_blocked_links() {
    use actinf::generative::location::{ExperienceConfig, LocationModel, StatePose};
    use actinf::geometry::Pose2 as P;
    let mut map = ExperienceMap::new(ExperienceConfig {
        pose_threshold: 1.0,
        pose_periods: [None, None, None],
        ..ExperienceConfig::default()
    })
    .unwrap();
    let mut prev = P::new(0.0, 0.0, 0.0);
    for i in 0..3 {
        let here = P::new(2.0 * i as f64, 0.0, 0.0);
        map.learn(
            &StatePose {
                state: vec![1.0, i as f64],
                pose: [2.0 * i as f64, 0.0, 0.0],
            },
            &here.relative_to(&prev),
        )
        .unwrap();
        prev = here;
    }
    let mut f = map_frame::MapFrame {
        map,
        metres: 1.0,
        reach: 0.5,
        blocked: Vec::new(),
    };
    let near = |x: f64| map_frame::MapEvidence {
        state: vec![1.0, 0.0],
        pose: [x, 0.0, 0.0],
    };
    let p1 = f.map.node(1).unwrap().map_pose.x;
    assert!(f.reached(1, &near(p1 + 0.3)).unwrap());
    assert!(!f.reached(1, &near(p1 + 0.7)).unwrap());
    assert!(f.reached(9, &near(0.0)).is_err());
    assert_eq!(f.moves(1).unwrap().len(), 2);
    f.block(2, 1);
    f.block(1, 2);
    assert_eq!(f.blocked.len(), 1, "one unordered pair");
    let m = f.moves(1).unwrap();
    assert_eq!(m.len(), 1);
    assert_eq!(m[0].to, 0);
    assert!(f.moves(2).unwrap().is_empty());
}

#[test]
fn horizon_scans_of_the_warehouse_recover_a_known_offset() {
    use actinf::generative::pose::{ScanMatchConfig, match_scans};
    use actinf::world::{CameraConfig, Renderer, scenes};
    let scene = scenes::warehouse();
    let renderer = Renderer::new(
        &scene,
        CameraConfig {
            width: 64,
            height: 48,
            ..CameraConfig::default()
        },
    )
    .unwrap();
    let focal = renderer.camera().focal_px();
    let cfg = ScanMatchConfig::default();
    // facing east along an aisle towards the east cross aisle, and at a rack end
    let (mut checked, mut full) = (0, 0);
    for (x, y, th) in [
        (12.0, 5.1, 0.0),
        (16.0, 8.1, 1.2),
        (2.4, 1.6, 0.3),
        (9.0, 11.6, 3.0),
    ] {
        let at = Pose2::unwrapped(x, y, th);
        let reference = super::drive::horizon_scan(&renderer.render(&at), focal).unwrap();
        // the robot 0.3 m on, 0.1 m to the left, turned by 0.1 rad
        let truth = Pose2::new(0.3, 0.1, 0.1);
        let moved = at.compose(&Pose2::unwrapped(truth.x, truth.y, truth.theta));
        let current = super::drive::horizon_scan(&renderer.render(&moved), focal).unwrap();
        let Some(m) = match_scans(&current, &reference, Pose2::default(), &cfg) else {
            continue;
        };
        checked += 1;
        // across the scanned surfaces the offset is recovered to a few cm
        assert!(
            (m.pose.theta - truth.theta).abs() < 0.03,
            "{x},{y}: {:?}",
            m.pose
        );
        if m.fully_constrained {
            full += 1;
            assert!(
                (m.pose.x - truth.x).hypot(m.pose.y - truth.y) < 0.08,
                "{x},{y}: {:?}",
                m.pose
            );
        }
    }
    assert!(
        checked >= 3 && full >= 1,
        "{checked} matched, {full} fully constrained"
    );
}

#[test]
fn episode_pose_error_and_turn_share_come_from_the_trace() {
    let row = |x: f64, est_x: f64, action: [f64; 2]| navigate::TraceRow {
        step: 0,
        true_pose: [x, 1.0, 0.0],
        est_pose: [0.0; 3],
        est_world: [est_x, 1.0],
        location: 0,
        location_prob: 1.0,
        next: 0,
        state_distance: 0.0,
        action,
        collided: false,
    };
    let metrics = actinf::world::metrics::NavMetrics {
        success: 0.0,
        spl: 0.0,
        soft_spl: 0.0,
        distance_to_goal: 1.0,
        dts: 0.0,
        path_length: 0.0,
    };
    let mut e = EpisodeResult {
        image_goal: true,
        start: [0.0; 2],
        goal: [0.0; 2],
        goal_node: 0,
        goal_node_error: 0.0,
        steps: 0,
        high_level_steps: 0,
        replans: 0,
        bumps: 0,
        detours: 0,
        metrics,
        trajectory: Vec::new(),
        first_route: Vec::new(),
        trace: Vec::new(),
    };
    assert_eq!(e.mean_pose_error(), 0.0);
    assert_eq!(e.turn_steps(), (0, 0));
    e.trace = vec![
        row(0.0, 1.0, [0.5, 0.0]),
        row(0.0, 3.0, [0.0, 1.5]),
        row(2.0, 2.0, [0.0, -1.5]),
        // the final stop: counts for the pose error, not as a move
        row(2.0, 0.0, [0.0, 0.0]),
    ];
    assert!((e.mean_pose_error() - (1.0 + 3.0 + 0.0 + 2.0) / 4.0).abs() < 1e-12);
    assert_eq!(e.turn_steps(), (2, 3));
}
