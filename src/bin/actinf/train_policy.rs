//! `actinf train policy`: behaviour cloning of paper 000's learned image-goal policies
//! (TMFT, and the LSTM and reactive baselines) from the shortest-path expert in training
//! apartments, on the shipped (frozen) `F_sim`; the map is built online along each
//! demonstration as at test time. One recording serves every kind; each trained policy is
//! saved as `goal_<kind>_apartments.safetensors` and evaluated on demonstrations in
//! held-out training apartments (imitation accuracy).

use actinf::Result;
use actinf::agent::goal_demos::{Executor, record_demos};
use actinf::agent::image_goal::ImageGoalSuite;
use actinf::agent::place_data::place_camera;
use actinf::generative::location::TopologicalConfig;
use actinf::generative::neural::goal_net::{
    GoalDemo, GoalNet, GoalNetConfig, GoalTrainConfig, MemoryKind, evaluate_goal_net,
    train_goal_net,
};
use actinf::generative::neural::place::{PlaceEncoder, shipped};
use actinf::world::scenes::Split;
use clap::Args;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `actinf train policy`.
#[derive(Args, Debug, Clone)]
pub struct TrainPolicyArgs {
    /// Kinds to train, comma-separated, of: reactive, lstm, tmft.
    #[arg(long, value_delimiter = ',', default_value = "reactive,lstm,tmft")]
    pub kinds: Vec<String>,
    /// Directory for the bundles (`goal_<kind>_apartments.safetensors`).
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// F_sim bundle (default: the shipped one).
    #[arg(long)]
    pub fsim: Option<PathBuf>,
    /// First training apartment (F_sim was trained on 0..50).
    #[arg(long, default_value_t = 100)]
    pub first_scene: usize,
    /// Training apartments.
    #[arg(long, default_value_t = 40)]
    pub scenes: usize,
    /// Expert episodes per difficulty and apartment.
    #[arg(long, default_value_t = 6)]
    pub episodes: usize,
    /// Held-out apartments (after the training ones) for the imitation report.
    #[arg(long, default_value_t = 6)]
    pub val_scenes: usize,
    /// Probability of a random executed action in the demonstrations (DART).
    #[arg(long, default_value_t = 0.2)]
    pub perturb: f64,
    /// Optimiser steps.
    #[arg(long, default_value_t = 1500)]
    pub steps: usize,
    /// Episodes per mini-batch.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Weight of the auxiliary distance-score loss (TMFT).
    #[arg(long, default_value_t = 1.0)]
    pub aux: f64,
    /// Seed of the networks, episodes and mini-batches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The tiny test networks.
    #[arg(long)]
    pub tiny: bool,
    /// Start from the bundles in this directory (`goal_<kind>_apartments.safetensors`); with
    /// `--steps 0` only the DAgger rounds train.
    #[arg(long)]
    pub init_dir: Option<PathBuf>,
    /// DAgger rounds after behaviour cloning: each records the learner's own episodes,
    /// labelled by the expert, in new training apartments, and trains on everything so far.
    #[arg(long, default_value_t = 0)]
    pub dagger_rounds: usize,
    /// Apartments per DAgger round (after the held-out ones).
    #[arg(long, default_value_t = 20)]
    pub dagger_scenes: usize,
    /// Episodes per difficulty and apartment in a DAgger round.
    #[arg(long, default_value_t = 4)]
    pub dagger_episodes: usize,
    /// Probability that the learner's action is executed in a DAgger round (else the expert's).
    #[arg(long, default_value_t = 0.5)]
    pub dagger_share: f64,
    /// Optimiser steps after each DAgger round.
    #[arg(long, default_value_t = 1500)]
    pub dagger_steps: usize,
}

fn suite(
    first: usize,
    scenes: usize,
    per_scene: usize,
    camera_of: &PlaceEncoder,
    seed: u64,
) -> ImageGoalSuite {
    ImageGoalSuite {
        split: Split::Train,
        scenes: (first..first + scenes).collect(),
        episodes_per_difficulty: scenes * per_scene,
        camera: place_camera(camera_of.config()),
        ..ImageGoalSuite::paper(1, seed)
    }
}

/// Runs `actinf train policy`; returns the report.
pub fn run(a: &TrainPolicyArgs) -> Result<String> {
    let enc = Arc::new(match &a.fsim {
        Some(p) => PlaceEncoder::load_bundle(p, None)?,
        None => shipped::apartments()?,
    });
    let d = enc.config().embedding_dim;
    let kinds = a
        .kinds
        .iter()
        .map(|k| MemoryKind::parse(k))
        .collect::<Result<Vec<_>>>()?;
    let make_cfg = |k| {
        if a.tiny {
            GoalNetConfig::tiny(k, d)
        } else {
            GoalNetConfig::cpu(k, d)
        }
    };
    // one recording with maps serves every kind (the others ignore the map)
    let record_cfg = make_cfg(MemoryKind::Tmft);
    let map = TopologicalConfig::default();
    let t0 = Instant::now();
    let train = record_demos(
        &suite(a.first_scene, a.scenes, a.episodes, &enc, a.seed),
        &enc,
        &record_cfg,
        map,
        &Executor::Expert { perturb: a.perturb },
    )?;
    let val = record_demos(
        &suite(
            a.first_scene + a.scenes,
            a.val_scenes,
            a.episodes,
            &enc,
            a.seed ^ 1,
        ),
        &enc,
        &record_cfg,
        map,
        &Executor::Expert { perturb: a.perturb },
    )?;
    if let Some(dir) = &a.out_dir {
        std::fs::create_dir_all(dir).map_err(|e| actinf::Error::io(dir, e))?;
    }
    let steps: usize = train.iter().map(|d| d.steps.len()).sum();
    let longest = train.iter().map(|d| d.steps.len()).max().unwrap_or(0);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Behaviour cloning of the image-goal policies (paper 000 §III-D)\n\n\
         demonstrations: {} episodes ({steps} steps, the longest {longest}) in train apartments \
         {}..{}, {} held out in {}..{}; DART perturbation {}; recorded in {:.0} s\n",
        train.len(),
        a.first_scene,
        a.first_scene + a.scenes,
        val.len(),
        a.first_scene + a.scenes,
        a.first_scene + a.scenes + a.val_scenes,
        a.perturb,
        t0.elapsed().as_secs_f64()
    );
    out.push_str(&majority_line(&val));
    out.push_str("| policy | parameters | training (s) | loss first→last 50 | held-out accuracy | held-out CE | score MSE | DAgger steps |\n|---|---|---|---|---|---|---|---|\n");
    let rec = Recording {
        encoder: enc.clone(),
        record_cfg,
        map,
    };
    for k in kinds {
        out.push_str(&train_kind(a, make_cfg(k), &train, &val, &rec)?);
    }
    Ok(out)
}

/// How demonstrations are recorded.
struct Recording {
    encoder: Arc<PlaceEncoder>,
    record_cfg: GoalNetConfig,
    map: TopologicalConfig,
}

/// DAgger: `a.dagger_rounds` rounds of the learner's own episodes (labelled by the expert) in
/// new apartments, each followed by training on all data so far; returns the steps added.
fn dagger(
    a: &TrainPolicyArgs,
    net: &GoalNet,
    data: &mut Vec<GoalDemo>,
    rec: &Recording,
) -> Result<usize> {
    let mut added = 0;
    for r in 0..a.dagger_rounds {
        let first = a.first_scene + a.scenes + a.val_scenes + r * a.dagger_scenes;
        let more = record_demos(
            &suite(
                first,
                a.dagger_scenes,
                a.dagger_episodes,
                &rec.encoder,
                a.seed ^ (2 + r as u64),
            ),
            &rec.encoder,
            &rec.record_cfg,
            rec.map,
            &Executor::Learner {
                net: Arc::new(net.clone()),
                share: a.dagger_share,
            },
        )?;
        added += more.iter().map(|d| d.steps.len()).sum::<usize>();
        data.extend(more);
        let tc = GoalTrainConfig {
            steps: a.dagger_steps,
            batch: a.batch,
            lr: a.lr * 0.5,
            aux_weight: a.aux,
            seed: a.seed ^ (100 + r as u64),
            progress: true,
            ..GoalTrainConfig::default()
        };
        train_goal_net(net, data, &tc)?;
    }
    Ok(added)
}

/// Trains one policy on `train` (then DAgger rounds), saves it, and returns its report row
/// (imitation of `val`).
fn train_kind(
    a: &TrainPolicyArgs,
    cfg: GoalNetConfig,
    train: &[GoalDemo],
    val: &[GoalDemo],
    rec: &Recording,
) -> Result<String> {
    let k = cfg.kind;
    let net = match &a.init_dir {
        Some(d) => GoalNet::load_bundle(
            &d.join(format!("goal_{}_apartments.safetensors", k.name())),
            Some(&cfg),
        )?,
        None => GoalNet::new(cfg, a.seed)?,
    };
    let t1 = Instant::now();
    let tc = GoalTrainConfig {
        steps: a.steps,
        batch: a.batch,
        lr: a.lr,
        aux_weight: a.aux,
        seed: a.seed,
        progress: true,
        ..GoalTrainConfig::default()
    };
    // no first training from given weights with --steps 0: no losses to report (NaN)
    let (head, tail) = if a.steps == 0 && a.init_dir.is_some() {
        (f64::NAN, f64::NAN)
    } else {
        train_goal_net(&net, train, &tc)?.head_tail_loss(50)
    };
    let mut data = train.to_vec();
    let added = dagger(a, &net, &mut data, rec)?;
    let secs = t1.elapsed().as_secs_f64();
    let ev = evaluate_goal_net(&net, val)?;
    let line = format!(
        "| {} | {} | {secs:.0} | {head:.3} → {tail:.3} | {:.3} | {:.3} | {} | {added} |\n",
        k.name(),
        net.store().num_params(),
        ev.accuracy,
        ev.cross_entropy,
        ev.score_mse.map_or("—".into(), |m| format!("{m:.4}"))
    );
    if let Some(dir) = &a.out_dir {
        let p = dir.join(format!("goal_{}_apartments.safetensors", k.name()));
        net.save_bundle(&p)?;
    }
    Ok(line)
}

/// The accuracy of always taking the expert's most frequent action on `val`.
fn majority_line(val: &[GoalDemo]) -> String {
    // the reference a policy must beat: always the expert's most frequent action
    let mut counts = [0usize; 3];
    for d in val {
        for &act in &d.actions {
            counts[act.min(2)] += 1;
        }
    }
    let total: usize = counts.iter().sum();
    let majority = *counts.iter().max().unwrap_or(&0) as f64 / total.max(1) as f64;
    format!(
        "held-out expert actions: forward {}, left {}, right {}; always the most frequent: \
         accuracy {majority:.3}\n",
        counts[0], counts[1], counts[2]
    )
}
