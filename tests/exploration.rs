//! Paper 002's exploration: the global policies on a real belief (frames of the 7 × 7 m room
//! mapped into the octree), the information-gain goal against brute force, and whole
//! episodes — deterministic, improving on the random baseline, with a sound map.

use actinf::agent::explore::{
    ExploreMethod, ExploreSettings, ExplorerConfig, GeometricMapper, MapperConfig,
};
use actinf::agent::metric_map::camera_intrinsics;
use actinf::geometry::Pose2;
use actinf::planning::exploration::{
    DistanceField, GlobalPolicy, GoalContext, InformationGainGoal, NearestFrontier, PlanningGrid,
    RandomGoal, ViewModel, reachable_frontiers,
};
use actinf::world::scenes::room;
use actinf::world::{CameraConfig, Renderer};

/// The room seen from one place at two headings: known free space in front, unknown behind.
fn belief() -> (GeometricMapper, PlanningGrid, DistanceField, Pose2) {
    let scene = room();
    let camera = CameraConfig::default();
    let renderer = Renderer::new(&scene, camera).unwrap();
    let mut mapper = GeometricMapper::new(camera, MapperConfig::default()).unwrap();
    let pose = Pose2::new(0.0, 0.0, 0.0);
    for theta in [0.0, 0.6] {
        let p = Pose2::new(pose.x, pose.y, theta);
        mapper.insert(&renderer.render(&p), &p).unwrap();
    }
    let grid = mapper.belief(1.0).unwrap().expect("something is known");
    let planning = PlanningGrid::new(&grid, 0.2, &[]).unwrap();
    let reach = planning.distance_from([pose.x, pose.y]).unwrap().unwrap();
    (mapper, planning, reach, pose)
}

fn view(mapper: &GeometricMapper) -> ViewModel {
    let camera = CameraConfig::default();
    ViewModel {
        intrinsics: camera_intrinsics(&camera),
        height: camera.height_m,
        stride: 8,
        max_range: 3.2,
        unknown_occupancy: mapper.tree().empirical_occupancy(),
    }
}

/// Runs `f` on a goal context over [`belief`].
fn with_context<R>(f: impl FnOnce(&GoalContext<'_>, &DistanceField) -> R) -> R {
    let (mapper, planning, reach, pose) = belief();
    let ctx = GoalContext {
        planning: &planning,
        reach: &reach,
        pose,
        map: mapper.tree(),
        view: view(&mapper),
    };
    f(&ctx, &reach)
}

#[test]
fn information_gain_goal_is_the_least_efe_frontier_by_brute_force() {
    with_context(|ctx, reach| {
        let mut policy = InformationGainGoal {
            max_candidates: usize::MAX,
            ..InformationGainGoal::default()
        };
        let choice = policy.choose(ctx).unwrap().expect("the room has frontiers");
        let frontiers = reachable_frontiers(ctx, policy.min_cluster, policy.min_distance);
        assert_eq!(choice.candidates, frontiers.len());
        // Brute force over every candidate and heading.
        let best = frontiers
            .iter()
            .map(|&(cell, d)| {
                let p = reach.center(cell);
                let ig = (0..4)
                    .map(|k| {
                        let h = std::f64::consts::TAU * k as f64 / 4.0;
                        ctx.map
                            .expected_information_gain(&ctx.view.at(p, h))
                            .unwrap()
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
                (cell, policy.cost_per_metre * d - ig, ig, d)
            })
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .unwrap();
        assert_eq!(choice.cell, best.0);
        let efe = choice.efe.unwrap();
        assert!((efe.total() - best.1).abs() < 1e-9);
        assert!((efe.state_info_gain - best.2).abs() < 1e-9);
        assert!((efe.utility + policy.cost_per_metre * best.3).abs() < 1e-9);
        efe.check_consistency(1e-9).unwrap();
        assert!(efe.state_info_gain > 0.0);
    });
}

#[test]
fn a_prohibitive_path_cost_makes_information_gain_the_nearest_frontier() {
    with_context(|ctx, reach| {
        let mut far_sighted = InformationGainGoal {
            max_candidates: usize::MAX,
            cost_per_metre: 1e9,
            ..InformationGainGoal::default()
        };
        let a = far_sighted.choose(ctx).unwrap().unwrap();
        let b = NearestFrontier::default().choose(ctx).unwrap().unwrap();
        assert_eq!(reach.values[a.cell], reach.values[b.cell]);
        // And a free path makes distance irrelevant: the view of most information wins.
        let mut free = InformationGainGoal {
            max_candidates: usize::MAX,
            cost_per_metre: 0.0,
            ..InformationGainGoal::default()
        };
        let c = free.choose(ctx).unwrap().unwrap();
        assert!(c.efe.unwrap().state_info_gain >= a.efe.unwrap().state_info_gain);
    });
}

#[test]
fn random_goals_are_reachable_and_seeded() {
    with_context(|ctx, reach| {
        let draw = |seed| {
            let mut p = RandomGoal::new(seed);
            (0..5)
                .map(|_| p.choose(ctx).unwrap().unwrap().cell)
                .collect::<Vec<_>>()
        };
        let a = draw(3);
        assert_eq!(a, draw(3));
        assert_ne!(a, draw(4));
        for cell in a {
            assert!(reach.values[cell].is_some_and(|d| d >= 1.0));
        }
    });
}

#[test]
fn exploring_the_room_is_deterministic_paired_and_maps_soundly() {
    let scene = room();
    let settings = ExploreSettings {
        steps: 150,
        ..ExploreSettings::default()
    };
    let cfg = ExplorerConfig::default();
    let run = |m: &str| {
        let mut o = ExploreMethod::parse(m)
            .unwrap()
            .run(&scene, &settings, cfg, 5)
            .unwrap();
        o.agent_seconds = 0.0; // wall time is the one thing a seed does not fix
        o
    };
    let ig = run("info-gain");
    assert_eq!(ig, run("info-gain"), "same seed, same episode");
    let random = run("random");
    assert_eq!(ig.steps, 150);
    assert_eq!(ig.trajectory[0], random.trajectory[0], "paired starts");
    assert_ne!(ig.trajectory, random.trajectory);
    // Coverage never falls along the episode.
    assert!(
        ig.curve
            .windows(2)
            .all(|w| w[1].1.area_m2 >= w[0].1.area_m2)
    );
    assert!(ig.coverage.fraction > 0.8, "{}", ig.coverage.fraction);
    let iou = ig.map_iou.expect("reference map built");
    assert!(iou.free > 0.6, "{iou:?}");
}

/// The first two training apartments, 300 steps, seed 0: the
/// expected-free-energy goal covers more than random goals and than the nearest frontier.
#[test]
fn information_gain_explores_apartments_faster_than_random_goals_and_frontiers() {
    let settings = ExploreSettings {
        steps: 300,
        reference_map: false,
        ..ExploreSettings::default()
    };
    let cfg = ExplorerConfig::default();
    let total = |m: &str| -> f64 {
        (0..2)
            .map(|i| {
                let scene =
                    actinf::world::scenes::apartment(actinf::world::scenes::Split::Train, i)
                        .unwrap();
                ExploreMethod::parse(m)
                    .unwrap()
                    .run(&scene, &settings, cfg, 0)
                    .unwrap()
                    .coverage
                    .area_m2
            })
            .sum()
    };
    let (ig, frontier, random) = (total("info-gain"), total("frontier"), total("random"));
    assert!(ig > random, "info-gain {ig:.2} vs random {random:.2}");
    assert!(ig > frontier, "info-gain {ig:.2} vs frontier {frontier:.2}");
}
