//! TUM RGB-D dataset I/O: write a simulated sequence, read it back, read a TUM-format
//! sequence with real-style timestamps, typed errors on corrupt input, atomicity,
//! and a property test over the text parsers.

use actinf::geometry::Pose2;
use actinf::io::image::{ImageData, write_png};
use actinf::io::tum::{TumSequence, parse_file_list, parse_trajectory, yaw_from_quat};
use actinf::world::robot::{Command, DiscreteAction};
use actinf::world::tum_writer::TumWriter;
use actinf::world::{Environment, NavConfig, NavEnv, TaskConfig, scenes};
use proptest::prelude::*;

fn record(dir: &std::path::Path, n: usize) -> (Vec<actinf::world::Frame>, Vec<Pose2>) {
    let mut env = NavEnv::new(scenes::room(), NavConfig::new(TaskConfig::exploration())).unwrap();
    let mut obs = env.reset(5).unwrap();
    let cam_h = env.config().camera.height_m;
    let mut w = TumWriter::create(dir, cam_h).unwrap();
    let (mut frames, mut poses) = (vec![], vec![]);
    let mut odo = env.current_info().pose;
    for k in 0..n {
        let truth = env.current_info().pose;
        let cmd = Command::Discrete(if k % 3 == 0 {
            DiscreteAction::TurnLeft
        } else {
            DiscreteAction::MoveForward
        });
        w.push(
            k as f64 / 10.0 + 100.0,
            &obs.frame,
            &truth,
            &odo,
            Some((&cmd, 0.25, 0.5)),
        )
        .unwrap();
        frames.push(obs.frame.clone());
        poses.push(truth);
        let r = env.step(&cmd).unwrap();
        odo = odo.compose(&r.observation.odometry);
        obs = r.observation;
    }
    w.finish().unwrap();
    (frames, poses)
}

#[test]
fn write_then_read_roundtrip() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    let (frames, poses) = record(&dir, 6);
    let seq = TumSequence::open(&dir, 0.02).unwrap();
    assert_eq!(seq.len(), 6);
    for k in 0..6 {
        let f = seq.frame(k).unwrap();
        assert_eq!(f.rgb, frames[k].rgb);
        for (a, b) in f.depth.iter().zip(&frames[k].depth) {
            assert!((a - b).abs() <= 1.0e-4 + 1e-6, "{a} {b}");
        }
        assert_eq!(seq.semantic(k, 0.02).unwrap().unwrap(), frames[k].semantic);
        let g = seq.groundtruth_at(k, 0.02).unwrap();
        assert!((g[0] - poses[k].x).abs() < 1e-6 && (g[1] - poses[k].y).abs() < 1e-6);
        let yaw = yaw_from_quat([g[3], g[4], g[5], g[6]]);
        assert!((yaw - poses[k].theta).abs() < 1e-5);
    }
    assert_eq!(seq.actions.as_ref().unwrap().len(), 6);
    assert_eq!(seq.actions.as_ref().unwrap()[0].1[0], "turn_left");
    assert_eq!(seq.odometry.as_ref().unwrap().len(), 6);
    // Only the final directory exists: no temporary left behind.
    let names: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("seq")]);
    // Refuses to overwrite.
    assert!(TumWriter::create(&dir, 0.88).is_err());
}

#[test]
fn unfinished_writer_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    {
        let mut w = TumWriter::create(tmp.path().join("seq"), 0.88).unwrap();
        let f = actinf::world::Frame::new(4, 3);
        w.push(0.0, &f, &Pose2::default(), &Pose2::default(), None)
            .unwrap();
    }
    assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
}

/// A directory in the TUM benchmark's own format (headers, 30 Hz RGB and depth with
/// their real-style offsets, 100 Hz ground truth), written by hand, not by TumWriter.
#[test]
fn reads_tum_benchmark_layout() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::create_dir_all(d.join("rgb")).unwrap();
    std::fs::create_dir_all(d.join("depth")).unwrap();
    let rgb_t = [
        "1305031102.175304",
        "1305031102.211214",
        "1305031102.243211",
        "1305031102.275326",
    ];
    let depth_t = [
        "1305031102.160407",
        "1305031102.194330",
        "1305031102.226738",
        "1305031102.262886",
    ];
    let mut rgb_txt = String::from(
        "# color images\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n",
    );
    let mut depth_txt = String::from(
        "# depth maps\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n",
    );
    for (k, t) in rgb_t.iter().enumerate() {
        write_png(
            d.join(format!("rgb/{t}.png")),
            8,
            6,
            &ImageData::Rgb8(vec![k as u8; 8 * 6 * 3]),
        )
        .unwrap();
        rgb_txt += &format!("{t} rgb/{t}.png\n");
    }
    for (k, t) in depth_t.iter().enumerate() {
        write_png(
            d.join(format!("depth/{t}.png")),
            8,
            6,
            &ImageData::Gray16(vec![5000 * (k as u16 + 1); 48]),
        )
        .unwrap();
        depth_txt += &format!("{t} depth/{t}.png\n");
    }
    std::fs::write(d.join("rgb.txt"), rgb_txt).unwrap();
    std::fs::write(d.join("depth.txt"), depth_txt).unwrap();
    let mut gt = String::from(
        "# ground truth trajectory\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp tx ty tz qx qy qz qw\n",
    );
    for k in 0..30 {
        gt += &format!(
            "{:.4} 1.3405 0.6266 1.6575 0.6574 0.6126 -0.2949 -0.3248\n",
            1305031102.17 + k as f64 * 0.01
        );
    }
    std::fs::write(d.join("groundtruth.txt"), gt).unwrap();
    let seq = TumSequence::open(d, 0.02).unwrap();
    // Candidates |t_rgb - t_depth| < 0.02, by hand: r3-d3 .012440, r0-d0 .014897,
    // r1-d2 .015524, r2-d2 .016473, r1-d1 .016884, r0-d1 .019026, r2-d3 .019675.
    // Greedy from the closest: (3,3), (0,0), (1,2); the rest reuse a taken stamp.
    assert_eq!(seq.pairs, vec![(0, 0), (1, 2), (3, 3)]);
    let f = seq.frame(1).unwrap();
    assert_eq!(f.rgb[0], 1);
    assert!((f.depth[0] - 3.0).abs() < 1e-6);
    assert!(seq.groundtruth_at(0, 0.02).is_some());
    assert!(seq.semantic(0, 0.02).unwrap().is_none());
    // Tighter threshold: only pairs closer than 0.015 s survive.
    let tight = TumSequence::open(d, 0.015).unwrap();
    assert_eq!(tight.pairs, vec![(0, 0), (3, 3)]);
}

#[test]
fn corrupt_and_truncated_files_are_typed_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    record(&dir, 3);
    // Truncated PNG.
    let seq = TumSequence::open(&dir, 0.02).unwrap();
    let rgb_file = dir.join(&seq.rgb[1].1[0]);
    let bytes = std::fs::read(&rgb_file).unwrap();
    std::fs::write(&rgb_file, &bytes[..bytes.len() / 2]).unwrap();
    let e = seq.frame(1).unwrap_err();
    assert!(matches!(e, actinf::Error::Parse { .. }), "{e}");
    assert!(e.to_string().contains(&seq.rgb[1].1[0]), "{e}");
    // Depth stored as 8-bit instead of 16-bit.
    let depth_file = dir.join(&seq.depth[seq.pairs[2].1].1[0]);
    write_png(&depth_file, 80, 64, &ImageData::Gray8(vec![0; 80 * 64])).unwrap();
    let e = seq.frame(2).unwrap_err();
    assert!(e.to_string().contains("16-bit"), "{e}");
    assert!(matches!(
        seq.frame(7),
        Err(actinf::Error::OutOfRange { .. })
    ));
    // Truncated ground-truth line.
    let gt = std::fs::read_to_string(dir.join("groundtruth.txt")).unwrap();
    std::fs::write(dir.join("groundtruth.txt"), &gt[..gt.len() - 12]).unwrap();
    let e = TumSequence::open(&dir, 0.02).unwrap_err();
    assert!(e.to_string().contains("groundtruth.txt"), "{e}");
    // Missing depth list.
    std::fs::remove_file(dir.join("depth.txt")).unwrap();
    assert!(matches!(
        TumSequence::open(&dir, 0.02),
        Err(actinf::Error::Io { .. })
    ));
}

proptest! {
    #[test]
    fn parsers_never_panic(text in "\\PC*") {
        let _ = parse_file_list(&text, "fuzz");
        let _ = parse_trajectory(&text, "fuzz");
    }

    #[test]
    fn parsers_never_panic_on_tum_like_lines(lines in proptest::collection::vec("[0-9 .,#\\t-]{0,40}( rgb/[0-9.]{0,12}\\.png)?", 0..20)) {
        let text = lines.join("\n");
        let _ = parse_file_list(&text, "fuzz");
        let _ = parse_trajectory(&text, "fuzz");
    }

    #[test]
    fn trajectories_roundtrip(poses in proptest::collection::vec((0.0f64..1e6, -50.0f64..50.0, -50.0f64..50.0, -3.1f64..3.1), 1..30)) {
        let mut text = String::from("# timestamp tx ty tz qx qy qz qw\n");
        for (t, x, y, th) in &poses {
            let q = actinf::io::tum::quat_from_yaw(*th);
            text += &format!("{t:.6} {x:.6} {y:.6} 0.88 {} {} {} {}\n", q[0], q[1], q[2], q[3]);
        }
        let got = parse_trajectory(&text, "gen").unwrap();
        prop_assert_eq!(got.len(), poses.len());
        for ((t, v), (t0, x, y, th)) in got.iter().zip(&poses) {
            prop_assert!((t - t0).abs() < 1e-6 && (v[0] - x).abs() < 1e-6 && (v[1] - y).abs() < 1e-6);
            prop_assert!((yaw_from_quat([v[3], v[4], v[5], v[6]]) - th).abs() < 1e-9);
        }
    }
}
