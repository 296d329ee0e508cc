//! All-at-once (Jacobi) graph relaxation: paper 003 eq. 16 evaluated for every
//! node from the poses of the previous pass.

use super::relax::{check_links, sin_cos_fill, wrap_near};
use crate::Result;
use crate::geometry::Pose2;

/// Passes between exact recomputations of the cached `sin θ`, `cos θ`.
const REFRESH: usize = 64;

/// Relaxes map poses with all-at-once (Jacobi) passes of eq. 16.
///
/// Every pass first computes the residual of every link `(i, j, t)`,
/// `r = (p_j − (p_i ⊕ t)` in position, `θ_j − θ_i − t_θ` wrapped to `(−π, π]`),
/// from the poses at the start of the pass, and then moves every node at once:
///
/// `Δp_k = (c / n_k) · [ Σ_{links k→j} r − Σ_{links i→k} r ]`
///
/// with `c = correction` and `n_k` the number of links at node `k`. This is
/// eq. 16 (`Δp^i = ½ [Σ_inbound (…) + Σ_outbound (…)]`, each term the
/// disagreement of one link seen from node `i`) with the sum replaced by the
/// mean over the node's links: for a node with one link it is eq. 16 exactly;
/// the literal sum with ½ overshoots wherever a node has more than one link
/// (on an even ring the alternating mode is multiplied by `1 − ½·4 = −1` every
/// pass and never decays; nodes with three or more links diverge). With the
/// mean, the linearised position update is `x ← x − c·D⁻¹(L x − b)` (graph
/// Laplacian `L`, degrees `D`), whose factors `1 − c·λ(D⁻¹L)` lie in
/// `[1 − 2c, 1]`, i.e. in `[0, 1]` for RatSLAM's `c = ½`: no overshoot.
/// A self-link (`i == j`) adds `+r` and `−r` to the same node and is skipped.
/// The degree-weighted mean pose `Σ n_k p_k` is left unchanged by every pass.
///
/// Fixed point: `Σ_{k→j} r = Σ_{i→k} r` at every node, which is the
/// least-squares configuration of the headings (`min Σ r_θ²`) and, for those
/// headings, of the positions (`min Σ |r_xy|²`); eq. 16 ignores the pull of
/// the position residuals on the headings, as RatSLAM does. A consistent graph
/// ends with every link satisfied (tested, also against a brute-force
/// least-squares solution). Compared with the link-by-link
/// [`relax_links`](super::relax_links) (Gauss–Seidel), a pass moves
/// information along a chain of links one node at a time instead of all the
/// way down the chain, so it needs more passes to spread a correction, but
/// every pass is independent of the link order, and its fixed point is the
/// least-squares one.
///
/// Runs at most `loops` passes and stops early once no pose moved by more than
/// `tolerance` (metres or radians) in a pass; returns that largest movement of
/// the last pass (0 when `loops` is 0). Errors when a link names a pose that
/// does not exist.
///
/// Complexity: `O(loops · (links + poses))`. Implementation: node state in
/// structure-of-arrays form; links `k → k + 1` (the common case in an
/// experience map, whose new nodes link to the previous one) are stored as a
/// dense band indexed by `k`, and one loop over the nodes computes each band
/// residual and moves each node (the residual of link `k → k + 1` is carried
/// in registers to node `k + 1`); runs of interior nodes (a band link in and
/// out, no other link, so `n_k = 2`) take a branch-free variant without
/// masks or scatter sums that vectorises (AVX2 where the CPU has it, same
/// numbers: no fused multiply–adds). The other links are scattered into sums
/// first. `sin θ`, `cos θ` are carried through the heading corrections (a
/// short series for the small angle) and recomputed every 64 passes, and in
/// any pass that turns a node by 0.05 rad or more. Agrees with a direct
/// implementation of the update to 1e-12 (tested). Timings against
/// [`relax_links`](super::relax_links): `cargo run --release --example location_speed`.
///
/// Reference: `papers/hierarchical-active-inference.md` (eq. 16).
///
/// ```
/// use actinf::generative::location::relax_links_jacobi;
/// use actinf::geometry::Pose2;
/// // a square whose last corner is 0.4 m off: relaxation pulls it into shape
/// let t = Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2);
/// let links = [(0, 1, t), (1, 2, t), (2, 3, t), (3, 0, t)];
/// let mut p = vec![Pose2::new(0.0, 0.0, 0.0); 4];
/// for k in 1..4 {
///     p[k] = p[k - 1].compose(&t);
/// }
/// p[3].x += 0.4;
/// let moved = relax_links_jacobi(&mut p, &links, 0.5, 500, 1e-12)?;
/// assert!(moved < 1e-12);
/// let q = p[3].compose(&t);
/// assert!(q.distance(&p[0]) < 1e-9);
/// # Ok::<(), actinf::Error>(())
/// ```
pub fn relax_links_jacobi(
    poses: &mut [Pose2],
    links: &[(usize, usize, Pose2)],
    correction: f64,
    loops: usize,
    tolerance: f64,
) -> Result<f64> {
    let n = check_links(poses.len(), links)?;
    if n == 0 || loops == 0 {
        return Ok(0.0);
    }
    let mut ws = Workspace::new(poses, links, correction);
    let mut moved = 0.0;
    for pass in 0..loops {
        if pass > 0 && pass % REFRESH == 0 {
            ws.refresh_sin_cos();
        }
        moved = ws.pass().sqrt();
        if moved < tolerance {
            break;
        }
    }
    for (k, q) in poses.iter_mut().enumerate() {
        // wrap_near keeps headings in (−π, π], so no re-wrapping is needed
        *q = Pose2 {
            x: ws.x[k],
            y: ws.y[k],
            theta: ws.th[k],
        };
    }
    Ok(moved)
}

/// Node state, the band of `k → k + 1` links, the other links and the
/// per-pass scratch of [`relax_links_jacobi`].
struct Workspace {
    /// Node poses (`x`, `y`, `θ` with one padding element at the end, so the
    /// band loop may read node `k + 1` for every `k`) and the cached
    /// `sin θ`, `cos θ`.
    x: Vec<f64>,
    y: Vec<f64>,
    th: Vec<f64>,
    sn: Vec<f64>,
    cs: Vec<f64>,
    /// `c / n_k` (0 for a node without links).
    w: Vec<f64>,
    /// Band link `k → k + 1`: present (1) or not (0, always for the last
    /// node), and its transform.
    bm: Vec<f64>,
    btx: Vec<f64>,
    bty: Vec<f64>,
    btt: Vec<f64>,
    /// Sums of the other links' residuals at each node (0 at nodes without
    /// such links; the entries the scatter wrote are cleared after use).
    ax: Vec<f64>,
    ay: Vec<f64>,
    at: Vec<f64>,
    /// The other links: endpoints and transform.
    ends: Vec<[usize; 2]>,
    tr: Vec<[f64; 3]>,
    /// Maximal runs `[a, b)` of interior nodes: a band link in and a band
    /// link out and no other link, so `n_k = 2` and no scatter sum.
    runs: Vec<[usize; 2]>,
    /// `c / 2`, the weight of an interior node.
    half: f64,
}

impl Workspace {
    fn new(poses: &[Pose2], links: &[(usize, usize, Pose2)], correction: f64) -> Self {
        let n = poses.len();
        let zeros = |m: usize| vec![0.0f64; m];
        let mut ws = Self {
            x: poses.iter().map(|q| q.x).chain([0.0]).collect(),
            y: poses.iter().map(|q| q.y).chain([0.0]).collect(),
            th: poses
                .iter()
                .map(|q| wrap_near(q.theta))
                .chain([0.0])
                .collect(),
            sn: zeros(n),
            cs: zeros(n),
            w: zeros(n),
            bm: zeros(n),
            btx: zeros(n),
            bty: zeros(n),
            btt: zeros(n),
            ax: zeros(n),
            ay: zeros(n),
            at: zeros(n),
            ends: Vec::new(),
            tr: Vec::new(),
            runs: Vec::new(),
            half: 0.5 * correction,
        };
        for &(i, j, t) in links {
            if i == j {
                continue;
            }
            ws.w[i] += 1.0;
            ws.w[j] += 1.0;
            if j == i + 1 && ws.bm[i] == 0.0 {
                ws.bm[i] = 1.0;
                (ws.btx[i], ws.bty[i], ws.btt[i]) = (t.x, t.y, wrap_near(t.theta));
            } else {
                ws.ends.push([i, j]);
                ws.tr.push([t.x, t.y, wrap_near(t.theta)]);
            }
        }
        let mut general = vec![false; n];
        for &[i, j] in &ws.ends {
            (general[i], general[j]) = (true, true);
        }
        let interior = |k: usize| k > 0 && ws.bm[k] == 1.0 && ws.bm[k - 1] == 1.0 && !general[k];
        let mut k = 0;
        while k < n {
            if interior(k) {
                let a = k;
                while k < n && interior(k) {
                    k += 1;
                }
                ws.runs.push([a, k]);
            } else {
                k += 1;
            }
        }
        for v in &mut ws.w {
            *v = if *v > 0.0 { correction / *v } else { 0.0 };
        }
        ws.refresh_sin_cos();
        ws
    }

    fn refresh_sin_cos(&mut self) {
        let n = self.sn.len();
        sin_cos_fill(&self.th[..n], &mut self.sn, &mut self.cs);
    }

    /// One pass; returns the largest squared movement (position² or heading²).
    /// The two dense loops run as AVX2 code where the CPU has it (the same
    /// operations in the same order, so the same numbers: no fused
    /// multiply–adds are formed).
    fn pass(&mut self) -> f64 {
        for (e, t) in self.ends.iter().zip(&self.tr) {
            let [i, j] = *e;
            let (s, c) = (self.sn[i], self.cs[i]);
            let ex = self.x[j] - (self.x[i] + c * t[0] - s * t[1]);
            let ey = self.y[j] - (self.y[i] + s * t[0] + c * t[1]);
            let et = wrap_once(self.th[j] - (self.th[i] + t[2]));
            self.ax[i] += ex;
            self.ay[i] += ey;
            self.at[i] += et;
            self.ax[j] -= ex;
            self.ay[j] -= ey;
            self.at[j] -= et;
        }
        #[cfg(target_arch = "x86_64")]
        let (large_turns, moved2) = if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { update_all_avx2(self) }
        } else {
            update_all(self)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let (large_turns, moved2) = update_all(self);
        for &[i, j] in &self.ends {
            (self.ax[i], self.ay[i], self.at[i]) = (0.0, 0.0, 0.0);
            (self.ax[j], self.ay[j], self.at[j]) = (0.0, 0.0, 0.0);
        }
        if large_turns > 0 {
            self.refresh_sin_cos();
        }
        moved2
    }
}

/// [`update_all`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn update_all_avx2(ws: &mut Workspace) -> (usize, f64) {
    update_all(ws)
}

/// [`update_nodes`] over all nodes in order: each run of interior nodes in
/// one dense loop, the nodes between runs one by one. Returns the number of
/// nodes turned by 0.05 rad or more and the largest squared movement.
#[inline(always)]
fn update_all(ws: &mut Workspace) -> (usize, f64) {
    let n = ws.w.len();
    let mut carry = Carry::default();
    let mut k = 0;
    for r in 0..ws.runs.len() {
        let [a, b] = ws.runs[r];
        if k < a {
            update_nodes::<false>(ws, k, a, &mut carry);
        }
        update_nodes::<true>(ws, a, b, &mut carry);
        k = b;
    }
    if k < n {
        update_nodes::<false>(ws, k, n, &mut carry);
    }
    (carry.large, f64::from_bits(carry.most as u64))
}

/// What the node loop carries from one node (and one run) to the next.
#[derive(Default)]
struct Carry {
    /// Residual of the band link into the next node (0 when it has none).
    r: [f64; 3],
    /// Nodes turned by 0.05 rad or more so far.
    large: usize,
    /// Largest squared movement so far, as the bits of a non-negative f64,
    /// which order like the values: an integer max, which vectorises.
    most: i64,
}

/// Moves nodes `a..b` by `w_k` times their summed residuals and turns their
/// cached `sin θ`, `cos θ`, in one loop: the residual of band link `k → k + 1`
/// is computed from node `k` before its move and node `k + 1` before its own
/// (the loop reaches it next), and carried to node `k + 1` in registers, so
/// every residual sees the poses of the previous pass. `INTERIOR`: all nodes
/// of the range are interior (weight `c/2`, band links in and out, no scatter
/// sum), which leaves out three loads and the band mask.
#[inline(always)]
fn update_nodes<const INTERIOR: bool>(ws: &mut Workspace, a: usize, b: usize, carry: &mut Carry) {
    let (x, y, th) = (&mut ws.x[a..=b], &mut ws.y[a..=b], &mut ws.th[a..=b]);
    let (sn, cs) = (&mut ws.sn[a..b], &mut ws.cs[a..b]);
    let (w, bm) = (&ws.w[a..b], &ws.bm[a..b]);
    let (ax, ay, at) = (&ws.ax[a..b], &ws.ay[a..b], &ws.at[a..b]);
    let (tx, ty, tt) = (&ws.btx[a..b], &ws.bty[a..b], &ws.btt[a..b]);
    let half = ws.half;
    let [mut px, mut py, mut pt] = carry.r;
    let (mut large, mut most) = (carry.large, carry.most);
    for k in 0..b - a {
        let (s, c) = (sn[k], cs[k]);
        let mut rx = x[k + 1] - (x[k] + c * tx[k] - s * ty[k]);
        let mut ry = y[k + 1] - (y[k] + s * tx[k] + c * ty[k]);
        let mut rt = wrap_once(th[k + 1] - (th[k] + tt[k]));
        let (dx, dy, d);
        if INTERIOR {
            dx = half * (rx - px);
            dy = half * (ry - py);
            d = half * (rt - pt);
        } else {
            (rx, ry, rt) = (bm[k] * rx, bm[k] * ry, bm[k] * rt);
            let wk = w[k];
            dx = wk * ((ax[k] + rx) - px);
            dy = wk * ((ay[k] + ry) - py);
            d = wk * ((at[k] + rt) - pt);
        }
        (px, py, pt) = (rx, ry, rt);
        x[k] += dx;
        y[k] += dy;
        th[k] = wrap_once(th[k] + d);
        // sin d, cos d to |d|⁹/9! and |d|⁸/8! (< 1e-15 for |d| < 0.05)
        let d2 = d * d;
        let sd = d + d * d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 - d2 * (1.0 / 5040.0)));
        let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 - d2 * (1.0 / 720.0)));
        sn[k] = s * cd + c * sd;
        cs[k] = c * cd - s * sd;
        let v = dx * dx + dy * dy;
        let v = if d2 > v { d2 } else { v };
        most = most.max(v.to_bits() as i64);
        large += usize::from(d2 >= 0.0025);
    }
    carry.r = [px, py, pt];
    (carry.large, carry.most) = (large, most);
}

/// `a` wrapped into `(−π, π]` for `a ∈ (−3π, 3π]` (one turn added or
/// subtracted), branch-free so that the loops using it vectorise.
#[inline(always)]
fn wrap_once(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let a = if a > PI { a - TAU } else { a };
    if a <= -PI { a + TAU } else { a }
}

#[cfg(test)]
mod tests {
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
        let wsum = |f: &dyn Fn(&Pose2) -> f64| -> f64 {
            start.iter().zip(&deg).map(|(q, d)| f(q) * d).sum()
        };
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
}
