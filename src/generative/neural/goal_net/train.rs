//! Behaviour cloning of a [`GoalNet`] from demonstrations (paper 000 §III-D): the
//! cross-entropy of the expert's actions (eq. 9) plus, for TMFT, `λ` times the L2 error of
//! the distance score (eqs. 10–12), over seeded mini-batches of whole episodes (the LSTM
//! starts from zero at each episode's start, as at test time).

use super::config::MemoryKind;
use super::net::GoalNet;
use super::step::{GoalBatch, GoalDemo};
use crate::generative::neural::ops::log_softmax;
use crate::generative::neural::train::{TrainConfig, TrainReport, Trainer};
use crate::{Error, Result};
use candle_core::{D, DType, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Hyper-parameters of [`train_goal_net`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalTrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Episodes per mini-batch.
    pub batch: usize,
    /// Peak learning rate (cosine decay after 5 % warm-up).
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Weight `λ` of the auxiliary distance-score loss (TMFT only).
    pub aux_weight: f64,
    /// Mini-batch draws.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
}

impl Default for GoalTrainConfig {
    /// 1500 steps of 16 episodes, lr 1e-3, weight decay 1e-4, `λ = 1`, seed 0.
    fn default() -> Self {
        Self {
            steps: 1500,
            batch: 16,
            lr: 1e-3,
            weight_decay: 1e-4,
            aux_weight: 1.0,
            seed: 0,
            progress: false,
        }
    }
}

/// Masked mean cross-entropy of `logits` `(B, T, A)` against `labels` `(B, T)` (u32) and the
/// masked mean squared error of `score` against `targets`, both over `valid` `(B, T)`.
fn losses(
    logits: &Tensor,
    labels: &Tensor,
    valid: &Tensor,
    score: Option<(&Tensor, &Tensor)>,
) -> candle_core::Result<(Tensor, Option<Tensor>)> {
    let n = valid.sum_all()?;
    let lp = log_softmax(logits, D::Minus1)?;
    let picked = lp.gather(&labels.unsqueeze(2)?, 2)?.squeeze(2)?;
    let ce = (picked * valid)?.sum_all()?.neg()?.broadcast_div(&n)?;
    let mse = match score {
        Some((s, target)) => Some(
            ((s - target)?.sqr()? * valid)?
                .sum_all()?
                .broadcast_div(&n)?,
        ),
        None => None,
    };
    Ok((ce, mse))
}

/// Labels `(B, T)` and score targets `(B, T)` of a batch of demos, zero-padded.
fn targets(demos: &[&GoalDemo], t: usize) -> candle_core::Result<(Tensor, Tensor)> {
    let b = demos.len();
    let mut a = vec![0u32; b * t];
    let mut s = vec![0f32; b * t];
    for (k, d) in demos.iter().enumerate() {
        for (i, (&act, &sc)) in d.actions.iter().zip(&d.scores).enumerate() {
            a[k * t + i] = act as u32;
            s[k * t + i] = sc;
        }
    }
    let dev = &candle_core::Device::Cpu;
    Ok((
        Tensor::from_vec(a, (b, t), dev)?,
        Tensor::from_vec(s, (b, t), dev)?,
    ))
}

fn batch_of(net: &GoalNet, demos: &[&GoalDemo]) -> Result<GoalBatch> {
    let seqs: Vec<(&[f32], &[crate::generative::neural::goal_net::GoalStep])> = demos
        .iter()
        .map(|d| (d.goal.as_slice(), d.steps.as_slice()))
        .collect();
    GoalBatch::new(net.config(), &seqs)
}

/// Trains `net` in place on `demos`; the same seed and demos give the same weights.
///
/// # Errors
/// [`Error::Config`] for no demos, zero batch or steps; the demos' own check
/// ([`GoalDemo::check`]); [`Error::Numerical`] when the loss diverges.
pub fn train_goal_net(
    net: &GoalNet,
    demos: &[GoalDemo],
    cfg: &GoalTrainConfig,
) -> Result<TrainReport> {
    if demos.is_empty() || cfg.batch == 0 || cfg.steps == 0 {
        return Err(Error::Config(format!(
            "goal-policy training needs demos, a batch and steps (got {} demos, batch {}, {} steps)",
            demos.len(),
            cfg.batch,
            cfg.steps
        )));
    }
    for (i, d) in demos.iter().enumerate() {
        d.check(net.config())
            .map_err(|e| Error::Config(format!("demo {i}: {e}")))?;
    }
    let tc = TrainConfig::warmup_cosine(cfg.steps, cfg.lr, cfg.weight_decay, cfg.progress);
    let mut trainer = Trainer::new(net.store(), tc);
    let b = cfg.batch.min(demos.len());
    let aux = net.config().kind == MemoryKind::Tmft && cfg.aux_weight > 0.0;
    trainer.run(|t| {
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (t as u64).wrapping_mul(0x9e37_79b9));
        let picks: Vec<&GoalDemo> = (0..b)
            .map(|_| &demos[rng.random_range(0..demos.len())])
            .collect();
        let batch = batch_of(net, &picks).map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        let (labels, scores) = targets(&picks, batch.steps)?;
        let out = net.forward(&batch, None)?;
        let score = out.score.as_ref().filter(|_| aux).map(|s| (s, &scores));
        let (ce, mse) = losses(&out.logits, &labels, &batch.valid, score)?;
        let loss = match mse {
            Some(m) => (ce + (m * cfg.aux_weight)?)?,
            None => ce,
        };
        let steps = batch
            .valid
            .sum_all()?
            .to_dtype(DType::F32)?
            .to_scalar::<f32>()?;
        Ok((loss, steps as usize))
    })
}

/// How well a network imitates held-out demonstrations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImitationReport {
    /// Steps evaluated.
    pub steps: usize,
    /// Mean cross-entropy of the expert's actions (nats).
    pub cross_entropy: f64,
    /// Fraction of steps whose most likely action is the expert's.
    pub accuracy: f64,
    /// Mean squared error of the distance score (TMFT only).
    pub score_mse: Option<f64>,
}

/// Evaluates `net` on `demos` (each episode run from the zero state, as in training).
///
/// # Errors
/// As [`GoalDemo::check`], and backend errors.
pub fn evaluate_goal_net(net: &GoalNet, demos: &[GoalDemo]) -> Result<ImitationReport> {
    let terr = |e: candle_core::Error| Error::Numerical(format!("goal-policy evaluation: {e}"));
    let _guard = crate::generative::neural::ops::no_grad();
    let (mut n, mut ce, mut hits, mut se) = (0usize, 0.0, 0usize, 0.0);
    for chunk in demos.chunks(16) {
        for d in chunk {
            d.check(net.config())?;
        }
        let picks: Vec<&GoalDemo> = chunk.iter().collect();
        let batch = batch_of(net, &picks)?;
        let out = net.forward(&batch, None).map_err(terr)?;
        let lp = log_softmax(&out.logits, D::Minus1)
            .and_then(|x| x.to_vec3::<f32>())
            .map_err(terr)?;
        let sc = out
            .score
            .map(|s| s.to_vec2::<f32>())
            .transpose()
            .map_err(terr)?;
        for (k, d) in chunk.iter().enumerate() {
            for (t, &a) in d.actions.iter().enumerate() {
                let row = &lp[k][t];
                let best = (0..row.len())
                    .max_by(|&i, &j| row[i].total_cmp(&row[j]))
                    .unwrap_or(0);
                n += 1;
                ce -= row[a] as f64;
                hits += usize::from(best == a);
                if let Some(s) = &sc {
                    se += ((s[k][t] - d.scores[t]) as f64).powi(2);
                }
            }
        }
    }
    let n_f = n.max(1) as f64;
    Ok(ImitationReport {
        steps: n,
        cross_entropy: ce / n_f,
        accuracy: hits as f64 / n_f,
        score_mse: (net.config().kind == MemoryKind::Tmft).then_some(se / n_f),
    })
}
