//! `actinf bench pomdp`: the discrete engine's hot calls on the pymdp bench fixtures
//! ([`actinf::pymdp::BenchCase`]), side by side with jitted pymdp 1.0.4.
//!
//! Rows per model: `infer_states`; `infer_policies` with the evaluator built once per model
//! (what an agent holding the evaluator pays per step; its first-call column includes the
//! build); `infer_policies_cold` with the evaluator built inside every call (the
//! model-dependent precomputation, e.g. `H[A]`, redone each time as pymdp does); and
//! `infer_policies_planner`, the generic `Planner<ExactEfe>` whose cached tables are built
//! on the first call (included in its first-call column) and reused while the model is
//! unchanged. Before timing, all results are checked against the pymdp values stored in the
//! file; the largest deviation is reported.
//!
//! Our timings are the median over `runs` calls, plus the very first call (no warm-up is
//! needed: there is no JIT). When `python3` can import pymdp, the same run executes
//! `scripts/bench_pymdp.py` (jitted, float64, median after warm-up) on the same files and
//! each row carries pymdp's median and the ratio `pymdp / ours`.

use actinf::generative::discrete::traits::vecs_to_belief;
use actinf::pymdp::{BENCH_MODELS, BenchCase};
use actinf::{Error, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One line of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRow {
    /// Model name.
    pub model: String,
    /// `infer_states`, `infer_policies` (evaluator built once per model, as an agent
    /// holds it), `infer_policies_cold` (evaluator built inside every call) or
    /// `infer_policies_planner` (the generic `Planner<ExactEfe>` with its table cache);
    /// pymdp's time for all policy rows is its `infer_policies`.
    pub call: String,
    /// Number of policies of the model.
    pub num_policies: usize,
    /// Our median seconds per call.
    pub ours: f64,
    /// Our first call, seconds (no warm-up).
    pub ours_first: f64,
    /// pymdp's median seconds per call (jitted, after warm-up), when it ran.
    pub pymdp: Option<f64>,
    /// Largest deviation from pymdp's stored outputs (both calls).
    pub max_deviation: f64,
}

impl BenchRow {
    /// `pymdp / ours` (how many times faster we are).
    pub fn ratio(&self) -> Option<f64> {
        self.pymdp.map(|p| p / self.ours)
    }
}

/// The whole report: rows plus a note on whether/why pymdp did not run.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    /// One row per model and call.
    pub rows: Vec<BenchRow>,
    /// Why pymdp timings are absent (if they are).
    pub pymdp_note: Option<String>,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{:<12} {:<23} {:>9} {:>12} {:>12} {:>12} {:>9} {:>9}",
            "model", "call", "policies", "ours", "ours_first", "pymdp", "ratio", "max_dev"
        )?;
        let fmt_t = |s: f64| {
            if s < 1e-3 {
                format!("{:.2} µs", s * 1e6)
            } else {
                format!("{:.3} ms", s * 1e3)
            }
        };
        for r in &self.rows {
            writeln!(
                f,
                "{:<12} {:<23} {:>9} {:>12} {:>12} {:>12} {:>9} {:>9.1e}",
                r.model,
                r.call,
                r.num_policies,
                fmt_t(r.ours),
                fmt_t(r.ours_first),
                r.pymdp.map_or("-".into(), fmt_t),
                r.ratio().map_or("-".into(), |x| format!("{x:.1}x")),
                r.max_deviation
            )?;
        }
        if let Some(n) = &self.pymdp_note {
            writeln!(f, "pymdp: {n}")?;
        }
        Ok(())
    }
}

/// Median and first-call time of `f` over `runs` calls.
pub fn time_calls<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, f64) {
    let mut ts = Vec::with_capacity(runs.max(1));
    for _ in 0..runs.max(1) {
        let t0 = Instant::now();
        std::hint::black_box(f());
        ts.push(t0.elapsed().as_secs_f64());
    }
    let first = ts[0];
    ts.sort_by(f64::total_cmp);
    (ts[ts.len() / 2], first)
}

/// Options of [`run_bench`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Directory with the bench JSON files (default: the crate's `tests/fixtures/bench`).
    pub dir: PathBuf,
    /// Timed calls per model and call (ours and pymdp's).
    pub runs: usize,
    /// Run pymdp via `python3 <script>` when importable.
    pub with_pymdp: bool,
    /// The pymdp bench script (default `scripts/bench_pymdp.py`).
    pub script: PathBuf,
    /// Models to run (default all three).
    pub models: Vec<String>,
}

impl Default for BenchOptions {
    /// The crate's own `tests/fixtures/bench` and `scripts/bench_pymdp.py`, 200 runs, pymdp on.
    fn default() -> Self {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        Self {
            dir: root.join("tests/fixtures/bench"),
            runs: 200,
            with_pymdp: true,
            script: root.join("scripts/bench_pymdp.py"),
            models: BENCH_MODELS.iter().map(|s| s.to_string()).collect(),
        }
    }
}

/// pymdp medians keyed by (model, call), or why they are missing.
fn pymdp_timings(opts: &BenchOptions) -> std::result::Result<Vec<(String, String, f64)>, String> {
    let probe = std::process::Command::new("python3")
        .args(["-c", "import pymdp, jax, equinox"])
        .output()
        .map_err(|e| format!("python3 not runnable ({e})"))?;
    if !probe.status.success() {
        return Err("not importable by python3 (pip install inferactively-pymdp==1.0.4)".into());
    }
    let out = std::process::Command::new("python3")
        .arg(&opts.script)
        .args(["--runs", &opts.runs.to_string(), "--dir"])
        .arg(&opts.dir)
        .args(["--models", &opts.models.join(",")])
        .output()
        .map_err(|e| format!("could not run {}: {e}", opts.script.display()))?;
    if !out.status.success() {
        return Err(format!(
            "{} failed: {}",
            opts.script.display(),
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ));
    }
    let mut rows = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Ok(v) = serde_json::from_str::<Value>(line) else {
            continue;
        };
        if let (Some(m), Some(c), Some(s)) = (
            v["model"].as_str(),
            v["call"].as_str(),
            v["seconds"].as_f64(),
        ) {
            rows.push((m.to_string(), c.to_string(), s));
        }
    }
    Ok(rows)
}

/// Our four rows of one bench model (see the module docs), after checking its outputs.
fn case_rows(case: &BenchCase, runs: usize) -> Result<Vec<BenchRow>> {
    let dev = case.max_deviation()?;
    if dev.is_nan() || dev > 1e-10 {
        return Err(Error::Numerical(format!(
            "bench model {}: our outputs deviate from pymdp's by {dev:e}",
            case.name
        )));
    }
    let row = |call: &str, (ours, ours_first): (f64, f64)| BenchRow {
        model: case.name.clone(),
        call: call.into(),
        num_policies: case.policies.len(),
        ours,
        ours_first,
        pymdp: None,
        max_deviation: dev,
    };
    let mut rows = vec![row(
        "infer_states",
        time_calls(runs, || case.infer_states()),
    )];
    let qs = case.infer_states()?;
    // first call of the cached row includes building the evaluator
    let t0 = Instant::now();
    let ev = case.evaluator()?;
    std::hint::black_box(case.infer_policies_with(&ev, &qs)?);
    let first = t0.elapsed().as_secs_f64();
    let (med, _) = time_calls(runs, || case.infer_policies_with(&ev, &qs));
    rows.push(row("infer_policies", (med, first)));
    let cold = time_calls(runs, || case.infer_policies(&qs));
    rows.push(row("infer_policies_cold", cold));
    // the generic API: first call builds the planner's cached tables
    let belief = vecs_to_belief(&qs)?;
    let t0 = Instant::now();
    let planner = case.planner();
    std::hint::black_box(case.infer_policies_planner(&planner, &belief)?);
    let first = t0.elapsed().as_secs_f64();
    let (med, _) = time_calls(runs, || case.infer_policies_planner(&planner, &belief));
    rows.push(row("infer_policies_planner", (med, first)));
    Ok(rows)
}

/// Runs the benchmark (ours, then pymdp in a subprocess where available).
///
/// # Errors
/// I/O, parse and model errors for the bench files; [`Error::Numerical`] when our outputs
/// deviate from pymdp's stored values by more than 1e-10 (timing wrong numbers is useless).
pub fn run_bench(opts: &BenchOptions) -> Result<BenchReport> {
    let mut rows = Vec::new();
    for name in &opts.models {
        rows.extend(case_rows(&BenchCase::load(&opts.dir, name)?, opts.runs)?);
    }
    let mut note = None;
    if opts.with_pymdp {
        match pymdp_timings(opts) {
            Ok(t) => {
                for r in &mut rows {
                    let call = r
                        .call
                        .trim_end_matches("_cold")
                        .trim_end_matches("_planner");
                    r.pymdp = t
                        .iter()
                        .find(|(m, c, _)| *m == r.model && c == call)
                        .map(|x| x.2);
                }
            }
            Err(e) => note = Some(e),
        }
    } else {
        note = Some("skipped (--no-pymdp)".into());
    }
    Ok(BenchReport {
        rows,
        pymdp_note: note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bench_runs_every_model_and_call() {
        let r = run_bench(&BenchOptions {
            runs: 3,
            with_pymdp: false,
            ..BenchOptions::default()
        })
        .unwrap();
        assert_eq!(r.rows.len(), 12);
        assert!(r.rows.iter().all(|row| row.max_deviation < 1e-10));
        assert!(r.to_string().contains("random_2x20"));
        assert!(
            run_bench(&BenchOptions {
                dir: Path::new("/nonexistent").into(),
                runs: 1,
                with_pymdp: false,
                ..BenchOptions::default()
            })
            .is_err()
        );
    }
}
