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
//! `qs_t` ([`infer_policies_with`]), then `prior_{t+1} = B(actions_t) · qs_t`.
//!
//! Output: `{"policies": …, "steps": [{"qs", "free_energy", "vfe_components", "neg_efe",
//! "q_pi", "efe", "action_marginals", "action_probs_marginal", "policy_probs_full",
//! "selected_action_full", "selected_action_marginal"[, "qs_window", "free_energy_t"]}]
//! [, "smoothing": {"marginals", "joints"}]}`. `vfe_components` splits the complexity of
//! the [`FreeEnergy`] ledger as pymdp's `calc_vfe` does (`neg_entropy`,
//! `prior_cross_entropy`, `transition_cross_entropy`). `neg_efe` is pymdp's score (= −G);
//! each `efe` entry is the generic [`Efe`] ledger (`param_info_gain` = novelty, `risk` the
//! KL risk, `log_partition`) with `neg_efe` and `efe` = G.

pub use super::params::{Algo, ReplayParams};

use super::control::{
    action_marginals, first_argmax, infer_policies_with, neg_efe, precision_weighted,
};
use super::params::perr;
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::json::{tensor_from_json, usize_from_json, usize_list_from_json};
use crate::inference::FreeEnergy;
use crate::inference::discrete::likelihood::{cross_entropy, neg_entropy};
use crate::inference::discrete::mmp::transition_cross_entropy;
use crate::inference::discrete::{FpiOptions, fpi, mmp, smooth_filtered, validate_observation};
use crate::planning::discrete::EfeEvaluator;
use crate::planning::{Efe, PolicyPosterior};
use serde_json::{Map, Value, json};

/// A parsed replay document.
struct Replay {
    model: DiscreteModel,
    params: ReplayParams,
    obs: Vec<Vec<Vec<f64>>>,
    actions: Vec<Vec<usize>>,
}

/// Prefixes the `what` of a shape or value error with `observations[t]`.
fn at_step(e: Error, t: usize) -> Error {
    match e {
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
    validate_observation(model, &out).map_err(|e| at_step(e, t))?;
    Ok(out)
}

/// Model, params, observations and actions of a replay document, checked against each
/// other.
fn parse_replay(doc: &Value) -> Result<Replay> {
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
    let replay = Replay {
        model,
        params,
        obs,
        actions,
    };
    check_replay(&replay)?;
    Ok(replay)
}

/// One fewer action than observations, actions in range, `exact` only for one factor,
/// `E` of one entry per policy.
fn check_replay(r: &Replay) -> Result<()> {
    let (model, params) = (&r.model, &r.params);
    if r.actions.len() + 1 != r.obs.len() {
        return Err(Error::Shape {
            what: "actions".into(),
            expected: format!("{} steps (one fewer than observations)", r.obs.len() - 1),
            found: format!("{}", r.actions.len()),
        });
    }
    for (t, a) in r.actions.iter().enumerate() {
        model.check_action(&format!("actions[{t}]"), a)?;
    }
    if params.algo == Algo::Exact
        && (model.num_factors() != 1
            || model.b_dependencies != vec![vec![0]]
            || model.a_dependencies.iter().any(|d| d != &vec![0]))
    {
        return Err(Error::Config("inference algo \"exact\" needs one hidden factor with B_dependencies [[0]] and A_dependencies [[0], …]".into()));
    }
    if let Some(e) = &model.e
        && e.len() != params.policies.len()
    {
        return Err(Error::Shape {
            what: "E".into(),
            expected: format!("{} entries (one per policy)", params.policies.len()),
            found: format!("{}", e.len()),
        });
    }
    Ok(())
}

/// pymdp's `calc_vfe` components of a ledger: the complexity split into the negative
/// entropy and the prior and transition cross-entropies.
fn vfe_json(fe: &FreeEnergy, neg_entropy: f64, prior_ce: f64, transition_ce: f64) -> Value {
    json!({"neg_entropy": neg_entropy, "prior_cross_entropy": prior_ce, "transition_cross_entropy": transition_ce, "accuracy": fe.accuracy, "complexity": fe.complexity})
}

fn efe_json(e: &Efe) -> Value {
    json!({
        "utility": e.utility, "state_info_gain": e.state_info_gain, "param_info_gain": e.novelty,
        "risk": e.risk, "ambiguity": e.ambiguity, "log_partition": e.log_partition,
        "neg_efe": e.neg_efe(), "efe": e.total()
    })
}

/// `qs_t` by the replay's algorithm, with its free-energy entries written to `step`.
fn infer_step(
    r: &Replay,
    t: usize,
    prior: &[Vec<f64>],
    step: &mut Map<String, Value>,
) -> Result<Vec<Vec<f64>>> {
    let (model, params) = (&r.model, &r.params);
    if params.algo != Algo::Mmp {
        let opts = FpiOptions {
            num_iter: params.num_iter,
            df_tol: None,
        };
        let post = fpi(model, &r.obs[t], prior, &opts)?;
        let qs = post.belief;
        let fe = post.free_energy;
        step.insert("free_energy".into(), json!(fe.total()));
        let components = vfe_json(&fe, neg_entropy(&qs), cross_entropy(&qs, prior), 0.0);
        step.insert("vfe_components".into(), components);
        return Ok(qs);
    }
    let start = params
        .inference_horizon
        .map_or(0, |h| (t + 1).saturating_sub(h));
    let acts = &r.actions[start..t];
    let post = mmp(model, &r.obs[start..=t], acts, &model.d, params.num_iter)?;
    let window = &post.qs;
    let neg: f64 = window.iter().map(|q| neg_entropy(q)).sum();
    let transition: f64 = (1..window.len())
        .map(|k| transition_cross_entropy(model, &window[k], &window[k - 1], &acts[k - 1]))
        .sum();
    let prior_ce = cross_entropy(&window[0], &model.d);
    step.insert("free_energy".into(), json!(post.free_energy()));
    step.insert(
        "vfe_components".into(),
        vfe_json(&post.free_energy_ledger(), neg, prior_ce, transition),
    );
    let f_t: Vec<f64> = post.free_energy_t.iter().map(FreeEnergy::total).collect();
    step.insert("free_energy_t".into(), json!(f_t));
    step.insert("qs_window".into(), json!(window));
    Ok(window.last().expect("non-empty window").clone())
}

/// The policy and action entries of one step.
fn policy_step(
    r: &Replay,
    qs: &[Vec<f64>],
    post: &PolicyPosterior,
    step: &mut Map<String, Value>,
) -> Result<()> {
    let (model, params) = (&r.model, &r.params);
    let q_pi = &post.q_pi;
    let marginals = action_marginals(q_pi, &params.policies, &model.num_controls);
    let probs_marginal: Vec<Vec<f64>> = marginals
        .iter()
        .map(|m| precision_weighted(m, params.alpha))
        .collect();
    let selected_marginal: Vec<usize> = marginals
        .iter()
        .map(|m| first_argmax(m))
        .collect::<Result<_>>()?;
    step.insert("qs".into(), json!(qs));
    step.insert("neg_efe".into(), json!(neg_efe(post)));
    step.insert("q_pi".into(), json!(q_pi));
    let efe: Vec<Value> = post.efe.iter().map(efe_json).collect();
    step.insert("efe".into(), Value::Array(efe));
    step.insert("action_probs_marginal".into(), json!(probs_marginal));
    step.insert("selected_action_marginal".into(), json!(selected_marginal));
    step.insert("action_marginals".into(), json!(marginals));
    step.insert(
        "policy_probs_full".into(),
        json!(precision_weighted(q_pi, params.alpha)),
    );
    step.insert(
        "selected_action_full".into(),
        json!(params.policies.action(first_argmax(q_pi)?, 0)),
    );
    Ok(())
}

/// Runs the replay protocol on a parsed replay document.
///
/// # Errors
/// Typed errors for a malformed model, params, observations or actions (naming the
/// array, index and value).
pub fn replay_value(doc: &Value) -> Result<Value> {
    let r = parse_replay(doc)?;
    let (model, params) = (&r.model, &r.params);
    let evaluator = EfeEvaluator::new(model, params.efe)?;
    let mut prior = model.d.clone();
    let mut steps = Vec::with_capacity(r.obs.len());
    let mut filtered = Vec::new();
    for t in 0..r.obs.len() {
        let mut step = Map::new();
        let qs = infer_step(&r, t, &prior, &mut step)?;
        let post = infer_policies_with(&evaluator, &qs, &params.policies, params.gamma)?;
        policy_step(&r, &qs, &post, &mut step)?;
        steps.push(Value::Object(step));
        if t + 1 < r.obs.len() && params.algo != Algo::Mmp {
            prior = model.predict_states(&qs, &r.actions[t]);
        }
        filtered.push(qs);
    }
    let mut out = Map::new();
    out.insert("policies".into(), json!(params.policies.to_nested()));
    out.insert("steps".into(), Value::Array(steps));
    if params.algo == Algo::Exact {
        let filt: Vec<Vec<f64>> = filtered.iter().map(|q| q[0].clone()).collect();
        let sm = smooth_filtered(model, &filt, &r.actions)?;
        out.insert(
            "smoothing".into(),
            json!({"marginals": sm.marginals, "joints": sm.joints}),
        );
    }
    Ok(Value::Object(out))
}
