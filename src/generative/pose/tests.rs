//! Tests of the pose-cell network and the view memory.

use super::*;
use crate::belief::{Categorical, KlDivergence};
use crate::geometry::Twist;
use std::f64::consts::TAU;

fn small() -> PoseCellConfig {
    PoseCellConfig {
        dims: [21, 17, 12],
        ..PoseCellConfig::default()
    }
}

/// Activity-weighted linear centroid along `axis`, unwrapping around `about`.
fn centroid(pc: &PoseCells, axis: usize, about: f64) -> f64 {
    let d = pc.config().dims[axis] as f64;
    let (mut s, mut m) = (0.0, 0.0);
    for (i, v) in pc.activity().iter().enumerate() {
        if *v == 0.0 {
            continue;
        }
        let c = pc.cell_of(i)[axis] as f64;
        let u = about + (c - about + d / 2.0).rem_euclid(d) - d / 2.0;
        s += v * u;
        m += v;
    }
    s / m
}

fn wrapped_gap(a: f64, b: f64, d: f64) -> f64 {
    let g = (a - b).rem_euclid(d);
    g.min(d - g)
}

#[test]
fn path_integration_moves_the_centroid_exactly() {
    // No attractor: pure eq. 14 shift in cells, trilinear splat.
    let cfg = PoseCellConfig::default();
    let nt = cfg.dims[2] as f64;
    for (k, tc, rc) in [(0usize, 2.3, 0.0), (9, 1.7, 0.4), (5, 0.25, -1.3)] {
        let mut pc = PoseCells::new(cfg.clone()).unwrap();
        pc.reset_at([30, 30, k]).unwrap();
        pc_path_integrate(&mut pc, tc, rc);
        let dir = (k as f64 + rc) * TAU / nt;
        let mass: f64 = pc.activity().iter().sum();
        assert!((mass - 1.0).abs() < 1e-14);
        assert!((centroid(&pc, 0, 30.0) - (30.0 + tc * dir.cos())).abs() < 1e-12);
        assert!((centroid(&pc, 1, 30.0) - (30.0 + tc * dir.sin())).abs() < 1e-12);
        assert!((centroid(&pc, 2, k as f64) - (k as f64 + rc)).abs() < 1e-12);
    }
}

fn pc_path_integrate(pc: &mut PoseCells, tc: f64, rc: f64) {
    pc.path_integrate_for_test(tc, rc);
}

/// The x–y shift in cells that path integration gives the whole packet:
/// every θ-layer `k` moves `tc` cells along its own heading `(k + rc)·2π/n_θ`,
/// so the packet moves by `tc Σ_k m_k (cos, sin)` with `m_k` its θ marginal.
fn expected_shift(pc: &PoseCells, tc: f64, rc: f64) -> (f64, f64) {
    let nt = pc.config().dims[2];
    let mut m = vec![0.0; nt];
    for (i, v) in pc.activity().iter().enumerate() {
        m[pc.cell_of(i)[2]] += v;
    }
    m.iter().enumerate().fold((0.0, 0.0), |(x, y), (k, mk)| {
        let dir = (k as f64 + rc) * TAU / nt as f64;
        (x + tc * mk * dir.cos(), y + tc * mk * dir.sin())
    })
}

#[test]
fn path_integration_of_a_spread_packet_is_exact() {
    let mut pc = PoseCells::new(PoseCellConfig::default()).unwrap();
    pc.reset_at([30, 30, 4]).unwrap();
    for _ in 0..3 {
        pc.step(&Twist::new(0.0, 0.0), 1.0, &[]).unwrap();
    }
    let (tc, rc) = (1.37, 0.3);
    let (dx, dy) = expected_shift(&pc, tc, rc);
    let (x0, y0, k0) = (
        centroid(&pc, 0, 30.0),
        centroid(&pc, 1, 30.0),
        centroid(&pc, 2, 4.0),
    );
    pc.path_integrate_for_test(tc, rc);
    assert!((centroid(&pc, 0, 30.0) - x0 - dx).abs() < 1e-12);
    assert!((centroid(&pc, 1, 30.0) - y0 - dy).abs() < 1e-12);
    assert!((centroid(&pc, 2, 4.0) - k0 - rc).abs() < 1e-12);
    // the θ spread shortens the step a little (RatSLAM's behaviour)
    let len = dx.hypot(dy);
    assert!(len < tc && len > 0.9 * tc, "{len}");
}

#[test]
fn packet_follows_commanded_odometry() {
    // Full dynamics, 40 steps from θ-layer 4 (40°). Path integration alone is
    // exact (tests above); the attractor then reshapes the sheared, asymmetric
    // packet and its clamping moves the centre slightly: measured speed ratios
    // 0.94–1.02, direction errors ≤ 1.2° and θ errors ≤ 0.36 cell after 40
    // steps for these commands (the known speed non-linearity of RatSLAM's
    // network). The test demands that the
    // packet travels the closed-form distance within 10 % and direction
    // within 2°, and its θ centre within 0.01 cell per step.
    let cfg = PoseCellConfig::default();
    let [nx, ny, nt] = cfg.dims.map(|d| d as f64);
    for (v, r) in [(0.35, 0.1), (0.35, 0.0), (1.0, 0.0), (0.5, 0.5)] {
        let mut pc = PoseCells::new(cfg.clone()).unwrap();
        pc.reset_at([30, 30, 4]).unwrap();
        for _ in 0..3 {
            pc.step(&Twist::new(0.0, 0.0), 1.0, &[]).unwrap();
        }
        let start = pc.cell_pose();
        let (mut px, mut py, mut pk) = (0.0f64, 0.0f64, 0.0f64);
        let (mut gx, mut gy) = (0.0f64, 0.0f64);
        let mut last = start;
        for _ in 0..40 {
            let (dx, dy) = expected_shift(&pc, v, r);
            px += dx;
            py += dy;
            pk += r;
            let st = pc.step(&Twist::new(v, r * TAU / nt), 1.0, &[]).unwrap();
            // unwrap the decoded track step by step
            let d = |a: f64, b: f64, n: f64| (a - b + n / 2.0).rem_euclid(n) - n / 2.0;
            gx += d(st.cell_pose[0], last[0], nx);
            gy += d(st.cell_pose[1], last[1], ny);
            last = st.cell_pose;
        }
        let ratio = gx.hypot(gy) / px.hypot(py);
        let angle = (gy.atan2(gx) - py.atan2(px)).abs().to_degrees();
        let th = wrapped_gap(last[2], start[2] + pk, nt);
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "v {v} r {r}: speed ratio {ratio}"
        );
        assert!(angle < 2.0, "v {v} r {r}: direction off by {angle}°");
        assert!(th < 0.4, "v {v} r {r}: θ off by {th} cells");
        assert!(px.hypot(py) > 10.0);
    }
}

/// Tolerance in cells after one 3-cell step of the full dynamics (the
/// attractor's reshaping of the sheared packet; see above).
const TOL_TRACK: f64 = 0.05; // measured ≤ 0.016

#[test]
fn packet_wraps_on_every_axis() {
    let cfg = PoseCellConfig::default();
    let [nx, ny, nt] = cfg.dims.map(|d| d as f64);
    let mut pc = PoseCells::new(cfg).unwrap();
    // two cells from the x edge, one layer from the θ edge
    pc.reset_at([59, 2, 35]).unwrap();
    pc.step(&Twist::new(0.0, 0.0), 1.0, &[]).unwrap();
    // +2 θ cells: 35 → 1 across the θ edge (an integer shift keeps the
    // symmetric packet symmetric, so this is exact)
    let st = pc.step(&Twist::new(0.0, 2.0 * TAU / nt), 1.0, &[]).unwrap();
    assert!(
        wrapped_gap(st.cell_pose[2], 1.0, nt) < 1e-9,
        "{:?}",
        st.cell_pose
    );
    assert!(wrapped_gap(st.cell_pose[0], 59.0, nx) < 1e-9);
    // 3 cells along layer 1 (10°): across x = 0
    let (dx, dy) = expected_shift(&pc, 3.0, 0.0);
    let st = pc.step(&Twist::new(3.0, 0.0), 1.0, &[]).unwrap();
    let ex = (59.0 + dx).rem_euclid(nx);
    assert!(ex < 2.0, "expected a wrap past x = 0, {ex}");
    assert!(
        wrapped_gap(st.cell_pose[0], ex, nx) < TOL_TRACK,
        "{:?} vs {ex}",
        st.cell_pose
    );
    assert!(wrapped_gap(st.cell_pose[1], 2.0 + dy, ny) < TOL_TRACK);
    // turn to layer 27 (270°) and drive 3 cells: across y = 0
    pc.step(&Twist::new(0.0, 26.0 * TAU / nt), 1.0, &[])
        .unwrap();
    let before = pc.cell_pose();
    assert!(wrapped_gap(before[2], 27.0, nt) < TOL_TRACK, "{before:?}");
    let (dx, dy) = expected_shift(&pc, 3.0, 0.0);
    let st = pc.step(&Twist::new(3.0, 0.0), 1.0, &[]).unwrap();
    assert!(before[1] + dy < 0.0, "expected a wrap past y = 0");
    assert!(wrapped_gap(st.cell_pose[0], before[0] + dx, nx) < TOL_TRACK);
    assert!(
        wrapped_gap(st.cell_pose[1], before[1] + dy, ny) < TOL_TRACK,
        "{:?}",
        st.cell_pose
    );
    assert!(st.cell_pose[1] > ny - 2.0);
}

#[test]
fn decoding_recovers_an_injected_pose() {
    let mut pc = PoseCells::new(PoseCellConfig::default()).unwrap();
    let target = [7.0, 52.0, 33.0];
    let inj = [Injection {
        cell: target,
        energy: 0.5,
    }];
    // Repeated view evidence moves the packet from (30, 30, 18) to the target.
    for _ in 0..30 {
        pc.step(&Twist::new(0.0, 0.0), 1.0, &inj).unwrap();
    }
    for _ in 0..5 {
        pc.step(&Twist::new(0.0, 0.0), 1.0, &[]).unwrap();
    }
    let p = pc.cell_pose();
    for a in 0..3 {
        let d = pc.config().dims[a] as f64;
        assert!(wrapped_gap(p[a], target[a], d) < 1e-9, "{p:?}");
    }
    // and the old packet is gone
    assert_eq!(pc.activity()[pc.index([30, 30, 18])], 0.0);
}

#[test]
fn circular_mean_across_the_wrap_boundary() {
    let cfg = small();
    let [nx, ny, nt] = cfg.dims;
    let mut pc = PoseCells::new(cfg).unwrap();
    // split one cell's activity evenly between x = nx−1 and x = 0
    pc.reset_at([nx - 1, 4, 0]).unwrap();
    pc.path_integrate_for_test(0.5, 0.0);
    let m = pc.circular_mean_around([0, 4, 0]);
    assert!(
        wrapped_gap(m[0], nx as f64 - 0.5, nx as f64) < 1e-12,
        "{m:?}"
    );
    assert!((m[1] - 4.0).abs() < 1e-12);
    // the same across θ: layer nt−1 and layer 0
    pc.reset_at([3, ny - 1, nt - 1]).unwrap();
    pc.path_integrate_for_test(0.0, 0.5);
    let m = pc.circular_mean_around([3, ny - 1, 0]);
    assert!(
        wrapped_gap(m[2], nt as f64 - 0.5, nt as f64) < 1e-12,
        "{m:?}"
    );
    // a naive linear mean would sit in the middle of the axis instead
    assert!(m[2] > nt as f64 - 1.0);
}

#[test]
fn fast_path_equals_the_full_grid_reference() {
    let cfg = small();
    let mut fast = PoseCells::new(cfg.clone()).unwrap();
    let mut slow = PoseCells::new(cfg).unwrap();
    fast.reset_at([19, 15, 10]).unwrap();
    slow.reset_at([19, 15, 10]).unwrap();
    let mut max_kl_gap = 0.0f64;
    for t in 0..30 {
        let twist = Twist::new(0.6 + 0.1 * (t % 3) as f64, 0.3 * ((t as f64) * 0.7).sin());
        let inj: Vec<Injection> = if t % 7 == 3 {
            vec![Injection {
                cell: [1.0, 2.0, (t % 12) as f64],
                energy: 0.2,
            }]
        } else {
            vec![]
        };
        let a = fast.step(&twist, 0.8, &inj).unwrap();
        let b = slow.step_reference(&twist, 0.8, &inj).unwrap();
        let diff = fast
            .activity()
            .iter()
            .zip(slow.activity())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-13, "step {t}: activities differ by {diff}");
        max_kl_gap = max_kl_gap.max((a.pose_estimation - b.pose_estimation).abs());
        for ax in 0..3 {
            assert!((a.cell_pose[ax] - b.cell_pose[ax]).abs() < 1e-9);
        }
        assert!(a.box_cells <= b.box_cells);
    }
    assert!(max_kl_gap < 1e-10);
}

#[test]
fn pose_estimation_term_is_the_kl_to_the_odometry_prediction() {
    let cfg = small();
    let mut pc = PoseCells::new(cfg.clone()).unwrap();
    for _ in 0..3 {
        pc.step(&Twist::new(0.5, 0.0), 1.0, &[]).unwrap();
    }
    // prior: the path-integrated previous posterior
    let mut pred = pc.clone();
    pred.path_integrate_for_test(0.5, 0.0);
    let eps = cfg.prior_floor;
    let n = cfg.len() as f64;
    let prior = Categorical::new(
        pred.activity()
            .iter()
            .map(|p| (1.0 - eps) * p + eps / n)
            .collect(),
    )
    .unwrap();
    let inj = [Injection {
        cell: [2.0, 2.0, 2.0],
        energy: 0.3,
    }];
    let st = pc.step(&Twist::new(0.5, 0.0), 1.0, &inj).unwrap();
    let kl = pc.belief().kl_divergence(&prior).unwrap();
    assert!(
        (st.pose_estimation - kl).abs() < 1e-9,
        "{} vs {kl}",
        st.pose_estimation
    );
    // surprising view evidence costs more than a step that only odometry drives
    let quiet = pc.step(&Twist::new(0.5, 0.0), 1.0, &[]).unwrap();
    assert!(st.pose_estimation > quiet.pose_estimation && quiet.pose_estimation >= 0.0);
    // it can enter a free-energy ledger as complexity
    let f = crate::inference::FreeEnergy {
        complexity: st.pose_estimation,
        accuracy: 0.0,
    };
    assert_eq!(f.total(), st.pose_estimation);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let mut pc = PoseCells::new(small()).unwrap();
    assert!(pc.step(&Twist::new(f64::NAN, 0.0), 1.0, &[]).is_err());
    assert!(pc.step(&Twist::new(0.0, 0.0), -1.0, &[]).is_err());
    let inj = [Injection {
        cell: [0.0, 0.0, 0.0],
        energy: f64::INFINITY,
    }];
    assert!(pc.step(&Twist::new(0.0, 0.0), 1.0, &inj).is_err());
    assert!(pc.reset_at([21, 0, 0]).is_err());
    let bad = PoseCellConfig {
        excite_size: 6,
        ..small()
    };
    assert!(PoseCells::new(bad).is_err());
    let bad = PoseCellConfig {
        dims: [0, 3, 3],
        ..small()
    };
    assert!(PoseCells::new(bad).is_err());
    // a network whose inhibition kills everything reports it instead of NaNs
    let dead = PoseCellConfig {
        global_inhibition: 1.0,
        ..small()
    };
    let mut pc = PoseCells::new(dead).unwrap();
    assert!(matches!(
        pc.step(&Twist::new(0.0, 0.0), 1.0, &[]),
        Err(crate::Error::Numerical(_))
    ));
}

#[test]
fn view_memory_decays_and_restores() {
    let cfg = ViewConfig {
        recent_guard: 2,
        ..ViewConfig::default()
    };
    let mut vm = ViewMemory::new(cfg.clone()).unwrap();
    let basis = |i: usize| -> Vec<f64> {
        let mut s = vec![0.0; 8];
        s[i] = 1.0;
        s
    };
    for i in 0..4 {
        let m = vm.observe(&basis(i), [i as f64, 0.0, 0.0]).unwrap();
        assert!(m.created && m.injection.is_none());
    }
    let e = |d: f64| cfg.inject_energy * (30.0 - (1.2 * d).exp()) / 30.0;
    // first match of view 0: decay at its floor 1
    let m = vm.observe(&basis(0), [9.0, 9.0, 9.0]).unwrap();
    assert!(!m.created && m.view == 0);
    let inj = m.injection.unwrap();
    assert_eq!(inj.cell, [0.0, 0.0, 0.0]);
    assert!((inj.energy - e(1.0)).abs() < 1e-15);
    // staying on the same view raises its decay: 1 + 1
    let m = vm.observe(&basis(0), [9.0, 9.0, 9.0]).unwrap();
    assert!((m.injection.unwrap().energy - e(2.0)).abs() < 1e-15);
    // 1.95 + 1 = 2.95: exp(1.2·2.95) > 30, no energy
    assert!(vm.observe(&basis(0), [0.0; 3]).unwrap().injection.is_none());
    // leave for 10 frames (view 1 is still recent-guarded? 1 + 2 < 4: not guarded)
    for _ in 0..10 {
        vm.observe(&basis(1), [0.0; 3]).unwrap();
    }
    // decay restored from 2.9 by 10 × 0.05 = 2.4
    let m = vm.observe(&basis(0), [0.0; 3]).unwrap();
    assert!((m.injection.unwrap().energy - e(2.4)).abs() < 1e-12);
    // the newest views never inject
    let m = vm.observe(&basis(3), [0.0; 3]).unwrap();
    assert!(!m.created && m.injection.is_none());
    // a nearly identical state matches, a different one does not
    let mut s = basis(2);
    s[5] = 0.1; // cosine distance 1 − 1/√1.01 ≈ 0.005
    assert_eq!(vm.observe(&s, [0.0; 3]).unwrap().view, 2);
    assert!(vm.observe(&basis(6), [0.0; 3]).unwrap().created);
    assert!(vm.observe(&[0.0; 8], [0.0; 3]).is_err());
    assert!(vm.observe(&[1.0; 3], [0.0; 3]).is_err());
}
