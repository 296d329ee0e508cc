//! Navigation hot paths of paper 003 (issue 7, "Speed"), each next to its
//! reference measured side by side:
//!
//! * one pose-cell update at 61 × 61 × 36 (`PoseCells::step`, the box-confined
//!   separable path, vs `PoseCells::step_reference`, the full-grid 3-D-kernel
//!   implementation); target ≤ 1 ms;
//! * relaxation of 5000 links × 20 passes: the optimised link-by-link kernel
//!   (`relax_links`, Gauss–Seidel) vs `relax_links_reference`, the
//!   all-at-once kernel (`relax_links_jacobi`), and the experience map's
//!   `relax` with either schedule, which also gathers the poses and links out
//!   of petgraph; target ≤ 0.5 ms;
//! * localisation `Q(l | s, p)` against 10⁴ nodes with 32-d states; target ≤ 1 ms.
//!
//! Run: `cargo bench --bench navigation` (criterion prints the time per call).

use actinf::generative::location::{
    ExperienceConfig, ExperienceMap, LocationModel, RelaxationSchedule, StatePose, relax_links,
    relax_links_jacobi, relax_links_reference,
};
use actinf::generative::pose::{PoseCellConfig, PoseCells};
use actinf::geometry::{Pose2, Twist};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;
use std::time::Duration;

fn pose_cells(c: &mut Criterion) {
    let mut pc = PoseCells::new(PoseCellConfig::default()).unwrap();
    let twist = Twist::new(0.5, 0.2);
    for _ in 0..20 {
        pc.step(&twist, 0.2, &[]).unwrap();
    }
    let mut g = c.benchmark_group("pose_cells_61x61x36");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    g.bench_function("step", |b| {
        let mut p = pc.clone();
        b.iter(|| black_box(p.step(&twist, 0.2, &[]).unwrap()))
    });
    g.sample_size(10);
    g.bench_function("step_reference", |b| {
        let mut p = pc.clone();
        b.iter(|| black_box(p.step_reference(&twist, 0.2, &[]).unwrap()))
    });
    g.finish();
}

/// A ring of `m` links with noisy odometry (so the loop does not close and
/// every pass moves every pose), and the dead-reckoned poses.
fn ring(m: usize) -> (Vec<Pose2>, Vec<(usize, usize, Pose2)>) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = Normal::new(0.0, 1.0).unwrap();
    let step = 2.0 * std::f64::consts::PI / m as f64;
    let links: Vec<(usize, usize, Pose2)> = (0..m)
        .map(|i| {
            let t = Pose2::new(
                0.1 + 0.01 * n.sample(&mut rng),
                0.002 * n.sample(&mut rng),
                step + 0.001 * n.sample(&mut rng),
            );
            (i, (i + 1) % m, t)
        })
        .collect();
    let mut poses = vec![Pose2::default(); m];
    for i in 1..m {
        poses[i] = poses[i - 1].compose(&links[i - 1].2);
    }
    (poses, links)
}

/// An experience map driven around a ring of `m` frames that closes its loop:
/// `m` nodes and `m` links; tolerance 0 so `relax` always runs every pass.
fn ring_map(m: usize, relax_schedule: RelaxationSchedule) -> ExperienceMap {
    let (_, links) = ring(m);
    let cfg = ExperienceConfig {
        pose_periods: [None; 3],
        relax_tolerance: 0.0,
        relax_loops: 0,
        relax_schedule,
        ..ExperienceConfig::default()
    };
    let mut map = ExperienceMap::new(cfg).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n = Normal::new(0.0, 1.0).unwrap();
    let states: Vec<Vec<f64>> = (0..m)
        .map(|_| (0..8).map(|_| n.sample(&mut rng)).collect())
        .collect();
    for (i, l) in links.iter().enumerate().take(m) {
        let k = i % m;
        map.learn(
            &StatePose {
                state: states[k].clone(),
                pose: [10.0 * k as f64, 0.0, 0.0],
            },
            &l.2,
        )
        .unwrap();
    }
    // back at the first node: the loop-closure link
    map.learn(
        &StatePose {
            state: states[0].clone(),
            pose: [0.0, 0.0, 0.0],
        },
        &links[m - 1].2,
    )
    .unwrap();
    map
}

fn relaxation(c: &mut Criterion) {
    let m = 5000;
    let (poses, links) = ring(m);
    let mut g = c.benchmark_group("relaxation_5000_links_x20");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    g.bench_function("relax_links", |b| {
        b.iter_batched_ref(
            || poses.clone(),
            |p| black_box(relax_links(p, &links, 0.5, 20, 0.0).unwrap()),
            criterion::BatchSize::SmallInput,
        )
    });
    g.bench_function("relax_links_reference", |b| {
        b.iter_batched_ref(
            || poses.clone(),
            |p| black_box(relax_links_reference(p, &links, 0.5, 20, 0.0).unwrap()),
            criterion::BatchSize::SmallInput,
        )
    });
    g.bench_function("relax_links_jacobi", |b| {
        b.iter_batched_ref(
            || poses.clone(),
            |p| black_box(relax_links_jacobi(p, &links, 0.5, 20, 0.0).unwrap()),
            criterion::BatchSize::SmallInput,
        )
    });
    for (name, schedule) in [
        ("experience_map_relax", RelaxationSchedule::GaussSeidel),
        ("experience_map_relax_jacobi", RelaxationSchedule::Jacobi),
    ] {
        let map = ring_map(m, schedule);
        assert!(map.link_count() >= m - 1, "{} links", map.link_count());
        g.bench_function(name, |b| {
            b.iter_batched_ref(
                || map.clone(),
                |mp| black_box(mp.relax(20)),
                criterion::BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

fn localisation(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = Normal::new(0.0, 1.0).unwrap();
    let cfg = ExperienceConfig {
        pose_periods: [None; 3],
        ..ExperienceConfig::default()
    };
    let mut map = ExperienceMap::new(cfg).unwrap();
    for i in 0..10_000 {
        let state: Vec<f64> = (0..32).map(|_| n.sample(&mut rng)).collect();
        let pose = [10.0 * i as f64, 0.0, 0.0];
        map.learn(&StatePose { state, pose }, &Pose2::new(1.0, 0.0, 0.0))
            .unwrap();
    }
    let probe = StatePose {
        state: (0..32).map(|_| n.sample(&mut rng)).collect(),
        pose: [5.0, 0.0, 0.0],
    };
    let mut g = c.benchmark_group("localisation_10k_nodes_32d");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    g.bench_function("localise", |b| {
        b.iter(|| black_box(map.localise(&probe).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, pose_cells, relaxation, localisation);
criterion_main!(benches);
