//! Criterion benchmarks of the discrete engine on the pymdp bench models
//! (`tests/fixtures/bench/*.json`, written by `scripts/bench_pymdp.py`): one
//! `infer_states` (FPI at the first observation, prior D) and one `infer_policies`
//! (EFE of every policy + posterior) per model.

use actinf::generative::discrete::DiscreteModel;
use actinf::inference::discrete::{FpiOptions, fpi, one_hot};
use actinf::planning::discrete::replay::ReplayParams;
use actinf::planning::discrete::{EfeEvaluator, infer_policies};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn load(name: &str) -> (DiscreteModel, ReplayParams, Vec<usize>) {
    let path = format!(
        "{}/tests/fixtures/bench/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let model = DiscreteModel::from_json_value(&doc["model"]).unwrap();
    let params = ReplayParams::from_json(doc.get("params"), &model).unwrap();
    let obs: Vec<usize> = doc["observations"][0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    (model, params, obs)
}

fn bench(c: &mut Criterion) {
    for name in ["tmaze", "grid5x5", "random_2x20"] {
        let (model, params, obs) = load(name);
        let o = one_hot(&model, &obs).unwrap();
        let opts = FpiOptions {
            num_iter: params.num_iter,
            df_tol: None,
        };
        c.bench_function(&format!("{name}/infer_states"), |b| {
            b.iter(|| fpi(black_box(&model), black_box(&o), &model.d, &opts).unwrap())
        });
        let qs = fpi(&model, &o, &model.d, &opts).unwrap().qs;
        c.bench_function(
            &format!("{name}/infer_policies ({} policies)", params.policies.len()),
            |b| {
                b.iter(|| {
                    infer_policies(
                        black_box(&model),
                        black_box(&qs),
                        &params.policies,
                        params.efe,
                        params.gamma,
                    )
                    .unwrap()
                })
            },
        );
        // the agent-loop case: the evaluator (H(A), Dirichlet weights, ln softmax C) is built
        // once per model and reused until the model is learned
        let ev = EfeEvaluator::new(&model, params.efe).unwrap();
        c.bench_function(&format!("{name}/infer_policies, reused evaluator"), |b| {
            b.iter(|| {
                ev.infer(black_box(&qs), &params.policies, params.gamma)
                    .unwrap()
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
