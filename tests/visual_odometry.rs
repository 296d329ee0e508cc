//! Paper 000's `F_vo`: frame pairs from expert drives carry their true relative pose, the
//! network learns to regress it, and its bundle round-trips with typed errors.
#![cfg(feature = "neural")]

use actinf::agent::map_drive::MapDriveConfig;
use actinf::agent::vo_data::{odometry_error, vo_drives};
use actinf::generative::neural::odometry::{
    VisualOdometry, VoConfig, VoTrainConfig, train_visual_odometry,
};
use actinf::geometry::Pose2;
use actinf::world::scenes::Split;

fn drive(steps: usize) -> MapDriveConfig {
    MapDriveConfig {
        steps,
        ..MapDriveConfig::default()
    }
}

#[test]
fn drives_give_true_increments_and_fvo_learns_them() {
    let vo = VisualOdometry::new(VoConfig::tiny(), 1).unwrap();
    let drives = vo_drives(&vo, Split::Train, &[3, 4], &drive(60)).unwrap();
    assert_eq!(
        drives,
        vo_drives(&vo, Split::Train, &[3, 4], &drive(60)).unwrap()
    );
    for d in &drives {
        assert_eq!(d.samples.len(), 60);
        assert_eq!(d.wheel.len(), 60);
        // Habitat's actions: a step of at most about 0.25 m (less after a bump) or a turn of
        // about 30°, never a full step and a full turn together
        for s in &d.samples {
            let (r, t) = (s.delta.norm(), s.delta.theta.abs().to_degrees());
            assert!(r < 0.3 && t < 40.0, "{:?}", s.delta);
            assert!(r < 0.12 || t < 10.0, "{:?}", s.delta);
        }
    }
    // the truth scores zero, the noisy wheel a little
    let truth: Vec<Vec<Pose2>> = drives
        .iter()
        .map(|d| d.samples.iter().map(|s| s.delta).collect())
        .collect();
    let exact = odometry_error(&drives, &truth);
    assert!(exact.step_translation < 1e-12 && exact.drift < 1e-9);
    let wheel: Vec<Vec<Pose2>> = drives.iter().map(|d| d.wheel.clone()).collect();
    let w = odometry_error(&drives, &wheel);
    assert!(
        w.step_translation > 0.0 && w.step_translation < 0.05,
        "{w:?}"
    );
    // training lowers the regression error on the training pairs
    let samples: Vec<_> = drives.iter().flat_map(|d| d.samples.clone()).collect();
    let before = {
        let p = vo
            .predict(&samples.iter().map(|s| s.pair.clone()).collect::<Vec<_>>())
            .unwrap();
        odometry_error(&drives[..1], &[p[..60].to_vec()])
    };
    let cfg = VoTrainConfig {
        steps: 150,
        batch: 16,
        lr: 3e-3,
        ..VoTrainConfig::default()
    };
    let rep = train_visual_odometry(&vo, &samples, &cfg).unwrap();
    assert!(rep.final_loss.is_finite());
    let after = {
        let p = vo
            .predict(&samples.iter().map(|s| s.pair.clone()).collect::<Vec<_>>())
            .unwrap();
        odometry_error(&drives[..1], &[p[..60].to_vec()])
    };
    assert!(
        after.step_heading < 0.5 * before.step_heading,
        "{before:?} → {after:?}"
    );
}

#[test]
fn bad_configurations_pairs_and_bundles_are_refused() {
    let mut cfg = VoConfig::tiny();
    cfg.encoder.channels = 4;
    assert!(
        VisualOdometry::new(cfg, 0).is_err(),
        "one frame is not a pair"
    );
    let mut cfg = VoConfig::tiny();
    cfg.scale[2] = 0.0;
    assert!(VisualOdometry::new(cfg, 0).is_err());
    let vo = VisualOdometry::new(VoConfig::tiny(), 0).unwrap();
    let e = &vo.config().encoder;
    let one = actinf::generative::neural::ssm::SsmImage::new(
        4,
        e.height,
        e.width,
        vec![0.1; 4 * e.height * e.width],
    )
    .unwrap();
    let other = actinf::generative::neural::ssm::SsmImage::new(
        3,
        e.height,
        e.width,
        vec![0.1; 3 * e.height * e.width],
    )
    .unwrap();
    assert!(vo.stack(&one, &other).is_err());
    let pair = vo.stack(&one, &one).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("fvo.safetensors");
    vo.save_bundle(&p).unwrap();
    let back = VisualOdometry::load_bundle(&p, Some(vo.config())).unwrap();
    assert_eq!(
        vo.predict(std::slice::from_ref(&pair)).unwrap(),
        back.predict(&[pair]).unwrap()
    );
    assert!(VisualOdometry::load_bundle(&p, Some(&VoConfig::cpu())).is_err());
    let bytes = std::fs::read(&p).unwrap();
    assert!(VisualOdometry::from_bytes_named(&bytes[..bytes.len() / 3], None, "cut").is_err());
}

#[test]
fn the_shipped_visual_odometry_loads() {
    let vo = actinf::generative::neural::odometry::shipped::apartments().unwrap();
    assert_eq!(vo.config(), &VoConfig::cpu());
}
