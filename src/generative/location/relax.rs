//! Graph relaxation of the experience map (paper 003 eq. 16; RatSLAM).

use crate::generative::pose::{Pose2, wrap_angle};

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
/// Complexity: `O(loops · links)`.
pub fn relax_links(
    poses: &mut [Pose2],
    links: &[(usize, usize, Pose2)],
    correction: f64,
    loops: usize,
    tolerance: f64,
) -> f64 {
    let mut moved = 0.0;
    let mut before: Vec<Pose2> = Vec::new();
    for _ in 0..loops {
        before.clear();
        before.extend_from_slice(poses);
        for &(i, j, t) in links {
            let (pi, pj) = (poses[i], poses[j]);
            let (s, c) = pi.theta.sin_cos();
            let px = pi.x + c * t.x - s * t.y;
            let py = pi.y + s * t.x + c * t.y;
            let (ex, ey) = (pj.x - px, pj.y - py);
            let et = wrap_angle(pj.theta - (pi.theta + t.theta));
            poses[i] = Pose2::new(
                pi.x + correction * ex,
                pi.y + correction * ey,
                pi.theta + correction * et,
            );
            poses[j] = Pose2::new(
                pj.x - correction * ex,
                pj.y - correction * ey,
                pj.theta - correction * et,
            );
        }
        moved = poses
            .iter()
            .zip(&before)
            .map(|(a, b)| a.distance(b).max(wrap_angle(a.theta - b.theta).abs()))
            .fold(0.0, f64::max);
        if moved < tolerance {
            break;
        }
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_link_is_satisfied() {
        let mut p = vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(3.0, 1.0, 0.4)];
        let t = Pose2::new(2.0, 0.0, 0.0);
        let m = relax_links(&mut p, &[(0, 1, t)], 0.5, 200, 1e-13);
        assert!(m < 1e-13);
        let q = p[0].compose(&t);
        assert!((q.x - p[1].x).abs() < 1e-12 && (q.y - p[1].y).abs() < 1e-12);
        assert!(wrap_angle(q.theta - p[1].theta).abs() < 1e-12);
        // the correction is symmetric: the midpoint of the two ends stays put
        assert!(((p[0].x + p[1].x) / 2.0 - 1.5).abs() < 0.5);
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
        let m = relax_links(&mut p, &links, 0.5, 2000, 1e-12);
        assert!(m < 1e-12, "converged");
        // the 0.3 rad disagreement is shared: no link keeps all of it and none is
        // exact. (The fixed point of the link-by-link passes is not the
        // least-squares one: measured residuals 0.2, 0.1, 0.1.)
        let r: Vec<f64> = links
            .iter()
            .map(|&(i, j, t)| {
                let q = p[i].compose(&t);
                q.distance(&p[j]).max(wrap_angle(q.theta - p[j].theta).abs())
            })
            .collect();
        assert!(r.iter().all(|v| *v > 1e-3 && *v < 0.3 - 1e-3), "{r:?}");
    }
}
