//! Paper 001's end-to-end velocity regressor: it learns the expert's twist from RGB-D and
//! the goal on held-out drives, its bundles round-trip, and bad input gets typed errors.

use actinf::Error;
use actinf::agent::velocity_data::{
    VelocityDataConfig, avoidance_errors, goal_in_body, velocity_drives, velocity_view,
};
use actinf::generative::neural::ssm::SsmImage;
use actinf::generative::neural::velocity::{
    VelocityConfig, VelocityRegressor, VelocitySample, VelocityTrainConfig, train_velocity,
    velocity_errors,
};
use actinf::geometry::Pose2;
use actinf::world::scenes::room;

fn drives(episodes: usize, seed: u64) -> Vec<VelocitySample> {
    let cfg = VelocityDataConfig {
        episodes,
        seed,
        ..VelocityDataConfig::default()
    };
    velocity_drives(&room(), &VelocityConfig::tiny(), &cfg)
        .unwrap()
        .into_iter()
        .flat_map(|d| d.samples)
        .collect()
}

/// Eq. 5 on the scaled twist of the constant prediction `mean` (the training mean).
fn constant_mse(samples: &[VelocitySample], mean: [f64; 2], scale: [f64; 2]) -> f64 {
    samples
        .iter()
        .map(|s| {
            ((s.twist[0] - mean[0]) / scale[0]).powi(2)
                + ((s.twist[1] - mean[1]) / scale[1]).powi(2)
        })
        .sum::<f64>()
        / (2.0 * samples.len() as f64)
}

#[test]
fn the_regressor_learns_the_experts_twist_on_held_out_drives() {
    let (train, val) = (drives(8, 0), drives(3, 0xa11));
    assert!(
        train.len() > 600 && val.len() > 150,
        "{} / {}",
        train.len(),
        val.len()
    );
    let net = VelocityRegressor::new(VelocityConfig::tiny(), 0).unwrap();
    let scale = net.config().twist_scale;
    let n = train.len() as f64;
    let mean = [
        train.iter().map(|s| s.twist[0]).sum::<f64>() / n,
        train.iter().map(|s| s.twist[1]).sum::<f64>() / n,
    ];
    let baseline = constant_mse(&val, mean, scale);
    let untrained = velocity_errors(&net, &val).unwrap();
    let cfg = VelocityTrainConfig {
        steps: 200,
        eval_every: 50,
        eval_train_samples: 128,
        ..VelocityTrainConfig::default()
    };
    let rep = train_velocity(&net, &train, &val, &cfg).unwrap();
    let trained = rep.curve.last().unwrap().validation;
    assert_eq!(rep.curve.len(), 5, "steps 0, 50, ..., 200");
    assert_eq!(rep.curve[0].validation, untrained);
    // The untrained network is no better than the constant; the trained one removes over a
    // third of the error the constant leaves (the twist is mostly "ahead at v_max", so the
    // constant is a strong baseline; turning is where the images and the goal matter).
    assert!(
        untrained.mse > baseline,
        "untrained {untrained:?} vs {baseline}"
    );
    assert!(
        trained.mse < 0.65 * baseline,
        "trained {trained:?} vs constant {baseline}"
    );
    assert!(trained.mae_omega < 0.35, "{trained:?}");
    // The split by the blind law covers every frame; on the "direct" frames the blind law is
    // within its 0.3 rad/s band by definition, on the others outside it.
    let av = avoidance_errors(&net, &val).unwrap();
    assert_eq!(av.avoidance_frames + av.direct_frames, val.len());
    assert!(av.direct_blind <= 0.3 && av.avoidance_blind > 0.3, "{av:?}");
}

#[test]
fn training_is_deterministic_and_bundles_round_trip() {
    let samples = drives(1, 5);
    let (train, val) = samples.split_at(samples.len() - 20);
    let cfg = VelocityTrainConfig {
        steps: 4,
        batch: 8,
        eval_every: 2,
        eval_train_samples: 16,
        ..VelocityTrainConfig::default()
    };
    let run = || {
        let net = VelocityRegressor::new(VelocityConfig::tiny(), 3).unwrap();
        let rep = train_velocity(&net, train, val, &cfg).unwrap();
        (net, rep)
    };
    let (a, ra) = run();
    let (_, rb) = run();
    assert_eq!(ra.train.losses, rb.train.losses);
    assert_eq!(ra.curve, rb.curve);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.safetensors");
    a.save_bundle(&path).unwrap();
    let b = VelocityRegressor::load_bundle(&path, Some(&VelocityConfig::tiny())).unwrap();
    let views: Vec<SsmImage> = val.iter().map(|s| s.view.clone()).collect();
    let goals: Vec<[f64; 2]> = val.iter().map(|s| s.goal).collect();
    assert_eq!(
        a.predict(&views, &goals).unwrap(),
        b.predict(&views, &goals).unwrap()
    );
    // Another configuration, truncated and corrupt files: typed errors.
    assert!(matches!(
        VelocityRegressor::load_bundle(&path, Some(&VelocityConfig::cpu())),
        Err(Error::Config(_))
    ));
    let bytes = std::fs::read(&path).unwrap();
    for cut in [0, 8, bytes.len() / 2, bytes.len() - 1] {
        let r = VelocityRegressor::from_bytes_named(&bytes[..cut], None, "cut");
        assert!(matches!(r, Err(Error::Parse { .. })), "cut at {cut}: {r:?}");
    }
}

#[test]
fn bad_inputs_get_typed_errors() {
    let cfg = VelocityConfig::tiny();
    let net = VelocityRegressor::new(cfg.clone(), 0).unwrap();
    let wrong = SsmImage::new(
        3,
        cfg.height,
        cfg.width,
        vec![0.5; 3 * cfg.height * cfg.width],
    )
    .unwrap();
    assert!(matches!(
        net.predict(&[wrong], &[[1.0, 0.0]]),
        Err(Error::Shape { .. })
    ));
    let view = SsmImage::new(4, cfg.height, cfg.width, vec![0.5; cfg.pixels()]).unwrap();
    assert!(matches!(
        net.predict(std::slice::from_ref(&view), &[[f64::NAN, 0.0]]),
        Err(Error::Numerical(_))
    ));
    assert!(matches!(
        net.predict(&[view], &[]),
        Err(Error::Shape { .. })
    ));
    let bad = VelocityConfig {
        twist_scale: [0.0, 1.0],
        ..cfg.clone()
    };
    assert!(matches!(
        VelocityRegressor::new(bad, 0),
        Err(Error::Config(_))
    ));
    // A frame whose depth buffer does not match its size.
    let mut frame = actinf::world::camera::Frame::new(20, 16);
    frame.depth.pop();
    assert!(matches!(
        velocity_view(&frame, &cfg),
        Err(Error::Shape { .. })
    ));
    // The goal in the body frame: ahead is +x, to the left is +y.
    let pose = Pose2::new(1.0, 1.0, std::f64::consts::FRAC_PI_2);
    let g = goal_in_body(&pose, [1.0, 3.0]);
    assert!((g[0] - 2.0).abs() < 1e-12 && g[1].abs() < 1e-12, "{g:?}");
    let g = goal_in_body(&pose, [0.0, 1.0]);
    assert!(g[0].abs() < 1e-12 && (g[1] - 1.0).abs() < 1e-12, "{g:?}");
}

#[test]
fn the_shipped_regressor_loads_and_drives_a_held_out_room_episode_to_its_goal() {
    use actinf::agent::point_goal::{PointGoalConfig, PointGoalMethod, run_point_goal_suite};
    let net = actinf::generative::neural::velocity::shipped::room().unwrap();
    assert_eq!(net.config(), &VelocityConfig::cpu());
    // Episodes of seed 77: drawn by the point-goal suite's own stream, unlike the training and
    // validation drives, and not among the report's episodes (seed 1000).
    let s = run_point_goal_suite(
        &room(),
        (1.5, 5.0),
        1,
        77,
        &[PointGoalMethod::Regressor(&net)],
        &PointGoalConfig::default(),
    )
    .unwrap();
    assert_eq!(s[0].success, 1.0, "{:?}", s[0]);
}
