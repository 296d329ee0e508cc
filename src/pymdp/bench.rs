//! The pymdp bench fixtures `tests/fixtures/bench/*.json` (written by
//! `scripts/bench_pymdp.py`) as call arguments plus pymdp's expected outputs: what
//! `actinf bench pomdp` and `benches/pomdp.rs` time.
//!
//! * `tmaze`: 4 locations × 2 contexts, 3 modalities, policy length 2 (16 policies);
//! * `grid5x5`: 25 states, noisy location, 4 moves, policy length 3 (64 policies);
//! * `random_2x20`: 2 factors × 20 states, 3 modalities × 10 outcomes, controls [3, 3],
//!   policy length 3 (729 policies).
//!
//! `infer_states` is [`fpi`](crate::inference::discrete::fpi()) from the one-hot
//! observation and `D`; `infer_policies` is [`infer_policies`] (EFE of every policy and
//! `q_π`), i.e. what pymdp's `Agent.infer_states` / `Agent.infer_policies` compute, with the
//! [`EfeEvaluator`] built inside the call ([`BenchCase::infer_policies`]) or once per model
//! ([`BenchCase::infer_policies_with`]); [`BenchCase::infer_policies_planner`] is the path
//! of the generic API, [`Planner::plan`] with [`ExactEfe`] over [`DiscretePolicy`] lists and
//! a [`MeanField`] belief.

use super::control::{infer_policies, infer_policies_with, neg_efe};
use crate::belief::{Categorical, MeanField};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::vecs_to_belief;
use crate::inference::discrete::{FpiOptions, fpi, one_hot};
use crate::planning::Planner;
use crate::planning::discrete::{DiscretePolicy, EfeEvaluator, EfeOptions, ExactEfe, Policies};
use serde_json::Value;
use std::path::Path;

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
        Ok(fpi(&self.model, &self.obs, &self.model.d, &self.fpi)?.belief)
    }

    /// pymdp's `infer_policies` at `qs`: `(neg_efe, q_pi)`, building the
    /// [`EfeEvaluator`] inside the call (the "cold" row of the report).
    ///
    /// # Errors
    /// As [`infer_policies`].
    pub fn infer_policies(&self, qs: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<f64>)> {
        let p = infer_policies(&self.model, qs, &self.policies, self.efe, self.gamma)?;
        Ok((neg_efe(&p), p.q_pi))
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
    /// As [`infer_policies_with`].
    pub fn infer_policies_with(
        &self,
        ev: &EfeEvaluator<'_>,
        qs: &[Vec<f64>],
    ) -> Result<(Vec<f64>, Vec<f64>)> {
        let p = infer_policies_with(ev, qs, &self.policies, self.gamma)?;
        Ok((neg_efe(&p), p.q_pi))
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
        Ok((neg_efe(&post), post.q_pi))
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
        assert!(BenchCase::load(Path::new("/nonexistent"), "tmaze").is_err());
    }
}
