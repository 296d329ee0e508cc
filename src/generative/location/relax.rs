//! Graph relaxation of the experience map (paper 003 eq. 16; RatSLAM).

use crate::geometry::{Pose2, wrap_angle};

use crate::{Error, Result};

/// Relaxes map poses so that they agree with the odometric link transforms.
///
/// Each link `(i, j, t)` says `p_j = p_i ⊕ t`. A pass visits every link and
/// moves both ends towards agreement by `correction` of the residual
/// `r = p_j − (p_i ⊕ t)` (position and heading): `p_i += c·r`, `p_j −= c·r`.
/// With RatSLAM's `c = 0.5` one link alone is satisfied exactly; over a node's
/// links the updates add up to eq. 16's `½ Σ (p^j − p^i − Δp^{ij})`, applied
/// link by link (Gauss–Seidel, as RatSLAM does) rather than all at once.
///
/// A loop whose odometry does not add up cannot satisfy every link; the passes
/// converge to the configuration that spreads the disagreement over the loop.
/// Runs at most `loops` passes and stops early once no pose moved by more than
/// `tolerance` (metres or radians) in a pass. Returns that largest movement of
/// the last pass (0 when `loops` is 0).
///
/// Complexity: `O(loops · links)`. Errors when a link names a pose that does
/// not exist.
///
/// This is the optimised kernel: node state in structure-of-arrays form
/// (`x`, `y`, `θ`, `sin θ`, `cos θ` each contiguous, scalar loads and stores,
/// so a pose written by one link is forwarded to the next without stalls) and
/// links packed as `u32` endpoints plus the transform; `sin θ`, `cos θ` are
/// carried through the heading corrections and recomputed every 8th pass
/// instead of every pass (by a vectorised sin/cos, not the library call). Agrees with
/// [`relax_links_reference`] to 1e-12 (tested). Each link's correction
/// depends on the one before it (on a chain, node `k + 1`'s pose is written by
/// link `k` and read by link `k + 1`), so a pass is one long dependency chain
/// and does not vectorise; the all-at-once alternative
/// [`relax_links_jacobi`](super::relax_links_jacobi)(super::relax_links_jacobi) (see
/// [`RelaxationSchedule`](super::RelaxationSchedule)) does. Timings:
/// `cargo run --release --example location_speed`.
pub fn relax_links(
    poses: &mut [Pose2],
    links: &[(usize, usize, Pose2)],
    correction: f64,
    loops: usize,
    tolerance: f64,
) -> Result<f64> {
    let n = check_links(poses.len(), links)?;
    if n > u32::MAX as usize {
        return relax_links_reference(poses, links, correction, loops, tolerance);
    }
    let packed: Vec<PackedLink> = links
        .iter()
        .map(|&(i, j, t)| PackedLink {
            i: i as u32,
            j: j as u32,
            tx: t.x,
            ty: t.y,
            tt: t.theta,
        })
        .collect();
    let mut x: Vec<f64> = poses.iter().map(|q| q.x).collect();
    let mut y: Vec<f64> = poses.iter().map(|q| q.y).collect();
    let mut th: Vec<f64> = poses.iter().map(|q| q.theta).collect();
    // sin θ, cos θ are rotated with every heading correction (each rotation is
    // exact to an ulp or two) and recomputed only every REFRESH passes (the
    // reference recomputes them every pass), which keeps the drift < 1e-13.
    const REFRESH: usize = 8;
    let mut sn = vec![0.0; n];
    let mut cs = vec![0.0; n];
    let mut before = vec![[0.0f64; 3]; n];
    let mut moved = 0.0;
    for pass in 0..loops {
        if pass % REFRESH == 0 {
            sin_cos_fill(&th, &mut sn, &mut cs);
        }
        for k in 0..n {
            before[k] = [x[k], y[k], th[k]];
        }
        for l in &packed {
            let (i, j) = (l.i as usize, l.j as usize);
            let (s, c) = (sn[i], cs[i]);
            let (xi, yi, ti) = (x[i], y[i], th[i]);
            let (xj, yj, tj) = (x[j], y[j], th[j]);
            let (sj, cj) = (sn[j], cs[j]);
            // off the dependency chain first (the node carried from the
            // previous link enters last): ex = (xj − R(θi)·t) − xi
            let ex = (xj - (c * l.tx - s * l.ty)) - xi;
            let ey = (yj - (s * l.tx + c * l.ty)) - yi;
            let et = wrap_near((tj - l.tt) - ti);
            let d = correction * et;
            x[i] = xi + correction * ex;
            y[i] = yi + correction * ey;
            x[j] = xj - correction * ex;
            y[j] = yj - correction * ey;
            if d != 0.0 {
                // sin(−d) = −sin d, cos(−d) = cos d (the series is odd/even)
                let (sd, cd) = small_sin_cos(d);
                th[i] = wrap_near(ti + d);
                sn[i] = s * cd + c * sd;
                cs[i] = c * cd - s * sd;
                // node j from the values read before node i's update (as the
                // reference does, also when i == j)
                th[j] = wrap_near(tj + -d);
                sn[j] = sj * cd + cj * -sd;
                cs[j] = cj * cd - sj * -sd;
            }
        }
        // Largest movement; max is exact, so four accumulators give the same
        // value as one and let the loop vectorise.
        let mut acc = [0.0f64; 4];
        for (k, b) in before.iter().enumerate() {
            let (dx, dy) = (x[k] - b[0], y[k] - b[1]);
            let dt = wrap_near(th[k] - b[2]);
            let v = (dx * dx + dy * dy).max(dt * dt);
            let a = &mut acc[k % 4];
            if v > *a {
                *a = v;
            }
        }
        moved = acc.iter().fold(0.0f64, |m, v| m.max(*v)).sqrt();
        if moved < tolerance {
            break;
        }
    }
    for (k, q) in poses.iter_mut().enumerate() {
        // wrap_near instead of Pose2::new's general wrap (an fmod per pose)
        *q = Pose2 {
            x: x[k],
            y: y[k],
            theta: wrap_near(th[k]),
        };
    }
    Ok(moved)
}

/// One link in the packed layout of [`relax_links`].
struct PackedLink {
    i: u32,
    j: u32,
    tx: f64,
    ty: f64,
    tt: f64,
}

/// Validates link endpoints; returns the number of poses.
pub(super) fn check_links(n: usize, links: &[(usize, usize, Pose2)]) -> Result<usize> {
    for (k, &(i, j, _)) in links.iter().enumerate() {
        if i.max(j) >= n {
            return Err(Error::OutOfRange {
                what: format!("relaxation link {k} endpoint"),
                index: i.max(j),
                bound: n,
            });
        }
    }
    Ok(n)
}

/// The direct implementation of [`relax_links`] (array-of-structures node
/// state, link by link); kept as the reference the optimised kernel is
/// tested against. Same arguments, results and errors.
pub fn relax_links_reference(
    poses: &mut [Pose2],
    links: &[(usize, usize, Pose2)],
    correction: f64,
    loops: usize,
    tolerance: f64,
) -> Result<f64> {
    let n = check_links(poses.len(), links)?;
    // Per node: x, y, θ and the cached sin θ, cos θ. Headings move by small
    // corrections, so the cache is rotated by each correction (a short series
    // for sin/cos of the small angle) and refreshed exactly every pass.
    let mut p: Vec<[f64; 5]> = poses
        .iter()
        .map(|q| [q.x, q.y, q.theta, 0.0, 0.0])
        .collect();
    let mut before: Vec<[f64; 3]> = vec![[0.0; 3]; n];
    let mut moved = 0.0;
    for _ in 0..loops {
        for (b, a) in before.iter_mut().zip(p.iter_mut()) {
            *b = [a[0], a[1], a[2]];
            let (s, c) = a[2].sin_cos();
            a[3] = s;
            a[4] = c;
        }
        for &(i, j, t) in links {
            let (pi, pj) = (p[i], p[j]);
            let (s, c) = (pi[3], pi[4]);
            let ex = pj[0] - (pi[0] + c * t.x - s * t.y);
            let ey = pj[1] - (pi[1] + s * t.x + c * t.y);
            let et = wrap_near(pj[2] - (pi[2] + t.theta));
            let d = correction * et;
            p[i] = turn(
                [
                    pi[0] + correction * ex,
                    pi[1] + correction * ey,
                    pi[2],
                    s,
                    c,
                ],
                d,
            );
            p[j] = turn(
                [
                    pj[0] - correction * ex,
                    pj[1] - correction * ey,
                    pj[2],
                    pj[3],
                    pj[4],
                ],
                -d,
            );
        }
        let mut m2 = 0.0f64;
        for (a, b) in p.iter().zip(&before) {
            let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
            let dt = wrap_near(a[2] - b[2]);
            m2 = m2.max(dx * dx + dy * dy).max(dt * dt);
        }
        moved = m2.sqrt();
        if moved < tolerance {
            break;
        }
    }
    for (q, a) in poses.iter_mut().zip(&p) {
        *q = Pose2::new(a[0], a[1], a[2]);
    }
    Ok(moved)
}

/// Fills `sn[k], cs[k] = sin th[k], cos th[k]` (within 2 ulp of the library
/// `sin_cos`; tested): for headings in `[−π, π]` a branch-free Cody–Waite
/// reduction to `|r| ≤ π/4` and Taylor series to `r¹⁵` and `r¹⁶` (truncation
/// < 1e-16), which vectorises (AVX2 where the CPU has it); the library call
/// for any heading outside.
pub(super) fn sin_cos_fill(th: &[f64], sn: &mut [f64], cs: &mut [f64]) {
    use std::f64::consts::PI;
    if !th.iter().all(|t| t.abs() <= PI) {
        for ((s, c), t) in sn.iter_mut().zip(cs.iter_mut()).zip(th) {
            (*s, *c) = t.sin_cos();
        }
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { sin_cos_fill_avx2(th, sn, cs) };
        return;
    }
    sin_cos_fill_in_range(th, sn, cs);
}

/// [`sin_cos_fill_in_range`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sin_cos_fill_avx2(th: &[f64], sn: &mut [f64], cs: &mut [f64]) {
    sin_cos_fill_in_range(th, sn, cs);
}

#[inline(always)]
fn sin_cos_fill_in_range(th: &[f64], sn: &mut [f64], cs: &mut [f64]) {
    for ((s, c), t) in sn.iter_mut().zip(cs.iter_mut()).zip(th) {
        (*s, *c) = sin_cos_in_range(*t);
    }
}

/// `(sin a, cos a)` for `|a| ≤ π` (see [`sin_cos_fill`]).
#[inline(always)]
fn sin_cos_in_range(a: f64) -> (f64, f64) {
    // adding 1.5·2⁵² rounds to an integer (round to nearest, no SSE4.1 needed)
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    // π/2 = P1 + P2 (P1 has trailing zeros, so q·P1 is exact for |q| ≤ 2)
    const P1: f64 = std::f64::consts::FRAC_PI_2;
    const P2: f64 = 6.123_233_995_736_766e-17;
    let q = (a * std::f64::consts::FRAC_2_PI + MAGIC) - MAGIC;
    let r = (a - q * P1) - q * P2;
    let r2 = r * r;
    let s = r + r
        * r2
        * (-1.0 / 6.0
            + r2 * (1.0 / 120.0
                + r2 * (-1.0 / 5040.0
                    + r2 * (1.0 / 362_880.0
                        + r2 * (-1.0 / 39_916_800.0
                            + r2 * (1.0 / 6_227_020_800.0 + r2 * (-1.0 / 1_307_674_368_000.0)))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0
                                + r2 * (-1.0 / 87_178_291_200.0
                                    + r2 * (1.0 / 20_922_789_888_000.0))))))));
    // quadrant q ∈ {−2, …, 2}: (s, c), (c, −s), (−c, s), (−s, −c)
    let aq = q.abs();
    let (s1, c1) = if aq == 1.0 { (c, s) } else { (s, c) };
    let ns = if q == -1.0 || aq == 2.0 { -1.0 } else { 1.0 };
    let nc = if q == 1.0 || aq == 2.0 { -1.0 } else { 1.0 };
    (s1 * ns, c1 * nc)
}

/// Rotates a node's heading by `d`, keeping its cached `(sin θ, cos θ)` in step.
#[inline]
fn turn(mut a: [f64; 5], d: f64) -> [f64; 5] {
    if d == 0.0 {
        return a;
    }
    let (sd, cd) = small_sin_cos(d);
    let (s, c) = (a[3], a[4]);
    a[2] = wrap_near(a[2] + d);
    a[3] = s * cd + c * sd;
    a[4] = c * cd - s * sd;
    a
}

/// `(sin d, cos d)`: a short series for the small corrections of relaxation
/// (|error| < |d|⁷/5040 < 2e-13 for |d| < 0.05), the library call otherwise.
#[inline]
fn small_sin_cos(d: f64) -> (f64, f64) {
    if d.abs() < 0.05 {
        let d2 = d * d;
        // multiplications by the reciprocals, not divisions (the kernel's
        // corrections are otherwise bound by the divider)
        (
            d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0))),
            1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0))),
        )
    } else {
        d.sin_cos()
    }
}

/// Wraps an angle to `(−π, π]` by adding or subtracting 2π as needed; exact
/// and cheap for the small excursions of relaxation (falls back to
/// [`wrap_angle`] for large ones).
#[inline]
pub(super) fn wrap_near(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > PI {
        if a - TAU > PI { wrap_angle(a) } else { a - TAU }
    } else if a <= -PI {
        if a + TAU <= -PI {
            wrap_angle(a)
        } else {
            a + TAU
        }
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ring with chords and a self-loop, noisy odometry, headings near ±π
    /// (so wrapping happens) and a large first correction (library sin/cos path).
    fn messy_graph(m: usize) -> (Vec<Pose2>, Vec<(usize, usize, Pose2)>) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let step = std::f64::consts::TAU / m as f64;
        let mut links: Vec<(usize, usize, Pose2)> = (0..m)
            .map(|i| {
                let t = Pose2::new(
                    0.1 + 0.01 * rng.random::<f64>(),
                    0.002 * (rng.random::<f64>() - 0.5),
                    step + 0.01 * (rng.random::<f64>() - 0.5),
                );
                (i, (i + 1) % m, t)
            })
            .collect();
        for k in 0..m / 10 {
            let (i, j) = (rng.random_range(0..m), rng.random_range(0..m));
            links.push((i, j, Pose2::new(0.3, -0.1, 0.2 * k as f64)));
        }
        links.push((3, 3, Pose2::new(0.01, 0.0, 0.02)));
        let mut poses = vec![Pose2::new(0.0, 0.0, 3.1); m];
        for i in 1..m {
            poses[i] = poses[i - 1].compose(&links[i - 1].2);
        }
        (poses, links)
    }

    #[test]
    fn the_optimised_kernel_equals_the_reference() {
        let (poses, links) = messy_graph(400);
        for (loops, tol) in [(1, 0.0), (20, 0.0), (200, 1e-9)] {
            let (mut a, mut b) = (poses.clone(), poses.clone());
            let ma = relax_links(&mut a, &links, 0.5, loops, tol).unwrap();
            let mb = relax_links_reference(&mut b, &links, 0.5, loops, tol).unwrap();
            assert!((ma - mb).abs() < 1e-12, "movement {ma} vs {mb}");
            for (p, q) in a.iter().zip(&b) {
                assert!(
                    (p.x - q.x).abs() < 1e-12 && (p.y - q.y).abs() < 1e-12,
                    "{p:?} {q:?}"
                );
                assert!(wrap_angle(p.theta - q.theta).abs() < 1e-12, "{p:?} {q:?}");
            }
        }
        // same errors
        let mut p = poses.clone();
        assert!(relax_links(&mut p, &[(0, 400, Pose2::default())], 0.5, 1, 0.0).is_err());
        assert_eq!(p, poses);
        assert_eq!(relax_links(&mut p, &links, 0.5, 0, 0.0).unwrap(), 0.0);
    }

    #[test]
    fn the_vectorised_sin_cos_matches_the_library() {
        use std::f64::consts::PI;
        let mut th: Vec<f64> = (0..=20_000)
            .map(|k| -PI + 2.0 * PI * k as f64 / 20_000.0)
            .collect();
        th.extend([
            PI,
            -PI,
            0.0,
            -0.0,
            PI / 4.0,
            -PI / 4.0,
            3.0 * PI / 4.0,
            1e-300,
        ]);
        let (mut s, mut c) = (vec![0.0; th.len()], vec![0.0; th.len()]);
        sin_cos_fill(&th, &mut s, &mut c);
        for (k, t) in th.iter().enumerate() {
            let (s0, c0) = t.sin_cos();
            assert!(
                (s[k] - s0).abs() <= 2.3e-16 && (c[k] - c0).abs() <= 2.3e-16,
                "{t}"
            );
        }
        // a heading outside [−π, π] takes the library path for all
        th[3] = 10.0;
        sin_cos_fill(&th, &mut s, &mut c);
        assert_eq!((s[3], c[3]), 10.0f64.sin_cos());
    }

    #[test]
    fn a_single_link_is_satisfied() {
        let mut p = vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(3.0, 1.0, 0.4)];
        let t = Pose2::new(2.0, 0.0, 0.0);
        let m = relax_links(&mut p, &[(0, 1, t)], 0.5, 200, 1e-13).unwrap();
        assert!(relax_links(&mut p, &[(0, 2, t)], 0.5, 1, 0.0).is_err());
        assert!(m < 1e-13);
        let q = p[0].compose(&t);
        assert!((q.x - p[1].x).abs() < 1e-12 && (q.y - p[1].y).abs() < 1e-12);
        assert!(wrap_angle(q.theta - p[1].theta).abs() < 1e-12);
        // the correction is symmetric (p_i += c·r, p_j −= c·r), so the sum of
        // the two ends, hence their midpoint (1.5, 0.5) and mean heading 0.2,
        // is invariant; only rounding (an ulp of the coordinates per pass)
        // can move it
        let mid = |a: f64, b: f64| (a + b) / 2.0;
        assert!((mid(p[0].x, p[1].x) - 1.5).abs() < 1e-12, "{p:?}");
        assert!((mid(p[0].y, p[1].y) - 0.5).abs() < 1e-12, "{p:?}");
        assert!((mid(p[0].theta, p[1].theta) - 0.2).abs() < 1e-12, "{p:?}");
    }

    #[test]
    fn an_inconsistent_triangle_shares_its_error() {
        // three equal links whose turns add up to 2π + 0.3: no pose set satisfies all
        let t = Pose2::new(1.0, 0.0, 2.0 * std::f64::consts::PI / 3.0 + 0.1);
        let mut p = vec![
            Pose2::new(0.0, 0.0, 0.0),
            Pose2::new(1.1, 0.0, 2.094),
            Pose2::new(0.5, 0.95, -2.094),
        ];
        let links = [(0, 1, t), (1, 2, t), (2, 0, t)];
        let m = relax_links(&mut p, &links, 0.5, 2000, 1e-12).unwrap();
        assert!(m < 1e-12, "converged");
        // the 0.3 rad disagreement is shared: no link keeps all of it and none is
        // exact. (The fixed point of the link-by-link passes is not the
        // least-squares one: measured residuals 0.2, 0.1, 0.1.)
        let r: Vec<f64> = links
            .iter()
            .map(|&(i, j, t)| {
                let q = p[i].compose(&t);
                q.distance(&p[j])
                    .max(wrap_angle(q.theta - p[j].theta).abs())
            })
            .collect();
        assert!(r.iter().all(|v| *v > 1e-3 && *v < 0.3 - 1e-3), "{r:?}");
    }
}
