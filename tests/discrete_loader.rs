//! The pymdp-compatible model loader: targeted bad inputs give typed errors naming the
//! array, index and value; random mutations of a valid model never panic.

use actinf::Error;
use actinf::generative::discrete::DiscreteModel;
use proptest::prelude::*;
use serde_json::{Value, json};

/// A two-factor model with sparse dependencies, one uncontrolled factor and pA/pB.
fn valid() -> Value {
    json!({
        "num_states": [2, 3],
        "num_obs": [2, 3],
        "num_controls": [2, 1],
        "A": [
            [[0.9, 0.2], [0.1, 0.8]],
            [[[0.5, 0.2, 0.1], [0.5, 0.2, 0.1]], [[0.25, 0.4, 0.1], [0.25, 0.4, 0.8]], [[0.25, 0.4, 0.8], [0.25, 0.4, 0.1]]]
        ],
        "A_dependencies": [[0], [0, 1]],
        "B": [
            [[[1.0, 0.0], [0.0, 1.0]], [[0.0, 1.0], [1.0, 0.0]]],
            [[[0.0], [0.0], [1.0]], [[1.0], [0.0], [0.0]], [[0.0], [1.0], [0.0]]]
        ],
        "B_dependencies": [[0], [1]],
        "C": [[0.0, 1.0], [0.0, 0.0, -1.0]],
        "D": [[0.5, 0.5], [1.0, 0.0, 0.0]],
        "pA": [
            [[9.0, 2.0], [1.0, 8.0]],
            [[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]], [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]], [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]]
        ]
    })
}

fn err_text(v: &Value) -> String {
    match DiscreteModel::from_json_value(v) {
        Ok(_) => panic!("expected an error for {v}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn valid_model_loads_and_round_trips() {
    let m = DiscreteModel::from_json_value(&valid()).unwrap();
    assert_eq!(m.num_states, vec![2, 3]);
    assert_eq!(m.num_obs, vec![2, 3]);
    assert_eq!(m.num_controls, vec![2, 1]);
    assert_eq!(m.control_factors(), vec![0]);
    let back = DiscreteModel::from_json_value(&m.to_json()).unwrap();
    assert_eq!(back, m);
}

#[test]
fn defaults_follow_pymdp() {
    let m = DiscreteModel::from_json_str(
        r#"{"A": [[[0.9, 0.1], [0.1, 0.9]]], "B": [[[[1.0], [0.0]], [[0.0], [1.0]]]]}"#,
    )
    .unwrap();
    assert_eq!(m.c[0].data(), &[0.5, 0.5]); // pymdp: C = ones / num_obs
    assert_eq!(m.d[0], vec![0.5, 0.5]);
    assert_eq!(m.a_dependencies, vec![vec![0]]);
    assert_eq!(m.b_dependencies, vec![vec![0]]);
}

#[test]
fn column_not_summing_to_one_names_array_and_column() {
    let mut v = valid();
    v["A"][1][0][1][2] = json!(0.3);
    let e = DiscreteModel::from_json_value(&v).unwrap_err();
    assert!(matches!(e, Error::NotNormalised { .. }), "{e}");
    let s = e.to_string();
    assert!(
        s.contains("A[1]") && s.contains("[.., 1, 2]") && s.contains("1.2"),
        "{s}"
    );
}

#[test]
fn negative_and_non_numeric_entries() {
    let mut v = valid();
    v["B"][0][0][1][0] = json!(-0.5);
    v["B"][0][1][1][0] = json!(1.5);
    let s = err_text(&v);
    assert!(
        s.contains("B[0]") && s.contains("[0, 1, 0]") && s.contains("-0.5"),
        "{s}"
    );
    let mut v = valid();
    v["D"][1][2] = json!("NaN");
    let s = err_text(&v);
    assert!(s.contains("D[1][2]") && s.contains("NaN"), "{s}");
    let mut v = valid();
    v["pA"][0][1][1] = json!(-1.0);
    let s = err_text(&v);
    assert!(s.contains("pA[0]") && s.contains("-1"), "{s}");
}

#[test]
fn wrong_shapes_and_ragged_arrays() {
    let mut v = valid();
    v["A"][0][1] = json!([0.1, 0.8, 0.0]);
    let s = err_text(&v);
    assert!(s.contains("A[0][1]") && s.contains("ragged"), "{s}");
    let mut v = valid();
    v["A_dependencies"] = json!([[0], [1]]);
    let s = err_text(&v);
    assert!(
        s.contains("A[1]") && s.contains("[3, 3]") && s.contains("[3, 2, 3]"),
        "{s}"
    );
    let mut v = valid();
    v["num_obs"] = json!([2, 4]);
    let s = err_text(&v);
    assert!(s.contains("num_obs"), "{s}");
    let mut v = valid();
    v["C"][1] = json!([0.0, 1.0]);
    let s = err_text(&v);
    assert!(s.contains("C[1]"), "{s}");
}

#[test]
fn dependency_index_out_of_range() {
    let mut v = valid();
    v["A_dependencies"] = json!([[0], [0, 2]]);
    let e = DiscreteModel::from_json_value(&v).unwrap_err();
    assert!(
        matches!(
            e,
            Error::OutOfRange {
                index: 2,
                bound: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("A_dependencies[1][1]"));
    let mut v = valid();
    v["B_dependencies"] = json!([[1], [1]]);
    let s = err_text(&v);
    assert!(s.contains("B_dependencies[0]"), "{s}");
}

#[test]
fn malformed_json_is_a_parse_error() {
    let e = DiscreteModel::from_json_str("{\"A\": [[0.5, 0.5]").unwrap_err();
    assert!(matches!(e, Error::Parse { .. }), "{e}");
    let e = DiscreteModel::from_json_str("{\"A\": [[[1.0]]], \"B\": [[[[1.0]]]], \"Q\": 1}")
        .unwrap_err();
    assert!(e.to_string().contains("\"Q\""), "{e}");
    assert!(DiscreteModel::from_json_str("[1, 2]").is_err());
    assert!(DiscreteModel::from_json_str("{\"B\": []}").is_err());
}

/// Every path to a value inside `v`.
fn paths(v: &Value, prefix: &mut Vec<PathStep>, out: &mut Vec<Vec<PathStep>>) {
    out.push(prefix.clone());
    match v {
        Value::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                prefix.push(PathStep::Index(i));
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        Value::Object(map) => {
            for (k, x) in map {
                prefix.push(PathStep::Key(k.clone()));
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

#[derive(Clone, Debug)]
enum PathStep {
    Index(usize),
    Key(String),
}

fn at<'a>(v: &'a mut Value, path: &[PathStep]) -> &'a mut Value {
    let mut cur = v;
    for step in path {
        cur = match step {
            PathStep::Index(i) => &mut cur[*i],
            PathStep::Key(k) => &mut cur[k.as_str()],
        };
    }
    cur
}

fn mutate(v: &mut Value, pick: usize, kind: u8, x: f64) {
    let mut all = Vec::new();
    paths(v, &mut Vec::new(), &mut all);
    let path = all[pick % all.len()].clone();
    let target = at(v, &path);
    match kind % 9 {
        0 => *target = json!(x),
        1 => *target = json!(-x.abs() - 1e-3),
        2 => *target = Value::Null,
        3 => *target = json!("NaN"),
        4 => *target = json!([]),
        5 => {
            if let Value::Array(items) = target {
                if !items.is_empty() {
                    items.remove(pick % items.len());
                }
            }
        }
        6 => {
            if let Value::Array(items) = target {
                let dup = items.first().cloned().unwrap_or(json!(0.0));
                items.push(dup);
            }
        }
        7 => *target = json!((x.abs() * 7.0) as u64),
        _ => *target = json!({"x": x}),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Random structural and numeric mutations give `Ok` or a typed error, never a panic.
    #[test]
    fn mutated_models_never_panic(muts in proptest::collection::vec((0usize..10_000, 0u8..9, -5.0f64..5.0), 1..4)) {
        let mut v = valid();
        for (pick, kind, x) in muts {
            mutate(&mut v, pick, kind, x);
        }
        if let Ok(m) = DiscreteModel::from_json_value(&v) {
            // whatever loaded must satisfy every invariant
            prop_assert!(m.validate().is_ok());
        }
    }

    /// Truncated or byte-flipped JSON text is a parse (or validation) error, never a panic.
    #[test]
    fn corrupted_text_never_panics(cut in 0usize..2000, flip in 0usize..2000, byte in 32u8..127) {
        let text = valid().to_string();
        let mut bytes = text.into_bytes();
        let n = bytes.len();
        bytes[flip % n] = byte;
        bytes.truncate(cut % (n + 1));
        let s = String::from_utf8(bytes).unwrap();
        let _ = DiscreteModel::from_json_str(&s);
    }
}
