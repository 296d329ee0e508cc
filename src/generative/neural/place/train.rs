//! Training `F_sim` on labelled view pairs (paper 000 §III-D): AdamW on the mean
//! [cosine embedding loss](super::cosine_embedding_loss) of seeded mini-batches; both views
//! of a batch pass the network as one batch of `2B` (standardised by the batch's own
//! statistics), and the population statistics are calibrated on the training views at the
//! end.

use super::encoder::PlaceEncoder;
use super::loss::cosine_embedding_loss;
use super::metrics::{SimilarityReport, cosine};
use crate::generative::neural::ssm::SsmImage;
use crate::generative::neural::train::{TrainConfig, TrainReport, Trainer};
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Two views and whether they show the same place.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacePair {
    /// First view.
    pub a: SsmImage,
    /// Second view.
    pub b: SsmImage,
    /// Label `+1` (true) or `−1` (false).
    pub same: bool,
}

/// Hyper-parameters of [`train_place_encoder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaceTrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Pairs per mini-batch.
    pub batch_pairs: usize,
    /// Peak learning rate (cosine decay after 5 % warm-up).
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Margin of the negative term (PyTorch's default 0).
    pub margin: f64,
    /// Mini-batch draws.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
}

impl Default for PlaceTrainConfig {
    /// 2000 steps of 32 pairs, lr 1e-3, weight decay 1e-4, margin 0, seed 0.
    fn default() -> Self {
        Self {
            steps: 2000,
            batch_pairs: 32,
            lr: 1e-3,
            weight_decay: 1e-4,
            margin: 0.0,
            seed: 0,
            progress: false,
        }
    }
}

/// Trains `encoder` in place on `pairs`, then calibrates its feature statistics on the
/// training views; the same seed and pairs give the same weights.
///
/// # Errors
/// [`Error::Config`] for no pairs, zero batch or steps; [`Error::Shape`] for a view of
/// another shape; [`Error::Numerical`] when the loss diverges.
pub fn train_place_encoder(
    encoder: &PlaceEncoder,
    pairs: &[PlacePair],
    cfg: &PlaceTrainConfig,
) -> Result<TrainReport> {
    if pairs.is_empty() || cfg.batch_pairs == 0 || cfg.steps == 0 {
        return Err(Error::Config(format!(
            "place training needs pairs, a batch and steps (got {} pairs, batch {}, {} steps)",
            pairs.len(),
            cfg.batch_pairs,
            cfg.steps
        )));
    }
    for (i, p) in pairs.iter().enumerate() {
        encoder
            .batch(&[&p.a, &p.b])
            .map_err(|e| Error::Config(format!("training pair {i}: {e}")))?;
    }
    let tc = TrainConfig::warmup_cosine(cfg.steps, cfg.lr, cfg.weight_decay, cfg.progress);
    let mut trainer = Trainer::new(encoder.store(), tc);
    let b = cfg.batch_pairs.min(pairs.len());
    let report = trainer.run(|t| {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (t as u64).wrapping_mul(0x9e37_79b9));
        let picks: Vec<&PlacePair> = (0..b)
            .map(|_| &pairs[rng.random_range(0..pairs.len())])
            .collect();
        let views: Vec<&SsmImage> = picks
            .iter()
            .map(|p| &p.a)
            .chain(picks.iter().map(|p| &p.b))
            .collect();
        let x = encoder
            .batch(&views)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let h = encoder.forward_train(&x)?;
        let labels: Vec<f32> = picks
            .iter()
            .map(|p| if p.same { 1.0 } else { -1.0 })
            .collect();
        let y = Tensor::from_vec(labels, b, &Device::Cpu)?;
        let loss = cosine_embedding_loss(&h.narrow(0, 0, b)?, &h.narrow(0, b, b)?, &y, cfg.margin)?;
        Ok((loss, b))
    })?;
    // population statistics of the pooled features over (up to 4096 of) the training views
    let step = (2 * pairs.len()).div_ceil(4096).max(1);
    let views: Vec<&SsmImage> = pairs
        .iter()
        .flat_map(|p| [&p.a, &p.b])
        .step_by(step)
        .collect();
    encoder.calibrate(&views)?;
    Ok(report)
}

/// Similarities of the two views of each pair under `encoder`.
///
/// # Errors
/// As [`PlaceEncoder::embed`].
pub fn pair_similarities(encoder: &PlaceEncoder, pairs: &[PlacePair]) -> Result<Vec<f64>> {
    let views: Vec<SsmImage> = pairs
        .iter()
        .flat_map(|p| [p.a.clone(), p.b.clone()])
        .collect();
    let h = encoder.embed(&views)?;
    Ok(h.chunks(2).map(|ab| cosine(&ab[0], &ab[1])).collect())
}

/// [`SimilarityReport`] of `encoder` on `pairs` at `threshold`.
///
/// # Errors
/// As [`pair_similarities`] and [`SimilarityReport::new`].
pub fn evaluate_place_encoder(
    encoder: &PlaceEncoder,
    pairs: &[PlacePair],
    threshold: f64,
) -> Result<SimilarityReport> {
    let s = pair_similarities(encoder, pairs)?;
    let labels: Vec<bool> = pairs.iter().map(|p| p.same).collect();
    SimilarityReport::new(&s, &labels, threshold)
}
