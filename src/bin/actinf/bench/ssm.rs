//! `actinf bench ssm`: the deep state-space model's speed, side by side with PyTorch.
//!
//! * training throughput (frames/s) of eq. (13) on minibatches of 8 subsequences of 8
//!   frames (backward + Adam), ours and `scripts/bench_ssm_torch.py` (the same networks in
//!   PyTorch, CPU, same thread count), alternating rounds, best round kept, with the ratio;
//! * perception and planning latency (ours): one posterior step (`filter_posterior`), one
//!   step with the free-energy ledger (`filter`), and one G_low evaluation (eq. 12,
//!   N = 10 samples × 3 policies × horizon 10).
//!
//! The configuration is the shipped warehouse model's ([`actinf::generative::neural::ssm::shipped::warehouse_config`]).

use actinf::generative::neural::layers::standard_normal;
use actinf::generative::neural::ssm::{DeepSsm, SsmConfig, SsmImage};
use actinf::generative::neural::train::AdamWConfig;
use actinf::planning::PolicyEvaluator;
use actinf::planning::g_low::{GLow, StatePreference};
use actinf::planning::policies::repeated;
use actinf::{Error, Result};
use candle_core::DType;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;
use std::time::Instant;

/// Maps a candle error to a typed [`Error::Numerical`] naming the operation.
fn terr(what: &str) -> impl Fn(candle_core::Error) -> Error + '_ {
    move |e| Error::Numerical(format!("{what}: {e}"))
}

/// Options of [`bench_ssm`].
#[derive(Clone, Debug)]
pub struct SsmBenchOptions {
    /// Timed training steps per round (after 2 warm-up steps).
    pub steps: usize,
    /// Rounds (ours then PyTorch's); the best round of each side is kept.
    pub rounds: usize,
    /// Threads for both sides (0 = leave as configured).
    pub threads: usize,
    /// Python interpreter for the PyTorch side (`None` skips it).
    pub python: Option<String>,
    /// The PyTorch script.
    pub torch_script: PathBuf,
}

impl Default for SsmBenchOptions {
    fn default() -> Self {
        Self {
            steps: 5,
            rounds: 2,
            threads: 2,
            python: Some("python3".into()),
            torch_script: PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/scripts/bench_ssm_torch.py"
            )),
        }
    }
}

/// Our training throughput (frames/s) over `steps` steps of batch 8 × 8 frames.
fn ours_train(cfg: &SsmConfig, steps: usize) -> Result<f64> {
    let m = DeepSsm::new(cfg.clone(), 0)?;
    let mut opt = m.optimizer(AdamWConfig {
        weight_decay: 0.0,
        ..AdamWConfig::default()
    });
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let e = terr("SSM bench");
    let (b, t) = (8, 8);
    let obs = standard_normal(
        &[b, t, cfg.channels, cfg.height, cfg.width],
        DType::F32,
        &mut rng,
    )
    .and_then(|x| (x * 0.1)? + 0.5)
    .and_then(|x| x.clamp(0f32, 1f32))
    .map_err(&e)?;
    let act = standard_normal(&[b, t, cfg.action_dim], DType::F32, &mut rng)
        .and_then(|x| x * 0.3)
        .map_err(&e)?;
    let mut step = |rng: &mut ChaCha8Rng| -> Result<()> {
        let l = m.sequence_loss(&obs, &act, rng).map_err(&e)?;
        let g = l.loss.backward().map_err(&e)?;
        opt.step(&g, 1e-4, None).map_err(&e)?;
        Ok(())
    };
    for _ in 0..2 {
        step(&mut rng)?;
    }
    let t0 = Instant::now();
    for _ in 0..steps.max(1) {
        step(&mut rng)?;
    }
    Ok((steps.max(1) * b * t) as f64 / t0.elapsed().as_secs_f64())
}

/// Runs the PyTorch script; `Err(note)` says why it was skipped.
fn torch_train(
    opts: &SsmBenchOptions,
    cfg: &SsmConfig,
) -> std::result::Result<(f64, String), String> {
    let py = opts.python.as_ref().ok_or("PyTorch side disabled")?;
    let dir = tempfile_dir().map_err(|e| e.to_string())?;
    let cp = dir.join("ssm_config.json");
    std::fs::write(&cp, serde_json::to_vec(cfg).map_err(|e| e.to_string())?)
        .map_err(|e| e.to_string())?;
    let out = std::process::Command::new(py)
        .arg(&opts.torch_script)
        .args(["--config", &cp.display().to_string()])
        .args(["--steps", &opts.steps.max(1).to_string()])
        .args(["--threads", &opts.threads.max(1).to_string()])
        .output()
        .map_err(|e| format!("could not run {py}: {e}"))?;
    let _ = std::fs::remove_dir_all(&dir);
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        return Err(format!(
            "PyTorch skipped: {}",
            err.lines().last().unwrap_or("script failed")
        ));
    }
    let v: serde_json::Value = serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim())
        .map_err(|e| format!("bad JSON from PyTorch script: {e}"))?;
    if let Some(s) = v["skipped"].as_str() {
        return Err(s.to_string());
    }
    let fps = v["frames_per_s"]
        .as_f64()
        .ok_or("PyTorch script printed no frames_per_s")?;
    Ok((
        fps,
        format!(
            "PyTorch {}, {} threads",
            v["torch"].as_str().unwrap_or("?"),
            v["threads"]
        ),
    ))
}

fn tempfile_dir() -> std::io::Result<PathBuf> {
    let d = std::env::temp_dir().join(format!("actinf_bench_ssm_{}", std::process::id()));
    std::fs::create_dir_all(&d)?;
    Ok(d)
}

/// Mean milliseconds of `f` over `reps` calls after one warm-up call.
fn time_ms<F: FnMut() -> Result<()>>(reps: usize, mut f: F) -> Result<f64> {
    f()?;
    let t0 = Instant::now();
    for _ in 0..reps {
        f()?;
    }
    Ok(t0.elapsed().as_secs_f64() * 1e3 / reps as f64)
}

/// Runs the benchmark and returns its report (one line per measurement).
///
/// # Errors
/// [`Error::Config`] when the thread count cannot be applied; model errors.
pub fn bench_ssm(opts: &SsmBenchOptions) -> Result<String> {
    if opts.threads > 0 {
        actinf::generative::neural::set_num_threads(opts.threads)?;
    }
    let model = actinf::generative::neural::ssm::shipped::warehouse()?;
    let cfg = model.config().clone();
    let (mut ours, mut torch): (f64, Option<f64>) = (0.0, None);
    let mut note = String::new();
    for _ in 0..opts.rounds.max(1) {
        ours = ours.max(ours_train(&cfg, opts.steps)?);
        match torch_train(opts, &cfg) {
            Ok((f, n)) => {
                torch = Some(torch.unwrap_or(0.0).max(f));
                note = n;
            }
            Err(n) => note = n,
        }
    }
    let mut out = format!(
        "# actinf bench ssm (shipped warehouse configuration, {} parameters; {note}; best of \
         {} rounds x {} steps of 8x8 frames)\n",
        model.store().num_params(),
        opts.rounds.max(1),
        opts.steps.max(1)
    );
    out.push_str(&match torch {
        Some(t) => format!(
            "train eq. (13): ours {ours:.1} frames/s, PyTorch {t:.1} frames/s, ours/PyTorch {:.2}\n",
            ours / t
        ),
        None => format!("train eq. (13): ours {ours:.1} frames/s (no PyTorch)\n"),
    });
    let img = SsmImage::new(
        cfg.channels,
        cfg.height,
        cfg.width,
        (0..cfg.pixels())
            .map(|i| ((i * 37) % 255) as f32 / 255.0)
            .collect(),
    )?;
    let b0 = model.filter_posterior(None, &[0.0, 0.0], &img)?;
    let post = time_ms(50, || {
        model
            .filter_posterior(Some(&b0), &[0.25, 0.0], &img)
            .map(|_| ())
    })?;
    let full = time_ms(20, || {
        model.filter(Some(&b0), &[0.25, 0.0], &img).map(|_| ())
    })?;
    let g = GLow {
        samples: 10,
        seed: 0,
        preference: StatePreference::from_goal(&model, &img)?,
    };
    let policies = repeated(&[[0.0, 1.0], [0.25, 0.0], [0.0, -1.0]], 10)?;
    let glow = time_ms(20, || g.evaluate_all(&model, &b0, &policies).map(|_| ()))?;
    out.push_str(&format!(
        "posterior step {post:.2} ms; filter step with F ledger {full:.2} ms; G_low (N=10 x 3 \
         policies x H=10) {glow:.2} ms\n"
    ));
    if !ours.is_finite() {
        return Err(Error::Numerical("non-finite throughput".into()));
    }
    Ok(out)
}
