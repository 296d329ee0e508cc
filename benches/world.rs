//! Render throughput of the 2.5-D ray caster: RGB + depth + semantics per frame at
//! 64 × 80 (H × W), 90° HFOV, on one core, over a fixed set of poses in each scene.
//!
//! `cargo bench --bench world`; frames/s = 1 / (reported time per frame).
//! For comparison: MiniWorld is quoted at ~950 frames/s at 80 × 60 in its simplest
//! room (hardware GL); `scripts/bench_miniworld.py` measures it side by side here
//! (headless Mesa llvmpipe, one thread). `examples/render_timing.rs` also reports
//! frames per CPU-second, which does not depend on other load on the machine.

use actinf::geometry::Pose2;
use actinf::world::{CameraConfig, Frame, OccupancyGrid, Renderer, scenes};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use std::hint::black_box;

fn poses(scene: &actinf::world::Scene, n: usize) -> Vec<Pose2> {
    let g = OccupancyGrid::from_scene(scene, 0.05, 0.18).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut out = Vec::new();
    while out.len() < n {
        let i = rng.random_range(0..g.occupied.len());
        if !g.occupied[i] {
            let p = g.center(i / g.cols, i % g.cols);
            out.push(Pose2::new(
                p.x,
                p.y,
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            ));
        }
    }
    out
}

fn render(c: &mut Criterion) {
    let mut group = c.benchmark_group("render_64x80");
    group.throughput(Throughput::Elements(1));
    for name in ["room", "warehouse", "apartment-train-0"] {
        let scene = scenes::by_name(name).unwrap();
        let r = Renderer::new(&scene, CameraConfig::default()).unwrap();
        let ps = poses(&scene, 256);
        let mut frame = Frame::new(80, 64);
        let mut k = 0usize;
        group.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % ps.len();
                r.render_into(black_box(&ps[k]), &mut frame);
                black_box(&frame);
            })
        });
    }
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
