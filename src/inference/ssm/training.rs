//! Training the deep state-space model by minimising eq. (13) of paper 003,
//! `L = Σ_t KL[q_φ(s_t | s_{t−1}, a_{t−1}, o_t) ‖ p_θ(s_t | s_{t−1}, a_{t−1})] − ln p_ξ(o_t | s_t)`,
//! over random minibatches of subsequences (§5.2: length 8, batch 8, every other frame,
//! Adam 1e-4) of TUM-layout sequences, and evaluating it on held-out sequences.

use crate::generative::neural::ssm::{DeepSsm, SsmImage, terr};
use crate::generative::neural::train::{
    AdamWConfig, LrSchedule, TrainConfig, TrainReport, Trainer,
};
use crate::inference::FreeEnergy;
use crate::io::tum::TumSequence;
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// A recorded sequence: frames and the twist `(v, ω)` applied after each frame.
#[derive(Clone, Debug)]
pub struct SsmSequence {
    /// Where it was read from (for reports).
    pub source: String,
    /// Frames in time order.
    pub frames: Vec<SsmImage>,
    /// `actions[k]` = nominal twist `(v, ω)` commanded after frame `k`.
    pub actions: Vec<[f32; 2]>,
}

/// Reads a TUM-layout sequence (RGB + `actions.txt`, as written by `actinf world record`).
/// Images must be `width × height` unless `resize` is set (then nearest-neighbour).
///
/// # Errors
/// Reader errors; [`Error::Parse`] for a missing/short `actions.txt` or bad numbers;
/// [`Error::Shape`] for a wrong image size without `resize`; [`Error::InvalidValue`] for
/// non-finite actions.
pub fn load_sequence(dir: &Path, width: usize, height: usize, resize: bool) -> Result<SsmSequence> {
    let seq = TumSequence::open(dir, 0.02)?;
    let src = dir.display().to_string();
    let acts = seq.actions.as_ref().ok_or_else(|| Error::Parse {
        source_name: format!("{src}/actions.txt"),
        message: "missing: the SSM needs the commanded twists".into(),
    })?;
    let mut frames = Vec::with_capacity(seq.len());
    let mut actions = Vec::with_capacity(seq.len());
    for k in 0..seq.len() {
        let f = seq.frame(k)?;
        let mut im = SsmImage::from_rgb8(f.width, f.height, &f.rgb)?;
        if (f.width, f.height) != (width, height) {
            if !resize {
                return Err(Error::Shape {
                    what: format!("{src} frame {k} (width x height)"),
                    expected: format!("{width} x {height}"),
                    found: format!("{} x {}", f.width, f.height),
                });
            }
            im = im.resized(height, width);
        }
        let (_, fields) = acts
            .iter()
            .min_by(|a, b| (a.0 - f.t).abs().total_cmp(&(b.0 - f.t).abs()))
            .filter(|a| (a.0 - f.t).abs() < 0.02)
            .ok_or_else(|| Error::Parse {
                source_name: format!("{src}/actions.txt"),
                message: format!("no action within 0.02 s of frame t = {}", f.t),
            })?;
        let num = |i: usize| -> Result<f32> {
            let s = fields.get(i).ok_or_else(|| Error::Parse {
                source_name: format!("{src}/actions.txt"),
                message: format!("t = {}: expected 'action v omega dt'", f.t),
            })?;
            let v: f32 = s.parse().map_err(|_| Error::Parse {
                source_name: format!("{src}/actions.txt"),
                message: format!("t = {}: '{s}' is not a number", f.t),
            })?;
            if !v.is_finite() {
                return Err(Error::InvalidValue {
                    what: format!("{src}/actions.txt"),
                    index: format!("t = {}", f.t),
                    value: s.clone(),
                    reason: "twists must be finite".into(),
                });
            }
            Ok(v)
        };
        actions.push([num(1)?, num(2)?]);
        frames.push(im);
    }
    Ok(SsmSequence {
        source: src,
        frames,
        actions,
    })
}

/// The sequence directories under `dir`: `dir` itself if it holds `rgb.txt`, else its
/// sub-directories that do (sorted by name).
///
/// # Errors
/// I/O errors, or [`Error::Config`] when none is found.
pub fn sequence_dirs(dir: &Path) -> Result<Vec<PathBuf>> {
    if dir.join("rgb.txt").exists() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("rgb.txt").exists())
        .collect();
    out.sort();
    if out.is_empty() {
        return Err(Error::Config(format!(
            "no TUM sequence (a directory with rgb.txt) in {}",
            dir.display()
        )));
    }
    Ok(out)
}

/// Minibatch sampling and optimiser settings (defaults: paper 003 §5.2).
#[derive(Clone, Debug, PartialEq)]
pub struct SsmTrainConfig {
    /// Subsequence length `T` (8).
    pub seq_len: usize,
    /// Subsequences per minibatch (8).
    pub batch: usize,
    /// Frame skip (2: every other frame).
    pub skip: usize,
    /// Adam learning rate (1e-4).
    pub lr: f64,
    /// Optimiser steps.
    pub steps: usize,
    /// Seed of the minibatch sampler and the reparameterisation noise.
    pub seed: u64,
    /// Progress bar on stderr.
    pub progress: bool,
    /// Checkpoint file (written atomically every `checkpoint_every` steps and at the end).
    pub checkpoint: Option<PathBuf>,
    /// Checkpoint period in steps.
    pub checkpoint_every: usize,
}

impl Default for SsmTrainConfig {
    fn default() -> Self {
        Self {
            seq_len: 8,
            batch: 8,
            skip: 2,
            lr: 1e-4,
            steps: 1000,
            seed: 0,
            progress: false,
            checkpoint: None,
            checkpoint_every: 100,
        }
    }
}

impl SsmTrainConfig {
    /// Frames a subsequence spans in the raw sequence.
    pub fn span(&self) -> usize {
        (self.seq_len - 1) * self.skip + 1
    }

    fn validate(&self) -> Result<()> {
        if self.seq_len == 0 || self.batch == 0 || self.skip == 0 {
            return Err(Error::Config(
                "SSM training: seq_len, batch and skip must be ≥ 1".into(),
            ));
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(Error::Config(format!(
                "SSM training: learning rate {} must be finite and > 0",
                self.lr
            )));
        }
        Ok(())
    }
}

/// Builds the `(B, T, C, H, W)` observations and `(B, T, 2)` actions of subsequences
/// starting at `starts = [(sequence, frame)]`. The action fed at step `t ≥ 1` is the mean
/// twist commanded over the `skip` raw frames between the two kept frames; zero at `t = 0`.
fn batch_tensors(
    model: &DeepSsm,
    seqs: &[SsmSequence],
    starts: &[(usize, usize)],
    cfg: &SsmTrainConfig,
) -> Result<(Tensor, Tensor)> {
    let c = model.config();
    let (t, b) = (cfg.seq_len, starts.len());
    let mut obs = Vec::with_capacity(b * t * c.pixels());
    let mut act = Vec::with_capacity(b * t * 2);
    for &(si, st) in starts {
        let s = &seqs[si];
        for j in 0..t {
            let k = st + j * cfg.skip;
            let im = &s.frames[k];
            model.check_image(im, &format!("{} frame {k}", s.source))?;
            obs.extend_from_slice(im.data());
            if j == 0 {
                act.extend_from_slice(&[0.0, 0.0]);
            } else {
                let prev = &s.actions[k - cfg.skip..k];
                for d in 0..2 {
                    act.push(prev.iter().map(|a| a[d]).sum::<f32>() / cfg.skip as f32);
                }
            }
        }
    }
    let o = Tensor::from_vec(obs, (b, t, c.channels, c.height, c.width), &Device::Cpu)
        .map_err(terr("batch"))?;
    let a = Tensor::from_vec(act, (b, t, 2), &Device::Cpu).map_err(terr("batch"))?;
    Ok((o, a))
}

fn valid_starts(seqs: &[SsmSequence], cfg: &SsmTrainConfig) -> Result<Vec<usize>> {
    let counts: Vec<usize> = seqs
        .iter()
        .map(|s| (s.frames.len() + 1).saturating_sub(cfg.span()))
        .collect();
    if counts.iter().all(|&c| c == 0) {
        return Err(Error::Config(format!(
            "no sequence is long enough for subsequences spanning {} frames",
            cfg.span()
        )));
    }
    Ok(counts)
}

/// Uniform random subsequence starts `(sequence, frame)` over all valid starts.
fn sample_starts<R: Rng + ?Sized>(
    counts: &[usize],
    total: usize,
    batch: usize,
    rng: &mut R,
) -> Vec<(usize, usize)> {
    (0..batch)
        .map(|_| {
            let mut r = rng.random_range(0..total);
            let mut si = 0;
            while r >= counts[si] {
                r -= counts[si];
                si += 1;
            }
            (si, r)
        })
        .collect()
}

/// Adam without weight decay at a constant rate, checkpointing as configured.
fn trainer_config(cfg: &SsmTrainConfig) -> TrainConfig {
    TrainConfig {
        steps: cfg.steps,
        lr: LrSchedule::Constant(cfg.lr),
        adamw: AdamWConfig {
            weight_decay: 0.0,
            ..AdamWConfig::default()
        },
        clip_norm: None,
        checkpoint_every: cfg.checkpoint_every,
        checkpoint: cfg.checkpoint.clone(),
        progress: cfg.progress,
    }
}

/// Trains `model` on `seqs` (Adam without weight decay, constant rate). Returns the
/// trainer's report (loss = eq. (13) per frame at every step).
///
/// # Errors
/// Configuration errors, sequences too short or of the wrong image size, a non-finite loss.
pub fn train(model: &DeepSsm, seqs: &[SsmSequence], cfg: &SsmTrainConfig) -> Result<TrainReport> {
    cfg.validate()?;
    let counts = valid_starts(seqs, cfg)?;
    let total: usize = counts.iter().sum();
    let tc = trainer_config(cfg);
    if let Some(p) = &cfg.checkpoint {
        // Writes the configuration sidecar; the trainer then overwrites the parameters.
        model.save_params(p)?;
    }
    let mut trainer = Trainer::new(model.store(), tc);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut batch_err: Option<Error> = None;
    let report = trainer.run(|step| {
        let starts = sample_starts(&counts, total, cfg.batch, &mut rng);
        let (o, a) = batch_tensors(model, seqs, &starts, cfg).map_err(|e| {
            let msg = e.to_string();
            batch_err = Some(e);
            candle_core::Error::Msg(format!("batch at step {step}: {msg}"))
        })?;
        let l = model.sequence_loss(&o, &a, &mut rng)?;
        Ok((l.loss, cfg.batch * cfg.seq_len))
    });
    if let Some(e) = batch_err {
        return Err(e);
    }
    let report = report?;
    if let Some(p) = &cfg.checkpoint {
        model.save(trainer.optimizer(), p)?;
    }
    Ok(report)
}

/// Trains only the prior `p_θ` (LSTM and its Gaussian head) on `seqs`, with the encoder,
/// posterior and likelihood frozen: [`DeepSsm::prior_loss`], eq. (13)'s complexity term,
/// the only part of eq. (13) that depends on θ, so this is an exact block-coordinate descent
/// step on eq. (13) that leaves the latent space (posterior states, reconstructions, place
/// recognition, maps built on them) unchanged and makes the prior track the posterior under
/// each action. The encoder features of every frame are computed once (no gradients), so a
/// step costs only the posterior head, the LSTM and the KL: orders of magnitude cheaper than
/// a [`train`] step, and larger batches are affordable. Minibatches, actions and checkpoints
/// as in [`train`] (the reported loss is the KL per frame).
///
/// # Errors
/// As [`train`].
pub fn train_prior(
    model: &DeepSsm,
    seqs: &[SsmSequence],
    cfg: &SsmTrainConfig,
) -> Result<TrainReport> {
    cfg.validate()?;
    let counts = valid_starts(seqs, cfg)?;
    let total: usize = counts.iter().sum();
    // Encoder features of every frame, (frames, F) per sequence.
    let feats: Vec<Tensor> = {
        let _g = crate::generative::neural::ops::no_grad();
        seqs.iter()
            .map(|s| {
                let mut parts = Vec::new();
                for (ci, chunk) in s.frames.chunks(64).enumerate() {
                    for (j, im) in chunk.iter().enumerate() {
                        model.check_image(im, &format!("{} frame {}", s.source, ci * 64 + j))?;
                    }
                    let refs: Vec<&SsmImage> = chunk.iter().collect();
                    let o = model.images_tensor(&refs)?;
                    parts.push(
                        model
                            .encode(&o)
                            .and_then(|f| f.detach().contiguous())
                            .map_err(terr("encoder features"))?,
                    );
                }
                Tensor::cat(&parts, 0).map_err(terr("encoder features"))
            })
            .collect::<Result<_>>()?
    };
    let tc = trainer_config(cfg);
    if let Some(p) = &cfg.checkpoint {
        model.save_params(p)?;
    }
    let mut trainer = Trainer::new(model.store(), tc);
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let report = trainer.run(|_| {
        let starts = sample_starts(&counts, total, cfg.batch, &mut rng);
        let mut f = Vec::with_capacity(starts.len());
        let mut act = Vec::with_capacity(starts.len() * cfg.seq_len * 2);
        for &(si, st) in &starts {
            let idx: Vec<u32> = (0..cfg.seq_len)
                .map(|j| (st + j * cfg.skip) as u32)
                .collect();
            let idx = Tensor::from_vec(idx, cfg.seq_len, &Device::Cpu)?;
            f.push(feats[si].index_select(&idx, 0)?);
            for j in 0..cfg.seq_len {
                if j == 0 {
                    act.extend_from_slice(&[0.0, 0.0]);
                } else {
                    let k = st + j * cfg.skip;
                    let prev = &seqs[si].actions[k - cfg.skip..k];
                    for d in 0..2 {
                        act.push(prev.iter().map(|a| a[d]).sum::<f32>() / cfg.skip as f32);
                    }
                }
            }
        }
        let f = Tensor::stack(&f, 0)?;
        let a = Tensor::from_vec(act, (starts.len(), cfg.seq_len, 2), &Device::Cpu)?;
        Ok((model.prior_loss(&f, &a, &mut rng)?, cfg.batch * cfg.seq_len))
    })?;
    if let Some(p) = &cfg.checkpoint {
        model.save(trainer.optimizer(), p)?;
    }
    Ok(report)
}

/// Held-out evaluation of eq. (13), per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SsmEvaluation {
    /// Frames scored.
    pub frames: usize,
    /// Complexity and accuracy per frame (`accuracy = −NLL`); `F = KL + NLL`.
    pub free_energy: FreeEnergy,
    /// Mean squared reconstruction error per pixel (pixels in `[0, 1]`).
    pub mse: f64,
}

/// Scores non-overlapping subsequences (all starts `0, span, 2·span, …` of every sequence),
/// one reparameterised sample per frame from `seed`.
///
/// # Errors
/// As [`train`].
pub fn evaluate(
    model: &DeepSsm,
    seqs: &[SsmSequence],
    cfg: &SsmTrainConfig,
    seed: u64,
) -> Result<SsmEvaluation> {
    cfg.validate()?;
    valid_starts(seqs, cfg)?;
    let span = cfg.span();
    let starts: Vec<(usize, usize)> = seqs
        .iter()
        .enumerate()
        .flat_map(|(si, s)| {
            (0..(s.frames.len() + 1).saturating_sub(span))
                .step_by(span)
                .map(move |st| (si, st))
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut kl, mut nll, mut mse, mut n) = (0.0, 0.0, 0.0, 0usize);
    let _guard = crate::generative::neural::ops::no_grad();
    for chunk in starts.chunks(cfg.batch) {
        let (o, a) = batch_tensors(model, seqs, chunk, cfg)?;
        let l = model
            .sequence_loss(&o, &a, &mut rng)
            .map_err(terr("evaluation"))?;
        let f = (chunk.len() * cfg.seq_len) as f64;
        kl += l.kl * f;
        nll += l.nll * f;
        mse += l.mse * f;
        n += chunk.len() * cfg.seq_len;
    }
    let nf = n as f64;
    Ok(SsmEvaluation {
        frames: n,
        free_energy: FreeEnergy {
            complexity: kl / nf,
            accuracy: -nll / nf,
        },
        mse: mse / nf,
    })
}
