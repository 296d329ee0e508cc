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
mod tests;
