use super::*;
use crate::generative::location::relax_links;
use crate::geometry::wrap_angle;

/// Largest disagreement of any link: position distance or heading.
fn worst_link(p: &[Pose2], links: &[(usize, usize, Pose2)]) -> f64 {
    links
        .iter()
        .map(|&(i, j, t)| {
            let q = p[i].compose(&t);
            q.distance(&p[j])
                .max(wrap_angle(q.theta - p[j].theta).abs())
        })
        .fold(0.0, f64::max)
}

/// Σ over links of the squared residuals: (position², heading²).
fn sq_residuals(p: &[Pose2], links: &[(usize, usize, Pose2)]) -> (f64, f64) {
    links.iter().fold((0.0, 0.0), |(a, b), &(i, j, t)| {
        let q = p[i].compose(&t);
        let d = q.distance(&p[j]);
        let e = wrap_angle(p[j].theta - q.theta);
        (a + d * d, b + e * e)
    })
}

/// A ring of `m` nodes with two chords, headings near ±π, consistent
/// odometry (ground truth `truth`), and initial poses off by up to 0.3 m
/// and 0.1 rad.
type Graph = (Vec<Pose2>, Vec<Pose2>, Vec<(usize, usize, Pose2)>);

fn consistent_graph(m: usize) -> Graph {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let truth: Vec<Pose2> = (0..m)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / m as f64;
            Pose2::new(5.0 * a.cos(), 5.0 * a.sin(), a + 3.0)
        })
        .collect();
    let rel = |i: usize, j: usize| truth[j].relative_to(&truth[i]);
    let mut links: Vec<(usize, usize, Pose2)> = (0..m)
        .map(|k| (k, (k + 1) % m, rel(k, (k + 1) % m)))
        .collect();
    links.push((2, m / 2, rel(2, m / 2)));
    links.push((m - 2, 1, rel(m - 2, 1))); // a backward link, off the band
    links.push((4, 4, Pose2::new(0.0, 0.0, 0.0))); // a consistent self-link
    let start = truth
        .iter()
        .map(|q| {
            Pose2::new(
                q.x + 0.3 * (rng.random::<f64>() - 0.5),
                q.y + 0.3 * (rng.random::<f64>() - 0.5),
                q.theta + 0.1 * (rng.random::<f64>() - 0.5),
            )
        })
        .collect();
    (truth, start, links)
}

/// The all-at-once update written directly (residuals from
/// `Pose2::compose`, sums per node, library sin/cos every pass).
fn jacobi_direct(p: &mut [Pose2], links: &[(usize, usize, Pose2)], c: f64, loops: usize) {
    let n = p.len();
    let mut deg = vec![0.0; n];
    for &(i, j, _) in links.iter().filter(|l| l.0 != l.1) {
        deg[i] += 1.0;
        deg[j] += 1.0;
    }
    for _ in 0..loops {
        let mut sum = vec![[0.0f64; 3]; n];
        for &(i, j, t) in links.iter().filter(|l| l.0 != l.1) {
            let q = p[i].compose(&t);
            let r = [p[j].x - q.x, p[j].y - q.y, wrap_angle(p[j].theta - q.theta)];
            for a in 0..3 {
                sum[i][a] += r[a];
                sum[j][a] -= r[a];
            }
        }
        for k in 0..n {
            if deg[k] > 0.0 {
                let w = c / deg[k];
                let [dx, dy, d] = sum[k].map(|v| w * v);
                p[k] = Pose2::new(p[k].x + dx, p[k].y + dy, p[k].theta + d);
            }
        }
    }
}

#[test]
fn the_kernel_equals_the_direct_update() {
    // ring with chords, a backward link, a duplicate band link, a
    // self-link, a gap in the band, an isolated node, headings near ±π
    // and a first pass with large turns (the exact sin/cos path)
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let m = 300;
    let mut links: Vec<(usize, usize, Pose2)> = (0..m)
        .filter(|&i| i != 150)
        .map(|i| {
            let t = Pose2::new(
                0.1 + 0.01 * rng.random::<f64>(),
                0.002 * (rng.random::<f64>() - 0.5),
                std::f64::consts::TAU / m as f64 + 0.01 * (rng.random::<f64>() - 0.5),
            );
            (i, (i + 1) % m, t)
        })
        .collect();
    for k in 0..m / 10 {
        let (i, j) = (rng.random_range(0..m), rng.random_range(0..m));
        links.push((i, j, Pose2::new(0.3, -0.1, 0.2 * k as f64)));
    }
    links.push((40, 41, Pose2::new(0.12, 0.0, 0.03)));
    links.push((77, 76, Pose2::new(-0.1, 0.0, -0.02)));
    links.push((3, 3, Pose2::new(0.01, 0.0, 0.02)));
    let mut poses = vec![Pose2::new(0.0, 0.0, 3.1); m + 1];
    for i in 1..m {
        poses[i] = poses[i - 1].compose(&links[i - 1].2);
    }
    poses[m] = Pose2::new(9.0, 9.0, -3.0); // no links
    for loops in [1, 20, 200] {
        let (mut a, mut b) = (poses.clone(), poses.clone());
        relax_links_jacobi(&mut a, &links, 0.5, loops, 0.0).unwrap();
        jacobi_direct(&mut b, &links, 0.5, loops);
        for (p, q) in a.iter().zip(&b) {
            assert!(
                (p.x - q.x).abs() < 1e-12 && (p.y - q.y).abs() < 1e-12,
                "{loops}: {p:?} {q:?}"
            );
            assert!(wrap_angle(p.theta - q.theta).abs() < 1e-12, "{p:?} {q:?}");
        }
        assert_eq!(a[m], poses[m]);
    }
}

#[test]
fn a_consistent_graph_relaxes_to_the_true_shape() {
    let (truth, mut p, links) = consistent_graph(24);
    assert!(worst_link(&p, &links) > 0.05);
    let moved = relax_links_jacobi(&mut p, &links, 0.5, 20_000, 1e-13).unwrap();
    assert!(moved < 1e-13, "converged: {moved}");
    // every link satisfied: the true poses up to one rigid motion
    assert!(worst_link(&p, &links) < 1e-10, "{}", worst_link(&p, &links));
    // g ⊕ p_k = truth_k for one rigid motion g = truth_0 ⊕ p_0⁻¹
    let g = truth[0].compose(&Pose2::default().relative_to(&p[0]));
    for (q, t) in p.iter().zip(&truth) {
        let back = g.compose(q);
        assert!(back.distance(t) < 1e-9, "{back:?} {t:?}");
        assert!(
            wrap_angle(back.theta - t.theta).abs() < 1e-9,
            "{back:?} {t:?}"
        );
    }
}

#[test]
fn each_pass_keeps_the_degree_weighted_mean() {
    let (_, mut p, links) = consistent_graph(24);
    let n_k = |p: &[Pose2]| {
        let mut deg = vec![0.0; p.len()];
        for &(i, j, _) in links.iter().filter(|l| l.0 != l.1) {
            deg[i] += 1.0;
            deg[j] += 1.0;
        }
        let s: f64 = deg.iter().sum();
        let mx: f64 = p.iter().zip(&deg).map(|(q, d)| q.x * d).sum();
        let my: f64 = p.iter().zip(&deg).map(|(q, d)| q.y * d).sum();
        (mx / s, my / s)
    };
    let before = n_k(&p);
    relax_links_jacobi(&mut p, &links, 0.5, 3, 0.0).unwrap();
    let after = n_k(&p);
    assert!((before.0 - after.0).abs() < 1e-12 && (before.1 - after.1).abs() < 1e-12);
}

/// Dense Gaussian elimination with partial pivoting (tests only).
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        b.swap(c, p);
        let (top, rest) = a.split_at_mut(c + 1);
        let pivot = &top[c];
        for (r, row) in rest.iter_mut().enumerate() {
            let f = row[c] / pivot[c];
            for (v, pv) in row[c..].iter_mut().zip(&pivot[c..]) {
                *v -= f * pv;
            }
            b[c + 1 + r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

/// Least squares of `Σ_l (z_j − z_i − g_l)²` over `z` for one scalar
/// coordinate, with the gauge fixed by `Σ_k n_k z_k = mean` (the quantity
/// every Jacobi pass conserves): normal equations plus a Lagrange row.
fn ls_scalar(n: usize, links: &[(usize, usize, f64)], deg: &[f64], mean: f64) -> Vec<f64> {
    let mut a = vec![vec![0.0; n + 1]; n + 1];
    let mut b = vec![0.0; n + 1];
    for &(i, j, g) in links {
        a[i][i] += 1.0;
        a[j][j] += 1.0;
        a[i][j] -= 1.0;
        a[j][i] -= 1.0;
        b[i] -= g;
        b[j] += g;
    }
    for k in 0..n {
        a[k][n] = deg[k];
        a[n][k] = deg[k];
    }
    b[n] = mean;
    let mut z = solve(a, b);
    z.truncate(n);
    z
}

#[test]
fn an_inconsistent_graph_reaches_the_least_squares_poses() {
    // two loops sharing the edge 1 → 2, with disagreeing odometry: the
    // turns of 0→1→2→3→0 add up to 2π + 0.07, those of 1→4→5→2 differ
    // from 1→2's by 0.05 rad, and the translations disagree by decimetres.
    // No heading comes within 0.5 rad of ±π, so none wraps while relaxing
    // and the brute force below can work with unwrapped headings.
    let t = |x: f64, y: f64, th: f64| Pose2::new(x, y, th);
    let links = vec![
        (0, 1, t(1.0, 0.05, 1.6)),
        (1, 2, t(1.1, -0.1, 1.5)),
        (2, 3, t(0.9, 0.0, 1.55)),
        (3, 0, t(1.2, 0.1, 1.7)),
        (1, 4, t(0.5, 0.0, -0.2)),
        (4, 5, t(0.8, 0.2, 0.5)),
        (5, 2, t(0.6, 0.3, 1.25)),
    ];
    let n = 6;
    let mut p = vec![Pose2::new(0.0, 0.0, 0.7); n];
    for &(i, j, tr) in links.iter().filter(|l| l.1 != 0 && l.1 != 2 || l.0 == 1) {
        p[j] = p[i].compose(&tr);
    }
    let start = p.clone();
    let moved = relax_links_jacobi(&mut p, &links, 0.5, 50_000, 1e-14).unwrap();
    assert!(moved < 1e-14, "converged: {moved}");
    // brute force: headings by linear least squares (residuals stay well
    // inside (−π, π], so no wrap enters), then positions for those headings
    let mut deg = vec![0.0; n];
    for &(i, j, _) in &links {
        deg[i] += 1.0;
        deg[j] += 1.0;
    }
    let wsum =
        |f: &dyn Fn(&Pose2) -> f64| -> f64 { start.iter().zip(&deg).map(|(q, d)| f(q) * d).sum() };
    // each link's turn, shifted by the whole turns that make its start
    // residual the wrapped one (the branch relaxation works on)
    let th_links: Vec<(usize, usize, f64)> = links
        .iter()
        .map(|&(i, j, tr)| {
            let raw = start[j].theta - start[i].theta;
            (i, j, raw - wrap_angle(raw - tr.theta))
        })
        .collect();
    let th = ls_scalar(n, &th_links, &deg, wsum(&|q| q.theta));
    let gx: Vec<(usize, usize, f64)> = links
        .iter()
        .map(|&(i, j, tr)| (i, j, th[i].cos() * tr.x - th[i].sin() * tr.y))
        .collect();
    let gy: Vec<(usize, usize, f64)> = links
        .iter()
        .map(|&(i, j, tr)| (i, j, th[i].sin() * tr.x + th[i].cos() * tr.y))
        .collect();
    let x = ls_scalar(n, &gx, &deg, wsum(&|q| q.x));
    let y = ls_scalar(n, &gy, &deg, wsum(&|q| q.y));
    for k in 0..n {
        assert!((p[k].x - x[k]).abs() < 1e-9, "x{k}: {} vs {}", p[k].x, x[k]);
        assert!((p[k].y - y[k]).abs() < 1e-9, "y{k}: {} vs {}", p[k].y, y[k]);
        assert!(wrap_angle(p[k].theta - th[k]).abs() < 1e-9, "θ{k}");
    }
    // no worse than link-by-link relaxation run to its own fixed point
    let mut g = start.clone();
    relax_links(&mut g, &links, 0.5, 50_000, 1e-14).unwrap();
    let (jp, jt) = sq_residuals(&p, &links);
    let (gp, gt) = sq_residuals(&g, &links);
    assert!(
        jt <= gt + 1e-12,
        "heading residual² {jt} vs Gauss–Seidel {gt}"
    );
    assert!(
        jp + jt <= gp + gt + 1e-12,
        "total {} vs {}",
        jp + jt,
        gp + gt
    );
}

#[test]
fn the_inconsistent_triangle_shares_its_error_equally() {
    // as in the Gauss–Seidel test: turns add up to 2π + 0.3
    let t = Pose2::new(1.0, 0.0, 2.0 * std::f64::consts::PI / 3.0 + 0.1);
    let mut p = vec![
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(1.1, 0.0, 2.094),
        Pose2::new(0.5, 0.95, -2.094),
    ];
    let links = [(0, 1, t), (1, 2, t), (2, 0, t)];
    let mut g = p.clone();
    let m = relax_links_jacobi(&mut p, &links, 0.5, 20_000, 1e-13).unwrap();
    assert!(m < 1e-13);
    // least squares over a symmetric loop: each link keeps a third of the
    // 0.3 rad (Gauss–Seidel's fixed point keeps 0.2, 0.1, 0.1)
    for &(i, j, t) in &links {
        let e = wrap_angle(p[j].theta - p[i].theta - t.theta);
        assert!((e + 0.1).abs() < 1e-9, "{e}");
    }
    relax_links(&mut g, &links, 0.5, 20_000, 1e-13).unwrap();
    let (jp, jt) = sq_residuals(&p, &links);
    let (gp, gt) = sq_residuals(&g, &links);
    assert!(jp + jt < gp + gt, "{} vs {}", jp + jt, gp + gt);
}

#[test]
fn it_does_not_overshoot_on_an_even_ring_or_a_hub() {
    // a star: node 0 linked to 8 leaves, all links 1 m off; eq. 16's
    // literal sum would move the hub by ½·8 residuals and diverge
    let mut links: Vec<(usize, usize, Pose2)> =
        (1..9).map(|k| (0, k, Pose2::new(1.0, 0.0, 0.0))).collect();
    // an even ring 9..17 with one link 0.5 m long
    for k in 0..8 {
        let len = if k == 0 { 1.5 } else { 1.0 };
        links.push((
            9 + k,
            9 + (k + 1) % 8,
            Pose2::new(len, 0.0, std::f64::consts::FRAC_PI_4),
        ));
    }
    let mut p = vec![Pose2::default(); 17];
    for k in 1..8 {
        p[9 + k] = p[9 + k - 1].compose(&Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_4));
    }
    let mut last = f64::INFINITY;
    for _ in 0..200 {
        let m = relax_links_jacobi(&mut p, &links, 0.5, 1, 0.0).unwrap();
        assert!(
            m.is_finite() && m <= last + 1e-12,
            "movement grew: {m} after {last}"
        );
        last = m;
    }
    assert!(last < 1e-3, "{last}");
}

#[test]
fn errors_and_trivial_cases() {
    let (_, p0, links) = consistent_graph(12);
    let mut p = p0.clone();
    assert!(relax_links_jacobi(&mut p, &[(0, 12, Pose2::default())], 0.5, 1, 0.0).is_err());
    assert_eq!(p, p0);
    assert_eq!(
        relax_links_jacobi(&mut p, &links, 0.5, 0, 0.0).unwrap(),
        0.0
    );
    assert_eq!(p, p0);
    assert_eq!(relax_links_jacobi(&mut [], &[], 0.5, 5, 0.0).unwrap(), 0.0);
    // an isolated node does not move; a single link ends satisfied, and a
    // transform heading given unwrapped (struct literal) counts as wrapped
    let mut q = vec![
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(3.0, 1.0, 0.4),
        Pose2::new(7.0, 7.0, 1.0),
    ];
    let t = Pose2 {
        x: 2.0,
        y: 0.0,
        theta: 0.1 + 2.0 * std::f64::consts::TAU,
    };
    relax_links_jacobi(&mut q, &[(0, 1, t)], 0.5, 500, 1e-14).unwrap();
    assert!(worst_link(&q, &[(0, 1, t)]) < 1e-12, "{q:?}");
    assert_eq!(q[2], Pose2::new(7.0, 7.0, 1.0));
}
