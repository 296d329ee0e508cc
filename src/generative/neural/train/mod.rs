//! Training utilities: AdamW, learning-rate schedules, global-norm clipping, periodic
//! atomic checkpoints, resume, and early stop on a non-finite loss; the loop is a
//! [`crate::run`] process, so observers (a progress bar, logging) see every step.
//!
//! ```
//! use actinf::generative::neural::params::ParamStore;
//! use actinf::generative::neural::train::{LrSchedule, TrainConfig, Trainer};
//! use candle_core::{DType, Module, Tensor};
//! let store = ParamStore::new(0);
//! let lin = candle_nn::linear(2, 1, store.var_builder(DType::F32).pp("lin"))?;
//! let x = Tensor::new(&[[1f32, 2.], [3., 4.]], &candle_core::Device::Cpu)?;
//! let y = Tensor::new(&[[1f32], [2.]], &candle_core::Device::Cpu)?;
//! let cfg = TrainConfig { steps: 200, lr: LrSchedule::Constant(0.05), ..TrainConfig::default() };
//! let mut trainer = Trainer::new(&store, cfg);
//! let report = trainer.run(|_| Ok((lin.forward(&x)?.sub(&y)?.sqr()?.mean_all()?, 2)))?;
//! assert!(report.final_loss < 1e-2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod adamw;
mod checkpoint;
mod schedule;

pub use adamw::{AdamW, AdamWConfig, StepStats};
pub(crate) use checkpoint::save_safetensors_atomic;
pub use checkpoint::{load_checkpoint, save_checkpoint};
pub use schedule::LrSchedule;

use crate::generative::neural::params::ParamStore;
use crate::run::{Checkpoint, Iterate, Observer, ObserverMode, Runner};
use crate::{Error, Result};
use candle_core::Tensor;
use std::path::PathBuf;
use std::time::Instant;

/// Configuration of a [`Trainer`] run.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    /// Total optimiser steps (a resumed run continues to this count).
    pub steps: usize,
    /// Learning-rate schedule.
    pub lr: LrSchedule,
    /// AdamW hyper-parameters.
    pub adamw: AdamWConfig,
    /// Clip the global gradient norm to this value.
    pub clip_norm: Option<f64>,
    /// Write a checkpoint every this many steps (and at the end) when `checkpoint` is set.
    pub checkpoint_every: usize,
    /// Checkpoint file.
    pub checkpoint: Option<PathBuf>,
    /// Show a progress bar on stderr (loss, samples/s); needs the `progress` feature.
    pub progress: bool,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            steps: 1000,
            lr: LrSchedule::Constant(1e-3),
            adamw: AdamWConfig::default(),
            clip_norm: None,
            checkpoint_every: 100,
            checkpoint: None,
            progress: false,
        }
    }
}

impl TrainConfig {
    /// The recipe the supervised networks share: `steps` AdamW steps with weight decay
    /// `weight_decay`, the learning rate warming up over the first 5 % to `lr` and decaying
    /// by a cosine to `lr / 20`, the gradient norm clipped to 5.
    pub fn warmup_cosine(steps: usize, lr: f64, weight_decay: f64, progress: bool) -> Self {
        Self {
            steps,
            lr: LrSchedule::WarmupCosine {
                peak: lr,
                warmup: (steps / 20).max(1),
                total: steps,
                min: lr * 0.05,
            },
            adamw: AdamWConfig {
                weight_decay,
                ..AdamWConfig::default()
            },
            clip_norm: Some(5.0),
            progress,
            ..Self::default()
        }
    }
}

/// Summary of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainReport {
    /// Steps completed in total (including those before a resume).
    pub steps: usize,
    /// Loss of the last step.
    pub final_loss: f64,
    /// Loss of every step of this run.
    pub losses: Vec<f64>,
    /// Samples per second over this run.
    pub samples_per_sec: f64,
}

impl TrainReport {
    /// Mean loss of the first and of the last `n` steps of this run (fewer when the run
    /// was shorter; NaN for an empty run).
    pub fn head_tail_loss(&self, n: usize) -> (f64, f64) {
        let k = self.losses.len().min(n);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        (
            mean(&self.losses[..k]),
            mean(&self.losses[self.losses.len() - k..]),
        )
    }
}

/// Runs AdamW over all variables of a [`ParamStore`].
#[derive(Debug)]
pub struct Trainer {
    opt: AdamW,
    cfg: TrainConfig,
}

fn tensor_err(what: &str, e: candle_core::Error) -> Error {
    Error::Numerical(format!("{what}: {e}"))
}

impl Trainer {
    /// A trainer over every variable currently in `store` (create the model first).
    pub fn new(store: &ParamStore, cfg: TrainConfig) -> Self {
        Self {
            opt: AdamW::new(store.named_vars(), cfg.adamw),
            cfg,
        }
    }

    /// Restores parameters, optimiser state and step count from a checkpoint.
    ///
    /// # Errors
    /// As [`load_checkpoint`].
    pub fn resume(&mut self, path: &std::path::Path) -> Result<()> {
        load_checkpoint(&mut self.opt, path)
    }

    /// The optimiser (step count, moments).
    pub fn optimizer(&self) -> &AdamW {
        &self.opt
    }

    /// Trains until `cfg.steps` steps are done. `step_fn(t)` returns the scalar loss of step
    /// `t` and the number of samples it used. With `cfg.progress` (and the `progress`
    /// feature) a [`ProgressBar`](crate::run::ProgressBar) observes the run.
    ///
    /// # Errors
    /// [`Error::Numerical`] naming the step when the loss or gradient norm is not finite
    /// (parameters keep their last finite values and the last checkpoint is not overwritten),
    /// or errors from `step_fn`, the backend and checkpoint I/O.
    pub fn run<F>(&mut self, step_fn: F) -> Result<TrainReport>
    where
        F: FnMut(usize) -> candle_core::Result<(Tensor, usize)>,
    {
        #[cfg(feature = "progress")]
        if self.cfg.progress {
            let mut bar = crate::run::ProgressBar::new(
                self.cfg.steps as u64,
                self.opt.steps(),
                |s: &TrainStep| format!("loss {:.4e}  {:.1} samples/s", s.loss, s.samples_per_sec),
            );
            return self.run_observed(step_fn, &mut [&mut bar]);
        }
        self.run_observed(step_fn, &mut [])
    }

    /// [`Self::run`] with observers of every step (the [`crate::run`] loop).
    ///
    /// # Errors
    /// As [`Self::run`], and the observers' errors.
    pub fn run_observed<F>(
        &mut self,
        step_fn: F,
        observers: &mut [&mut dyn Observer<TrainStep>],
    ) -> Result<TrainReport>
    where
        F: FnMut(usize) -> candle_core::Result<(Tensor, usize)>,
    {
        let start = self.opt.steps() as usize;
        let process = TrainLoop {
            opt: &mut self.opt,
            cfg: &self.cfg,
            step_fn,
            t0: Instant::now(),
            samples: 0,
            losses: Vec::with_capacity(self.cfg.steps.saturating_sub(start)),
        };
        let mut runner = Runner::new(process).start_at(start);
        for o in observers.iter_mut() {
            runner = runner.observe(&mut **o, ObserverMode::Always);
        }
        if let Some(p) = &self.cfg.checkpoint {
            runner = runner.checkpoint_every(p.clone(), self.cfg.checkpoint_every);
        }
        let done = runner.run()?.process;
        Ok(TrainReport {
            steps: done.opt.steps() as usize,
            final_loss: done.losses.last().copied().unwrap_or(f64::NAN),
            samples_per_sec: done.samples as f64 / done.t0.elapsed().as_secs_f64().max(1e-9),
            losses: done.losses,
        })
    }
}

/// One optimiser step, as observers see it.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainStep {
    /// The step number (counting steps before a resume).
    pub step: usize,
    /// Its loss.
    pub loss: f64,
    /// Samples per second so far in this run.
    pub samples_per_sec: f64,
}

/// The training loop as an [`Iterate`] process.
struct TrainLoop<'a, F> {
    opt: &'a mut AdamW,
    cfg: &'a TrainConfig,
    step_fn: F,
    t0: Instant,
    samples: usize,
    losses: Vec<f64>,
}

impl<F> Iterate for TrainLoop<'_, F>
where
    F: FnMut(usize) -> candle_core::Result<(Tensor, usize)>,
{
    type Record = TrainStep;

    fn iterate(&mut self, t: usize) -> Result<Option<TrainStep>> {
        if t >= self.cfg.steps {
            return Ok(None);
        }
        let (loss, n) =
            (self.step_fn)(t).map_err(|e| tensor_err(&format!("training step {t}"), e))?;
        let lv = loss
            .to_dtype(candle_core::DType::F64)
            .and_then(|l| l.to_scalar::<f64>())
            .map_err(|e| tensor_err("loss", e))?;
        if !lv.is_finite() {
            return Err(Error::Numerical(format!(
                "training loss is {lv} at step {t}"
            )));
        }
        let grads = loss
            .backward()
            .map_err(|e| tensor_err(&format!("backward at step {t}"), e))?;
        let norm = self
            .opt
            .grad_norm(&grads)
            .map_err(|e| tensor_err("gradient norm", e))?;
        if !norm.is_finite() {
            return Err(Error::Numerical(format!(
                "gradient norm is {norm} at step {t}"
            )));
        }
        self.opt
            .step(&grads, self.cfg.lr.at(t), self.cfg.clip_norm)
            .map_err(|e| tensor_err("AdamW step", e))?;
        self.samples += n;
        self.losses.push(lv);
        Ok(Some(TrainStep {
            step: t,
            loss: lv,
            samples_per_sec: self.samples as f64 / self.t0.elapsed().as_secs_f64().max(1e-9),
        }))
    }
}

impl<F> Checkpoint for TrainLoop<'_, F> {
    fn save_checkpoint(&self, path: &std::path::Path) -> Result<()> {
        save_checkpoint(self.opt, path)
    }
}
