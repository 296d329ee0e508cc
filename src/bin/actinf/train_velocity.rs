//! `actinf train velocity`: train paper 001's end-to-end velocity regressor on expert drives
//! in the 7×7 m room, write its MSE and MAE curves (training and held-out validation drives)
//! as PNG, and optionally drive point-goal episodes with it beside the A* mapper and the
//! expert.

use actinf::Result;
use actinf::agent::point_goal::{PointGoalConfig, PointGoalMethod, run_point_goal_suite};
use actinf::agent::velocity_data::{
    VelocityDataConfig, VelocityDrive, avoidance_errors, velocity_drives,
};
use actinf::generative::neural::velocity::{
    CurvePoint, VelocityConfig, VelocityErrors, VelocityRegressor, VelocitySample,
    VelocityTrainConfig, train_velocity,
};
use actinf::io::chart::{LineChart, PALETTE, Series};
use clap::Args;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `actinf train velocity`.
#[derive(Args, Debug, Clone)]
pub struct TrainVelocityArgs {
    /// Output bundle (weights + configuration, safetensors).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Folder for the curves (`velocity_mse.png`, `velocity_mae.png`, `velocity_curve.csv`).
    #[arg(long)]
    pub curves: Option<PathBuf>,
    /// Scene of the drives (paper 001: the 7 x 7 m room).
    #[arg(long, default_value = "room")]
    pub scene: String,
    /// Training episodes (expert drives to random point goals).
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Held-out validation episodes (other seeds).
    #[arg(long, default_value_t = 20)]
    pub val_episodes: usize,
    /// Optimiser steps.
    #[arg(long, default_value_t = 3000)]
    pub steps: usize,
    /// Samples per mini-batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Measure the curves every this many steps.
    #[arg(long, default_value_t = 100)]
    pub eval_every: usize,
    /// Seed of the network, the training drives and the mini-batches (validation drives use
    /// `seed ^ 0xa11`).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Point-goal episodes to drive with the trained network (0: none), beside the expert
    /// and the A* mapper, on episodes of seed `seed + 1000`.
    #[arg(long, default_value_t = 0)]
    pub pointgoal_episodes: usize,
    /// The tiny test network (16 x 20 inputs).
    #[arg(long)]
    pub tiny: bool,
}

fn samples(drives: &[VelocityDrive]) -> Vec<VelocitySample> {
    drives.iter().flat_map(|d| d.samples.clone()).collect()
}

fn errors_row(name: &str, e: &VelocityErrors) -> String {
    format!(
        "| {name} | {:.4} | {:.4} | {:.3} | {:.3} |\n",
        e.mse, e.mae, e.mae_v, e.mae_omega
    )
}

/// Writes the MSE and MAE charts and the CSV of the curves into `dir`.
fn write_curves(dir: &Path, curve: &[CurvePoint]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| actinf::Error::io(dir, e))?;
    for (name, pick) in [
        (
            "mse",
            (|e: &VelocityErrors| e.mse) as fn(&VelocityErrors) -> f64,
        ),
        ("mae", |e: &VelocityErrors| e.mae),
    ] {
        let series = |label: &str, color, f: &dyn Fn(&CurvePoint) -> f64| Series {
            name: label.into(),
            color,
            points: curve.iter().map(|p| (p.epoch, f(p))).collect(),
        };
        let chart = LineChart {
            title: format!("velocity regressor {} (scaled v, w)", name.to_uppercase()),
            x_label: "epoch".into(),
            log_y: name == "mse",
            series: vec![
                series("train", PALETTE[0], &|p| pick(&p.train)),
                series("validation", PALETTE[1], &|p| pick(&p.validation)),
            ],
        };
        chart.write_png(dir.join(format!("velocity_{name}.png")), 640, 400)?;
    }
    let mut csv = String::from(
        "step,epoch,train_mse,train_mae,train_mae_v,train_mae_omega,val_mse,val_mae,val_mae_v,val_mae_omega\n",
    );
    for p in curve {
        let (t, v) = (p.train, p.validation);
        let _ = writeln!(
            csv,
            "{},{:.4},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            p.step, p.epoch, t.mse, t.mae, t.mae_v, t.mae_omega, v.mse, v.mae, v.mae_v, v.mae_omega
        );
    }
    actinf::io::fsio::atomic_write(dir.join("velocity_curve.csv"), csv.as_bytes())
}

fn point_goal_rows(a: &TrainVelocityArgs, net: &VelocityRegressor, out: &mut String) -> Result<()> {
    let scene = actinf::world::scenes::by_name(&a.scene)?;
    let methods = [
        PointGoalMethod::Expert,
        PointGoalMethod::OnlineMap,
        PointGoalMethod::GoalBearing,
        PointGoalMethod::Regressor(net),
    ];
    let rows = run_point_goal_suite(
        &scene,
        (1.5, 5.0),
        a.pointgoal_episodes,
        a.seed + 1000,
        &methods,
        &PointGoalConfig::default(),
    )?;
    let _ = writeln!(
        out,
        "\npoint goal in {} ({} episodes, seed {}, 1.5-5 m, success within 0.5 m):\n\n| method | SR | SPL | collisions / episode | final distance (m) |\n|---|---|---|---|---|",
        a.scene,
        a.pointgoal_episodes,
        a.seed + 1000
    );
    for s in rows {
        let _ = writeln!(
            out,
            "| {} | {:.1} % | {:.3} | {:.1} | {:.2} |",
            s.method,
            100.0 * s.success,
            s.spl,
            s.collisions,
            s.distance_to_goal
        );
    }
    Ok(())
}

/// Runs `actinf train velocity`; returns the report.
pub fn run(a: &TrainVelocityArgs) -> Result<String> {
    let cfg = if a.tiny {
        VelocityConfig::tiny()
    } else {
        VelocityConfig::cpu()
    };
    let net = VelocityRegressor::new(cfg.clone(), a.seed)?;
    let scene = actinf::world::scenes::by_name(&a.scene)?;
    let t0 = Instant::now();
    let data = |episodes, seed| VelocityDataConfig {
        episodes,
        seed,
        ..VelocityDataConfig::default()
    };
    let train_drives = velocity_drives(&scene, &cfg, &data(a.episodes, a.seed))?;
    let val_drives = velocity_drives(&scene, &cfg, &data(a.val_episodes, a.seed ^ 0xa11))?;
    let (train, val) = (samples(&train_drives), samples(&val_drives));
    let t_data = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let tc = VelocityTrainConfig {
        steps: a.steps,
        batch: a.batch,
        lr: a.lr,
        eval_every: a.eval_every,
        seed: a.seed,
        progress: true,
        ..VelocityTrainConfig::default()
    };
    let rep = train_velocity(&net, &train, &val, &tc)?;
    let t_train = t1.elapsed().as_secs_f64();
    let mut out = String::new();
    let reached = |d: &[VelocityDrive]| d.iter().filter(|x| x.reached).count();
    let _ = writeln!(
        out,
        "# velocity regressor (paper 001 §3.4)\n\nnetwork: EfficientNet-B2 layout scaled to stem {}, stages {:?} (channels x repeats), head {}, RESB {}x{}, fusion {}; {}x{} RGB-D; {} parameters\ndata: {} training samples from {} expert drives in {} ({} reached), {} validation samples from {} held-out drives ({} reached); the paper: 26,062 / 4,000\ntraining: {} steps of {}, lr {}, loss {:.4} -> {:.4}; data {t_data:.0} s, training {t_train:.0} s\n",
        cfg.stem,
        cfg.stages
            .iter()
            .map(|s| (s.channels, s.repeats))
            .collect::<Vec<_>>(),
        cfg.head,
        cfg.pose_blocks,
        cfg.pose_width,
        cfg.fusion,
        cfg.height,
        cfg.width,
        net.store().num_params(),
        train.len(),
        a.episodes,
        a.scene,
        reached(&train_drives),
        val.len(),
        a.val_episodes,
        reached(&val_drives),
        a.steps,
        a.batch,
        a.lr,
        rep.train.head_tail_loss(50).0,
        rep.train.head_tail_loss(50).1,
    );
    out.push_str("| errors | MSE (scaled) | MAE (scaled) | MAE v (m/s) | MAE w (rad/s) |\n|---|---|---|---|---|\n");
    let (first, last) = (rep.curve[0], rep.curve[rep.curve.len() - 1]);
    out.push_str(&errors_row("untrained, validation", &first.validation));
    out.push_str(&errors_row("trained, training subset", &last.train));
    out.push_str(&errors_row("trained, validation", &last.validation));
    let av = avoidance_errors(&net, &val)?;
    let _ = writeln!(
        out,
        "\nturn-rate MAE (rad/s) on validation frames where the expert turns unlike the blind goal-bearing law ({} frames): network {:.3}, blind law {:.3}; on the others ({} frames): network {:.3}, blind law {:.3}",
        av.avoidance_frames,
        av.avoidance_net,
        av.avoidance_blind,
        av.direct_frames,
        av.direct_net,
        av.direct_blind
    );
    if let Some(dir) = &a.curves {
        write_curves(dir, &rep.curve)?;
        let _ = writeln!(out, "\ncurves: {}/velocity_{{mse,mae}}.png", dir.display());
    }
    if a.pointgoal_episodes > 0 {
        point_goal_rows(a, &net, &mut out)?;
    }
    if let Some(p) = &a.out {
        net.save_bundle(p)?;
        let _ = writeln!(out, "\nsaved: {}", p.display());
    }
    Ok(out)
}
