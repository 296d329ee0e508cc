//! End to end: pose cells + view memory + experience map on a simulated
//! square drive with biased odometry (the pipeline of
//! `examples/experience_map.rs`, shortened).
//!
//! Latent states are a synthetic STAND-IN for the learned model's: random
//! Fourier features of the true pose plus noise.

use actinf::generative::location::{
    ExperienceConfig, ExperienceMap, LocationModel, StatePose, align_similarity,
};
use actinf::generative::pose::{PoseCellConfig, PoseCells, ViewConfig, ViewMemory};
use actinf::geometry::{Pose2, Twist};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::{FRAC_PI_2, TAU};

struct Run {
    map: ExperienceMap,
    raw_rms: f64,
    relaxed_rms: f64,
    closures: usize,
    wrong: usize,
}

fn run(seed: u64, laps: usize) -> Run {
    let dt = 0.2;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let g = Normal::new(0.0, 1.0).unwrap();
    let feats: Vec<([f64; 4], f64)> = (0..32)
        .map(|_| {
            (
                [
                    g.sample(&mut rng) / 2.0,
                    g.sample(&mut rng) / 2.0,
                    g.sample(&mut rng),
                    g.sample(&mut rng),
                ],
                rng.random::<f64>() * TAU,
            )
        })
        .collect();
    let noise = Normal::new(0.0, 0.02).unwrap();
    let mut lap = Vec::new();
    for _ in 0..4 {
        lap.extend(std::iter::repeat_n(Twist::new(0.5, 0.0), 80));
        lap.extend(std::iter::repeat_n(Twist::new(0.0, FRAC_PI_2 / 2.0), 10));
    }
    let mut pc = PoseCells::new(PoseCellConfig {
        cell_size: 0.25,
        ..PoseCellConfig::default()
    })
    .unwrap();
    let mut views = ViewMemory::new(ViewConfig::default()).unwrap();
    let mut map = ExperienceMap::new(ExperienceConfig::default()).unwrap();
    let mut truth = Pose2::default();
    let (mut node_truth, mut node_raw) = (Vec::new(), Vec::new());
    let (mut closures, mut wrong) = (0, 0);
    for cmd in (0..laps).flat_map(|_| lap.iter()) {
        truth = truth.integrate(cmd, dt);
        let odo = Twist::new(
            cmd.linear * 1.03 + noise.sample(&mut rng),
            cmd.angular + 0.01 + noise.sample(&mut rng),
        );
        let (s, c) = truth.theta.sin_cos();
        let state: Vec<f64> = feats
            .iter()
            .map(|(w, ph)| {
                (w[0] * truth.x + w[1] * truth.y + w[2] * c + w[3] * s + ph).cos()
                    + noise.sample(&mut rng)
            })
            .collect();
        let vm = views.observe(&state, pc.cell_pose()).unwrap();
        let inj: Vec<_> = vm.injection.into_iter().collect();
        let step = pc.step(&odo, dt, &inj).unwrap();
        assert!(pc.activity().iter().all(|v| v.is_finite() && *v >= 0.0));
        let u = map
            .learn(
                &StatePose {
                    state,
                    pose: step.cell_pose,
                },
                &Pose2::from_twist(&odo, dt),
            )
            .unwrap();
        if u.created {
            node_truth.push([truth.x, truth.y]);
            let p = map.node(u.location).unwrap().map_pose;
            node_raw.push([p.x, p.y]);
        }
        if u.loop_closure {
            closures += 1;
            let q: [f64; 2] = node_truth[u.location];
            if (q[0] - truth.x).hypot(q[1] - truth.y) > 1.0 {
                wrong += 1;
            }
        }
    }
    let relaxed: Vec<[f64; 2]> = (0..map.len())
        .map(|k| {
            let p = map.node(k).unwrap().map_pose;
            [p.x, p.y]
        })
        .collect();
    Run {
        raw_rms: align_similarity(&node_raw, &node_truth, false).unwrap().rms,
        relaxed_rms: align_similarity(&relaxed, &node_truth, false).unwrap().rms,
        map,
        closures,
        wrong,
    }
}

#[test]
fn drive_closes_the_loop_and_relaxation_removes_drift() {
    let r = run(1, 2);
    // measured (seed 1, 2 laps): raw 1.10 m → relaxed 0.149 m, one closure, 67 nodes
    assert!(r.closures >= 1, "the loop was never closed");
    assert_eq!(
        r.wrong, 0,
        "a loop closure joined places more than 1 m apart"
    );
    assert!(
        r.raw_rms > 0.5,
        "odometry drift too small to test: {}",
        r.raw_rms
    );
    assert!(
        r.relaxed_rms < 0.3 * r.raw_rms,
        "{} → {}",
        r.raw_rms,
        r.relaxed_rms
    );
    // the second lap re-uses the first lap's nodes instead of growing the map
    let one = run(1, 1);
    assert!(
        r.map.len() <= one.map.len() + 2,
        "{} vs {}",
        r.map.len(),
        one.map.len()
    );
    // same seed, same map
    let again = run(1, 2);
    assert_eq!(again.map.to_json().unwrap(), r.map.to_json().unwrap());
}
