//! Monte-Carlo policy evaluation throughput: sampled trajectories per second on
//! the mountain car and the linear-Gaussian model, with rayon pools of 1 and 2
//! threads (the scaling of `evaluate_all`, which runs policies in parallel).
//!
//! Run: `cargo bench --bench monte_carlo` (criterion reports `thrpt` in
//! trajectories/s; "sampling" is ancestral sampling alone, the other rows are
//! whole evaluations including the estimator and its standard errors).

#[path = "../examples/common/mountain_car.rs"]
mod mountain_car;

use actinf::belief::Gaussian;
use actinf::generative::GenerativeModel;
use actinf::generative::gaussian::LinearGaussian;
use actinf::planning::PolicyEvaluator;
use actinf::planning::gaussian_efe::GaussianPreference;
use actinf::planning::monte_carlo::{
    MomentMatched, MonteCarloConfig, SampleBased, sample_trajectories,
};
use actinf::planning::policies::{ActionPlan, action_grid};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::{DMatrix, DVector, dmatrix, dvector};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Duration;

const POLICIES: usize = 16;
const SAMPLES: usize = 100;

fn linear_gaussian() -> LinearGaussian {
    LinearGaussian::new(
        dmatrix![1.0, 0.1; 0.0, 0.95],
        dmatrix![0.0; 0.1],
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2) * 1e-3,
        DMatrix::identity(2, 2) * 1e-2,
        Gaussian::new(dvector![0.0, 0.0], DMatrix::identity(2, 2) * 0.1).unwrap(),
    )
    .unwrap()
}

fn bench_model<M>(
    c: &mut Criterion,
    name: &str,
    model: &M,
    plans: &[ActionPlan<DVector<f64>>],
    pref_state: Gaussian,
    sample_based: Option<&(dyn Fn(usize) -> usize + Sync)>,
) where
    M: actinf::generative::SampleModel<
            State = DVector<f64>,
            Action = DVector<f64>,
            Observation = DVector<f64>,
            Belief = Gaussian,
        > + actinf::generative::StateVector
        + actinf::generative::ObservationVector
        + Sync,
    MomentMatched: PolicyEvaluator<M, Policy = ActionPlan<DVector<f64>>>,
{
    let belief = model.prior();
    let horizon = plans[0].len();
    let mut g = c.benchmark_group(format!("{name}/H{horizon}/N{SAMPLES}/P{}", plans.len()));
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements((plans.len() * SAMPLES) as u64));
    let mm = MomentMatched::new(
        MonteCarloConfig::new(SAMPLES, 1),
        GaussianPreference::States(pref_state),
    );
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_with_input(BenchmarkId::new("sampling", threads), &threads, |b, _| {
            b.iter(|| {
                pool.install(|| {
                    plans
                        .par_iter()
                        .enumerate()
                        .map(|(i, p)| {
                            let mut rng = MonteCarloConfig::new(SAMPLES, 1).rng(i as u64);
                            sample_trajectories(model, &belief, p.actions(), SAMPLES, &mut rng)
                                .unwrap()
                                .states
                                .len()
                        })
                        .sum::<usize>()
                })
            })
        });
        g.bench_with_input(
            BenchmarkId::new("moment_matched", threads),
            &threads,
            |b, _| {
                b.iter(|| {
                    pool.install(|| black_box(mm.evaluate_all(model, &belief, plans).unwrap()))
                })
            },
        );
        if let Some(sb) = sample_based {
            g.bench_with_input(
                BenchmarkId::new("sample_based", threads),
                &threads,
                |b, _| b.iter(|| pool.install(|| black_box(sb(0)))),
            );
        }
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    let car = mountain_car::standard_model();
    let car_plans = action_grid(&[-2.0], &[2.0], POLICIES, 30).unwrap();
    let car_goal = Gaussian::new(
        dvector![0.5, 0.0],
        DMatrix::from_diagonal(&dvector![1e-2, 1.0]),
    )
    .unwrap();
    bench_model(c, "mountain_car", &car, &car_plans, car_goal, None);
    let lg = linear_gaussian();
    let lg_plans = action_grid(&[-1.0], &[1.0], POLICIES, 10).unwrap();
    let lg_goal = Gaussian::new(dvector![1.0, 0.0], DMatrix::identity(2, 2)).unwrap();
    let sb = SampleBased::new(MonteCarloConfig::new(SAMPLES, 1), lg_goal.clone());
    let belief = lg.prior();
    let run_sb = |_: usize| sb.evaluate_all(&lg, &belief, &lg_plans).unwrap().len();
    bench_model(c, "linear_gaussian", &lg, &lg_plans, lg_goal, Some(&run_sb));
}

criterion_group!(monte_carlo, benches);
criterion_main!(monte_carlo);
