//! Training the mapper: AdamW under the warm-up–cosine schedule on the per-cell binary
//! cross-entropy of both channels ([`map_bce_weighted`], obstacle cells weighted) over seeded
//! mini-batches, the dropout masks seeded per step.

use super::loss::{map_bce, map_bce_weighted};
use super::metrics::MapScores;
use super::net::AnsMapper;
use crate::generative::neural::ssm::SsmImage;
use crate::generative::neural::train::{TrainConfig, TrainReport, Trainer};
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One frame and its true egocentric maps.
#[derive(Clone, Debug, PartialEq)]
pub struct AnsSample {
    /// The RGB input view (`3×H×W`).
    pub view: SsmImage,
    /// `2·cells²` values in {0, 1}: the obstacle plane, then the explored plane (row-major,
    /// [`EgoGrid`](super::EgoGrid)'s layout).
    pub target: Vec<u8>,
}

/// Hyper-parameters of [`train_ans_mapper`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnsTrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Frames per mini-batch.
    pub batch: usize,
    /// Peak learning rate (cosine decay after 5 % warm-up).
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Weights of the positive cells of the obstacle and explored channels
    /// ([`map_bce_weighted`]; `[1, 1]` is plain BCE).
    pub pos_weight: [f64; 2],
    /// Mini-batch draws and dropout masks.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
}

impl Default for AnsTrainConfig {
    /// 1000 steps of 16 frames, lr 1e-3, weight decay 1e-4, obstacle cells weighted 5
    /// (explored 1), seed 0.
    fn default() -> Self {
        Self {
            steps: 1000,
            batch: 16,
            lr: 1e-3,
            weight_decay: 1e-4,
            pos_weight: [5.0, 1.0],
            seed: 0,
            progress: false,
        }
    }
}

/// Checks every sample against the mapper's input and map sizes.
fn check_samples(net: &AnsMapper, samples: &[AnsSample]) -> Result<()> {
    let m = net.config().map_values();
    for (i, s) in samples.iter().enumerate() {
        net.batch(&[&s.view])?;
        if s.target.len() != m {
            return Err(Error::Shape {
                what: format!("target of mapper sample {i}"),
                expected: format!("{m} cells"),
                found: s.target.len().to_string(),
            });
        }
        if let Some(&v) = s.target.iter().find(|&&v| v > 1) {
            return Err(Error::OutOfRange {
                what: format!("target cell of mapper sample {i}"),
                index: v as usize,
                bound: 2,
            });
        }
    }
    Ok(())
}

/// The targets of `picks` as an `(N, 2, cells, cells)` f32 tensor.
fn targets(net: &AnsMapper, picks: &[&AnsSample]) -> candle_core::Result<Tensor> {
    let s = net.config().grid.cells;
    let data: Vec<f32> = picks
        .iter()
        .flat_map(|p| p.target.iter().map(|&v| f32::from(v)))
        .collect();
    Tensor::from_vec(data, (picks.len(), 2, s, s), &Device::Cpu)
}

/// The seed of step `t`'s mini-batch and dropout masks.
fn step_seed(seed: u64, t: usize) -> u64 {
    seed ^ (t as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// Trains `net` in place on `samples`; the same seed, network and samples give the same
/// weights and loss curve.
///
/// # Errors
/// [`Error::Config`] for fewer than two samples, a batch under two or zero steps;
/// [`Error::Shape`] / [`Error::OutOfRange`] for a sample of another size or a target not
/// 0/1; [`Error::Numerical`] for a diverging loss.
pub fn train_ans_mapper(
    net: &AnsMapper,
    samples: &[AnsSample],
    cfg: &AnsTrainConfig,
) -> Result<TrainReport> {
    if samples.len() < 2 || cfg.batch < 2 || cfg.steps == 0 {
        return Err(Error::Config(format!(
            "mapper training needs ≥ 2 samples, a batch ≥ 2 and steps (got {}, {}, {})",
            samples.len(),
            cfg.batch,
            cfg.steps
        )));
    }
    if cfg.pos_weight.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(Error::Config(format!(
            "mapper training: positive weights must be > 0, got {:?}",
            cfg.pos_weight
        )));
    }
    check_samples(net, samples)?;
    let tc = TrainConfig::warmup_cosine(cfg.steps, cfg.lr, cfg.weight_decay, cfg.progress);
    let mut trainer = Trainer::new(net.store(), tc);
    let b = cfg.batch.min(samples.len());
    trainer.run(|t| {
        let seed = step_seed(cfg.seed, t);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let picks: Vec<&AnsSample> = (0..b)
            .map(|_| &samples[rng.random_range(0..samples.len())])
            .collect();
        let views: Vec<&SsmImage> = picks.iter().map(|p| &p.view).collect();
        let x = net
            .batch(&views)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let z = net.forward_train(&x, seed ^ 0xd0)?;
        let loss = map_bce_weighted(&z, &targets(net, &picks)?, &cfg.pos_weight)?;
        Ok((loss, b))
    })
}

/// The mean (unweighted) binary cross-entropy of `net` (inference mode) on `samples`.
///
/// # Errors
/// As [`AnsMapper::predict`]; [`Error::Shape`] for a target of another size.
pub fn mapper_loss(net: &AnsMapper, samples: &[AnsSample]) -> Result<f64> {
    check_samples(net, samples)?;
    let _g = crate::generative::neural::ops::no_grad();
    let mut sum = 0.0;
    for chunk in samples.chunks(32) {
        let picks: Vec<&AnsSample> = chunk.iter().collect();
        let views: Vec<&SsmImage> = picks.iter().map(|p| &p.view).collect();
        let x = net.batch(&views)?;
        let l = net
            .forward(&x)
            .and_then(|z| map_bce(&z, &targets(net, &picks)?)?.to_scalar::<f32>())
            .map_err(super::net::terr("loss"))?;
        sum += f64::from(l) * chunk.len() as f64;
    }
    Ok(sum / samples.len().max(1) as f64)
}

/// The map scores (threshold 0.5) of `net`'s predictions on `samples`.
///
/// # Errors
/// As [`AnsMapper::predict`] and [`MapScores::add`].
pub fn evaluate_ans_mapper(net: &AnsMapper, samples: &[AnsSample]) -> Result<MapScores> {
    let mut m = MapScores::default();
    for chunk in samples.chunks(64) {
        let views: Vec<SsmImage> = chunk.iter().map(|s| s.view.clone()).collect();
        for (s, p) in chunk.iter().zip(net.predict(&views)?) {
            m.add(&s.target, &p)?;
        }
    }
    Ok(m)
}
