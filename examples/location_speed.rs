//! Timings of the navigation hot paths (paper 003 §4.2–4.3), each against a
//! reference measured side by side on the same machine:
//!
//! * one pose-cell update at 61 × 61 × 36 (fast sparse/separable path vs the
//!   full-grid 3-D-kernel reference, RatSLAM's direct implementation);
//! * graph relaxation of a 5000-link loop, 20 passes: the link-by-link
//!   (Gauss–Seidel) kernel and the all-at-once (Jacobi) kernel, each against
//!   the direct link-by-link reference;
//! * localisation against 10⁴ experience-map nodes (32-d states).
//!
//! ```text
//! cargo run --release --no-default-features --example location_speed
//! ```
//! Numbers are medians over repetitions; no assertion depends on them.

use actinf::Result;
use actinf::generative::location::{
    ExperienceConfig, ExperienceMap, LocationModel, StatePose, relax_links, relax_links_jacobi,
    relax_links_reference,
};
use actinf::generative::pose::{PoseCellConfig, PoseCells};
use actinf::geometry::{Pose2, Twist};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::time::Instant;

fn median_ms(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2] * 1e3
}

fn main() -> Result<()> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = Normal::new(0.0, 1.0).unwrap();

    // Pose cells: a packet moving and turning, as in a drive.
    let mut pc = PoseCells::new(PoseCellConfig::default())?;
    let twist = Twist::new(0.5, 0.2);
    for _ in 0..20 {
        pc.step(&twist, 0.2, &[])?;
    }
    let mut reference = pc.clone();
    let mut box_cells = 0;
    let fast: Vec<f64> = (0..200)
        .map(|_| {
            let t = Instant::now();
            box_cells = pc.step(&twist, 0.2, &[]).unwrap().box_cells;
            t.elapsed().as_secs_f64()
        })
        .collect();
    let slow: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            reference.step_reference(&twist, 0.2, &[]).unwrap();
            t.elapsed().as_secs_f64()
        })
        .collect();
    let (f, s) = (median_ms(fast), median_ms(slow));
    println!("| measurement | time | reference | ratio |");
    println!("|---|---|---|---|");
    println!(
        "| pose-cell update, 61×61×36 (box {box_cells} of 133956 cells) | {f:.3} ms | {s:.1} ms (full grid) | ×{:.0} |",
        s / f
    );

    // Worst case: view energy injected across the cube from the packet, so
    // the bounding box of the active cells spans most of the grid.
    let far = [actinf::generative::pose::Injection {
        cell: [0.0, 0.0, 0.0],
        energy: 0.2,
    }];
    let mut two = pc.clone();
    let mut two_ref = pc.clone();
    let t = Instant::now();
    let st = two.step(&twist, 0.2, &far)?;
    let f2 = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    two_ref.step_reference(&twist, 0.2, &far)?;
    let s2 = t.elapsed().as_secs_f64() * 1e3;
    println!(
        "| pose-cell update with a far injection (box {} cells) | {f2:.3} ms | {s2:.1} ms | ×{:.0} |",
        st.box_cells,
        s2 / f2
    );

    // Relaxation: a ring of 5000 links with noisy odometry, 20 full passes.
    let m = 5000;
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
    // the three kernels interleaved, so that load on the machine hits all alike
    type Kernel = fn(&mut [Pose2], &[(usize, usize, Pose2)], f64, usize, f64) -> Result<f64>;
    let kernels: [Kernel; 3] = [relax_links, relax_links_jacobi, relax_links_reference];
    let mut times = vec![Vec::new(); 3];
    for _ in 0..41 {
        for (k, f) in kernels.iter().enumerate() {
            let mut p = poses.clone();
            let t = Instant::now();
            f(&mut p, &links, 0.5, 20, 0.0)?;
            times[k].push(t.elapsed().as_secs_f64());
        }
    }
    let [gs, jac, rr] = [0, 1, 2].map(|k| median_ms(times[k].clone()));
    println!(
        "| relaxation, {m} links × 20 passes, link by link (Gauss–Seidel) | {gs:.3} ms | {rr:.3} ms (reference kernel) | ×{:.1} |",
        rr / gs
    );
    println!(
        "| relaxation, {m} links × 20 passes, all at once (Jacobi) | {jac:.3} ms | {rr:.3} ms (reference kernel) | ×{:.1} |",
        rr / jac
    );

    // Localisation against 10⁴ nodes with 32-d states.
    let cfg = ExperienceConfig {
        pose_periods: [None; 3],
        ..ExperienceConfig::default()
    };
    let mut map = ExperienceMap::new(cfg)?;
    let nodes = 10_000;
    for i in 0..nodes {
        let state: Vec<f64> = (0..32).map(|_| n.sample(&mut rng)).collect();
        // 10 pose units apart: every frame is a new node
        let pose = [10.0 * i as f64, 0.0, 0.0];
        map.learn(&StatePose { state, pose }, &Pose2::new(1.0, 0.0, 0.0))?;
    }
    let probe = StatePose {
        state: (0..32).map(|_| n.sample(&mut rng)).collect(),
        pose: [5.0, 0.0, 0.0],
    };
    let loc: Vec<f64> = (0..50)
        .map(|_| {
            let t = Instant::now();
            let q = map.localise(&probe).unwrap();
            std::hint::black_box(q);
            t.elapsed().as_secs_f64()
        })
        .collect();
    println!(
        "| localisation, {} nodes × 32-d | {:.3} ms | – | – |",
        map.len(),
        median_ms(loc)
    );
    println!(
        "| map memory at {} nodes | {:.0} B/node | – | – |",
        map.len(),
        map.memory_per_node()
    );
    Ok(())
}
