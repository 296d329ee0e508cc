//! `actinf train seg`: train paper 001's semantic segmentation network (§4.1.1) on
//! augmented frames of training apartments and the 7×7 m room, report pixel accuracy and
//! mIoU on held-out test apartments beside a majority-class and a colour look-up baseline,
//! and compare the semantic map built from predicted labels with the one built from the
//! renderer's labels along a held-out drive (voxel label accuracy).

use actinf::Result;
use actinf::agent::segment_data::{
    Augment, ColourLookup, MapCompareConfig, PoseSource, SegDataConfig, SegScene,
    map_label_agreement, scene_frames, seg_camera, seg_view, segment_samples,
};
use actinf::generative::neural::segment::{
    ConfusionMatrix, SegNet, SegNetConfig, SegSample, SegTrainConfig, evaluate_segmentation,
    train_segmentation,
};
use actinf::world::SemanticClass;
use actinf::world::scenes::Split;
use clap::Args;
use rand::SeedableRng;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `actinf train seg`.
#[derive(Args, Debug, Clone)]
pub struct TrainSegArgs {
    /// Output bundle (weights + configuration, safetensors).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Training apartments 0..N (the 7×7 m room is always added).
    #[arg(long, default_value_t = 40)]
    pub scenes: usize,
    /// Frames per scene (every 4th frame of an expert drive).
    #[arg(long, default_value_t = 40)]
    pub frames: usize,
    /// Held-out test apartments 0..N (frames as for training, other seeds).
    #[arg(long, default_value_t = 10)]
    pub test_scenes: usize,
    /// Optimiser steps.
    #[arg(long, default_value_t = 1200)]
    pub steps: usize,
    /// Frames per mini-batch.
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 3e-3)]
    pub lr: f64,
    /// Seed of the network, the drives, the augmentation and the mini-batches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The tiny test network (16×20 frames).
    #[arg(long)]
    pub tiny: bool,
    /// Frames of the held-out map drive (test apartment 0, every 2nd frame).
    #[arg(long, default_value_t = 150)]
    pub map_frames: usize,
}

/// Held-out and training data, clean and augmented (the same frames).
struct Data {
    train: Vec<SegSample>,
    train_clean: Vec<SegSample>,
    test: Vec<SegSample>,
    test_clean: Vec<SegSample>,
}

fn data(a: &TrainSegArgs, cfg: &SegNetConfig) -> Result<Data> {
    let mut scenes: Vec<SegScene> = (0..a.scenes)
        .map(|i| SegScene::Apartment(Split::Train, i))
        .collect();
    scenes.push(SegScene::Room);
    let set = |scenes: Vec<SegScene>, augment, seed| SegDataConfig {
        scenes,
        frames_per_scene: a.frames,
        poses: PoseSource::Drive { every: 4 },
        augment,
        seed,
    };
    let test_scenes: Vec<SegScene> = (0..a.test_scenes)
        .map(|i| SegScene::Apartment(Split::Test, i))
        .collect();
    Ok(Data {
        train: segment_samples(&set(scenes.clone(), Augment::standard(), a.seed), cfg)?,
        train_clean: segment_samples(&set(scenes, Augment::none(), a.seed), cfg)?,
        test: segment_samples(
            &set(test_scenes.clone(), Augment::standard(), a.seed ^ 1),
            cfg,
        )?,
        test_clean: segment_samples(&set(test_scenes, Augment::none(), a.seed ^ 1), cfg)?,
    })
}

fn row(out: &mut String, name: &str, frames: &str, m: &ConfusionMatrix) {
    let _ = writeln!(
        out,
        "| {name} | {frames} | {:.1} % | {:.3} |",
        100.0 * m.pixel_accuracy(),
        m.mean_iou()
    );
}

fn class_table(out: &mut String, net: &ConfusionMatrix, colour: &ConfusionMatrix) {
    out.push_str(
        "\n| class | share of held-out pixels | IoU SegNet | IoU colour look-up |\n|---|---|---|---|\n",
    );
    let total = net.total().max(1) as f64;
    let f = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.3}"));
    for c in SemanticClass::ALL {
        let k = c.label() as usize;
        if net.support(k) == 0 && net.iou(k).is_none() {
            continue;
        }
        let _ = writeln!(
            out,
            "| {c:?} | {:.1} % | {} | {} |",
            100.0 * net.support(k) as f64 / total,
            f(net.iou(k)),
            f(colour.iou(k))
        );
    }
}

fn describe(g: &Augment) -> String {
    format!(
        "brightness ±{:.0} %, contrast ±{:.0} %, per-channel gain ±{:.0} %, RGB noise σ {}, \
         depth noise {:.0} %, depth dropout {:.0} %",
        100.0 * g.brightness,
        100.0 * g.contrast,
        100.0 * g.colour_gain,
        g.rgb_noise,
        100.0 * g.depth_noise,
        100.0 * g.depth_dropout
    )
}

/// The held-out, training and baseline confusion matrices.
struct Figures {
    train: ConfusionMatrix,
    train_frames: usize,
    test: ConfusionMatrix,
    clean: ConfusionMatrix,
    lookup_clean: ConfusionMatrix,
    lookup: ConfusionMatrix,
    majority: ConfusionMatrix,
}

fn figures(net: &SegNet, d: &Data) -> Result<Figures> {
    let k = net.config().classes;
    let step = d.train.len().div_ceil(600).max(1);
    let train_sub: Vec<SegSample> = d.train.iter().step_by(step).cloned().collect();
    let test = evaluate_segmentation(net, &d.test)?;
    let mut train_labels = ConfusionMatrix::new(k);
    for s in &d.train {
        train_labels.add(&s.labels, &s.labels)?;
    }
    Ok(Figures {
        train: evaluate_segmentation(net, &train_sub)?,
        train_frames: train_sub.len(),
        clean: evaluate_segmentation(net, &d.test_clean)?,
        lookup_clean: ColourLookup::fit(&d.train_clean, 16, k)?.evaluate(&d.test_clean, k)?,
        lookup: ColourLookup::fit(&d.train, 16, k)?.evaluate(&d.test, k)?,
        majority: test.constant(train_labels.majority_class().unwrap_or(0)),
        test,
    })
}

fn table(out: &mut String, d: &Data, f: &Figures) {
    out.push_str("| model | frames | pixel accuracy | mIoU |\n|---|---|---|---|\n");
    let n_test = format!("held-out, augmented ({})", d.test.len());
    let n_clean = format!("held-out, clean ({})", d.test_clean.len());
    row(out, "majority class (training)", &n_test, &f.majority);
    row(out, "colour look-up, 16³ bins", &n_clean, &f.lookup_clean);
    row(out, "colour look-up, 16³ bins", &n_test, &f.lookup);
    let n_train = format!("training, augmented ({})", f.train_frames);
    row(out, "SegNet", &n_train, &f.train);
    row(out, "SegNet", &n_clean, &f.clean);
    row(out, "SegNet", &n_test, &f.test);
    out.push_str(
        "| paper 001 (context: SUN RGB-D, 37 classes, real images) | SUN RGB-D test | 81.4 % | 0.479 |\n",
    );
    class_table(out, &f.test, &f.lookup);
}

/// Runs `actinf train seg`; returns the report.
pub fn run(a: &TrainSegArgs) -> Result<String> {
    let cfg = if a.tiny {
        SegNetConfig::tiny()
    } else {
        SegNetConfig::cpu()
    };
    let net = SegNet::new(cfg.clone(), a.seed)?;
    let t0 = Instant::now();
    let d = data(a, &cfg)?;
    let t_data = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let tc = SegTrainConfig {
        steps: a.steps,
        batch: a.batch,
        lr: a.lr,
        seed: a.seed,
        progress: true,
        ..SegTrainConfig::default()
    };
    let rep = train_segmentation(&net, &d.train, &tc)?;
    let t_train = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let k = cfg.classes;
    let f = figures(&net, &d)?;
    let t_eval = t2.elapsed().as_secs_f64();
    let t3 = Instant::now();
    let map = held_out_map(a, &net)?;
    let t_map = t3.elapsed().as_secs_f64();
    let mut out = String::new();
    let _ = writeln!(out, "# Semantic segmentation (paper 001 §4.1.1)\n");
    let (head, tail) = rep.head_tail_loss(50);
    let _ = writeln!(
        out,
        "network: U-Net, levels of {:?} channels on {}x{} RGB-D, {} classes, {} parameters\n\
         training: {} augmented frames (every 4th frame of one expert drive in each of training \
         apartments 0..{} and the 7×7 m room, {} per scene), {} steps of {}, lr {}, \
         inverse-√frequency class weights; loss {head:.3} → {tail:.3}\n\
         held-out: {} frames from test apartments 0..{} (other drive and augmentation seeds)\n\
         augmentation: {}\n",
        cfg.widths,
        cfg.height,
        cfg.width,
        k,
        net.store().num_params(),
        d.train.len(),
        a.scenes,
        a.frames,
        a.steps,
        a.batch,
        a.lr,
        d.test.len(),
        a.test_scenes,
        describe(&Augment::standard())
    );
    table(&mut out, &d, &f);
    let _ = writeln!(
        out,
        "\nmap: {} frames of an expert drive in test apartment 0 (every 2nd frame, labels \
         predicted from augmented frames, true depth and poses), 5 cm voxels, 4 m: voxel label \
         accuracy {:.1} % over {} occupied voxels (pixel accuracy on those frames {:.1} %, \
         mIoU {:.3})",
        map.frames,
        100.0 * map.accuracy(),
        map.voxels,
        100.0 * map.pixels.pixel_accuracy(),
        map.pixels.mean_iou()
    );
    let _ = writeln!(
        out,
        "\ntimings: data {t_data:.0} s, training {t_train:.0} s ({:.1} frames/s), evaluation \
         {t_eval:.0} s, map {t_map:.0} s",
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

/// The map comparison along a held-out drive in test apartment 0.
fn held_out_map(
    a: &TrainSegArgs,
    net: &SegNet,
) -> Result<actinf::agent::segment_data::MapAgreement> {
    let cfg = net.config();
    let camera = seg_camera(cfg);
    let scene = SegScene::Apartment(Split::Test, 0).scene()?;
    let frames = scene_frames(
        &scene,
        camera,
        PoseSource::Drive { every: 2 },
        a.map_frames,
        a.seed ^ 2,
    )?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed ^ 3);
    let aug = Augment::standard();
    map_label_agreement(
        &frames,
        &camera,
        &MapCompareConfig::default(),
        cfg.classes,
        |f| {
            let v = seg_view(f, cfg, &aug, &mut rng)?;
            Ok(net.predict(&[v])?.remove(0))
        },
    )
}
