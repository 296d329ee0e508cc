//! Paper 002's neural mapper (Active Neural SLAM's mapper with NAVS's switchable CBAM):
//! the geometric egocentric target on a hand-checkable view, the network's shapes and the
//! parameter sets of the four attention variants, a few training steps lower the loss, the
//! bundle round-trips with typed errors, and training is deterministic.
#![cfg(feature = "neural")]

use actinf::Error;
use actinf::agent::ans_data::{
    AnsDataConfig, EgoProjection, ans_samples, ego_target, mapper_camera,
};
use actinf::agent::segment_data::{Augment, SegScene};
use actinf::generative::neural::ans::{
    AnsMapper, AnsMapperConfig, AnsSample, AnsTrainConfig, Attention, MapScores,
    evaluate_ans_mapper, mapper_loss, train_ans_mapper,
};
use actinf::generative::neural::ssm::SsmImage;
use actinf::geometry::Pose2;
use actinf::world::Renderer;
use actinf::world::scenes::{Split, room};
use candle_core::{DType, Device, Tensor};

fn tiny_data(
    split: Split,
    scenes: std::ops::Range<usize>,
    frames: usize,
    seed: u64,
) -> Vec<AnsSample> {
    let cfg = AnsDataConfig {
        scenes: scenes.map(|i| SegScene::Apartment(split, i)).collect(),
        frames_per_scene: frames,
        augment: Augment::standard(),
        projection: EgoProjection::default(),
        seed,
    };
    ans_samples(&cfg, &AnsMapperConfig::tiny(Attention::Both)).unwrap()
}

#[test]
fn the_geometric_target_of_a_wall_ahead_is_a_row_of_obstacles_with_free_space_before_it() {
    // the room's west wall is the plane x = 0.1; from x = 2.15 facing west it is 2.05 m
    // ahead, in the middle of the cells 2.0–2.1 m (row 31 − 20 = 11 of the 32×32 map), and
    // nothing else of the room is in view (the table and pillar are outside the 90° field)
    let cfg = AnsMapperConfig::cpu(Attention::None);
    let camera = mapper_camera(&cfg);
    let scene = room();
    let frame =
        Renderer::new(&scene, camera)
            .unwrap()
            .render(&Pose2::new(2.15, 3.6, std::f64::consts::PI));
    let g = cfg.grid;
    let t = ego_target(&frame, &camera, &g, &EgoProjection::default()).unwrap();
    assert_eq!(t.len(), 2 * 32 * 32);
    let (obstacle, explored) = t.split_at(32 * 32);
    let at = |m: &[u8], r: usize, c: usize| m[r * 32 + c] == 1;
    assert_eq!(g.row_of_forward(2.05), Some(11));
    for r in 0..32 {
        for c in 0..32 {
            // the wall spans the whole 3.2 m width at 2.05 m (the field is ±2.05 m there)
            assert_eq!(at(obstacle, r, c), r == 11, "obstacle ({r}, {c})");
            // nothing explored behind the wall
            if r < 11 {
                assert!(!at(explored, r, c), "explored behind the wall ({r}, {c})");
            }
        }
        if r >= 11 {
            // the middle of the view is explored all the way to the wall
            assert!(at(explored, r, 15) && at(explored, r, 16), "row {r}");
        }
    }
    assert!((0..32).all(|c| at(explored, 11, c)));
    // near the robot only the narrow frustum: 0.05 m ahead is ±0.05 m wide
    assert!(!at(explored, 31, 0) && !at(explored, 31, 31));
    assert!(at(explored, 31, 15) && at(explored, 31, 16));
    // a frame of another size is refused
    let small = AnsMapperConfig::tiny(Attention::None);
    assert!(matches!(
        ego_target(
            &frame,
            &mapper_camera(&small),
            &small.grid,
            &EgoProjection::default()
        ),
        Err(Error::Shape { .. })
    ));
    let bad = EgoProjection {
        band: (0.7, 0.05),
        ..EgoProjection::default()
    };
    assert!(matches!(
        ego_target(&frame, &camera, &g, &bad),
        Err(Error::Config(_))
    ));
}

#[test]
fn the_cpu_mapper_maps_a_frame_to_two_32_by_32_planes() {
    let cfg = AnsMapperConfig::cpu(Attention::Both);
    assert_eq!(cfg.trunk_shape(), (128, 2, 3));
    let net = AnsMapper::new(cfg.clone(), 0).unwrap();
    let x = Tensor::zeros((2, 3, 64, 80), DType::F32, &Device::Cpu).unwrap();
    assert_eq!(net.forward(&x).unwrap().dims(), &[2, 2, 32, 32]);
    assert_eq!(net.forward_train(&x, 1).unwrap().dims(), &[2, 2, 32, 32]);
    let v = SsmImage::new(3, 64, 80, vec![0.4; 3 * 64 * 80]).unwrap();
    let p = net.predict(&[v.clone(), v]).unwrap();
    assert_eq!(p.len(), 2);
    assert!(p.iter().all(|m| m.len() == 2048));
    let wrong = SsmImage::new(4, 64, 80, vec![0.4; 4 * 64 * 80]).unwrap();
    assert!(matches!(net.predict(&[wrong]), Err(Error::Shape { .. })));
    // dropout: training logits depend on the seed, inference logits do not vary
    let a = net.forward_train(&x, 1).unwrap().flatten_all().unwrap();
    let b = net.forward_train(&x, 2).unwrap().flatten_all().unwrap();
    let d = (a - b).unwrap().abs().unwrap().sum_all().unwrap();
    assert!(d.to_scalar::<f32>().unwrap() > 0.0);
    for bad in [
        AnsMapperConfig {
            dropout: 1.0,
            ..cfg.clone()
        },
        AnsMapperConfig {
            height: 8,
            ..cfg.clone()
        },
        AnsMapperConfig {
            spatial_kernel: 4,
            ..cfg.clone()
        },
    ] {
        assert!(matches!(AnsMapper::new(bad, 0), Err(Error::Config(_))));
    }
    let mut odd = cfg;
    odd.grid.cells = 20;
    assert!(matches!(AnsMapper::new(odd, 0), Err(Error::Config(_))));
}

#[test]
fn the_four_attention_variants_have_the_expected_parameters() {
    let names = |a| {
        AnsMapper::new(AnsMapperConfig::cpu(a), 0)
            .unwrap()
            .store()
            .names()
    };
    let count = |a| {
        AnsMapper::new(AnsMapperConfig::cpu(a), 0)
            .unwrap()
            .store()
            .num_params()
    };
    let none = names(Attention::None);
    assert!(!none.iter().any(|n| n.starts_with("cbam_")));
    assert!(
        !AnsMapper::new(AnsMapperConfig::cpu(Attention::None), 0)
            .unwrap()
            .has_attention_params()
    );
    let has = |v: &[String], s: &str| v.iter().any(|n| n.contains(s));
    for (a, ch, sp) in [
        (Attention::Channel, true, false),
        (Attention::Spatial, false, true),
        (Attention::Both, true, true),
    ] {
        let v = names(a);
        for place in ["cbam_first", "cbam_last"] {
            assert_eq!(has(&v, &format!("{place}.channel.fc1")), ch, "{a:?}");
            assert_eq!(has(&v, &format!("{place}.spatial.conv")), sp, "{a:?}");
        }
        // the rest of the network is ANS's
        assert!(none.iter().all(|n| v.contains(n)), "{a:?}");
    }
    // channel MLPs 16 → 4 → 16 and 128 → 32 → 128; spatial 7×7 convolutions 2 → 1
    let ch = (16 * 4 + 4 + 4 * 16 + 16) + (128 * 32 + 32 + 32 * 128 + 128);
    let sp = 2 * (2 * 49 + 1);
    let base = count(Attention::None);
    assert_eq!(count(Attention::Channel), base + ch);
    assert_eq!(count(Attention::Spatial), base + sp);
    assert_eq!(count(Attention::Both), base + ch + sp);
    assert!(Attention::parse("Spatial").is_ok() && Attention::parse("cbam").is_err());
}

#[test]
fn a_few_steps_lower_the_loss_on_a_fixed_batch() {
    let samples = tiny_data(Split::Train, 0..1, 8, 0);
    assert_eq!(samples.len(), 8);
    assert!(samples.iter().all(|s| s.target.len() == 2 * 16 * 16));
    // the explored map is never empty (the frustum near the robot is always seen)
    assert!(samples.iter().all(|s| s.target[256..].contains(&1)));
    let net = AnsMapper::new(AnsMapperConfig::tiny(Attention::Both), 0).unwrap();
    let before = mapper_loss(&net, &samples).unwrap();
    let cfg = AnsTrainConfig {
        steps: 200,
        batch: 8,
        lr: 3e-3,
        ..AnsTrainConfig::default()
    };
    train_ans_mapper(&net, &samples, &cfg).unwrap();
    let after = mapper_loss(&net, &samples).unwrap();
    assert!(after < 0.7 * before, "loss {before} → {after}");
    let s = evaluate_ans_mapper(&net, &samples).unwrap();
    assert_eq!(s.obstacle().total(), 8 * 256);
    assert!(s.explored().iou() > 0.3, "{:?}", s.explored());
}

#[test]
fn the_bundle_round_trips_and_refuses_other_or_corrupt_files() {
    let dir = std::env::temp_dir().join(format!("actinf-ans-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mapper.safetensors");
    let cfg = AnsMapperConfig::tiny(Attention::Spatial);
    let net = AnsMapper::new(cfg.clone(), 7).unwrap();
    net.save_bundle(&path).unwrap();
    let back = AnsMapper::load_bundle(&path, Some(&cfg)).unwrap();
    let v = SsmImage::new(3, 16, 20, (0..960).map(|i| (i % 7) as f32 / 7.0).collect()).unwrap();
    assert_eq!(
        net.predict(std::slice::from_ref(&v)).unwrap(),
        back.predict(&[v]).unwrap()
    );
    let other = AnsMapperConfig::tiny(Attention::Channel);
    assert!(matches!(
        AnsMapper::load_bundle(&path, Some(&other)),
        Err(Error::Config(_))
    ));
    let bytes = std::fs::read(&path).unwrap();
    assert!(matches!(
        AnsMapper::from_bytes_named(&bytes[..bytes.len() / 2], None, "half"),
        Err(Error::Parse { .. })
    ));
    assert!(matches!(
        AnsMapper::from_bytes_named(b"not a bundle", None, "junk"),
        Err(Error::Parse { .. })
    ));
    assert!(matches!(
        AnsMapper::load_bundle(&dir.join("missing"), None),
        Err(Error::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn training_is_deterministic_and_checks_its_samples() {
    let samples = tiny_data(Split::Train, 1..2, 6, 3);
    assert_eq!(samples, tiny_data(Split::Train, 1..2, 6, 3));
    let cfg = AnsTrainConfig {
        steps: 5,
        batch: 4,
        seed: 9,
        ..AnsTrainConfig::default()
    };
    let weights = |seed| {
        let net = AnsMapper::new(AnsMapperConfig::tiny(Attention::Both), seed).unwrap();
        let losses = train_ans_mapper(&net, &samples, &cfg).unwrap().losses;
        let w: Vec<Vec<f32>> = net
            .store()
            .named_vars()
            .iter()
            .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
            .collect();
        (losses, w)
    };
    let a = weights(1);
    assert_eq!(a.0.len(), 5);
    assert_eq!(a, weights(1));
    assert_ne!(a.1, weights(2).1);
    let net = AnsMapper::new(AnsMapperConfig::tiny(Attention::None), 0).unwrap();
    let mut bad = samples[0].clone();
    bad.target[0] = 2;
    assert!(matches!(
        train_ans_mapper(&net, &[bad.clone(), bad], &cfg),
        Err(Error::OutOfRange { .. })
    ));
    let mut short = samples[0].clone();
    short.target.truncate(10);
    assert!(matches!(
        train_ans_mapper(&net, &[short.clone(), short], &cfg),
        Err(Error::Shape { .. })
    ));
    assert!(matches!(
        train_ans_mapper(&net, &samples[..1], &cfg),
        Err(Error::Config(_))
    ));
    let unweighted = AnsTrainConfig {
        pos_weight: [0.0, 1.0],
        ..cfg.clone()
    };
    assert!(matches!(
        train_ans_mapper(&net, &samples, &unweighted),
        Err(Error::Config(_))
    ));
}

#[test]
fn the_map_scores_are_the_hand_computed_ones() {
    // obstacle plane: truth 1 1 0 0, predicted 0.9 0.2 0.6 0.1 → tp 1, fn 1, fp 1, tn 1
    // explored plane: truth 1 1 1 0, predicted 0.5 0.7 0.8 0.0 → tp 3, tn 1
    let mut s = MapScores::default();
    s.add(
        &[1, 1, 0, 0, 1, 1, 1, 0],
        &[0.9, 0.2, 0.6, 0.1, 0.5, 0.7, 0.8, 0.0],
    )
    .unwrap();
    assert!((s.obstacle().iou() - 1.0 / 3.0).abs() < 1e-12);
    assert!((s.obstacle().f1() - 0.5).abs() < 1e-12);
    assert_eq!(s.explored().iou(), 1.0);
    assert_eq!(s.explored().f1(), 1.0);
    assert!((s.pixel_accuracy() - 6.0 / 8.0).abs() < 1e-12);
    assert!(matches!(s.add(&[1, 0], &[0.5]), Err(Error::Shape { .. })));
}
