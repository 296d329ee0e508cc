//! The `params` object of a replay file ([`ReplayParams`]).

use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::json::{usize_from_json, usize_list_from_json};
use crate::planning::discrete::{EfeOptions, ParamInfoGainForm, Policies, UtilityForm};
use serde_json::{Map, Value};

/// A parse error of the replay document.
pub(crate) fn perr(msg: String) -> Error {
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

/// Parsed `params` of a replay file (defaults = pymdp 1.x's `Agent`).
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

fn get_bool(p: &Map<String, Value>, k: &str, default: bool) -> Result<bool> {
    match p.get(k) {
        None | Some(Value::Null) => Ok(default),
        Some(Value::Bool(b)) => Ok(*b),
        Some(v) => Err(perr(format!("params.{k}: expected true/false, found {v}"))),
    }
}

fn get_f64(p: &Map<String, Value>, k: &str, default: f64) -> Result<f64> {
    match p.get(k) {
        None | Some(Value::Null) => Ok(default),
        Some(v) => v
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| perr(format!("params.{k}: expected a finite number, found {v}"))),
    }
}

/// `params.policies` (explicit list) or the enumeration for `params.policy_len` (1).
fn parse_policies(p: &Map<String, Value>, model: &DiscreteModel) -> Result<Policies> {
    match p.get("policies").filter(|x| !x.is_null()) {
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
                    .map(|(t, s)| usize_list_from_json(s, &format!("params.policies[{i}][{t}]")))
                    .collect();
                nested.push(steps?);
            }
            Policies::from_list(&nested, &model.num_controls)
        }
        Some(other) => Err(perr(format!(
            "params.policies: expected a list, found {other}"
        ))),
        None => {
            let len = match p.get("policy_len").filter(|x| !x.is_null()) {
                Some(x) => usize_from_json(x, "params.policy_len")?,
                None => 1,
            };
            Policies::enumerate(&model.num_controls, len)
        }
    }
}

/// `params.inference`: algorithm, sweeps and mmp window (`fpi`, 16, full history).
fn parse_inference(p: &Map<String, Value>) -> Result<(Algo, usize, Option<usize>)> {
    let inf = match p.get("inference").filter(|x| !x.is_null()) {
        None => return Ok((Algo::Fpi, 16, None)),
        Some(Value::Object(inf)) => inf,
        Some(other) => {
            return Err(perr(format!(
                "params.inference: expected an object, found {other}"
            )));
        }
    };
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
    Ok((algo, num_iter, horizon))
}

/// The `use_*` flags and the `utility` / `param_info_gain` forms.
fn parse_efe(p: &Map<String, Value>) -> Result<EfeOptions> {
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
    Ok(EfeOptions {
        use_utility: get_bool(p, "use_utility", true)?,
        use_states_info_gain: get_bool(p, "use_states_info_gain", true)?,
        use_param_info_gain: get_bool(p, "use_param_info_gain", false)?,
        utility,
        param_info_gain,
    })
}

impl ReplayParams {
    /// Parses `params` against a model (see [`super::replay`] for the keys).
    ///
    /// # Errors
    /// [`Error::Parse`] / [`Error::OutOfRange`] naming the offending key or index.
    pub fn from_json(v: Option<&Value>, model: &DiscreteModel) -> Result<Self> {
        let empty = Map::new();
        let p = match v {
            None | Some(Value::Null) => &empty,
            Some(Value::Object(o)) => o,
            Some(other) => return Err(perr(format!("params: expected an object, found {other}"))),
        };
        let policies = parse_policies(p, model)?;
        let (algo, num_iter, inference_horizon) = parse_inference(p)?;
        let efe = parse_efe(p)?;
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
