//! `actinf train ssm`: train the deep state-space model on TUM-layout sequences and report
//! held-out reconstruction error, KL and free energy per frame.

use actinf::generative::neural::ssm::{DeepSsm, SsmConfig};
use actinf::generative::neural::train::TrainReport;
use actinf::inference::ssm::training::{
    SsmEvaluation, SsmSequence, SsmTrainConfig, evaluate, load_sequence, sequence_dirs, train,
    train_prior,
};
use actinf::{Error, Result};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `actinf train ssm`.
#[derive(Args, Debug, Clone)]
pub struct TrainSsmArgs {
    /// A TUM sequence directory, or a directory of sequences (the last one, by name, is held
    /// out for testing when there are several; with one, its last 20 % of frames are).
    #[arg(long)]
    pub data: PathBuf,
    /// Output checkpoint (safetensors; the configuration goes to `<out>.config.json`).
    #[arg(long)]
    pub out: PathBuf,
    /// Optimiser steps.
    #[arg(long, default_value_t = 1000)]
    pub steps: usize,
    /// Subsequence length.
    #[arg(long, default_value_t = 8)]
    pub seq_len: usize,
    /// Minibatch size.
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Frame skip.
    #[arg(long, default_value_t = 2)]
    pub skip: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-4)]
    pub lr: f64,
    /// State dimension d.
    #[arg(long, default_value_t = 32)]
    pub state_dim: usize,
    /// Use the tiny test networks (4 conv layers of 4/8 filters, 32 hidden units).
    #[arg(long)]
    pub tiny: bool,
    /// Encoder filters per layer, comma-separated (default Table 1's 32,32,64,64,128,128,
    /// 256,256; strides alternate 2/1 starting with 2).
    #[arg(long, value_delimiter = ',')]
    pub filters: Option<Vec<usize>>,
    /// Width of the posterior's fully connected layer (default Table 1's 512).
    #[arg(long)]
    pub hidden: Option<usize>,
    /// LSTM cell size of the prior (default Table 1's 512).
    #[arg(long)]
    pub lstm: Option<usize>,
    /// Pixel standard deviation σ of the Gaussian likelihood (default 0.1).
    #[arg(long)]
    pub obs_sigma: Option<f64>,
    /// Held-out test sequences from another directory (a sequence or a directory of them);
    /// then every sequence under `--data` is used for training.
    #[arg(long)]
    pub test: Option<PathBuf>,
    /// Sequences held out for testing (the last ones by name) when there are several.
    #[arg(long, default_value_t = 1)]
    pub holdout: usize,
    /// Checkpoint period (steps).
    #[arg(long, default_value_t = 100)]
    pub checkpoint_every: usize,
    /// Also write a parameters-only bundle with the configuration embedded (the format of
    /// the shipped models, `DeepSsm::save_bundle`).
    #[arg(long)]
    pub bundle: Option<PathBuf>,
    /// Image width the model expects (default: that of the data).
    #[arg(long)]
    pub width: Option<usize>,
    /// Image height the model expects (default: that of the data).
    #[arg(long)]
    pub height: Option<usize>,
    /// Resize frames of another size (nearest neighbour) instead of failing.
    #[arg(long)]
    pub resize: bool,
    /// Resume from these parameters: a training checkpoint or a bundle such as
    /// `models/warehouse_ssm.safetensors` (same configuration required; fresh Adam moments).
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Train only the prior p_θ (LSTM + head) on eq. 13's KL term, with the encoder, posterior
    /// and likelihood frozen (`training::train_prior`): the latent space, and everything built
    /// on it, stays unchanged; steps are far cheaper. Use with `--init`.
    #[arg(long)]
    pub prior_only: bool,
    /// Seed (initialisation, minibatches, noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Show a progress bar.
    #[arg(long)]
    pub progress: bool,
}

/// Runs `actinf train ssm`; returns the report.
///
/// # Errors
/// Data, configuration, training and I/O errors.
pub fn run(a: &TrainSsmArgs) -> Result<String> {
    if a.prior_only && a.init.is_none() {
        return Err(Error::Config(
            "--prior-only trains the prior against a trained posterior: give --init".into(),
        ));
    }
    let dirs = sequence_dirs(&a.data)?;
    let first = actinf::io::tum::TumSequence::open(&dirs[0], 0.02)?;
    let f0 = first.frame(0)?;
    let cfg = model_config(a, f0.width, f0.height);
    cfg.validate()?;
    let (train_set, test_set, split) = split_data(a, &cfg, &dirs)?;
    let model = match &a.init {
        Some(p) => DeepSsm::load_init(&cfg, p)?,
        None => DeepSsm::new(cfg.clone(), a.seed)?,
    };
    let tc = SsmTrainConfig {
        seq_len: a.seq_len,
        batch: a.batch,
        skip: a.skip,
        lr: a.lr,
        steps: a.steps,
        seed: a.seed,
        progress: a.progress,
        checkpoint: Some(a.out.clone()),
        checkpoint_every: a.checkpoint_every.max(1),
    };
    let before = evaluate(&model, &test_set, &tc, a.seed ^ 0x5eed)?;
    let rep = if a.prior_only {
        train_prior(&model, &train_set, &tc)?
    } else {
        train(&model, &train_set, &tc)?
    };
    let after = evaluate(&model, &test_set, &tc, a.seed ^ 0x5eed)?;
    if !after.free_energy.total().is_finite() {
        return Err(Error::Numerical(
            "held-out free energy is not finite".into(),
        ));
    }
    if let Some(b) = &a.bundle {
        model.save_bundle(b)?;
    }
    Ok(report(
        a, &model, &cfg, &rep, &train_set, &split, &before, &after,
    ))
}

/// The network configuration: Table 1's (or the tiny test networks with `--tiny`) with
/// the sizes given on the command line, images `width × height` unless overridden.
fn model_config(a: &TrainSsmArgs, width: usize, height: usize) -> SsmConfig {
    let base = if a.tiny {
        SsmConfig::tiny()
    } else {
        SsmConfig::default()
    };
    let strides = match &a.filters {
        Some(f) => (0..f.len())
            .map(|i| if i % 2 == 0 { 2 } else { 1 })
            .collect(),
        None => base.strides.clone(),
    };
    SsmConfig {
        width: a.width.unwrap_or(width),
        height: a.height.unwrap_or(height),
        state_dim: a.state_dim,
        filters: a.filters.clone().unwrap_or_else(|| base.filters.clone()),
        strides,
        hidden: a.hidden.unwrap_or(base.hidden),
        lstm: a.lstm.unwrap_or(base.lstm),
        obs_sigma: a.obs_sigma.unwrap_or(base.obs_sigma),
        ..base
    }
}

/// Loads the sequences under `dirs` and splits them into training and held-out sets
/// (`--test`, else the last `--holdout` sequences, else the last 20 % of the only one);
/// returns both with a line saying what was held out.
fn split_data(
    a: &TrainSsmArgs,
    cfg: &SsmConfig,
    dirs: &[PathBuf],
) -> Result<(Vec<SsmSequence>, Vec<SsmSequence>, String)> {
    let mut seqs = dirs
        .iter()
        .map(|d| load_sequence(d, cfg.width, cfg.height, a.resize))
        .collect::<Result<Vec<_>>>()?;
    Ok(if let Some(t) = &a.test {
        let test = sequence_dirs(t)?
            .iter()
            .map(|d| load_sequence(d, cfg.width, cfg.height, a.resize))
            .collect::<Result<Vec<_>>>()?;
        let names: Vec<&str> = test.iter().map(|s| s.source.as_str()).collect();
        let s = format!("held out sequence(s) {}", names.join(", "));
        (seqs, test, s)
    } else if seqs.len() > 1 {
        if a.holdout == 0 || a.holdout >= seqs.len() {
            return Err(Error::Config(format!(
                "--holdout {} must be between 1 and {} (the number of sequences − 1)",
                a.holdout,
                seqs.len() - 1
            )));
        }
        let test = seqs.split_off(seqs.len() - a.holdout);
        let names: Vec<&str> = test.iter().map(|s| s.source.as_str()).collect();
        let s = format!("held out sequence(s) {}", names.join(", "));
        (seqs, test, s)
    } else {
        let s = seqs.pop().expect("one sequence");
        let cut = s.frames.len() * 4 / 5;
        let test = SsmSequence {
            source: format!("{} [{cut}..]", s.source),
            frames: s.frames[cut..].to_vec(),
            actions: s.actions[cut..].to_vec(),
        };
        let tr = SsmSequence {
            source: format!("{} [..{cut}]", s.source),
            frames: s.frames[..cut].to_vec(),
            actions: s.actions[..cut].to_vec(),
        };
        (
            vec![tr],
            vec![test],
            format!("held out frames {cut}.. of the only sequence"),
        )
    })
}

/// The report: model size, training throughput and loss, and the held-out free energy
/// per frame (eq. 13's KL and NLL terms) before and after training.
#[allow(clippy::too_many_arguments)]
fn report(
    a: &TrainSsmArgs,
    model: &DeepSsm,
    cfg: &SsmConfig,
    rep: &TrainReport,
    train_set: &[SsmSequence],
    split: &str,
    before: &SsmEvaluation,
    after: &SsmEvaluation,
) -> String {
    let fe = |e: &SsmEvaluation| {
        format!(
            "KL {:.3}  NLL {:.3}  F {:.3} nats/frame, pixel MSE {:.5} ({} frames)",
            e.free_energy.complexity,
            -e.free_energy.accuracy,
            e.free_energy.total(),
            e.mse,
            e.frames
        )
    };
    format!(
        "trained SSM ({} parameters, {}x{} images, d = {}) for {} steps on {} sequence(s) at \
         {:.1} frames/s; final training loss {:.3}\n{split}\nheld-out before: {}\nheld-out after:  {}\n\
         checkpoint: {}{}",
        model.store().num_params(),
        cfg.width,
        cfg.height,
        cfg.state_dim,
        rep.steps,
        train_set.len(),
        rep.samples_per_sec,
        rep.final_loss,
        fe(before),
        fe(after),
        a.out.display(),
        a.bundle
            .as_ref()
            .map(|b| format!("\nbundle: {}", b.display()))
            .unwrap_or_default()
    )
}
