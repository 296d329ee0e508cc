//! `actinf train fsim`: train paper 000's place-recognition embedding `F_sim` on view pairs
//! from the training apartments and report how it separates same-place from
//! different-place pairs in held-out test apartments, beside two references: the same
//! network untrained, and the correlation of raw pixels.

use actinf::agent::place_data::{PlaceDataConfig, place_pairs};
use actinf::generative::neural::place::train::{evaluate_place_encoder, pair_similarities};
use actinf::generative::neural::place::{
    PlaceEncoder, PlaceEncoderConfig, PlacePair, PlaceTrainConfig, SimilarityReport,
    train_place_encoder,
};
use actinf::world::scenes::Split;
use actinf::{Error, Result};
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `actinf train fsim`.
#[derive(Args, Debug, Clone)]
pub struct TrainFsimArgs {
    /// Output bundle (weights + configuration, safetensors).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Start from this bundle instead of a fresh network (with `--steps 0`: evaluate it).
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Training apartments (indices 0..N of the train split).
    #[arg(long, default_value_t = 40)]
    pub scenes: usize,
    /// Pairs per training apartment.
    #[arg(long, default_value_t = 250)]
    pub pairs: usize,
    /// Test apartments (indices 0..N of the test split).
    #[arg(long, default_value_t = 20)]
    pub test_scenes: usize,
    /// Pairs per test apartment.
    #[arg(long, default_value_t = 100)]
    pub test_pairs: usize,
    /// Optimiser steps.
    #[arg(long, default_value_t = 2000)]
    pub steps: usize,
    /// Pairs per mini-batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the network, the pairs and the mini-batches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The tiny test network (16×20 views).
    #[arg(long)]
    pub tiny: bool,
    /// RGB only (no depth channel).
    #[arg(long)]
    pub rgb: bool,
    /// Similarity threshold `s_th` for precision and recall.
    #[arg(long, default_value_t = 0.4)]
    pub threshold: f64,
    /// Also write the report (markdown) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// Cosine of the mean-centred pixel vectors of each pair (pixel correlation).
fn pixel_similarities(pairs: &[PlacePair]) -> Vec<f64> {
    let centred = |v: &[f32]| {
        let m = v.iter().map(|x| f64::from(*x)).sum::<f64>() / v.len() as f64;
        v.iter().map(|x| f64::from(*x) - m).collect::<Vec<f64>>()
    };
    pairs
        .iter()
        .map(|p| {
            actinf::generative::neural::place::cosine(&centred(p.a.data()), &centred(p.b.data()))
        })
        .collect()
}

fn row(name: &str, r: &SimilarityReport) -> String {
    format!(
        "| {name} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
        r.same_mean, r.different_mean, r.auc, r.precision, r.recall
    )
}

/// Trains `enc` on pairs of the training apartments (and calibrates `untrained` on the same
/// views); returns the report line.
fn train(
    a: &TrainFsimArgs,
    cfg: &PlaceEncoderConfig,
    enc: &PlaceEncoder,
    untrained: &PlaceEncoder,
) -> Result<String> {
    let t0 = Instant::now();
    let mut out = String::new();
    let (_, train) = place_pairs(
        &PlaceDataConfig::new(Split::Train, a.scenes, a.pairs, a.seed),
        cfg,
    )?;
    let t_data = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let tc = PlaceTrainConfig {
        steps: a.steps,
        batch_pairs: a.batch,
        lr: a.lr,
        seed: a.seed,
        progress: true,
        ..PlaceTrainConfig::default()
    };
    let rep = train_place_encoder(enc, &train, &tc)?;
    // the untrained reference gets the same population statistics treatment
    let views: Vec<_> = train.iter().flat_map(|p| [&p.a, &p.b]).take(4096).collect();
    untrained.calibrate(&views)?;
    let (head, tail) = rep.head_tail_loss(50);
    let _ = writeln!(
        out,
        "training: {} pairs from {} train apartments ({} same-place), {} steps of {} pairs, \
         loss {head:.4} → {tail:.4} (mean of first/last 50 steps); data {t_data:.0} s, \
         training {:.0} s",
        train.len(),
        a.scenes,
        train.iter().filter(|p| p.same).count(),
        a.steps,
        a.batch,
        t1.elapsed().as_secs_f64()
    );
    Ok(out)
}

/// Runs `actinf train fsim`; returns the report.
pub fn run(a: &TrainFsimArgs) -> Result<String> {
    let mut cfg = if a.tiny {
        PlaceEncoderConfig::tiny()
    } else {
        PlaceEncoderConfig::cpu()
    };
    if a.rgb {
        cfg.channels = 3;
    }
    let enc = match &a.init {
        Some(p) => PlaceEncoder::load_bundle(p, Some(&cfg))?,
        None => PlaceEncoder::new(cfg.clone(), a.seed)?,
    };
    let untrained = PlaceEncoder::new(cfg.clone(), a.seed)?;
    let (_, test) = place_pairs(
        &PlaceDataConfig::new(Split::Test, a.test_scenes, a.test_pairs, a.seed ^ 1),
        &cfg,
    )?;
    let mut out = String::new();
    let _ = writeln!(out, "# F_sim (paper 000 §III-D)\n");
    let _ = writeln!(
        out,
        "network: ResNet-18 blocks {:?}, widths {:?}, {} channels {}x{}, D = {}, {} parameters",
        cfg.blocks,
        cfg.widths,
        cfg.channels,
        cfg.height,
        cfg.width,
        cfg.embedding_dim,
        enc.store().num_params()
    );
    if a.steps > 0 {
        out.push_str(&train(a, &cfg, &enc, &untrained)?);
    } else if a.init.is_none() {
        return Err(Error::Config(
            "--steps 0 evaluates a model: give --init".into(),
        ));
    }
    if let Some(p) = &a.out {
        enc.save_bundle(p)?;
        let _ = writeln!(out, "saved: {}", p.display());
    }
    let labels: Vec<bool> = test.iter().map(|p| p.same).collect();
    let th = a.threshold;
    let _ = writeln!(
        out,
        "\ntest: {} pairs from {} held-out test apartments ({} same-place); decisions at s_th = {th}\n",
        test.len(),
        a.test_scenes,
        labels.iter().filter(|l| **l).count()
    );
    out.push_str("| embedding | mean s (same) | mean s (different) | ROC AUC | precision at s_th | recall at s_th |\n");
    out.push_str("|---|---|---|---|---|---|\n");
    out.push_str(&row(
        "F_sim (trained)",
        &evaluate_place_encoder(&enc, &test, th)?,
    ));
    out.push_str(&row(
        if a.steps > 0 {
            "F_sim (untrained, calibrated)"
        } else {
            "F_sim (untrained, uncalibrated)"
        },
        &SimilarityReport::new(&pair_similarities(&untrained, &test)?, &labels, th)?,
    ));
    out.push_str(&row(
        "pixel correlation",
        &SimilarityReport::new(&pixel_similarities(&test), &labels, th)?,
    ));
    if let Some(p) = &a.report {
        actinf::io::fsio::atomic_write(p, out.as_bytes())?;
    }
    Ok(out)
}
