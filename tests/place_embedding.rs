//! `F_sim` end to end on rendered apartments: pairs from training apartments, the cosine
//! embedding loss, and separation of same-place from different-place pairs in held-out test
//! apartments; determinism of training.
#![cfg(feature = "neural")]

use actinf::agent::place_data::{PlaceDataConfig, place_pairs, place_view};
use actinf::generative::neural::place::train::{evaluate_place_encoder, pair_similarities};
use actinf::generative::neural::place::{
    PlaceEncoder, PlaceEncoderConfig, PlaceTrainConfig, train_place_encoder,
};
use actinf::world::camera::Frame;
use actinf::world::scenes::Split;

#[test]
fn training_separates_places_in_unseen_apartments() {
    let cfg = PlaceEncoderConfig::tiny();
    let (poses, train) = place_pairs(&PlaceDataConfig::new(Split::Train, 4, 100, 0), &cfg).unwrap();
    assert_eq!(poses.len(), train.len());
    let (_, test) = place_pairs(&PlaceDataConfig::new(Split::Test, 4, 100, 1), &cfg).unwrap();
    let untrained = PlaceEncoder::new(cfg.clone(), 0).unwrap();
    let views: Vec<_> = train.iter().flat_map(|p| [&p.a, &p.b]).collect();
    untrained.calibrate(&views).unwrap();
    let before = evaluate_place_encoder(&untrained, &test, 0.4).unwrap();
    let enc = PlaceEncoder::new(cfg.clone(), 0).unwrap();
    let tc = PlaceTrainConfig {
        steps: 300,
        ..PlaceTrainConfig::default()
    };
    let rep = train_place_encoder(&enc, &train, &tc).unwrap();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(
        mean(&rep.losses[250..]) < 0.85 * mean(&rep.losses[..50]),
        "{rep:?}"
    );
    let after = evaluate_place_encoder(&enc, &test, 0.4).unwrap();
    // Training must open a gap between same-place and different-place similarity that the
    // random network does not have, on apartments it never saw.
    assert!(
        after.auc > before.auc + 0.05,
        "before {before:?} after {after:?}"
    );
    assert!(
        after.same_mean - after.different_mean > 0.1,
        "after training {after:?}"
    );
}

#[test]
fn training_is_deterministic_and_refuses_bad_input() {
    let cfg = PlaceEncoderConfig::tiny();
    let (_, pairs) = place_pairs(&PlaceDataConfig::new(Split::Train, 1, 20, 3), &cfg).unwrap();
    let tc = PlaceTrainConfig {
        steps: 5,
        batch_pairs: 8,
        ..PlaceTrainConfig::default()
    };
    let run = || {
        let enc = PlaceEncoder::new(cfg.clone(), 9).unwrap();
        train_place_encoder(&enc, &pairs, &tc).unwrap();
        pair_similarities(&enc, &pairs).unwrap()
    };
    assert_eq!(run(), run());
    let enc = PlaceEncoder::new(cfg.clone(), 9).unwrap();
    assert!(train_place_encoder(&enc, &[], &tc).is_err());
    // Calibration sets the population statistics: the calibration views' standardised
    // features then have zero mean, so their embeddings (a linear map of them) average to 0.
    let views: Vec<_> = pairs.iter().flat_map(|p| [&p.a, &p.b]).collect();
    enc.calibrate(&views).unwrap();
    let owned: Vec<_> = views.iter().map(|v| (*v).clone()).collect();
    let h = enc.embed(&owned).unwrap();
    for d in 0..cfg.embedding_dim {
        let m = h.iter().map(|e| e[d]).sum::<f64>() / h.len() as f64;
        assert!(m.abs() < 1e-3, "dimension {d}: mean {m}");
    }
    assert!(enc.calibrate(&views[..1]).is_err());
    let x = enc.batch(&views[..1]).unwrap();
    assert!(
        enc.forward_train(&x).is_err(),
        "a batch of one has no statistics"
    );
    // A frame of another size is a shape error.
    assert!(place_view(&Frame::new(20, 20), &cfg).is_err());
    assert!(place_view(&Frame::new(cfg.width, cfg.height), &cfg).is_ok());
    // Invalid network configurations are refused with a configuration error.
    for bad in [
        PlaceEncoderConfig {
            channels: 2,
            ..cfg.clone()
        },
        PlaceEncoderConfig {
            widths: [4, 0, 8, 8],
            ..cfg.clone()
        },
        PlaceEncoderConfig {
            max_depth: f64::NAN,
            ..cfg.clone()
        },
        PlaceEncoderConfig {
            height: 8,
            ..cfg.clone()
        },
    ] {
        assert!(matches!(
            PlaceEncoder::new(bad, 0),
            Err(actinf::Error::Config(_))
        ));
    }
}
