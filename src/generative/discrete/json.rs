//! pymdp-compatible JSON for [`DiscreteModel`].
//!
//! The format uses pymdp's names and axis conventions, all arrays as plain nested lists
//! (what `np.ndarray.tolist()` produces):
//!
//! ```json
//! {"A": [[[0.9, 0.1], [0.1, 0.9]]],          // list over modalities, each [o, s_deps...]
//!  "B": [[[[1, 0], [0, 1]], [[0, 1], [1, 0]]]],  // list over factors, each [s', s_deps..., u]
//!  "C": [[0.0, 1.0]], "D": [[0.5, 0.5]],
//!  "A_dependencies": [[0]], "B_dependencies": [[0]]}
//! ```
//!
//! Optional keys: `num_states`, `num_obs`, `num_controls` (checked against the arrays
//! when present), `C`, `D`, `E`, `pA`, `pB`, `pD`, `A_dependencies`, `B_dependencies`.
//! The walk is over a `serde_json::Value`, so every error names the array, the index
//! and the offending value, and no input can make it panic.
//!
//! ```
//! use actinf::generative::discrete::DiscreteModel;
//! let m = DiscreteModel::from_json_str(
//!     r#"{"A": [[[0.9, 0.1], [0.1, 0.9]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]]}"#,
//! ).unwrap();
//! assert_eq!(m.num_states, vec![2]);
//! assert_eq!(m.num_controls, vec![1]);
//! let bad = DiscreteModel::from_json_str(r#"{"A": [[[0.9, 0.2], [0.1, 0.9]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]]}"#);
//! assert!(bad.unwrap_err().to_string().contains("A[0]"));
//! ```

use super::model::{DiscreteModel, ModelSpec};
use super::tensor::Tensor;
use crate::error::{Error, Result};
use serde_json::Value;

const SRC: &str = "model JSON";

fn parse_err(msg: String) -> Error {
    Error::Parse {
        source_name: SRC.into(),
        message: msg,
    }
}

/// Parses a nested list of numbers into a [`Tensor`]; `name` is used in errors
/// (e.g. `"A[1]"`), which name the exact path of a bad element.
///
/// # Errors
/// [`Error::Parse`] for non-numeric or ragged input, naming the path.
pub fn tensor_from_json(v: &Value, name: &str) -> Result<Tensor> {
    // Shape from the first-element chain.
    let mut shape = Vec::new();
    let mut cur = v;
    while let Value::Array(items) = cur {
        shape.push(items.len());
        if shape.len() > 32 {
            return Err(parse_err(format!("{name}: more than 32 nested levels")));
        }
        match items.first() {
            Some(first) => cur = first,
            None => break,
        }
    }
    let total: usize = shape
        .iter()
        .try_fold(1usize, |acc, &n| acc.checked_mul(n))
        .ok_or_else(|| parse_err(format!("{name}: too large")))?;
    let mut data = Vec::with_capacity(total);
    let mut path = Vec::new();
    fill(v, &shape, 0, name, &mut path, &mut data)?;
    Tensor::new(shape, data)
}

fn fill(
    v: &Value,
    shape: &[usize],
    level: usize,
    name: &str,
    path: &mut Vec<usize>,
    out: &mut Vec<f64>,
) -> Result<()> {
    let here = || {
        format!(
            "{name}{}",
            path.iter().map(|i| format!("[{i}]")).collect::<String>()
        )
    };
    if level == shape.len() {
        return match v {
            Value::Number(n) => {
                let x = n.as_f64().ok_or_else(|| {
                    parse_err(format!(
                        "{}: number {n} is not representable as f64",
                        here()
                    ))
                })?;
                out.push(x);
                Ok(())
            }
            Value::Array(_) => Err(parse_err(format!(
                "{}: ragged array (expected a number at depth {level}, found a list)",
                here()
            ))),
            other => Err(parse_err(format!(
                "{}: expected a number, found {}",
                here(),
                short(other)
            ))),
        };
    }
    let Value::Array(items) = v else {
        return Err(parse_err(format!(
            "{}: ragged array (expected a list of length {}, found {})",
            here(),
            shape[level],
            short(v)
        )));
    };
    if items.len() != shape[level] {
        return Err(parse_err(format!(
            "{}: ragged array (expected length {}, found {})",
            here(),
            shape[level],
            items.len()
        )));
    }
    for (i, item) in items.iter().enumerate() {
        path.push(i);
        fill(item, shape, level + 1, name, path, out)?;
        path.pop();
    }
    Ok(())
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 40 {
        format!(
            "{}…",
            &s[..s.char_indices().nth(40).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s
    }
}

/// Parses a JSON list of tensors (pymdp's list-over-modalities / factors).
///
/// # Errors
/// [`Error::Parse`] naming the key and index.
pub fn tensor_list_from_json(v: &Value, key: &str) -> Result<Vec<Tensor>> {
    let Value::Array(items) = v else {
        return Err(parse_err(format!(
            "{key}: expected a list (one array per modality/factor), found {}",
            short(v)
        )));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, x)| tensor_from_json(x, &format!("{key}[{i}]")))
        .collect()
}

fn vector_list(v: &Value, key: &str) -> Result<Vec<Vec<f64>>> {
    let ts = tensor_list_from_json(v, key)?;
    ts.into_iter()
        .enumerate()
        .map(|(i, t)| {
            if t.ndim() != 1 {
                Err(Error::Shape {
                    what: format!("{key}[{i}]"),
                    expected: "a 1-d list".into(),
                    found: format!("{:?}", t.shape()),
                })
            } else {
                Ok(t.into_data())
            }
        })
        .collect()
}

/// Parses a non-negative integer.
///
/// # Errors
/// [`Error::Parse`] naming `what`.
pub fn usize_from_json(v: &Value, what: &str) -> Result<usize> {
    match v {
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                usize::try_from(u).map_err(|_| parse_err(format!("{what}: {u} too large")))
            } else if let Some(x) = n
                .as_f64()
                .filter(|x| x.fract() == 0.0 && *x >= 0.0 && *x < 9.0e15)
            {
                Ok(x as usize)
            } else {
                Err(parse_err(format!(
                    "{what}: expected a non-negative integer, found {n}"
                )))
            }
        }
        other => Err(parse_err(format!(
            "{what}: expected a non-negative integer, found {}",
            short(other)
        ))),
    }
}

/// Parses a list of non-negative integers.
///
/// # Errors
/// [`Error::Parse`] naming `what` and the index.
pub fn usize_list_from_json(v: &Value, what: &str) -> Result<Vec<usize>> {
    let Value::Array(items) = v else {
        return Err(parse_err(format!(
            "{what}: expected a list of integers, found {}",
            short(v)
        )));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, x)| usize_from_json(x, &format!("{what}[{i}]")))
        .collect()
}

fn deps_from_json(v: &Value, key: &str) -> Result<Vec<Vec<usize>>> {
    let Value::Array(items) = v else {
        return Err(parse_err(format!(
            "{key}: expected a list of lists of factor indices, found {}",
            short(v)
        )));
    };
    items
        .iter()
        .enumerate()
        .map(|(i, x)| usize_list_from_json(x, &format!("{key}[{i}]")))
        .collect()
}

const KNOWN_KEYS: &[&str] = &[
    "num_states",
    "num_obs",
    "num_controls",
    "A",
    "B",
    "C",
    "D",
    "E",
    "pA",
    "pB",
    "pD",
    "A_dependencies",
    "B_dependencies",
];

impl DiscreteModel {
    /// Builds a model from a parsed pymdp-style JSON object (see the module docs).
    ///
    /// # Errors
    /// [`Error::Parse`] for malformed structure, otherwise the validation errors of
    /// [`DiscreteModel::new`]; all name the array, index and value.
    pub fn from_json_value(v: &Value) -> Result<Self> {
        let Value::Object(obj) = v else {
            return Err(parse_err(format!(
                "expected a JSON object with keys A, B, ..., found {}",
                short(v)
            )));
        };
        if let Some(k) = obj.keys().find(|k| !KNOWN_KEYS.contains(&k.as_str())) {
            return Err(parse_err(format!(
                "unknown key {k:?} (known: {})",
                KNOWN_KEYS.join(", ")
            )));
        }
        let get = |k: &str| obj.get(k).filter(|x| !x.is_null());
        let a = tensor_list_from_json(
            get("A").ok_or_else(|| parse_err("missing key \"A\"".into()))?,
            "A",
        )?;
        let b = tensor_list_from_json(
            get("B").ok_or_else(|| parse_err("missing key \"B\"".into()))?,
            "B",
        )?;
        let spec = ModelSpec {
            a,
            b,
            c: get("C")
                .map(|x| tensor_list_from_json(x, "C"))
                .transpose()?,
            d: get("D").map(|x| vector_list(x, "D")).transpose()?,
            e: get("E")
                .map(|x| {
                    let t = tensor_from_json(x, "E")?;
                    if t.ndim() != 1 {
                        return Err(Error::Shape {
                            what: "E".into(),
                            expected: "a 1-d list".into(),
                            found: format!("{:?}", t.shape()),
                        });
                    }
                    Ok(t.into_data())
                })
                .transpose()?,
            pa: get("pA")
                .map(|x| tensor_list_from_json(x, "pA"))
                .transpose()?,
            pb: get("pB")
                .map(|x| tensor_list_from_json(x, "pB"))
                .transpose()?,
            pd: get("pD").map(|x| vector_list(x, "pD")).transpose()?,
            a_dependencies: get("A_dependencies")
                .map(|x| deps_from_json(x, "A_dependencies"))
                .transpose()?,
            b_dependencies: get("B_dependencies")
                .map(|x| deps_from_json(x, "B_dependencies"))
                .transpose()?,
        };
        let model = DiscreteModel::new(spec)?;
        for (key, have) in [
            ("num_states", &model.num_states),
            ("num_obs", &model.num_obs),
            ("num_controls", &model.num_controls),
        ] {
            if let Some(x) = get(key) {
                let given = usize_list_from_json(x, key)?;
                if &given != have {
                    return Err(Error::Shape {
                        what: key.into(),
                        expected: format!("{have:?} (from the arrays)"),
                        found: format!("{given:?}"),
                    });
                }
            }
        }
        Ok(model)
    }

    /// Parses a JSON string (see [`DiscreteModel::from_json_value`]).
    ///
    /// # Errors
    /// [`Error::Parse`] for malformed JSON (with line and column), then validation errors.
    pub fn from_json_str(s: &str) -> Result<Self> {
        let v: Value =
            serde_json::from_str(s).map_err(|e| parse_err(format!("malformed JSON: {e}")))?;
        Self::from_json_value(&v)
    }

    /// The model as pymdp-style JSON (round-trips through [`DiscreteModel::from_json_value`]).
    pub fn to_json(&self) -> Value {
        let list = |ts: &[Tensor]| Value::Array(ts.iter().map(Tensor::to_json).collect());
        let mut obj = serde_json::Map::new();
        obj.insert("num_states".into(), serde_json::json!(self.num_states));
        obj.insert("num_obs".into(), serde_json::json!(self.num_obs));
        obj.insert("num_controls".into(), serde_json::json!(self.num_controls));
        obj.insert("A".into(), list(&self.a));
        obj.insert("B".into(), list(&self.b));
        obj.insert("C".into(), list(&self.c));
        obj.insert("D".into(), serde_json::json!(self.d));
        if let Some(e) = &self.e {
            obj.insert("E".into(), serde_json::json!(e));
        }
        if let Some(pa) = &self.pa {
            obj.insert("pA".into(), list(pa));
        }
        if let Some(pb) = &self.pb {
            obj.insert("pB".into(), list(pb));
        }
        if let Some(pd) = &self.pd {
            obj.insert("pD".into(), serde_json::json!(pd));
        }
        obj.insert(
            "A_dependencies".into(),
            serde_json::json!(self.a_dependencies),
        );
        obj.insert(
            "B_dependencies".into(),
            serde_json::json!(self.b_dependencies),
        );
        Value::Object(obj)
    }
}
