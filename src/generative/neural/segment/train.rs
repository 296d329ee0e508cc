//! Training the segmentation network: AdamW under the warm-up–cosine schedule on the
//! (optionally class-weighted) per-pixel cross-entropy over seeded mini-batches.

use super::loss::{ClassWeighting, class_weights, cross_entropy};
use super::metrics::ConfusionMatrix;
use super::net::SegNet;
use crate::generative::neural::ssm::SsmImage;
use crate::generative::neural::train::{TrainConfig, TrainReport, Trainer};
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One labelled frame: the network input and the true class of every pixel (row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct SegSample {
    /// The input view (`C×H×W`).
    pub view: SsmImage,
    /// `H·W` labels.
    pub labels: Vec<u8>,
}

/// Hyper-parameters of [`train_segmentation`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegTrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Frames per mini-batch.
    pub batch: usize,
    /// Peak learning rate (cosine decay after 5 % warm-up).
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Class weights of the cross-entropy, computed from the training labels.
    pub weighting: ClassWeighting,
    /// Mini-batch draws.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
}

impl Default for SegTrainConfig {
    /// 1200 steps of 8 frames, lr 3e-3, weight decay 1e-4, inverse-√frequency weights
    /// capped at 5, seed 0.
    fn default() -> Self {
        Self {
            steps: 1200,
            batch: 8,
            lr: 3e-3,
            weight_decay: 1e-4,
            weighting: ClassWeighting::InverseSqrtFrequency { cap: 5.0 },
            seed: 0,
            progress: false,
        }
    }
}

/// Checks every sample against the network's input and label sizes.
fn check_samples(net: &SegNet, samples: &[SegSample]) -> Result<()> {
    let c = net.config();
    for (i, s) in samples.iter().enumerate() {
        net.batch(&[&s.view])?;
        if s.labels.len() != c.pixels() {
            return Err(Error::Shape {
                what: format!("labels of segmentation sample {i}"),
                expected: format!("{} pixels", c.pixels()),
                found: s.labels.len().to_string(),
            });
        }
        if let Some(&l) = s.labels.iter().find(|&&l| l as usize >= c.classes) {
            return Err(Error::OutOfRange {
                what: format!("label of segmentation sample {i}"),
                index: l as usize,
                bound: c.classes,
            });
        }
    }
    Ok(())
}

/// Trains `net` in place on `samples`; the same seed, network and samples give the same
/// weights and loss curve.
///
/// # Errors
/// [`Error::Config`] for fewer than two samples, a batch under two or zero steps;
/// [`Error::Shape`] / [`Error::OutOfRange`] for a sample of another size or a label `≥ K`;
/// [`Error::Numerical`] for a diverging loss.
pub fn train_segmentation(
    net: &SegNet,
    samples: &[SegSample],
    cfg: &SegTrainConfig,
) -> Result<TrainReport> {
    if samples.len() < 2 || cfg.batch < 2 || cfg.steps == 0 {
        return Err(Error::Config(format!(
            "segmentation training needs ≥ 2 samples, a batch ≥ 2 and steps (got {}, {}, {})",
            samples.len(),
            cfg.batch,
            cfg.steps
        )));
    }
    check_samples(net, samples)?;
    let weights = class_weights(
        samples.iter().map(|s| s.labels.as_slice()),
        net.config().classes,
        cfg.weighting,
    )?;
    let tc = TrainConfig::warmup_cosine(cfg.steps, cfg.lr, cfg.weight_decay, cfg.progress);
    let mut trainer = Trainer::new(net.store(), tc);
    let b = cfg.batch.min(samples.len());
    trainer.run(|t| {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (t as u64).wrapping_mul(0x9e37_79b9));
        let picks: Vec<&SegSample> = (0..b)
            .map(|_| &samples[rng.random_range(0..samples.len())])
            .collect();
        let views: Vec<&SsmImage> = picks.iter().map(|p| &p.view).collect();
        let labels: Vec<&[u8]> = picks.iter().map(|p| p.labels.as_slice()).collect();
        let x = net
            .batch(&views)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let loss = cross_entropy(&net.forward_train(&x)?, &labels, &weights)?;
        Ok((loss, b))
    })
}

/// The confusion matrix of `net`'s predictions on `samples`.
///
/// # Errors
/// As [`SegNet::predict`] and [`ConfusionMatrix::add`].
pub fn evaluate_segmentation(net: &SegNet, samples: &[SegSample]) -> Result<ConfusionMatrix> {
    let mut m = ConfusionMatrix::new(net.config().classes);
    for chunk in samples.chunks(64) {
        let views: Vec<SsmImage> = chunk.iter().map(|s| s.view.clone()).collect();
        for (s, p) in chunk.iter().zip(net.predict(&views)?) {
            m.add(&s.labels, &p)?;
        }
    }
    Ok(m)
}
