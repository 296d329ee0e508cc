//! `actinf train fvo`: train paper 000's visual odometry `F_vo` on consecutive frames of
//! expert drives in training apartments, and compare its drift on drives in held-out test
//! apartments with the two other sources a map can use: the wheel odometry and the
//! horizon-scan matcher.

use actinf::Result;
use actinf::agent::map_drive::MapDriveConfig;
use actinf::agent::vo_data::{OdometryError, VoDrive, odometry_error, vo_drives};
use actinf::generative::neural::odometry::{
    VisualOdometry, VoConfig, VoSample, VoTrainConfig, train_visual_odometry,
};
use actinf::geometry::Pose2;
use actinf::world::scenes::Split;
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `actinf train fvo`.
#[derive(Args, Debug, Clone)]
pub struct TrainFvoArgs {
    /// Output bundle (weights + configuration, safetensors).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// First training apartment.
    #[arg(long, default_value_t = 200)]
    pub first_scene: usize,
    /// Training apartments (one drive each).
    #[arg(long, default_value_t = 20)]
    pub scenes: usize,
    /// Steps per drive.
    #[arg(long, default_value_t = 300)]
    pub drive_steps: usize,
    /// Held-out test apartments 0..N (one drive each).
    #[arg(long, default_value_t = 7)]
    pub test_scenes: usize,
    /// Optimiser steps.
    #[arg(long, default_value_t = 1500)]
    pub steps: usize,
    /// Pairs per mini-batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Seed of the network, the drives and the mini-batches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The tiny test network (16×20 frames).
    #[arg(long)]
    pub tiny: bool,
}

fn row(name: &str, e: &OdometryError) -> String {
    format!(
        "| {name} | {:.1} | {:.2} | {:.1} % |\n",
        e.step_translation * 100.0,
        e.step_heading.to_degrees(),
        e.drift * 100.0
    )
}

/// Runs `actinf train fvo`; returns the report.
pub fn run(a: &TrainFvoArgs) -> Result<String> {
    let cfg = if a.tiny {
        VoConfig::tiny()
    } else {
        VoConfig::cpu()
    };
    let vo = VisualOdometry::new(cfg, a.seed)?;
    let drive = |steps, seed| MapDriveConfig {
        steps,
        seed,
        ..MapDriveConfig::default()
    };
    let t0 = Instant::now();
    let scenes: Vec<usize> = (a.first_scene..a.first_scene + a.scenes).collect();
    let train: Vec<VoSample> =
        vo_drives(&vo, Split::Train, &scenes, &drive(a.drive_steps, a.seed))?
            .into_iter()
            .flat_map(|d| d.samples)
            .collect();
    let test_scenes: Vec<usize> = (0..a.test_scenes).collect();
    let test = vo_drives(
        &vo,
        Split::Test,
        &test_scenes,
        &drive(a.drive_steps, a.seed ^ 1),
    )?;
    let t_data = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let tc = VoTrainConfig {
        steps: a.steps,
        batch: a.batch,
        lr: a.lr,
        seed: a.seed,
        progress: true,
        ..VoTrainConfig::default()
    };
    let rep = train_visual_odometry(&vo, &train, &tc)?;
    let t_train = t1.elapsed().as_secs_f64();
    let predicted = test
        .iter()
        .map(|d: &VoDrive| {
            let pairs: Vec<_> = d.samples.iter().map(|s| s.pair.clone()).collect();
            vo.predict(&pairs)
        })
        .collect::<Result<Vec<Vec<Pose2>>>>()?;
    let mut out = String::new();
    let _ = writeln!(out, "# F_vo (paper 000 §III-B-2)\n");
    let (head, tail) = rep.head_tail_loss(50);
    let _ = writeln!(
        out,
        "network: ResNet blocks {:?}, widths {:?} on two stacked {}x{} RGB-D frames, {} \
         parameters\ntraining: {} pairs from {} drives of {} steps in train apartments {}..{} \
         (moderate noise), {} steps of {}, loss {head:.4} → {tail:.4}; data {t_data:.0} s, \
         training {t_train:.0} s\n\ntest: one {}-step expert drive in each of test \
         apartments 0..{} ({} steps)\n",
        vo.config().encoder.blocks,
        vo.config().encoder.widths,
        vo.config().encoder.height,
        vo.config().encoder.width,
        vo.body().store().num_params(),
        train.len(),
        a.scenes,
        a.drive_steps,
        a.first_scene,
        a.first_scene + a.scenes,
        a.steps,
        a.batch,
        a.drive_steps,
        a.test_scenes,
        test.iter().map(|d| d.samples.len()).sum::<usize>()
    );
    out.push_str("| odometry | step translation RMSE (cm) | step heading RMSE (°) | final drift (% of path) |\n|---|---|---|---|\n");
    let wheel: Vec<Vec<Pose2>> = test.iter().map(|d| d.wheel.clone()).collect();
    let scan: Vec<Vec<Pose2>> = test.iter().map(|d| d.scan.clone()).collect();
    out.push_str(&row(
        "wheel (moderate noise)",
        &odometry_error(&test, &wheel),
    ));
    out.push_str(&row(
        "horizon-scan ICP from the wheel increment",
        &odometry_error(&test, &scan),
    ));
    out.push_str(&row("F_vo", &odometry_error(&test, &predicted)));
    if let Some(p) = &a.out {
        vo.save_bundle(p)?;
        let _ = writeln!(out, "\nsaved: {}", p.display());
    }
    Ok(out)
}
