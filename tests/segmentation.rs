//! Paper 001's semantic segmentation: labelled frames from the worlds, the U-Net learns
//! them beyond the majority class on held-out apartments, its figures are the textbook ones,
//! its bundle round-trips with typed errors, and the map built from true labels agrees
//! with itself.
#![cfg(feature = "neural")]

use actinf::Error;
use actinf::agent::segment_data::{
    Augment, MapCompareConfig, PoseSource, SegDataConfig, SegScene, map_label_agreement,
    scene_frames, seg_camera, segment_samples,
};
use actinf::generative::neural::segment::{
    ConfusionMatrix, SegNet, SegNetConfig, SegSample, SegTrainConfig, evaluate_segmentation,
    train_segmentation,
};
use actinf::generative::neural::ssm::SsmImage;
use actinf::world::scenes::Split;

fn data(split: Split, scenes: std::ops::Range<usize>, room: bool, seed: u64) -> Vec<SegSample> {
    let mut s: Vec<SegScene> = scenes.map(|i| SegScene::Apartment(split, i)).collect();
    if room {
        s.push(SegScene::Room);
    }
    let cfg = SegDataConfig {
        scenes: s,
        frames_per_scene: 24,
        poses: PoseSource::Drive { every: 3 },
        augment: Augment::standard(),
        seed,
    };
    segment_samples(&cfg, &SegNetConfig::tiny()).unwrap()
}

/// Majority class of the training labels scored on `m`'s pixels.
fn majority(train: &[SegSample], m: &ConfusionMatrix) -> ConfusionMatrix {
    let mut t = ConfusionMatrix::new(m.classes());
    for s in train {
        t.add(&s.labels, &s.labels).unwrap();
    }
    m.constant(t.majority_class().unwrap())
}

#[test]
fn the_tiny_net_beats_the_majority_class_on_held_out_apartments() {
    let train = data(Split::Train, 0..8, true, 0);
    let test = data(Split::Test, 0..3, false, 1);
    assert_eq!(train.len(), 9 * 24);
    assert!(train.iter().all(|s| s.labels.len() == 16 * 20));
    let net = SegNet::new(SegNetConfig::tiny(), 0).unwrap();
    let base = majority(&train, &evaluate_segmentation(&net, &test).unwrap());
    // a clear margin: 20 points of pixel accuracy and 0.2 of mIoU over the majority class
    // (trained: about 92 % / 0.46 against 66 % / 0.09; untrained: 8 % / 0.03)
    let beats = |m: &ConfusionMatrix| {
        m.pixel_accuracy() > base.pixel_accuracy() + 0.2 && m.mean_iou() > base.mean_iou() + 0.2
    };
    let before = evaluate_segmentation(&net, &test).unwrap();
    assert!(!beats(&before), "untrained: {:.3}", before.pixel_accuracy());
    let cfg = SegTrainConfig {
        steps: 300,
        batch: 16,
        lr: 5e-3,
        ..SegTrainConfig::default()
    };
    let rep = train_segmentation(&net, &train, &cfg).unwrap();
    let (head, tail) = rep.head_tail_loss(20);
    assert!(tail < 0.7 * head, "loss {head} → {tail}");
    let after = evaluate_segmentation(&net, &test).unwrap();
    assert!(
        beats(&after),
        "held-out {:.3} / {:.3} vs majority {:.3} / {:.3}",
        after.pixel_accuracy(),
        after.mean_iou(),
        base.pixel_accuracy(),
        base.mean_iou()
    );
}

#[test]
fn the_confusion_matrix_gives_the_hand_computed_figures() {
    // truth 0 0 0 1 1 2, predicted 0 0 1 1 2 2 (class 3 never appears)
    let mut m = ConfusionMatrix::new(4);
    m.add(&[0, 0, 0, 1, 1, 2], &[0, 0, 1, 1, 2, 2]).unwrap();
    assert_eq!(m.total(), 6);
    assert_eq!(m.count(0, 1), 1);
    assert!((m.pixel_accuracy() - 4.0 / 6.0).abs() < 1e-12);
    // IoU: class 0 2/3, class 1 1/(2+2−1) = 1/3, class 2 1/(1+2−1) = 1/2; class 3 none
    assert!((m.iou(0).unwrap() - 2.0 / 3.0).abs() < 1e-12);
    assert!((m.iou(1).unwrap() - 1.0 / 3.0).abs() < 1e-12);
    assert!((m.iou(2).unwrap() - 0.5).abs() < 1e-12);
    assert_eq!(m.iou(3), None);
    assert!((m.mean_iou() - (2.0 / 3.0 + 1.0 / 3.0 + 0.5) / 3.0).abs() < 1e-12);
    assert_eq!(m.majority_class(), Some(0));
    // a class predicted but absent from the truth is not averaged
    let mut p = ConfusionMatrix::new(4);
    p.add(&[0, 0], &[0, 3]).unwrap();
    assert!((p.mean_iou() - 0.5).abs() < 1e-12);
    assert_eq!(p.iou(3), Some(0.0));
    // the constant baseline
    let c = m.constant(0);
    assert!((c.pixel_accuracy() - 0.5).abs() < 1e-12);
    assert!((c.mean_iou() - 0.5 / 3.0).abs() < 1e-12);
    assert!(matches!(m.add(&[0], &[0, 1]), Err(Error::Shape { .. })));
    assert!(matches!(m.add(&[4], &[0]), Err(Error::OutOfRange { .. })));
    assert_eq!(m.total(), 6, "a refused image adds nothing");
}

fn tiny_view(seed: u32) -> SsmImage {
    let c = SegNetConfig::tiny();
    let data = (0..c.values())
        .map(|i| (((i as u32).wrapping_mul(2_654_435_761) ^ seed) % 1000) as f32 / 1000.0)
        .collect();
    SsmImage::new(c.channels, c.height, c.width, data).unwrap()
}

#[test]
fn bundles_round_trip_and_bad_bytes_are_typed_errors() {
    let net = SegNet::new(SegNetConfig::tiny(), 3).unwrap();
    let views = vec![tiny_view(1), tiny_view(2)];
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("seg.safetensors");
    net.save_bundle(&p).unwrap();
    let back = SegNet::load_bundle(&p, Some(net.config())).unwrap();
    assert_eq!(net.predict(&views).unwrap(), back.predict(&views).unwrap());
    assert!(matches!(
        SegNet::load_bundle(&p, Some(&SegNetConfig::cpu())),
        Err(Error::Config(_))
    ));
    let bytes = std::fs::read(&p).unwrap();
    for cut in [0, 7, bytes.len() / 3, bytes.len() - 1] {
        assert!(matches!(
            SegNet::from_bytes_named(&bytes[..cut], None, "cut"),
            Err(Error::Parse { .. })
        ));
    }
    let mut garbled = bytes.clone();
    for b in garbled.iter_mut().take(64).skip(8) {
        *b = b'#';
    }
    assert!(SegNet::from_bytes_named(&garbled, None, "garbled").is_err());
    assert!(matches!(
        SegNet::load_bundle(&tmp.path().join("missing"), None),
        Err(Error::Io { .. })
    ));
}

#[test]
fn inputs_of_the_wrong_shape_and_bad_configurations_are_refused() {
    let net = SegNet::new(SegNetConfig::tiny(), 0).unwrap();
    let rgb = SsmImage::new(3, 16, 20, vec![0.5; 3 * 16 * 20]).unwrap();
    assert!(matches!(net.predict(&[rgb]), Err(Error::Shape { .. })));
    let big = SsmImage::new(4, 32, 20, vec![0.5; 4 * 32 * 20]).unwrap();
    assert!(matches!(net.predict(&[big]), Err(Error::Shape { .. })));
    let sample = SegSample {
        view: tiny_view(0),
        labels: vec![0; 10],
    };
    let cfg = SegTrainConfig {
        steps: 1,
        batch: 2,
        ..SegTrainConfig::default()
    };
    assert!(matches!(
        train_segmentation(&net, &[sample.clone(), sample], &cfg),
        Err(Error::Shape { .. })
    ));
    for bad in [
        SegNetConfig {
            channels: 5,
            ..SegNetConfig::tiny()
        },
        SegNetConfig {
            widths: vec![],
            ..SegNetConfig::tiny()
        },
        SegNetConfig {
            classes: 1,
            ..SegNetConfig::tiny()
        },
        SegNetConfig {
            height: 2,
            ..SegNetConfig::tiny()
        },
    ] {
        assert!(matches!(SegNet::new(bad, 0), Err(Error::Config(_))));
    }
    let frame = actinf::world::Frame::new(80, 64);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    assert!(matches!(
        actinf::agent::segment_data::seg_view(
            &frame,
            &SegNetConfig::tiny(),
            &Augment::none(),
            &mut rng
        ),
        Err(Error::Shape { .. })
    ));
}

#[test]
fn the_same_seed_gives_the_same_data_and_loss_curve() {
    let train = data(Split::Train, 20..21, false, 5);
    assert_eq!(train, data(Split::Train, 20..21, false, 5));
    let clean = segment_samples(
        &SegDataConfig {
            scenes: vec![SegScene::Apartment(Split::Train, 20)],
            frames_per_scene: 24,
            poses: PoseSource::Drive { every: 3 },
            augment: Augment::none(),
            seed: 5,
        },
        &SegNetConfig::tiny(),
    )
    .unwrap();
    // the augmentation changes the input, never the labels
    assert_eq!(train[3].labels, clean[3].labels);
    assert_ne!(train[3].view, clean[3].view);
    let cfg = SegTrainConfig {
        steps: 6,
        batch: 4,
        ..SegTrainConfig::default()
    };
    let run = |seed| {
        let net = SegNet::new(SegNetConfig::tiny(), seed).unwrap();
        train_segmentation(&net, &train, &cfg).unwrap().losses
    };
    let a = run(1);
    assert_eq!(a.len(), 6);
    assert_eq!(a, run(1));
    assert_ne!(a, run(2));
}

#[test]
fn the_map_from_true_labels_agrees_with_itself() {
    let cfg = SegNetConfig::tiny();
    let camera = seg_camera(&SegNetConfig::cpu());
    let scene = SegScene::Apartment(Split::Test, 0).scene().unwrap();
    let frames = scene_frames(&scene, camera, PoseSource::Drive { every: 2 }, 12, 0).unwrap();
    let mc = MapCompareConfig {
        stride: 2,
        ..MapCompareConfig::default()
    };
    let same = map_label_agreement(&frames, &camera, &mc, cfg.classes, |f| {
        Ok(f.semantic.clone())
    })
    .unwrap();
    assert_eq!(same.frames, 12);
    assert!(same.voxels > 1000, "{}", same.voxels);
    assert_eq!(same.agreeing, same.voxels);
    assert_eq!(same.accuracy(), 1.0);
    assert_eq!(same.pixels.pixel_accuracy(), 1.0);
    // calling everything a wall is right on the wall voxels only
    let wall = actinf::world::SemanticClass::Wall.label();
    let walls = map_label_agreement(&frames, &camera, &mc, cfg.classes, |f| {
        Ok(vec![wall; f.semantic.len()])
    })
    .unwrap();
    assert_eq!(walls.voxels, same.voxels, "labels do not change occupancy");
    assert!(
        walls.accuracy() > 0.05 && walls.accuracy() < 0.9,
        "{}",
        walls.accuracy()
    );
    let short = map_label_agreement(&frames, &camera, &mc, cfg.classes, |_| Ok(vec![0; 3]));
    assert!(matches!(short, Err(Error::Shape { .. })));
}

#[test]
fn the_shipped_network_loads_and_labels_a_held_out_apartment() {
    let net = actinf::generative::neural::segment::shipped::apartments().unwrap();
    assert_eq!(net.config(), &SegNetConfig::cpu());
    // test apartment 10: not among the report's held-out apartments 0..10
    let cfg = SegDataConfig {
        scenes: vec![SegScene::Apartment(Split::Test, 10)],
        frames_per_scene: 8,
        poses: PoseSource::Drive { every: 4 },
        augment: Augment::standard(),
        seed: 9,
    };
    let test = segment_samples(&cfg, net.config()).unwrap();
    let m = evaluate_segmentation(&net, &test).unwrap();
    let base = majority(&test, &m);
    assert!(
        m.pixel_accuracy() > 0.9 && m.pixel_accuracy() > base.pixel_accuracy() + 0.15,
        "{:.3} vs majority {:.3}",
        m.pixel_accuracy(),
        base.pixel_accuracy()
    );
}
