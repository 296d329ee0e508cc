//! Criterion benchmark of the discrete engine's hot calls (`infer_states`,
//! `infer_policies`) on the bench models of `tests/fixtures/bench`; the same code backs
//! `actinf bench pomdp`, which also runs pymdp side by side.

use actinf::generative::discrete::traits::vecs_to_belief;
use actinf::pymdp::{BENCH_MODELS, BenchCase};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bench");
    for name in BENCH_MODELS {
        let case = BenchCase::load(&dir, name).expect("bench model");
        let qs = case.infer_states().expect("infer_states");
        c.bench_function(&format!("{name}/infer_states"), |b| {
            b.iter(|| black_box(case.infer_states().unwrap()))
        });
        c.bench_function(&format!("{name}/infer_policies_cold"), |b| {
            b.iter(|| black_box(case.infer_policies(&qs).unwrap()))
        });
        let ev = case.evaluator().expect("evaluator");
        c.bench_function(&format!("{name}/infer_policies"), |b| {
            b.iter(|| black_box(case.infer_policies_with(&ev, &qs).unwrap()))
        });
        let planner = case.planner();
        let belief = vecs_to_belief(&qs).expect("belief");
        c.bench_function(&format!("{name}/infer_policies_planner"), |b| {
            b.iter(|| black_box(case.infer_policies_planner(&planner, &belief).unwrap()))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
