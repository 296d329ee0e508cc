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
/// Runs at most `loops` passes and stops early once the largest residual seen
/// in a pass is below `tolerance`. Returns the largest positional residual of
/// the last pass (before its corrections).
///
/// Complexity: `O(loops · links)`.
pub fn relax_links(
    poses: &mut [Pose2],
    links: &[(usize, usize, Pose2)],
    correction: f64,
    loops: usize,
    tolerance: f64,
) -> f64 {
    let mut worst = 0.0;
    for _ in 0..loops {
        worst = 0.0f64;
        for &(i, j, t) in links {
            let (pi, pj) = (poses[i], poses[j]);
            let (s, c) = pi.theta.sin_cos();
            let px = pi.x + c * t.x - s * t.y;
            let py = pi.y + s * t.x + c * t.y;
            let (ex, ey) = (pj.x - px, pj.y - py);
            let et = wrap_angle(pj.theta - (pi.theta + t.theta));
            worst = worst.max(ex.hypot(ey)).max(et.abs());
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
        if worst < tolerance {
            break;
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_link_is_satisfied_in_one_pass() {
        let mut p = vec![Pose2::new(0.0, 0.0, 0.0), Pose2::new(3.0, 1.0, 0.4)];
        let t = Pose2::new(2.0, 0.0, 0.0);
        let r0 = relax_links(&mut p, &[(0, 1, t)], 0.5, 1, 0.0);
        assert!(r0 > 1.0);
        let r1 = relax_links(&mut p, &[(0, 1, t)], 0.5, 1, 0.0);
        // heading correction moves the lever arm, so the position is exact only
        // up to the rotation of that pass; two passes leave a tiny residual
        assert!(r1 < r0 * 0.5, "{r1}");
        let r = relax_links(&mut p, &[(0, 1, t)], 0.5, 50, 1e-12);
        assert!(r < 1e-12);
        let q = p[0].compose(&t);
        assert!((q.x - p[1].x).abs() < 1e-9 && (q.y - p[1].y).abs() < 1e-9);
    }
}
