//! The `actinf pomdp replay FILE.json` protocol (pymdp-compatible).
//!
//! Input: `{"model": {…pymdp JSON…}, "params": {…}, "observations": [[o_m …] per step],
//! "actions": [[u_f …] per step]}` with one fewer action than observations. An observation
//! entry is an outcome index or a probability vector (soft observation). `params` (all
//! optional, defaults = pymdp 1.x's `Agent`): `policy_len` (1) or explicit `policies`
//! (`[policy][t][factor]`), `gamma` (1.0), `alpha` (1.0), `inference`
//! (`{"algo": "fpi" | "mmp" | "exact", "num_iter": 16, "inference_horizon": null}`),
//! `use_utility` (true), `use_states_info_gain` (true), `use_param_info_gain` (false),
//! `utility` (`"raw"` | `"log_softmax"`), `param_info_gain` (`"pymdp"` | `"exact"`).
//!
//! Protocol: `prior_0 = D`; for each step `t`: `qs_t = infer(o_t, prior_t)` (mmp: over the
//! window of past observations and actions, first-slot prior `D`), evaluate every policy at
//! `qs_t`, then `prior_{t+1} = B(actions_t) · qs_t`.
//!
//! Output: `{"policies": …, "steps": [{"qs", "free_energy", "vfe_components", "neg_efe",
//! "q_pi", "efe", "action_marginals", "action_probs_marginal", "policy_probs_full",
//! "selected_action_full", "selected_action_marginal"[, "qs_window", "free_energy_t"]}]
//! [, "smoothing": {"marginals", "joints"}]}`. `neg_efe` is pymdp's score (= −G); each `efe`
//! entry is the full [`crate::planning::discrete::EfeLedger`] with `efe` = G.

use super::{
    EfeEvaluator, EfeLedger, EfeOptions, ParamInfoGainForm, Policies, UtilityForm,
    action_marginals, first_argmax, precision_weighted,
};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::json::{tensor_from_json, usize_from_json, usize_list_from_json};
use crate::inference::discrete::{FpiOptions, Vfe, fpi, mmp, smooth_filtered};
use serde_json::{Value, json};

fn perr(msg: String) -> Error {
    Error::Parse {
        source_name: "replay JSON".into(),
        message: msg,
    }
}

/// State-inference algorithm of the replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algo {
    /// Fixed-point iteration.
    Fpi,
    /// Marginal message passing over the history window.
    Mmp,
    /// Exact single-factor filtering (plus smoothing at the end).
    Exact,
}

/// Parsed `params` of a replay file.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayParams {
    /// The policy set.
    pub policies: Policies,
    /// Policy precision γ.
    pub gamma: f64,
    /// Action precision α.
    pub alpha: f64,
    /// Inference algorithm.
    pub algo: Algo,
    /// Sweeps for fpi / mmp.
    pub num_iter: usize,
    /// mmp window length (`None` = full history).
    pub inference_horizon: Option<usize>,
    /// EFE options.
    pub efe: EfeOptions,
}

fn get_bool(p: &serde_json::Map<String, Value>, k: &str, default: bool) -> Result<bool> {
    match p.get(k) {
        None | Some(Value::Null) => Ok(default),
        Some(Value::Bool(b)) => Ok(*b),
        Some(v) => Err(perr(format!("params.{k}: expected true/false, found {v}"))),
    }
}

fn get_f64(p: &serde_json::Map<String, Value>, k: &str, default: f64) -> Result<f64> {
    match p.get(k) {
        None | Some(Value::Null) => Ok(default),
        Some(v) => v
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| perr(format!("params.{k}: expected a finite number, found {v}"))),
    }
}

impl ReplayParams {
    /// Parses `params` against a model.
    ///
    /// # Errors
    /// [`Error::Parse`] / [`Error::OutOfRange`] naming the offending key or index.
    pub fn from_json(v: Option<&Value>, model: &DiscreteModel) -> Result<Self> {
        let empty = serde_json::Map::new();
        let p = match v {
            None | Some(Value::Null) => &empty,
            Some(Value::Object(o)) => o,
            Some(other) => return Err(perr(format!("params: expected an object, found {other}"))),
        };
        let policies = match p.get("policies").filter(|x| !x.is_null()) {
            Some(Value::Array(list)) => {
                let mut nested = Vec::with_capacity(list.len());
                for (i, pol) in list.iter().enumerate() {
                    let Value::Array(steps) = pol else {
                        return Err(perr(format!(
                            "params.policies[{i}]: expected a list of time steps"
                        )));
                    };
                    let steps: Result<Vec<Vec<usize>>> = steps
                        .iter()
                        .enumerate()
                        .map(|(t, s)| {
                            usize_list_from_json(s, &format!("params.policies[{i}][{t}]"))
                        })
                        .collect();
                    nested.push(steps?);
                }
                Policies::from_list(&nested, &model.num_controls)?
            }
            Some(other) => {
                return Err(perr(format!(
                    "params.policies: expected a list, found {other}"
                )));
            }
            None => {
                let len = match p.get("policy_len").filter(|x| !x.is_null()) {
                    Some(x) => usize_from_json(x, "params.policy_len")?,
                    None => 1,
                };
                Policies::enumerate(&model.num_controls, len)?
            }
        };
        let (algo, num_iter, inference_horizon) = match p.get("inference").filter(|x| !x.is_null())
        {
            None => (Algo::Fpi, 16, None),
            Some(Value::Object(inf)) => {
                let algo = match inf.get("algo").and_then(Value::as_str).unwrap_or("fpi") {
                    "fpi" => Algo::Fpi,
                    "mmp" => Algo::Mmp,
                    "exact" => Algo::Exact,
                    other => {
                        return Err(perr(format!(
                            "params.inference.algo: unknown algorithm {other:?} (fpi, mmp, exact)"
                        )));
                    }
                };
                let num_iter = match inf.get("num_iter").filter(|x| !x.is_null()) {
                    Some(x) => usize_from_json(x, "params.inference.num_iter")?,
                    None => 16,
                };
                let horizon = match inf.get("inference_horizon").filter(|x| !x.is_null()) {
                    Some(x) => {
                        let h = usize_from_json(x, "params.inference.inference_horizon")?;
                        if h == 0 {
                            return Err(perr(
                                "params.inference.inference_horizon must be ≥ 1".into(),
                            ));
                        }
                        Some(h)
                    }
                    None => None,
                };
                (algo, num_iter, horizon)
            }
            Some(other) => {
                return Err(perr(format!(
                    "params.inference: expected an object, found {other}"
                )));
            }
        };
        let utility = match p.get("utility").and_then(Value::as_str) {
            None | Some("raw") => UtilityForm::Raw,
            Some("log_softmax") => UtilityForm::LogSoftmax,
            Some(o) => {
                return Err(perr(format!(
                    "params.utility: unknown form {o:?} (raw, log_softmax)"
                )));
            }
        };
        let param_info_gain = match p.get("param_info_gain").and_then(Value::as_str) {
            None | Some("pymdp") => ParamInfoGainForm::Pymdp,
            Some("exact") => ParamInfoGainForm::Exact,
            Some(o) => {
                return Err(perr(format!(
                    "params.param_info_gain: unknown form {o:?} (pymdp, exact)"
                )));
            }
        };
        let efe = EfeOptions {
            use_utility: get_bool(p, "use_utility", true)?,
            use_states_info_gain: get_bool(p, "use_states_info_gain", true)?,
            use_param_info_gain: get_bool(p, "use_param_info_gain", false)?,
            utility,
            param_info_gain,
        };
        Ok(Self {
            policies,
            gamma: get_f64(p, "gamma", 1.0)?,
            alpha: get_f64(p, "alpha", 1.0)?,
            algo,
            num_iter,
            inference_horizon,
            efe,
        })
    }
}

fn parse_observation(v: &Value, t: usize, model: &DiscreteModel) -> Result<Vec<Vec<f64>>> {
    let Value::Array(items) = v else {
        return Err(perr(format!(
            "observations[{t}]: expected a list with one entry per modality"
        )));
    };
    if items.len() != model.num_modalities() {
        return Err(Error::Shape {
            what: format!("observations[{t}]"),
            expected: format!("{} modalities", model.num_modalities()),
            found: format!("{}", items.len()),
        });
    }
    let mut out = Vec::with_capacity(items.len());
    for (m, x) in items.iter().enumerate() {
        if let Value::Array(_) = x {
            let t_ = tensor_from_json(x, &format!("observations[{t}][{m}]"))?;
            out.push(t_.into_data());
        } else {
            let o = usize_from_json(x, &format!("observations[{t}][{m}]"))?;
            if o >= model.num_obs[m] {
                return Err(Error::OutOfRange {
                    what: format!("observations[{t}][{m}] (num_obs[{m}])"),
                    index: o,
                    bound: model.num_obs[m],
                });
            }
            let mut oh = vec![0.0; model.num_obs[m]];
            oh[o] = 1.0;
            out.push(oh);
        }
    }
    crate::inference::discrete::validate_observation(model, &out).map_err(|e| match e {
        Error::Shape {
            what,
            expected,
            found,
        } => Error::Shape {
            what: format!("observations[{t}]: {what}"),
            expected,
            found,
        },
        Error::InvalidValue {
            what,
            index,
            value,
            reason,
        } => Error::InvalidValue {
            what: format!("observations[{t}]: {what}"),
            index,
            value,
            reason,
        },
        other => other,
    })?;
    Ok(out)
}

fn vfe_json(v: &Vfe) -> Value {
    json!({"neg_entropy": v.neg_entropy, "prior_cross_entropy": v.prior_cross_entropy, "transition_cross_entropy": v.transition_cross_entropy, "accuracy": v.accuracy, "complexity": v.complexity()})
}

fn ledger_json(l: &EfeLedger) -> Value {
    json!({
        "utility": l.utility, "state_info_gain": l.state_info_gain, "param_info_gain": l.param_info_gain(),
        "param_info_gain_a": l.param_info_gain_a, "param_info_gain_b": l.param_info_gain_b,
        "risk": l.risk, "ambiguity": l.ambiguity, "log_partition": l.log_partition,
        "neg_efe": l.neg_efe, "efe": l.efe()
    })
}

/// Runs the replay protocol on a parsed replay document.
///
/// # Errors
/// Typed errors for a malformed model, params, observations or actions (naming the
/// array, index and value).
pub fn replay_value(doc: &Value) -> Result<Value> {
    let Value::Object(obj) = doc else {
        return Err(perr(
            "expected an object with keys model, params, observations, actions".into(),
        ));
    };
    let model = DiscreteModel::from_json_value(
        obj.get("model")
            .ok_or_else(|| perr("missing key \"model\"".into()))?,
    )?;
    let params = ReplayParams::from_json(obj.get("params"), &model)?;
    let Some(Value::Array(obs_json)) = obj.get("observations") else {
        return Err(perr("missing or non-list \"observations\"".into()));
    };
    if obs_json.is_empty() {
        return Err(perr("observations: need at least one step".into()));
    }
    let obs: Vec<Vec<Vec<f64>>> = obs_json
        .iter()
        .enumerate()
        .map(|(t, v)| parse_observation(v, t, &model))
        .collect::<Result<_>>()?;
    let actions: Vec<Vec<usize>> = match obj.get("actions").filter(|x| !x.is_null()) {
        None => Vec::new(),
        Some(Value::Array(list)) => list
            .iter()
            .enumerate()
            .map(|(t, a)| usize_list_from_json(a, &format!("actions[{t}]")))
            .collect::<Result<_>>()?,
        Some(other) => return Err(perr(format!("actions: expected a list, found {other}"))),
    };
    if actions.len() + 1 != obs.len() {
        return Err(Error::Shape {
            what: "actions".into(),
            expected: format!("{} steps (one fewer than observations)", obs.len() - 1),
            found: format!("{}", actions.len()),
        });
    }
    for (t, a) in actions.iter().enumerate() {
        model.check_action(&format!("actions[{t}]"), a)?;
    }
    if params.algo == Algo::Exact
        && (model.num_factors() != 1
            || model.b_dependencies != vec![vec![0]]
            || model.a_dependencies.iter().any(|d| d != &vec![0]))
    {
        return Err(Error::Config("inference algo \"exact\" needs one hidden factor with B_dependencies [[0]] and A_dependencies [[0], …]".into()));
    }
    if let Some(e) = &model.e {
        if e.len() != params.policies.len() {
            return Err(Error::Shape {
                what: "E".into(),
                expected: format!("{} entries (one per policy)", params.policies.len()),
                found: format!("{}", e.len()),
            });
        }
    }
    let evaluator = EfeEvaluator::new(&model, params.efe)?;
    let fpi_opts = FpiOptions {
        num_iter: params.num_iter,
        df_tol: None,
    };
    let mut prior = model.d.clone();
    let mut steps = Vec::with_capacity(obs.len());
    let mut filtered = Vec::new();
    for t in 0..obs.len() {
        let mut step = serde_json::Map::new();
        let qs = match params.algo {
            Algo::Fpi | Algo::Exact => {
                let post = fpi(&model, &obs[t], &prior, &fpi_opts)?;
                step.insert("free_energy".into(), json!(post.free_energy.total()));
                step.insert("vfe_components".into(), vfe_json(&post.free_energy));
                post.qs
            }
            Algo::Mmp => {
                let start = params
                    .inference_horizon
                    .map_or(0, |h| (t + 1).saturating_sub(h));
                let post = mmp(
                    &model,
                    &obs[start..=t],
                    &actions[start..t],
                    &model.d,
                    params.num_iter,
                )?;
                step.insert("free_energy".into(), json!(post.free_energy()));
                step.insert(
                    "vfe_components".into(),
                    vfe_json(&post.free_energy_ledger()),
                );
                step.insert(
                    "free_energy_t".into(),
                    json!(
                        post.free_energy_t
                            .iter()
                            .map(Vfe::total)
                            .collect::<Vec<_>>()
                    ),
                );
                step.insert("qs_window".into(), json!(post.qs));
                post.qs.last().expect("non-empty window").clone()
            }
        };
        let post = evaluator.infer(&qs, &params.policies, params.gamma)?;
        let neg_efe = post.neg_efe();
        let (ledgers, q_pi) = (post.efe, post.q_pi);
        let marginals = action_marginals(&q_pi, &params.policies, &model.num_controls);
        step.insert("qs".into(), json!(qs));
        step.insert("neg_efe".into(), json!(neg_efe));
        step.insert("q_pi".into(), json!(q_pi));
        step.insert(
            "efe".into(),
            Value::Array(ledgers.iter().map(ledger_json).collect()),
        );
        step.insert(
            "action_probs_marginal".into(),
            json!(
                marginals
                    .iter()
                    .map(|m| precision_weighted(m, params.alpha))
                    .collect::<Vec<_>>()
            ),
        );
        step.insert(
            "selected_action_marginal".into(),
            json!(
                marginals
                    .iter()
                    .map(|m| first_argmax(m))
                    .collect::<Result<Vec<_>>>()?
            ),
        );
        step.insert("action_marginals".into(), json!(marginals));
        step.insert(
            "policy_probs_full".into(),
            json!(precision_weighted(&q_pi, params.alpha)),
        );
        step.insert(
            "selected_action_full".into(),
            json!(params.policies.action(first_argmax(&q_pi)?, 0)),
        );
        steps.push(Value::Object(step));
        if t + 1 < obs.len() && params.algo != Algo::Mmp {
            prior = model.predict_states(&qs, &actions[t]);
        }
        filtered.push(qs);
    }
    let mut out = serde_json::Map::new();
    out.insert("policies".into(), json!(params.policies.to_nested()));
    out.insert("steps".into(), Value::Array(steps));
    if params.algo == Algo::Exact {
        let filt: Vec<Vec<f64>> = filtered.iter().map(|q| q[0].clone()).collect();
        let sm = smooth_filtered(&model, &filt, &actions)?;
        out.insert(
            "smoothing".into(),
            json!({"marginals": sm.marginals, "joints": sm.joints}),
        );
    }
    Ok(Value::Object(out))
}

/// Reads a replay file and runs [`replay_value`].
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Parse`] for malformed JSON, then
/// the errors of [`replay_value`].
pub fn run_replay(path: impl AsRef<std::path::Path>) -> Result<Value> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let doc: Value = serde_json::from_str(&text).map_err(|e| Error::Parse {
        source_name: path.display().to_string(),
        message: format!("malformed JSON: {e}"),
    })?;
    replay_value(&doc)
}
