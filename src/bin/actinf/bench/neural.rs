//! `actinf bench neural`: the workloads of issue 5 timed with our ops and, when PyTorch is
//! installed, with PyTorch (CPU, same thread count) in the same run.
//!
//! Workloads (f32; 3×3 convolutions, padding 1, bias, LeakyReLU(0.01)):
//! * `encoder-train`: the paper-003 encoder (8 convs 32,32,64,64,128,128,256,256, strides
//!   2/1), batch 8 of 3×64×80, loss `mean(y²)`, backward, AdamW step;
//! * `encoder-infer`: the same encoder, forward only under [`no_grad`](actinf::generative::neural::ops::no_grad), batch 30;
//! * `decoder-train`: the paper-003 decoder from a 32-d latent through a 256×4×5 base to
//!   3×64×80, batch 8, MSE loss, backward, AdamW;
//! * `lstm-forward` / `lstm-train`: `LSTMCell(512, 512)`, 10 steps, batch 30. Forward runs
//!   step by step under `no_grad`; training runs the 10 steps as one
//!   [`sequence`](actinf::generative::neural::layers::LstmCell::sequence) (BPTT inside one op), loss `mean(h_10²)`,
//!   backward and AdamW. PyTorch runs `LSTMCell` step by step in both;
//! * `convT-train`: a 3-layer transposed-convolution decoder (ANS's): 4×4 kernels, stride 2,
//!   padding 1, channels 64→32→16→2 with ReLU between, 8×8 to 64×64, batch 8, MSE loss,
//!   backward, AdamW;
//! * `gru-train`: `GRUCell(256, 256)`, 20 steps, batch 8, loss `mean(h_20²)`, backward,
//!   AdamW ([`sequence`](actinf::generative::neural::layers::GruCell::sequence) here,
//!   `GRUCell` step by step in PyTorch).
//!
//! Run it from a release build (`cargo run --release -- bench neural`): in the dev profile
//! (opt-level 2 but overflow checks and debug assertions on) the `gemm` kernels run about 5×
//! slower.
//!
//! Each workload reports the best wall-clock time over the repetitions (after two warm-up
//! runs) and the process CPU time per repetition; the machine this runs on is often shared,
//! and CPU time is the steadier comparison there. The PyTorch side is
//! `scripts/bench_neural_torch.py`, run as a subprocess that prints JSON.

use actinf::generative::neural::layers::{
    ConvEncoder, ConvEncoderConfig, ConvTranspose2d, ConvTranspose2dConfig, GruCell, GruConfig,
    LstmCell, LstmConfig, UpsampleDecoder, UpsampleDecoderConfig,
};
use actinf::generative::neural::params::ParamStore;
use actinf::generative::neural::train::{AdamW, AdamWConfig};
use actinf::{Error, Result};
use candle_core::{DType, Device, Module, Tensor};
use std::path::PathBuf;
use std::time::Instant;

/// Options of [`bench_neural`].
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Timed repetitions per workload (after 2 warm-up runs).
    pub reps: usize,
    /// Rounds; each round runs our side then PyTorch's, and the best of the rounds is kept,
    /// so that load changes on a shared machine hit both sides alike.
    pub rounds: usize,
    /// Threads for both sides (0 = leave as configured).
    pub threads: usize,
    /// Python interpreter used for the PyTorch side (`None` skips it).
    pub python: Option<String>,
    /// The PyTorch timing script.
    pub torch_script: PathBuf,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            reps: 10,
            rounds: 3,
            threads: 2,
            python: Some("python3".into()),
            torch_script: PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/scripts/bench_neural_torch.py"
            )),
        }
    }
}

/// Wall and CPU time of one workload.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Best (minimum) wall-clock time over the repetitions, milliseconds.
    pub wall_ms: f64,
    /// Process CPU time per repetition (all threads), milliseconds. On a shared, loaded
    /// machine this is the steadier figure.
    pub cpu_ms: f64,
}

/// One workload's result.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchLine {
    /// Workload name.
    pub name: String,
    /// Our timing.
    pub ours: Timing,
    /// PyTorch's timing, when measured.
    pub torch: Option<Timing>,
}

impl std::fmt::Display for BenchLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let o = self.ours;
        match self.torch {
            Some(t) => write!(
                f,
                "{:<14} ours {:>8.2} ms  torch {:>8.2} ms  ratio {:>5.2}x   (cpu: ours {:>8.2} ms  torch {:>8.2} ms  ratio {:>5.2}x)",
                self.name,
                o.wall_ms,
                t.wall_ms,
                o.wall_ms / t.wall_ms,
                o.cpu_ms,
                t.cpu_ms,
                o.cpu_ms / t.cpu_ms
            ),
            None => write!(
                f,
                "{:<14} ours {:>8.2} ms  torch      n/a   (cpu: ours {:>8.2} ms)",
                self.name, o.wall_ms, o.cpu_ms
            ),
        }
    }
}

/// Result of [`bench_neural`]: one line per workload, plus a note on the PyTorch side.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// Per-workload timings.
    pub lines: Vec<BenchLine>,
    /// Why PyTorch was skipped, or its version.
    pub torch_note: String,
}

/// CPU time of the whole process (all threads), seconds.
fn process_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into the valid pointer we pass.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn time_ms<F: FnMut() -> candle_core::Result<()>>(reps: usize, mut f: F) -> Result<Timing> {
    let err = |e: candle_core::Error| Error::Numerical(format!("bench: {e}"));
    for _ in 0..2 {
        f().map_err(err)?;
    }
    let reps = reps.max(1);
    let mut best = f64::INFINITY;
    let c0 = process_cpu_seconds();
    for _ in 0..reps {
        let t = Instant::now();
        f().map_err(err)?;
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
    }
    let cpu_ms = (process_cpu_seconds() - c0) * 1e3 / reps as f64;
    Ok(Timing {
        wall_ms: best,
        cpu_ms,
    })
}

/// Deterministic pseudo-data in `[-1, 1)`.
fn data(shape: &[usize], seed: u64) -> candle_core::Result<Tensor> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n: usize = shape.iter().product();
    let v: Vec<f32> = (0..n).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect();
    Tensor::from_vec(v, shape, &Device::Cpu)
}

/// Times our side of every workload; returns `(name, ms)`.
///
/// # Errors
/// Backend errors.
pub fn bench_ours(reps: usize) -> Result<Vec<(String, Timing)>> {
    let e = |e: candle_core::Error| Error::Numerical(format!("bench setup: {e}"));
    let mut out = Vec::new();
    let adam = AdamWConfig::default();

    let store = ParamStore::new(1);
    let enc = ConvEncoder::new(
        &ConvEncoderConfig::paper_003(3),
        store.var_builder(DType::F32).pp("enc"),
    )
    .map_err(e)?;
    let mut opt = AdamW::new(store.named_vars(), adam);
    let x8 = data(&[8, 3, 64, 80], 2).map_err(e)?;
    out.push((
        "encoder-train".into(),
        time_ms(reps, || {
            let loss = enc.forward(&x8)?.sqr()?.mean_all()?;
            let g = loss.backward()?;
            opt.step(&g, 1e-4, None).map(|_| ())
        })?,
    ));
    let x30 = data(&[30, 3, 64, 80], 3).map_err(e)?;
    out.push((
        "encoder-infer".into(),
        time_ms(reps, || enc.forward(&x30).map(|_| ()))?,
    ));

    let store = ParamStore::new(4);
    let dcfg = UpsampleDecoderConfig::paper_003(32, (4, 5), 3);
    let dec = UpsampleDecoder::new(&dcfg, store.var_builder(DType::F32).pp("dec")).map_err(e)?;
    let mut opt = AdamW::new(store.named_vars(), adam);
    let z = data(&[8, 32], 5).map_err(e)?;
    let target = data(&[8, 3, 64, 80], 6).map_err(e)?;
    out.push((
        "decoder-train".into(),
        time_ms(reps, || {
            let loss = dec.forward(&z)?.sub(&target)?.sqr()?.mean_all()?;
            let g = loss.backward()?;
            opt.step(&g, 1e-4, None).map(|_| ())
        })?,
    ));

    let store = ParamStore::new(7);
    let cell = LstmCell::new(
        &LstmConfig {
            input: 512,
            hidden: 512,
        },
        store.var_builder(DType::F32).pp("lstm"),
    )
    .map_err(e)?;
    let mut opt = AdamW::new(store.named_vars(), adam);
    let xs: Vec<Tensor> = (0..10)
        .map(|t| data(&[30, 512], 10 + t))
        .collect::<candle_core::Result<_>>()
        .map_err(e)?;
    let xseq = Tensor::stack(&xs, 0).map_err(e)?;
    out.push((
        "lstm-forward".into(),
        time_ms(reps, || {
            let _g = actinf::generative::neural::ops::no_grad();
            let mut s = cell.zero_state(30, DType::F32)?;
            for x in &xs {
                s = cell.step(x, &s)?;
            }
            Ok(())
        })?,
    ));
    out.push((
        "lstm-train".into(),
        time_ms(reps, || {
            let s = cell.zero_state(30, DType::F32)?;
            let (_, last) = cell.sequence(&xseq, &s)?;
            let loss = last.h.sqr()?.mean_all()?;
            let g = loss.backward()?;
            opt.step(&g, 1e-4, None).map(|_| ())
        })?,
    ));
    out.push(("convT-train".into(), bench_conv_transpose(reps, adam)?));
    out.push(("gru-train".into(), bench_gru(reps, adam)?));
    Ok(out)
}

/// `convT-train` (module docs).
fn bench_conv_transpose(reps: usize, adam: AdamWConfig) -> Result<Timing> {
    let e = |e: candle_core::Error| Error::Numerical(format!("bench setup: {e}"));
    let store = ParamStore::new(20);
    let vb = store.var_builder(DType::F32);
    let layers: Vec<ConvTranspose2d> = [(64, 32), (32, 16), (16, 2)]
        .iter()
        .enumerate()
        .map(|(k, &(ci, co))| {
            let cfg = ConvTranspose2dConfig::new(ci, co, 4, 2);
            ConvTranspose2d::new(&cfg, vb.pp(format!("up{k}")))
        })
        .collect::<candle_core::Result<_>>()
        .map_err(e)?;
    let mut opt = AdamW::new(store.named_vars(), adam);
    let z = data(&[8, 64, 8, 8], 21).map_err(e)?;
    let target = data(&[8, 2, 64, 64], 22).map_err(e)?;
    time_ms(reps, || {
        let mut h = z.clone();
        for (k, l) in layers.iter().enumerate() {
            h = l.forward(&h)?;
            if k + 1 < layers.len() {
                h = h.relu()?;
            }
        }
        let g = h.sub(&target)?.sqr()?.mean_all()?.backward()?;
        opt.step(&g, 1e-4, None).map(|_| ())
    })
}

/// `gru-train` (module docs).
fn bench_gru(reps: usize, adam: AdamWConfig) -> Result<Timing> {
    let e = |e: candle_core::Error| Error::Numerical(format!("bench setup: {e}"));
    let store = ParamStore::new(23);
    let cfg = GruConfig {
        input: 256,
        hidden: 256,
    };
    let cell = GruCell::new(&cfg, store.var_builder(DType::F32).pp("gru")).map_err(e)?;
    let mut opt = AdamW::new(store.named_vars(), adam);
    let xs = data(&[20, 8, 256], 24).map_err(e)?;
    time_ms(reps, || {
        let (_, h) = cell.sequence(&xs, &cell.zero_state(8, DType::F32)?)?;
        let g = h.sqr()?.mean_all()?.backward()?;
        opt.step(&g, 1e-4, None).map(|_| ())
    })
}

/// Runs the PyTorch script; `Err(note)` explains why it was skipped.
fn bench_torch(
    opts: &BenchOptions,
) -> std::result::Result<(Vec<(String, Timing)>, String), String> {
    let py = opts.python.as_ref().ok_or("PyTorch side disabled")?;
    if !opts.torch_script.exists() {
        return Err(format!(
            "PyTorch script {} not found",
            opts.torch_script.display()
        ));
    }
    let out = std::process::Command::new(py)
        .arg(&opts.torch_script)
        .arg("--reps")
        .arg(opts.reps.to_string())
        .arg("--threads")
        .arg(opts.threads.max(1).to_string())
        .output()
        .map_err(|e| format!("could not run {py}: {e}"))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "PyTorch skipped: {}",
            err.lines().last().unwrap_or("script failed")
        ));
    }
    let v: serde_json::Value = serde_json::from_str(stdout.trim())
        .map_err(|e| format!("bad JSON from PyTorch script: {e}"))?;
    let version = v["torch"].as_str().unwrap_or("?").to_string();
    if let Some(skip) = v["skipped"].as_str() {
        return Err(skip.to_string());
    }
    let times = v["times_ms"]
        .as_object()
        .ok_or("PyTorch script printed no times")?;
    let lines = times
        .iter()
        .filter_map(|(k, t)| {
            let wall_ms = t["wall_ms"].as_f64()?;
            let cpu_ms = t["cpu_ms"].as_f64()?;
            Some((k.clone(), Timing { wall_ms, cpu_ms }))
        })
        .collect();
    Ok((
        lines,
        format!("PyTorch {version}, {} threads", v["threads"]),
    ))
}

/// Runs every workload on our side and, if possible, on PyTorch's.
///
/// # Errors
/// [`Error::Config`] when the thread count cannot be applied; backend errors.
pub fn bench_neural(opts: &BenchOptions) -> Result<BenchReport> {
    if opts.threads > 0 {
        actinf::generative::neural::set_num_threads(opts.threads)?;
    }
    fn keep_best(acc: &mut Vec<(String, Timing)>, new: Vec<(String, Timing)>) {
        for (name, t) in new {
            match acc.iter_mut().find(|(n, _)| *n == name) {
                Some((_, b)) => {
                    b.wall_ms = b.wall_ms.min(t.wall_ms);
                    b.cpu_ms = b.cpu_ms.min(t.cpu_ms);
                }
                None => acc.push((name, t)),
            }
        }
    }
    let mut ours = Vec::new();
    let mut torch = Vec::new();
    let mut torch_note = String::new();
    let mut torch_ok = true;
    for _ in 0..opts.rounds.max(1) {
        keep_best(&mut ours, bench_ours(opts.reps)?);
        if torch_ok {
            match bench_torch(opts) {
                Ok((t, note)) => {
                    keep_best(&mut torch, t);
                    torch_note = note;
                }
                Err(note) => {
                    torch_ok = false;
                    torch_note = note;
                }
            }
        }
    }
    let torch_note = format!(
        "{torch_note}; best of {} rounds x {} reps",
        opts.rounds.max(1),
        opts.reps.max(1)
    );
    let lines = ours
        .into_iter()
        .map(|(name, ours)| {
            let torch = torch.iter().find(|(n, _)| *n == name).map(|(_, t)| *t);
            BenchLine { name, ours, torch }
        })
        .collect();
    Ok(BenchReport { lines, torch_note })
}
