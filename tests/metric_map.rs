//! Paper 001's map on a recorded drive: a TUM RGB-D sequence of the 7 × 7 m room, fused into
//! a semantic octree, checked against the scene's true geometry and labels, read back under
//! TUM's own (optical-frame) pose convention, and planned on.

use actinf::agent::metric_map::{
    PoseConvention, SequenceMapConfig, map_sequence, sequence_pose_convention,
};
use actinf::generative::map::{OccupancyOctree, OccupancyParams, SemanticOctree, VoxelData};
use actinf::geometry::{Pose2, Vec2};
use actinf::io::tum::TumSequence;
use actinf::planning::metric::{GridPlanner, PurePursuit};
use actinf::world::record::{DrivePolicy, RecordConfig, record};
use actinf::world::{OccupancyGrid, Scene, SemanticClass, scenes::room};
use std::path::Path;

fn recorded(dir: &Path, frames: usize) -> Scene {
    let scene = room();
    let cfg = RecordConfig {
        frames,
        policy: DrivePolicy::Loop,
        ..RecordConfig::default()
    };
    record(&scene, &cfg, dir).unwrap();
    scene
}

/// Distance from a point to the nearest solid of the scene, and that solid's class (walls
/// and obstacles are boxes; the floor and ceiling planes).
fn nearest_solid(scene: &Scene, p: [f64; 3]) -> (f64, SemanticClass) {
    let mut best = (p[2].abs(), SemanticClass::Floor);
    let ceiling = (scene.ceiling_height - p[2]).abs();
    if ceiling < best.0 {
        best = (ceiling, SemanticClass::Ceiling);
    }
    for o in &scene.objects {
        let xs: Vec<f64> = o.polygon.iter().map(|v| v[0]).collect();
        let ys: Vec<f64> = o.polygon.iter().map(|v| v[1]).collect();
        let lo = [
            xs.iter().cloned().fold(f64::MAX, f64::min),
            ys.iter().cloned().fold(f64::MAX, f64::min),
            o.z[0],
        ];
        let hi = [
            xs.iter().cloned().fold(f64::MIN, f64::max),
            ys.iter().cloned().fold(f64::MIN, f64::max),
            o.z[1],
        ];
        let d: f64 = (0..3)
            .map(|a| (lo[a] - p[a]).max(p[a] - hi[a]).max(0.0).powi(2))
            .sum::<f64>()
            .sqrt();
        if d < best.0 {
            best = (d, o.class);
        }
    }
    best
}

#[test]
fn the_semantic_octree_of_a_recorded_drive_matches_the_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("room");
    let scene = recorded(&dir, 120);
    let seq = TumSequence::open(&dir, 0.02).unwrap();
    assert_eq!(
        sequence_pose_convention(&seq).unwrap(),
        PoseConvention::Body
    );
    assert!(seq.camera.is_some(), "recordings carry camera.txt");
    let (tree, report) = map_sequence(&seq, &SequenceMapConfig::default(), |_, _| {}).unwrap();
    assert_eq!((report.frames, report.without_pose), (120, 0));
    assert!(report.labelled);
    let half_diagonal = tree.resolution() * 3f64.sqrt() / 2.0;
    let (mut occupied, mut labelled, mut right) = (0, 0, 0);
    for leaf in tree.leaves() {
        let d = tree.data(leaf.id);
        if leaf.depth < 16 || !tree.params().is_occupied(d.log_odds()) {
            continue;
        }
        occupied += 1;
        let (dist, class) = nearest_solid(&scene, tree.leaf_center(&leaf));
        // Exact depth and poses: every occupied voxel holds a surface point.
        assert!(
            dist <= half_diagonal + 1e-9,
            "occupied voxel {dist:.3} m from any surface"
        );
        if let Some(l) = d.label() {
            labelled += 1;
            right += usize::from(l == class.label());
        }
    }
    assert!(occupied > 5000, "{occupied} occupied voxels");
    let accuracy = right as f64 / labelled as f64;
    assert!(labelled as f64 > 0.99 * occupied as f64);
    eprintln!(
        "voxel label accuracy {accuracy:.4} ({labelled} labelled of {occupied} occupied voxels)"
    );
    // Voxels at the seams of two surfaces may carry the other one's label.
    assert!(accuracy > 0.9, "voxel label accuracy {accuracy:.3}");
    // The .bt and .ot files read back as the tree.
    let p = OccupancyParams::default();
    let bt = OccupancyOctree::from_bt_bytes(&tree.to_bt_bytes(), p, "bt").unwrap();
    assert!(bt.to_bt_bytes() == tree.to_bt_bytes(), ".bt round trip");
    let palette = actinf::agent::metric_map::class_palette();
    let ot =
        SemanticOctree::from_color_ot_bytes(&tree.to_color_ot_bytes(&palette), p, &palette, "ot")
            .unwrap();
    assert!(
        ot.to_color_ot_bytes(&palette) == tree.to_color_ot_bytes(&palette),
        ".ot round trip"
    );
}

/// Quaternion `[x, y, z, w]` of a rotation matrix (Shepperd's method).
fn quaternion(r: [[f64; 3]; 3]) -> [f64; 4] {
    let t = r[0][0] + r[1][1] + r[2][2];
    if t > 0.0 {
        let s = (t + 1.0).sqrt() * 2.0;
        [
            (r[2][1] - r[1][2]) / s,
            (r[0][2] - r[2][0]) / s,
            (r[1][0] - r[0][1]) / s,
            s / 4.0,
        ]
    } else if r[0][0] > r[1][1] && r[0][0] > r[2][2] {
        let s = (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt() * 2.0;
        [
            s / 4.0,
            (r[0][1] + r[1][0]) / s,
            (r[0][2] + r[2][0]) / s,
            (r[2][1] - r[1][2]) / s,
        ]
    } else if r[1][1] > r[2][2] {
        let s = (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt() * 2.0;
        [
            (r[0][1] + r[1][0]) / s,
            s / 4.0,
            (r[1][2] + r[2][1]) / s,
            (r[0][2] - r[2][0]) / s,
        ]
    } else {
        let s = (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt() * 2.0;
        [
            (r[0][2] + r[2][0]) / s,
            (r[1][2] + r[2][1]) / s,
            s / 4.0,
            (r[1][0] - r[0][1]) / s,
        ]
    }
}

#[test]
fn tum_optical_poses_give_the_same_map_as_body_poses() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("room");
    recorded(&dir, 40);
    let cfg = SequenceMapConfig {
        resolution: 0.1,
        ..SequenceMapConfig::default()
    };
    let body = map_sequence(&TumSequence::open(&dir, 0.02).unwrap(), &cfg, |_, _| {})
        .unwrap()
        .0;
    // Rewrite the ground truth as TUM writes it: the optical frame's pose, no actinf header.
    let gt = std::fs::read_to_string(dir.join("groundtruth.txt")).unwrap();
    let mut optical = String::from("# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n");
    for l in gt.lines().filter(|l| !l.starts_with('#')) {
        let v: Vec<f64> = l.split_whitespace().map(|w| w.parse().unwrap()).collect();
        let t = actinf::generative::map::RigidTransform::body_to_optical(
            [v[1], v[2], v[3]],
            [v[4], v[5], v[6], v[7]],
        )
        .unwrap();
        let q = quaternion(t.rotation);
        optical.push_str(&format!(
            "{} {} {} {} {} {} {} {}\n",
            l.split_whitespace().next().unwrap(),
            v[1],
            v[2],
            v[3],
            q[0],
            q[1],
            q[2],
            q[3]
        ));
    }
    std::fs::write(dir.join("groundtruth.txt"), optical).unwrap();
    let seq = TumSequence::open(&dir, 0.02).unwrap();
    assert_eq!(
        sequence_pose_convention(&seq).unwrap(),
        PoseConvention::Optical
    );
    let opt = map_sequence(&seq, &cfg, |_, _| {}).unwrap().0;
    // The same rotation rounded through a quaternion: at most a few border voxels differ.
    let keys = |t: &SemanticOctree| -> std::collections::BTreeSet<_> {
        t.leaves()
            .iter()
            .filter(|l| t.params().is_occupied(t.data(l.id).log_odds()))
            .map(|l| (l.key, l.depth))
            .collect()
    };
    let (a, b) = (keys(&body), keys(&opt));
    let differ = a.symmetric_difference(&b).count();
    assert!(
        differ * 1000 <= a.len(),
        "{differ} of {} occupied leaves differ",
        a.len()
    );
    // Swapping the conventions by hand is caught: the map changes wholesale.
    let wrong = SequenceMapConfig {
        poses: Some(PoseConvention::Body),
        ..cfg
    };
    let w = keys(&map_sequence(&seq, &wrong, |_, _| {}).unwrap().0);
    assert!(a.intersection(&w).count() * 2 < a.len());
}

#[test]
fn a_star_on_the_projected_map_drives_across_the_room_without_collision() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("room");
    let scene = recorded(&dir, 300);
    let seq = TumSequence::open(&dir, 0.02).unwrap();
    let (tree, _) = map_sequence(&seq, &SequenceMapConfig::default(), |_, _| {}).unwrap();
    let grid = tree.project(0.05, 0.7, |d| d.label()).unwrap();
    let planner = GridPlanner::new(&grid, 0.2, false).unwrap();
    let truth = OccupancyGrid::from_scene(&scene, 0.02, 0.15).unwrap();
    for (start, goal) in [([0.6, 0.6], [6.2, 4.5]), ([0.6, 6.5], [4.0, 2.8])] {
        let path = planner.plan(start, goal).unwrap().expect("a path");
        let straight = ((goal[0] - start[0]).powi(2) + (goal[1] - start[1]).powi(2)).sqrt();
        assert!(path.length >= straight - 1e-9 && path.length < 1.6 * straight);
        let pp = PurePursuit::default();
        let mut pose = Pose2::new(start[0], start[1], 0.0);
        let mut steps = 0;
        while let Some(t) = pp.command(&pose, &path.points) {
            pose = pose.integrate(&t, 0.1);
            assert!(
                truth.is_free(Vec2::new(pose.x, pose.y)),
                "collision at {pose:?}"
            );
            steps += 1;
            assert!(steps < 3000);
        }
        assert!(((pose.x - goal[0]).powi(2) + (pose.y - goal[1]).powi(2)).sqrt() <= 0.1);
    }
}

#[test]
fn point_goal_navigation_on_the_online_map_reaches_its_goals() {
    use actinf::agent::point_goal::{PointGoalConfig, PointGoalMethod, run_point_goal_suite};
    let methods = [PointGoalMethod::Expert, PointGoalMethod::OnlineMap];
    // The first two seeded episodes of the room (3.4 and 3.6 m geodesic): the map starts
    // empty, so the robot plans through unknown space and replans as it sees obstacles.
    let s = run_point_goal_suite(
        &room(),
        (1.5, 5.0),
        2,
        0,
        &methods,
        &PointGoalConfig::default(),
    )
    .unwrap();
    assert_eq!(s[0].success, 1.0, "expert {:?}", s[0]);
    assert_eq!(s[1].success, 1.0, "online map {:?}", s[1]);
    assert!(s[1].spl > 0.9 && s[1].collisions == 0.0, "{:?}", s[1]);
}
