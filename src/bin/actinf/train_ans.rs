//! `actinf train ans-mapper`: train paper 002's neural mapper (Active Neural SLAM's mapper
//! with the switchable CBAM of NAVS, §4.3) on RGB frames at seeded free poses of the
//! training apartments against the geometric projection of their depth, and report
//! held-out map scores (per channel IoU and F1 at 0.5, cell accuracy) on test apartments
//! beside a prior-map baseline (the per-cell frequency of the training targets).

use actinf::Result;
use actinf::agent::ans_data::{AnsDataConfig, EgoProjection, ans_samples};
use actinf::agent::segment_data::{Augment, SegScene};
use actinf::generative::neural::ans::{
    AnsMapper, AnsMapperConfig, AnsSample, AnsTrainConfig, Attention, MapScores,
    evaluate_ans_mapper, mapper_loss, train_ans_mapper,
};
use actinf::world::scenes::Split;
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `actinf train ans-mapper`.
#[derive(Args, Debug, Clone)]
pub struct TrainAnsArgs {
    /// Which CBAM parts the trunk applies: none (ANS), channel (NAVSca), spatial (NAVSsa),
    /// both (NAVS).
    #[arg(long, default_value = "both")]
    pub attention: String,
    /// Output bundle (weights + configuration, safetensors).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Training apartments 0..N.
    #[arg(long, default_value_t = 40)]
    pub scenes: usize,
    /// Frames per training apartment (seeded free poses).
    #[arg(long, default_value_t = 30)]
    pub frames: usize,
    /// Held-out test apartments 0..N.
    #[arg(long, default_value_t = 10)]
    pub test_scenes: usize,
    /// Frames per test apartment.
    #[arg(long, default_value_t = 20)]
    pub test_frames: usize,
    /// Optimiser steps.
    #[arg(long, default_value_t = 1000)]
    pub steps: usize,
    /// Frames per mini-batch.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Weight of the obstacle channel's positive cells in the BCE (1 = plain BCE).
    #[arg(long, default_value_t = 5.0)]
    pub obstacle_weight: f64,
    /// Seed of the network, the poses, the augmentation, the mini-batches and dropout.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The tiny test network (16×20 frames, 16×16 map).
    #[arg(long)]
    pub tiny: bool,
}

/// The augmentation of training frames: lighting only (brightness ±30 %, contrast ±20 %,
/// colour gain ±15 %, RGB noise σ 0.02); held-out frames are clean.
fn train_augment() -> Augment {
    Augment {
        brightness: 0.3,
        contrast: 0.2,
        colour_gain: 0.15,
        rgb_noise: 0.02,
        ..Augment::none()
    }
}

fn data(a: &TrainAnsArgs, cfg: &AnsMapperConfig) -> Result<(Vec<AnsSample>, Vec<AnsSample>)> {
    let set = |split, n: usize, frames, augment, seed| AnsDataConfig {
        scenes: (0..n).map(|i| SegScene::Apartment(split, i)).collect(),
        frames_per_scene: frames,
        augment,
        projection: EgoProjection::default(),
        seed,
    };
    let train = ans_samples(
        &set(Split::Train, a.scenes, a.frames, train_augment(), a.seed),
        cfg,
    )?;
    let test = ans_samples(
        &set(
            Split::Test,
            a.test_scenes,
            a.test_frames,
            Augment::none(),
            a.seed ^ 1,
        ),
        cfg,
    )?;
    Ok((train, test))
}

/// The prior-map baseline: every cell predicted with its frequency in the training targets.
fn prior_scores(train: &[AnsSample], test: &[AnsSample]) -> Result<MapScores> {
    let m = train.first().map_or(0, |s| s.target.len());
    let mut freq = vec![0f32; m];
    for s in train {
        for (f, &v) in freq.iter_mut().zip(&s.target) {
            *f += f32::from(v);
        }
    }
    freq.iter_mut()
        .for_each(|f| *f /= train.len().max(1) as f32);
    let mut scores = MapScores::default();
    for s in test {
        scores.add(&s.target, &freq)?;
    }
    Ok(scores)
}

fn row(out: &mut String, name: &str, s: &MapScores) {
    let (o, e) = (s.obstacle(), s.explored());
    let _ = writeln!(
        out,
        "| {name} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} % |",
        o.iou(),
        o.f1(),
        e.iou(),
        e.f1(),
        100.0 * s.pixel_accuracy()
    );
}

/// Runs `actinf train ans-mapper`; returns the report.
pub fn run(a: &TrainAnsArgs) -> Result<String> {
    let attention = Attention::parse(&a.attention)?;
    let cfg = if a.tiny {
        AnsMapperConfig::tiny(attention)
    } else {
        AnsMapperConfig::cpu(attention)
    };
    let net = AnsMapper::new(cfg.clone(), a.seed)?;
    let t0 = Instant::now();
    let (train, test) = data(a, &cfg)?;
    let t_data = t0.elapsed().as_secs_f64();
    let tc = AnsTrainConfig {
        steps: a.steps,
        batch: a.batch,
        lr: a.lr,
        pos_weight: [a.obstacle_weight, 1.0],
        seed: a.seed,
        progress: true,
        ..AnsTrainConfig::default()
    };
    let t1 = Instant::now();
    let rep = train_ans_mapper(&net, &train, &tc)?;
    let t_train = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let scores = evaluate_ans_mapper(&net, &test)?;
    let held_loss = mapper_loss(&net, &test)?;
    let prior = prior_scores(&train, &test)?;
    let t_eval = t2.elapsed().as_secs_f64();
    let (head, tail) = rep.head_tail_loss(50);
    let g = cfg.grid;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Neural mapper, {} (paper 002 §4.3, attention {attention:?})\n\n\
         network: RGB {}x{}, ResNet stages {:?} x {:?} blocks (group norm), FC {} and {} \
         (dropout {}), 3 transposed convolutions {:?} → 2; {} parameters\n\
         map: {}x{} cells of {} m ({:.1} m ahead x {:.1} m across), obstacle band {:?} m, \
         vision range {} m\n\
         training: {} frames (training apartments 0..{}, {} free poses each, lighting \
         augmentation), {} steps of {}, lr {}, seed {}, obstacle cells weighted {}; BCE \
         {head:.4} → {tail:.4}\n\
         held-out: {} clean frames (test apartments 0..{}, {} each); plain BCE {held_loss:.4}; true \
         obstacle cells {:.1} %, explored {:.1} %\n",
        attention.paper_name(),
        cfg.height,
        cfg.width,
        cfg.widths,
        cfg.blocks,
        cfg.fc,
        cfg.deconv[0] * cfg.code_side() * cfg.code_side(),
        cfg.dropout,
        cfg.deconv,
        net.store().num_params(),
        g.cells,
        g.cells,
        g.cell_m,
        g.extent(),
        g.extent(),
        EgoProjection::default().band,
        EgoProjection::default().range,
        train.len(),
        a.scenes,
        a.frames,
        a.steps,
        a.batch,
        a.lr,
        a.seed,
        a.obstacle_weight,
        test.len(),
        a.test_scenes,
        a.test_frames,
        100.0 * scores.obstacle().true_share(),
        100.0 * scores.explored().true_share(),
    );
    out.push_str(
        "| model | obstacle IoU | obstacle F1 | explored IoU | explored F1 | cell accuracy |\n\
         |---|---|---|---|---|---|\n",
    );
    row(&mut out, "prior map (training frequency)", &prior);
    row(&mut out, attention.paper_name(), &scores);
    let _ = writeln!(
        out,
        "\ntimings: data {t_data:.0} s, training {t_train:.0} s ({:.1} frames/s), evaluation \
         {t_eval:.0} s",
        rep.samples_per_sec
    );
    if let Some(p) = &a.out {
        net.save_bundle(p)?;
        let size = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
        let _ = writeln!(
            out,
            "\nsaved: {} ({:.2} MB)",
            p.display(),
            size as f64 / 1e6
        );
    }
    Ok(out)
}
