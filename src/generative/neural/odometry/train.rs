//! Training `F_vo` (paper 000 §III-D): AdamW on the mean squared error of the scaled
//! relative pose over seeded mini-batches of stacked frame pairs, then the body's pooled
//! feature statistics calibrated on the training pairs (as for `F_sim`).

use super::net::VisualOdometry;
use crate::generative::neural::ssm::SsmImage;
use crate::generative::neural::train::{TrainConfig, TrainReport, Trainer};
use crate::geometry::Pose2;
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Two consecutive frames, stacked ([`VisualOdometry::stack`]), and the true relative pose
/// of the second in the first's body axes.
#[derive(Clone, Debug, PartialEq)]
pub struct VoSample {
    /// The stacked pair.
    pub pair: SsmImage,
    /// The true relative pose.
    pub delta: Pose2,
}

/// Hyper-parameters of [`train_visual_odometry`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VoTrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Pairs per mini-batch.
    pub batch: usize,
    /// Peak learning rate (cosine decay after 5 % warm-up).
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Mini-batch draws.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
}

impl Default for VoTrainConfig {
    /// 1500 steps of 32 pairs, lr 1e-3, weight decay 1e-4, seed 0.
    fn default() -> Self {
        Self {
            steps: 1500,
            batch: 32,
            lr: 1e-3,
            weight_decay: 1e-4,
            seed: 0,
            progress: false,
        }
    }
}

/// Trains `vo` in place on `samples`, then calibrates its feature statistics; the same seed
/// and samples give the same weights.
///
/// # Errors
/// [`Error::Config`] for fewer than two samples, zero batch or steps; [`Error::Shape`] for a
/// pair of another shape; [`Error::Numerical`] for a non-finite target or a diverging loss.
pub fn train_visual_odometry(
    vo: &VisualOdometry,
    samples: &[VoSample],
    cfg: &VoTrainConfig,
) -> Result<TrainReport> {
    if samples.len() < 2 || cfg.batch < 2 || cfg.steps == 0 {
        return Err(Error::Config(format!(
            "F_vo training needs ≥ 2 samples, a batch ≥ 2 and steps (got {}, {}, {})",
            samples.len(),
            cfg.batch,
            cfg.steps
        )));
    }
    for (i, s) in samples.iter().enumerate() {
        vo.body()
            .batch(&[&s.pair])
            .map_err(|e| Error::Config(format!("F_vo sample {i}: {e}")))?;
        if !s.delta.is_finite() {
            return Err(Error::Numerical(format!(
                "F_vo sample {i}: non-finite target"
            )));
        }
    }
    let tc = TrainConfig::warmup_cosine(cfg.steps, cfg.lr, cfg.weight_decay, cfg.progress);
    let mut trainer = Trainer::new(vo.body().store(), tc);
    let b = cfg.batch.min(samples.len());
    let s = vo.config().scale;
    let report = trainer.run(|t| {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (t as u64).wrapping_mul(0x9e37_79b9));
        let picks: Vec<&VoSample> = (0..b)
            .map(|_| &samples[rng.random_range(0..samples.len())])
            .collect();
        let views: Vec<&SsmImage> = picks.iter().map(|p| &p.pair).collect();
        let x = vo
            .body()
            .batch(&views)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let target: Vec<f32> = picks
            .iter()
            .flat_map(|p| {
                [
                    (p.delta.x / s[0]) as f32,
                    (p.delta.y / s[1]) as f32,
                    (p.delta.theta / s[2]) as f32,
                ]
            })
            .collect();
        let y = Tensor::from_vec(target, (b, 3), &Device::Cpu)?;
        let loss = (vo.forward_train(&x)? - y)?.sqr()?.mean_all()?;
        Ok((loss, b))
    })?;
    let step = samples.len().div_ceil(4096).max(1);
    let views: Vec<&SsmImage> = samples.iter().step_by(step).map(|s| &s.pair).collect();
    vo.body().calibrate(&views)?;
    Ok(report)
}
