//! Training the velocity regressor (paper 001 §3.4, eq. 5): AdamW on the mean squared error
//! of the scaled twist over seeded mini-batches, with the training and validation errors
//! (MSE and MAE) measured every few steps for the curves the paper plots (Figs. 20–22).

use super::net::VelocityRegressor;
use crate::generative::neural::ssm::SsmImage;
use crate::generative::neural::train::{TrainConfig, TrainReport, TrainStep, Trainer};
use crate::run::Observer;
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One frame of an expert drive: the RGB-D view, the goal in the robot's body frame and the
/// expert's twist there.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocitySample {
    /// The RGB-D view (4 channels).
    pub view: SsmImage,
    /// The goal's `(x, y)` in the body frame (m; x forward, y left).
    pub goal: [f64; 2],
    /// The expert's `(v, ω)` (m/s, rad/s).
    pub twist: [f64; 2],
}

/// Errors of the regressor on a set of samples.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityErrors {
    /// Eq. 5 on the scaled twist `(v / s_v, ω / s_ω)` (the training loss).
    pub mse: f64,
    /// Mean absolute error of the scaled twist (the paper's metric).
    pub mae: f64,
    /// Mean absolute error of `v` (m/s).
    pub mae_v: f64,
    /// Mean absolute error of `ω` (rad/s).
    pub mae_omega: f64,
}

/// [`VelocityErrors`] of `net` on `samples`.
///
/// # Errors
/// An empty set, or as [`VelocityRegressor::predict`].
pub fn velocity_errors(
    net: &VelocityRegressor,
    samples: &[VelocitySample],
) -> Result<VelocityErrors> {
    if samples.is_empty() {
        return Err(Error::Config("velocity errors of no samples".into()));
    }
    let views: Vec<SsmImage> = samples.iter().map(|s| s.view.clone()).collect();
    let goals: Vec<[f64; 2]> = samples.iter().map(|s| s.goal).collect();
    let pred = net.predict(&views, &goals)?;
    let s = net.config().twist_scale;
    let (mut se, mut ae, mut av, mut aw) = (0.0, 0.0, 0.0, 0.0);
    for (p, x) in pred.iter().zip(samples) {
        let (dv, dw) = (p[0] - x.twist[0], p[1] - x.twist[1]);
        se += (dv / s[0]).powi(2) + (dw / s[1]).powi(2);
        ae += (dv / s[0]).abs() + (dw / s[1]).abs();
        av += dv.abs();
        aw += dw.abs();
    }
    let n = samples.len() as f64;
    Ok(VelocityErrors {
        mse: se / (2.0 * n),
        mae: ae / (2.0 * n),
        mae_v: av / n,
        mae_omega: aw / n,
    })
}

/// Hyper-parameters of [`train_velocity`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityTrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Samples per mini-batch.
    pub batch: usize,
    /// Peak learning rate (cosine decay after 5 % warm-up).
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Measure the curves every this many steps (and after the last).
    pub eval_every: usize,
    /// Training samples the training curve is measured on (a fixed seeded subset).
    pub eval_train_samples: usize,
    /// Mini-batch draws.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
}

impl Default for VelocityTrainConfig {
    /// 2000 steps of 32, lr 1e-3 (Adam as the paper; AdamW decay 1e-4), curves every 100
    /// steps on 512 training samples, seed 0.
    fn default() -> Self {
        Self {
            steps: 2000,
            batch: 32,
            lr: 1e-3,
            weight_decay: 1e-4,
            eval_every: 100,
            eval_train_samples: 512,
            seed: 0,
            progress: false,
        }
    }
}

/// One point of the training curves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Optimiser steps done.
    pub step: usize,
    /// Passes over the training set done (`step · batch / samples`).
    pub epoch: f64,
    /// Errors on the training subset.
    pub train: VelocityErrors,
    /// Errors on the validation set.
    pub validation: VelocityErrors,
}

/// What [`train_velocity`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityTrainReport {
    /// The optimiser's report (per-step losses, throughput).
    pub train: TrainReport,
    /// The curves, the untrained network first.
    pub curve: Vec<CurvePoint>,
}

/// Measures the curves during training.
struct CurveObserver<'a> {
    net: &'a VelocityRegressor,
    train: Vec<VelocitySample>,
    validation: &'a [VelocitySample],
    every: usize,
    epoch_per_step: f64,
    curve: Vec<CurvePoint>,
}

impl CurveObserver<'_> {
    fn measure(&mut self, step: usize) -> Result<()> {
        if self.curve.last().is_some_and(|p| p.step == step) {
            return Ok(());
        }
        self.curve.push(CurvePoint {
            step,
            epoch: step as f64 * self.epoch_per_step,
            train: velocity_errors(self.net, &self.train)?,
            validation: velocity_errors(self.net, self.validation)?,
        });
        Ok(())
    }
}

impl Observer<TrainStep> for CurveObserver<'_> {
    fn observe_init(&mut self) -> Result<()> {
        self.measure(0)
    }
    fn observe_step(&mut self, _t: usize, r: &TrainStep) -> Result<()> {
        if (r.step + 1) % self.every == 0 {
            self.measure(r.step + 1)?;
        }
        Ok(())
    }
    fn observe_final(&mut self, steps: usize) -> Result<()> {
        self.measure(steps)
    }
}

fn check_samples(net: &VelocityRegressor, samples: &[VelocitySample], what: &str) -> Result<()> {
    for (i, s) in samples.iter().enumerate() {
        net.batch(&[&s.view], &[s.goal])
            .map_err(|e| Error::Config(format!("velocity {what} sample {i}: {e}")))?;
        if !s.twist.iter().all(|v| v.is_finite()) {
            return Err(Error::Numerical(format!(
                "velocity {what} sample {i}: non-finite twist"
            )));
        }
    }
    Ok(())
}

/// Trains `net` in place on `train`, measuring the curves on a subset of `train` and on
/// `validation`; the same seed and samples give the same weights and curves.
///
/// # Errors
/// [`Error::Config`] for fewer than two training samples, no validation samples, zero batch,
/// steps or curve period; [`Error::Shape`]/[`Error::Numerical`] for a bad sample; a
/// diverging loss.
pub fn train_velocity(
    net: &VelocityRegressor,
    train: &[VelocitySample],
    validation: &[VelocitySample],
    cfg: &VelocityTrainConfig,
) -> Result<VelocityTrainReport> {
    if train.len() < 2
        || validation.is_empty()
        || cfg.batch < 1
        || cfg.steps == 0
        || cfg.eval_every == 0
    {
        return Err(Error::Config(format!(
            "velocity training needs ≥ 2 training and ≥ 1 validation samples, batch, steps and \
             eval_every ≥ 1 (got {}, {}, {}, {}, {})",
            train.len(),
            validation.len(),
            cfg.batch,
            cfg.steps,
            cfg.eval_every
        )));
    }
    check_samples(net, train, "training")?;
    check_samples(net, validation, "validation")?;
    let b = cfg.batch.min(train.len());
    let mut pick = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5eed);
    let subset: Vec<VelocitySample> = (0..cfg.eval_train_samples.min(train.len()))
        .map(|_| train[pick.random_range(0..train.len())].clone())
        .collect();
    let mut curves = CurveObserver {
        net,
        train: subset,
        validation,
        every: cfg.eval_every,
        epoch_per_step: b as f64 / train.len() as f64,
        curve: Vec::new(),
    };
    let tc = TrainConfig::warmup_cosine(cfg.steps, cfg.lr, cfg.weight_decay, cfg.progress);
    let mut trainer = Trainer::new(net.store(), tc);
    let s = net.config().twist_scale;
    let step = |t: usize| {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (t as u64).wrapping_mul(0x9e37_79b9));
        let picks: Vec<&VelocitySample> = (0..b)
            .map(|_| &train[rng.random_range(0..train.len())])
            .collect();
        let views: Vec<&SsmImage> = picks.iter().map(|p| &p.view).collect();
        let goals: Vec<[f64; 2]> = picks.iter().map(|p| p.goal).collect();
        let (x, g) = net
            .batch(&views, &goals)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let target: Vec<f32> = picks
            .iter()
            .flat_map(|p| [(p.twist[0] / s[0]) as f32, (p.twist[1] / s[1]) as f32])
            .collect();
        let y = Tensor::from_vec(target, (b, 2), &Device::Cpu)?;
        let loss = (net.forward(&x, &g)? - y)?.sqr()?.mean_all()?;
        Ok((loss, b))
    };
    #[cfg(feature = "progress")]
    let mut bar = cfg.progress.then(|| {
        crate::run::ProgressBar::new(cfg.steps as u64, 0, |s: &TrainStep| {
            format!("loss {:.4e}  {:.1} samples/s", s.loss, s.samples_per_sec)
        })
    });
    let mut observers: Vec<&mut dyn Observer<TrainStep>> = vec![&mut curves];
    #[cfg(feature = "progress")]
    if let Some(b) = bar.as_mut() {
        observers.push(b);
    }
    let report = trainer.run_observed(step, &mut observers)?;
    Ok(VelocityTrainReport {
        train: report,
        curve: curves.curve,
    })
}
