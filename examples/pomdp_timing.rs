//! Quick wall-clock timing of `infer_states` / `infer_policies` on the pymdp bench models
//! (`tests/fixtures/bench/*.json`); the criterion bench `benches/pomdp.rs` is the careful
//! measurement. Run: `cargo run --release --example pomdp_timing`.

use actinf::generative::discrete::DiscreteModel;
use actinf::inference::discrete::{FpiOptions, fpi, one_hot};
use actinf::planning::discrete::EfeEvaluator;
use actinf::pymdp::{ReplayParams, infer_policies, infer_policies_with};
use std::time::Instant;

fn main() {
    // optional: a model name to time only that one (e.g. under `perf stat`)
    let only: Option<String> = std::env::args().nth(1);
    for name in ["tmaze", "grid5x5", "random_2x20"] {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let path = format!(
            "{}/tests/fixtures/bench/{name}.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).expect("bench model"))
                .expect("json");
        let model = DiscreteModel::from_json_value(&doc["model"]).expect("model");
        let params = ReplayParams::from_json(doc.get("params"), &model).expect("params");
        let obs: Vec<usize> = doc["observations"][0]
            .as_array()
            .expect("obs")
            .iter()
            .map(|v| v.as_u64().expect("index") as usize)
            .collect();
        let o = one_hot(&model, &obs).expect("obs");
        let opts = FpiOptions {
            num_iter: params.num_iter,
            df_tol: None,
        };
        let reps = 200;
        let t0 = Instant::now();
        let mut qs = Vec::new();
        for _ in 0..reps {
            qs = fpi(&model, &o, &model.d, &opts).expect("fpi").belief;
        }
        let ts = t0.elapsed().as_secs_f64() / reps as f64;
        let t0 = Instant::now();
        let mut best = f64::INFINITY;
        for _ in 0..reps {
            let t1 = Instant::now();
            std::hint::black_box(
                infer_policies(&model, &qs, &params.policies, params.efe, params.gamma)
                    .expect("policies"),
            );
            best = best.min(t1.elapsed().as_secs_f64());
        }
        let tp = t0.elapsed().as_secs_f64() / reps as f64;
        let ev = EfeEvaluator::new(&model, params.efe).expect("evaluator");
        let mut best_reuse = f64::INFINITY;
        for _ in 0..reps {
            let t1 = Instant::now();
            std::hint::black_box(
                infer_policies_with(&ev, &qs, &params.policies, params.gamma).expect("policies"),
            );
            best_reuse = best_reuse.min(t1.elapsed().as_secs_f64());
        }
        println!(
            "{name:12} infer_states {:8.1} µs | infer_policies ({} policies): mean {:8.1} µs, best {:8.1} µs, best with a reused evaluator {:8.1} µs",
            ts * 1e6,
            params.policies.len(),
            tp * 1e6,
            best * 1e6,
            best_reuse * 1e6
        );
    }
}
