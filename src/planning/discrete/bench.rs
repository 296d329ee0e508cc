//! The discrete-engine benchmark behind `actinf bench pomdp` and `benches/pomdp.rs`.
//!
//! Times pymdp's two hot calls on the three models of `tests/fixtures/bench/*.json`
//! (written by `scripts/bench_pymdp.py`):
//!
//! * `tmaze`: 4 locations × 2 contexts, 3 modalities, policy length 2 (16 policies);
//! * `grid5x5`: 25 states, noisy location, 4 moves, policy length 3 (64 policies);
//! * `random_2x20`: 2 factors × 20 states, 3 modalities × 10 outcomes, controls [3, 3],
//!   policy length 3 (729 policies).
//!
//! `infer_states` is [`fpi`](crate::inference::discrete::fpi()) from the one-hot
//! observation and `D`; `infer_policies` is
//! [`infer_policies`] (EFE of every policy, including the per-call
//! precomputation, and `q_π`), i.e. what pymdp's `Agent.infer_states` /
//! `Agent.infer_policies` compute. It is timed twice: `infer_policies` with the
//! [`EfeEvaluator`] built once per model (what an agent holding the evaluator pays per
//! step; its first-call column includes the build) and `infer_policies_cold` with the
//! evaluator built inside every call (the model-dependent precomputation, e.g. `H[A]`,
//! redone each time as pymdp does). A third row, `infer_policies_planner`, is the path a
//! user of the generic API takes: [`Planner::plan`](crate::planning::Planner::plan) with
//! [`ExactEfe`] over [`DiscretePolicy`] lists and a [`MeanField`] belief, whose cached
//! tables are built on the first call (included in its first-call column) and reused
//! while the model is unchanged. Before timing, all results are checked against the
//! pymdp values stored in the file; the largest deviation is reported.
//!
//! Our timings are the median over `runs` calls, plus the very first call (no warm-up is
//! needed: there is no JIT). When `python3` can import pymdp, the same run executes
//! `scripts/bench_pymdp.py` (jitted, float64, median after warm-up) on the same files and
//! each row carries pymdp's median and the ratio `pymdp / ours`.

use super::adapter::{DiscretePolicy, ExactEfe};
use super::policies::Policies;
use super::{EfeEvaluator, EfeOptions, infer_policies};
use crate::belief::{Categorical, MeanField};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::vecs_to_belief;
use crate::inference::discrete::{FpiOptions, fpi, one_hot};
use crate::planning::Planner;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The bench models, in report order.
pub const BENCH_MODELS: [&str; 3] = ["tmaze", "grid5x5", "random_2x20"];

/// One bench model with its call arguments and pymdp's expected outputs.
#[derive(Debug, Clone)]
pub struct BenchCase {
    /// Model name (file stem).
    pub name: String,
    /// The model.
    pub model: DiscreteModel,
    /// The policy set (pymdp's enumeration for `policy_len`).
    pub policies: Policies,
    /// The same policies as the generic planner's [`DiscretePolicy`] list.
    pub planner_policies: Vec<DiscretePolicy>,
    /// One-hot observation per modality.
    pub obs: Vec<Vec<f64>>,
    /// FPI options (`num_iter` from the file).
    pub fpi: FpiOptions,
    /// Policy precision γ.
    pub gamma: f64,
    /// EFE options (utility + state information gain, as the bench script).
    pub efe: EfeOptions,
    /// pymdp's `qs`.
    pub expected_qs: Vec<Vec<f64>>,
    /// pymdp's `neg_efe`.
    pub expected_neg_efe: Vec<f64>,
    /// pymdp's `q_pi`.
    pub expected_q_pi: Vec<f64>,
}

fn parse_err(path: &Path, msg: impl Into<String>) -> Error {
    Error::Parse {
        source_name: path.display().to_string(),
        message: msg.into(),
    }
}

fn f64_vecs(v: &Value, path: &Path, what: &str) -> Result<Vec<Vec<f64>>> {
    let arr = v
        .as_array()
        .ok_or_else(|| parse_err(path, format!("{what} must be a list of lists")))?;
    arr.iter()
        .map(|x| {
            x.as_array()
                .ok_or_else(|| parse_err(path, format!("{what} must be a list of lists")))?
                .iter()
                .map(|y| {
                    y.as_f64()
                        .ok_or_else(|| parse_err(path, format!("{what}: non-number {y}")))
                })
                .collect()
        })
        .collect()
}

fn f64_vec(v: &Value, path: &Path, what: &str) -> Result<Vec<f64>> {
    Ok(f64_vecs(&Value::Array(vec![v.clone()]), path, what)?.remove(0))
}

impl BenchCase {
    /// Loads `dir/<name>.json`.
    ///
    /// # Errors
    /// [`Error::Io`] / [`Error::Parse`] for a missing or malformed file; model errors.
    pub fn load(dir: &Path, name: &str) -> Result<Self> {
        let path = dir.join(format!("{name}.json"));
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let doc: Value =
            serde_json::from_str(&text).map_err(|e| parse_err(&path, e.to_string()))?;
        let model = DiscreteModel::from_json_value(&doc["model"])?;
        let p = &doc["params"];
        let policy_len = p["policy_len"]
            .as_u64()
            .ok_or_else(|| parse_err(&path, "params.policy_len missing"))?
            as usize;
        let num_iter = p["inference"]["num_iter"].as_u64().unwrap_or(16) as usize;
        let gamma = p["gamma"].as_f64().unwrap_or(1.0);
        let efe = EfeOptions {
            use_utility: p["use_utility"].as_bool().unwrap_or(true),
            use_states_info_gain: p["use_states_info_gain"].as_bool().unwrap_or(true),
            use_param_info_gain: p["use_param_info_gain"].as_bool().unwrap_or(false),
            ..EfeOptions::default()
        };
        let o: Vec<usize> = doc["observations"][0]
            .as_array()
            .ok_or_else(|| parse_err(&path, "observations[0] missing"))?
            .iter()
            .map(|x| {
                x.as_u64()
                    .map(|v| v as usize)
                    .ok_or_else(|| parse_err(&path, format!("observation {x} is not an index")))
            })
            .collect::<Result<_>>()?;
        let obs = one_hot(&model, &o)?;
        let step = &doc["expected"]["steps"][0];
        Ok(Self {
            name: name.to_string(),
            policies: Policies::enumerate(&model.num_controls, policy_len)?,
            planner_policies: DiscretePolicy::enumerate(&model, policy_len)?,
            model,
            obs,
            fpi: FpiOptions {
                num_iter,
                df_tol: None,
            },
            gamma,
            efe,
            expected_qs: f64_vecs(&step["qs"], &path, "expected qs")?,
            expected_neg_efe: f64_vec(&step["neg_efe"], &path, "expected neg_efe")?,
            expected_q_pi: f64_vec(&step["q_pi"], &path, "expected q_pi")?,
        })
    }

    /// pymdp's `infer_states` on the bench observation, from `D`.
    ///
    /// # Errors
    /// As [`fpi`](crate::inference::discrete::fpi()).
    pub fn infer_states(&self) -> Result<Vec<Vec<f64>>> {
        Ok(fpi(&self.model, &self.obs, &self.model.d, &self.fpi)?.qs)
    }

    /// pymdp's `infer_policies` at `qs`: `(neg_efe, q_pi)`, building the
    /// [`EfeEvaluator`] inside the call (the "cold" row of the report).
    ///
    /// # Errors
    /// As [`infer_policies`].
    pub fn infer_policies(&self, qs: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<f64>)> {
        let p = infer_policies(&self.model, qs, &self.policies, self.efe, self.gamma)?;
        Ok((p.neg_efe(), p.q_pi))
    }

    /// The evaluator an agent builds once per model (and rebuilds after learning).
    ///
    /// # Errors
    /// As [`EfeEvaluator::new`].
    pub fn evaluator(&self) -> Result<EfeEvaluator<'_>> {
        EfeEvaluator::new(&self.model, self.efe)
    }

    /// pymdp's `infer_policies` at `qs` with a prebuilt evaluator: `(neg_efe, q_pi)`.
    ///
    /// # Errors
    /// As [`EfeEvaluator::infer`].
    pub fn infer_policies_with(
        &self,
        ev: &EfeEvaluator<'_>,
        qs: &[Vec<f64>],
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let p = ev.infer(qs, &self.policies, self.gamma)?;
        Ok((p.neg_efe(), p.q_pi))
    }

    /// The generic planner over [`ExactEfe`] with the bench's options, `γ` and habits
    /// (its table cache starts empty).
    pub fn planner(&self) -> Planner<ExactEfe> {
        let p = Planner::new(ExactEfe::new(self.efe)).with_gamma(self.gamma);
        match &self.model.e {
            Some(e) => p.with_habits(e),
            None => p,
        }
    }

    /// `infer_policies` through the generic API: `planner.plan` at `belief`,
    /// returned as pymdp's `(neg_efe, q_pi)` (`neg_efe = −G`).
    ///
    /// # Errors
    /// As [`Planner::plan`].
    pub fn infer_policies_planner(
        &self,
        planner: &Planner<ExactEfe>,
        belief: &MeanField<Categorical>,
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let post = planner.plan(&self.model, belief, &self.planner_policies)?;
        Ok((post.efe.iter().map(|e| -e.total()).collect(), post.q_pi))
    }

    /// Largest absolute deviation of our `qs`, `neg_efe`, `q_pi` from pymdp's.
    ///
    /// # Errors
    /// As the two calls.
    pub fn max_deviation(&self) -> Result<f64> {
        let qs = self.infer_states()?;
        let (g, q) = self.infer_policies(&qs)?;
        let (g2, q2) = self.infer_policies_with(&self.evaluator()?, &qs)?;
        if g2 != g || q2 != q {
            return Ok(f64::INFINITY);
        }
        let (g3, q3) = self.infer_policies_planner(&self.planner(), &vecs_to_belief(&qs)?)?;
        let mut worst: f64 = 0.0;
        for (a, b) in g3.iter().zip(&self.expected_neg_efe) {
            worst = worst.max((a - b).abs());
        }
        for (a, b) in q3.iter().zip(&self.expected_q_pi) {
            worst = worst.max((a - b).abs());
        }
        for (a, b) in qs.iter().flatten().zip(self.expected_qs.iter().flatten()) {
            worst = worst.max((a - b).abs());
        }
        for (a, b) in g.iter().zip(&self.expected_neg_efe) {
            worst = worst.max((a - b).abs());
        }
        for (a, b) in q.iter().zip(&self.expected_q_pi) {
            worst = worst.max((a - b).abs());
        }
        if qs.iter().flatten().count() != self.expected_qs.iter().flatten().count()
            || g.len() != self.expected_neg_efe.len()
        {
            return Ok(f64::INFINITY);
        }
        Ok(worst)
    }
}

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

/// Runs the benchmark (ours, then pymdp in a subprocess where available).
///
/// # Errors
/// I/O, parse and model errors for the bench files; [`Error::Numerical`] when our outputs
/// deviate from pymdp's stored values by more than 1e-10 (timing wrong numbers is useless).
pub fn run_bench(opts: &BenchOptions) -> Result<BenchReport> {
    let mut rows = Vec::new();
    for name in &opts.models {
        let case = BenchCase::load(&opts.dir, name)?;
        let dev = case.max_deviation()?;
        if dev.is_nan() || dev > 1e-10 {
            return Err(Error::Numerical(format!(
                "bench model {name}: our outputs deviate from pymdp's by {dev:e}"
            )));
        }
        let (med, first) = time_calls(opts.runs, || case.infer_states());
        let qs = case.infer_states()?;
        rows.push(BenchRow {
            model: name.clone(),
            call: "infer_states".into(),
            num_policies: case.policies.len(),
            ours: med,
            ours_first: first,
            pymdp: None,
            max_deviation: dev,
        });
        // first call of the cached row includes building the evaluator
        let t0 = Instant::now();
        let ev = case.evaluator()?;
        std::hint::black_box(case.infer_policies_with(&ev, &qs)?);
        let first = t0.elapsed().as_secs_f64();
        let (med, _) = time_calls(opts.runs, || case.infer_policies_with(&ev, &qs));
        rows.push(BenchRow {
            model: name.clone(),
            call: "infer_policies".into(),
            num_policies: case.policies.len(),
            ours: med,
            ours_first: first,
            pymdp: None,
            max_deviation: dev,
        });
        let (med, first) = time_calls(opts.runs, || case.infer_policies(&qs));
        rows.push(BenchRow {
            model: name.clone(),
            call: "infer_policies_cold".into(),
            num_policies: case.policies.len(),
            ours: med,
            ours_first: first,
            pymdp: None,
            max_deviation: dev,
        });
        // the generic API: first call builds the planner's cached tables
        let belief = vecs_to_belief(&qs)?;
        let t0 = Instant::now();
        let planner = case.planner();
        std::hint::black_box(case.infer_policies_planner(&planner, &belief)?);
        let first = t0.elapsed().as_secs_f64();
        let (med, _) = time_calls(opts.runs, || case.infer_policies_planner(&planner, &belief));
        rows.push(BenchRow {
            model: name.clone(),
            call: "infer_policies_planner".into(),
            num_policies: case.policies.len(),
            ours: med,
            ours_first: first,
            pymdp: None,
            max_deviation: dev,
        });
    }
    let mut note = None;
    if opts.with_pymdp {
        match pymdp_timings(opts) {
            Ok(t) => {
                for r in &mut rows {
                    r.pymdp = t
                        .iter()
                        .find(|(m, c, _)| {
                            *m == r.model
                                && c == r
                                    .call
                                    .trim_end_matches("_cold")
                                    .trim_end_matches("_planner")
                        })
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
    fn bench_models_reproduce_pymdp() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bench");
        for name in BENCH_MODELS {
            let case = BenchCase::load(&dir, name).unwrap();
            assert!(case.max_deviation().unwrap() < 1e-10, "{name}");
        }
        let r = run_bench(&BenchOptions {
            dir,
            runs: 3,
            with_pymdp: false,
            ..BenchOptions::default()
        })
        .unwrap();
        assert_eq!(r.rows.len(), 12);
        assert!(r.to_string().contains("random_2x20"));
        assert!(BenchCase::load(Path::new("/nonexistent"), "tmaze").is_err());
    }
}
