//! Planar range scans and their rigid alignment (point-to-point ICP).
//!
//! A depth camera's row at the horizon is a range scan; aligning the scan
//! seen now with the scan stored at a map node gives the robot's pose
//! relative to that node. RatSLAM takes only the heading offset from the
//! view match (`relative_rad`) and assumes the robot stands on the node;
//! along an aisle the view matches over metres, so that assumption puts the
//! robot up to δ_p off. The scan offset replaces it where the scan
//! constrains it (see [`match_scans`]).

use crate::geometry::Pose2;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Points of a planar scan in the robot's body frame (x forward, y left), metres.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Scan {
    points: Vec<[f64; 2]>,
}

impl Scan {
    /// A scan from body-frame points; errors on a non-finite point.
    pub fn from_points(points: Vec<[f64; 2]>) -> Result<Self> {
        if let Some(i) = points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(Error::InvalidValue {
                what: "scan point".into(),
                index: format!("[{i}]"),
                value: format!("{:?}", points[i]),
                reason: "scan points must be finite".into(),
            });
        }
        Ok(Self { points })
    }

    /// The scan of one depth-image row of a pinhole camera looking along the
    /// body x axis: column `u` at planar depth `z` is the point
    /// `(z, −z (u + ½ − W/2) / f)`. Depths that are not finite, not positive
    /// or beyond `max_range` are dropped (no return). Errors on a
    /// non-positive focal length or range.
    pub fn from_depth_row(depth_row: &[f32], focal_px: f64, max_range: f64) -> Result<Self> {
        if !(focal_px.is_finite() && focal_px > 0.0 && max_range.is_finite() && max_range > 0.0) {
            return Err(Error::Config(format!(
                "scan focal length {focal_px} and range {max_range} must be finite and > 0"
            )));
        }
        let c = depth_row.len() as f64 / 2.0;
        let points = depth_row
            .iter()
            .enumerate()
            .filter(|(_, z)| z.is_finite() && **z > 0.0 && f64::from(**z) <= max_range)
            .map(|(u, &z)| {
                let z = f64::from(z);
                [z, -z * (u as f64 + 0.5 - c) / focal_px]
            })
            .collect();
        Ok(Self { points })
    }

    /// The row just above the centre of a `width`-wide, `height`-high depth image (the
    /// horizon of a level camera) as a scan ([`Self::from_depth_row`]).
    ///
    /// # Errors
    /// A depth image of another size than `width × height`, or as `from_depth_row`.
    pub fn horizon(
        depth: &[f32],
        width: usize,
        height: usize,
        focal_px: f64,
        max_range: f64,
    ) -> Result<Self> {
        if depth.len() != width * height || height < 2 {
            return Err(Error::Shape {
                what: "depth image for a horizon scan".into(),
                expected: format!("{width} x {height} (height ≥ 2)"),
                found: format!("{} values", depth.len()),
            });
        }
        let row = height / 2 - 1;
        Self::from_depth_row(&depth[row * width..(row + 1) * width], focal_px, max_range)
    }

    /// The points.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// True when the straight path from the scan's origin to `target` (body
    /// frame, metres) lies in space this scan saw free: `target` within
    /// `half_fov` (rad) of the body x axis, so the path runs inside the field
    /// of view, and no return within `clearance` of the segment (a body of
    /// that radius could drive it). Returns beyond the scan's range were
    /// dropped, so an open direction has no points and counts as free out to
    /// that range. `O(points)`.
    pub fn path_seen_free(&self, target: [f64; 2], half_fov: f64, clearance: f64) -> bool {
        let len = target[0].hypot(target[1]);
        if !(len.is_finite() && half_fov.is_finite() && clearance.is_finite()) {
            return false;
        }
        if len > 0.0 && target[1].atan2(target[0]).abs() > half_fov {
            return false;
        }
        self.points
            .iter()
            .all(|p| segment_distance(*p, target) > clearance)
    }
}

/// Distance from `p` to the segment from the origin to `b`.
fn segment_distance(p: [f64; 2], b: [f64; 2]) -> f64 {
    let bb = b[0] * b[0] + b[1] * b[1];
    let t = if bb > 0.0 {
        ((p[0] * b[0] + p[1] * b[1]) / bb).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - t * b[0]).hypot(p[1] - t * b[1])
}

/// Parameters of [`match_scans`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScanMatchConfig {
    /// ICP iterations (Gauss–Newton steps).
    pub iterations: usize,
    /// Correspondence gate (m) of the first iteration …
    pub gate_start: f64,
    /// … shrinking geometrically to this one at the last.
    pub gate_end: f64,
    /// Neighbourhood radius (m) for the reference normals.
    pub normal_radius: f64,
    /// Fewest points in either scan, and fewest inliers at the end.
    pub min_points: usize,
    /// Fewest inliers at the end, as a fraction of the current scan's points.
    pub min_inlier_fraction: f64,
    /// Largest RMS point-to-line distance (m) of an accepted match.
    pub max_rmse: f64,
    /// Largest accepted distance (m) between the initial guess and the result.
    pub max_shift: f64,
    /// A translation direction `u` counts as unconstrained when the inliers'
    /// normals give it less than this share of the information,
    /// `Σ (n·u)² / n_inliers` (a wall or rack face seen alone: 0 along it).
    /// The position along `u` is then kept from the initial guess.
    pub min_information: f64,
}

impl Default for ScanMatchConfig {
    fn default() -> Self {
        Self {
            iterations: 30,
            gate_start: 0.6,
            gate_end: 0.15,
            normal_radius: 0.3,
            min_points: 12,
            min_inlier_fraction: 0.6,
            max_rmse: 0.05,
            max_shift: 2.5,
            min_information: 0.05,
        }
    }
}

/// An accepted alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanMatch {
    /// Pose of the current scan's frame in the reference scan's frame.
    pub pose: Pose2,
    /// RMS point-to-line distance (m) of the inliers.
    pub rmse: f64,
    /// Inlier correspondences.
    pub inliers: usize,
    /// False when one translation direction was unconstrained (a line) and
    /// the position along it came from the initial guess.
    pub fully_constrained: bool,
}

/// Aligns `current` to `reference` by point-to-line ICP from `init` (the
/// current frame's pose in the reference frame). Each reference point gets
/// the normal of the line through its neighbours within `normal_radius`.
/// Each iteration pairs every transformed current point `q = T a` with its
/// nearest reference point `b` (normal `n`) within the gate and takes one
/// Gauss–Newton step on `Σ ((q − b)·n)²` in `(t_x, t_y, θ)` (Jacobian
/// `[n_x, n_y, n·(−q_y, q_x)]`), composed on the left. A translation
/// direction the normals do not constrain (`min_information`) is held at the
/// guess. Returns `None` when the scans are too small, too few points pair
/// up, the residual is too large or the result moved more than `max_shift`
/// from the guess (see [`ScanMatchConfig`]). Cost `O(iterations · n · m)`.
pub fn match_scans(
    current: &Scan,
    reference: &Scan,
    init: Pose2,
    cfg: &ScanMatchConfig,
) -> Option<ScanMatch> {
    let (a, b) = (current.points(), reference.points());
    if a.len() < cfg.min_points || b.len() < cfg.min_points || !init.is_finite() {
        return None;
    }
    let normals = normals(b, cfg.normal_radius);
    let mut t = init;
    let ratio = if cfg.iterations > 1 {
        (cfg.gate_end / cfg.gate_start).powf(1.0 / (cfg.iterations - 1) as f64)
    } else {
        1.0
    };
    let mut gate = cfg.gate_start;
    let mut pairs = Vec::with_capacity(a.len());
    let mut fully_constrained = true;
    for _ in 0..cfg.iterations.max(1) {
        pair_up(a, b, &normals, &t, gate, &mut pairs);
        if pairs.len() < 3 {
            return None;
        }
        let (step, full) = gauss_newton_step(&pairs, cfg.min_information)?;
        fully_constrained = full;
        let (s, c) = step.theta.sin_cos();
        t = Pose2::new(
            c * t.x - s * t.y + step.x,
            s * t.x + c * t.y + step.y,
            t.theta + step.theta,
        );
        gate *= ratio;
    }
    pair_up(a, b, &normals, &t, cfg.gate_end, &mut pairs);
    let n = pairs.len();
    if n < cfg.min_points || (n as f64) < cfg.min_inlier_fraction * a.len() as f64 {
        return None;
    }
    let rmse = (pairs.iter().map(|p| p.r * p.r).sum::<f64>() / n as f64).sqrt();
    if rmse > cfg.max_rmse || (t.x - init.x).hypot(t.y - init.y) > cfg.max_shift {
        return None;
    }
    Some(ScanMatch {
        pose: t,
        rmse,
        inliers: n,
        fully_constrained,
    })
}

fn apply(t: &Pose2, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = t.theta.sin_cos();
    [t.x + c * p[0] - s * p[1], t.y + s * p[0] + c * p[1]]
}

/// Unit normal of the line through each point's neighbours (`None` with
/// fewer than 3 of them).
fn normals(b: &[[f64; 2]], radius: f64) -> Vec<Option<[f64; 2]>> {
    let r2 = radius * radius;
    b.iter()
        .map(|p| {
            let near: Vec<[f64; 2]> = b
                .iter()
                .filter(|q| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) <= r2)
                .copied()
                .collect();
            if near.len() < 3 {
                return None;
            }
            let (dir, _) = main_direction(&near);
            Some([-dir[1], dir[0]])
        })
        .collect()
}

/// A correspondence: the transformed current point, its point-to-line
/// residual and the reference normal.
struct Pair {
    q: [f64; 2],
    n: [f64; 2],
    r: f64,
}

/// Nearest reference point (with a normal) within `gate` of each transformed current point.
fn pair_up(
    a: &[[f64; 2]],
    b: &[[f64; 2]],
    normals: &[Option<[f64; 2]>],
    t: &Pose2,
    gate: f64,
    pairs: &mut Vec<Pair>,
) {
    pairs.clear();
    let g2 = gate * gate;
    for &p in a {
        let q = apply(t, p);
        let mut best = (g2, None);
        for (j, r) in b.iter().enumerate() {
            let d = (r[0] - q[0]).powi(2) + (r[1] - q[1]).powi(2);
            if d < best.0 && normals[j].is_some() {
                best = (d, Some(j));
            }
        }
        if let Some(j) = best.1 {
            let n = normals[j].expect("filtered above");
            let r = (q[0] - b[j][0]) * n[0] + (q[1] - b[j][1]) * n[1];
            pairs.push(Pair { q, n, r });
        }
    }
}

/// One Gauss–Newton step `(δx, δy, δθ)` on the point-to-line residuals, and
/// whether both translation directions were constrained.
fn gauss_newton_step(pairs: &[Pair], min_information: f64) -> Option<(Pose2, bool)> {
    use nalgebra::{Matrix2, Matrix3, Vector3};
    let mut h = Matrix3::<f64>::zeros();
    let mut g = Vector3::<f64>::zeros();
    for p in pairs {
        let j = Vector3::new(p.n[0], p.n[1], p.n[0] * -p.q[1] + p.n[1] * p.q[0]);
        h += j * j.transpose();
        g += j * p.r;
    }
    let m = pairs.len() as f64;
    let tt = Matrix2::new(h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]) / m;
    let eig = tt.symmetric_eigen();
    let mut full = true;
    for k in 0..2 {
        if eig.eigenvalues[k] < min_information {
            // hold the translation along this direction
            let u = eig.eigenvectors.column(k);
            let big = 1e6 * m;
            h[(0, 0)] += big * u[0] * u[0];
            h[(0, 1)] += big * u[0] * u[1];
            h[(1, 0)] += big * u[1] * u[0];
            h[(1, 1)] += big * u[1] * u[1];
            full = false;
        }
    }
    // a tiny damping keeps a pure-rotation-free set solvable
    h += Matrix3::identity() * 1e-9 * m;
    let d = h.cholesky()?.solve(&(-g));
    d.iter()
        .all(|v| v.is_finite())
        .then(|| (Pose2::new(d[0], d[1], d[2]), full))
}

/// Unit main direction of a point set and the standard deviation across it.
fn main_direction(points: &[[f64; 2]]) -> ([f64; 2], f64) {
    let n = points.len() as f64;
    if points.is_empty() {
        return ([1.0, 0.0], 0.0);
    }
    let m = points
        .iter()
        .fold([0.0; 2], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - m[0], p[1] - m[1]);
        xx += dx * dx / n;
        xy += dx * dy / n;
        yy += dy * dy / n;
    }
    let half_tr = 0.5 * (xx + yy);
    let disc = (0.25 * (xx - yy).powi(2) + xy * xy).sqrt();
    let minor = (half_tr - disc).max(0.0);
    let ang = 0.5 * (2.0 * xy).atan2(xx - yy);
    ([ang.cos(), ang.sin()], minor.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corner_scan() -> Vec<[f64; 2]> {
        // an L of walls: x = 3 (y ∈ [−1.5, 1.5]) and y = 1.5 (x ∈ [0.5, 3])
        let mut p: Vec<[f64; 2]> = (0..31).map(|i| [3.0, -1.5 + 0.1 * i as f64]).collect();
        p.extend((0..25).map(|i| [0.5 + 0.1 * i as f64, 1.5]));
        p
    }

    #[test]
    fn a_path_is_seen_free_only_inside_the_view_and_clear_of_returns() {
        let scan = Scan::from_points(corner_scan()).unwrap();
        let (fov, r) = (40f64.to_radians(), 0.2);
        // 2 m straight ahead: the wall at x = 3 is 1 m beyond the end
        assert!(scan.path_seen_free([2.0, 0.0], fov, r));
        // up to the wall: its returns lie within the clearance of the end
        assert!(!scan.path_seen_free([2.9, 0.0], fov, r));
        // towards the wall y = 1.5 at 35°: the segment ends 0.1 m short of it
        let (c, s) = (35f64.to_radians().cos(), 35f64.to_radians().sin());
        let t = [1.4 / s * c, 1.4];
        assert!(!scan.path_seen_free(t, fov, r));
        assert!(scan.path_seen_free([t[0] * 0.5, t[1] * 0.5], fov, r));
        // outside the field of view or behind: not seen, whatever is there
        assert!(!scan.path_seen_free([0.3, -0.5], fov, r));
        assert!(!scan.path_seen_free([-1.0, 0.0], fov, r));
        // the origin itself needs only clearance
        assert!(scan.path_seen_free([0.0, 0.0], fov, r));
        assert!(!scan.path_seen_free([1.0, f64::NAN], fov, r));
        // nothing returned (an open direction beyond the range): free
        assert!(
            Scan::from_points(vec![])
                .unwrap()
                .path_seen_free([1.0, 0.2], fov, r)
        );
    }

    #[test]
    fn recovers_a_known_rigid_offset() {
        let reference = Scan::from_points(corner_scan()).unwrap();
        // the current frame sits at `truth` in the reference frame
        let truth = Pose2::new(0.3, -0.2, 0.12);
        let inv = Pose2::default().relative_to(&truth);
        let cur: Vec<[f64; 2]> = corner_scan().into_iter().map(|p| apply(&inv, p)).collect();
        let current = Scan::from_points(cur).unwrap();
        let m = match_scans(
            &current,
            &reference,
            Pose2::default(),
            &ScanMatchConfig::default(),
        )
        .expect("a corner constrains the pose");
        assert!(m.fully_constrained);
        assert!((m.pose.x - truth.x).abs() < 1e-6, "{:?}", m.pose);
        assert!((m.pose.y - truth.y).abs() < 1e-6);
        assert!((m.pose.theta - truth.theta).abs() < 1e-6);
        assert!(m.rmse < 1e-6);
    }

    #[test]
    fn a_wall_does_not_move_the_guess_along_it() {
        let wall: Vec<[f64; 2]> = (0..40).map(|i| [2.0, -2.0 + 0.1 * i as f64]).collect();
        let reference = Scan::from_points(wall.clone()).unwrap();
        // current frame 0.2 m closer to the wall
        let cur: Vec<[f64; 2]> = wall.iter().map(|p| [p[0] - 0.2, p[1]]).collect();
        let current = Scan::from_points(cur).unwrap();
        let init = Pose2::new(0.0, 0.37, 0.0);
        let m = match_scans(&current, &reference, init, &ScanMatchConfig::default()).unwrap();
        assert!(!m.fully_constrained);
        assert!((m.pose.x - 0.2).abs() < 1e-3, "{:?}", m.pose);
        assert!((m.pose.y - 0.37).abs() < 1e-9, "{:?}", m.pose);
    }

    #[test]
    fn unrelated_or_small_scans_are_refused() {
        let reference = Scan::from_points(corner_scan()).unwrap();
        let far: Vec<[f64; 2]> = (0..30).map(|i| [8.0 + 0.3 * i as f64, -6.0]).collect();
        let current = Scan::from_points(far).unwrap();
        let cfg = ScanMatchConfig::default();
        assert!(match_scans(&current, &reference, Pose2::default(), &cfg).is_none());
        let tiny = Scan::from_points(vec![[1.0, 0.0]; 3]).unwrap();
        assert!(match_scans(&tiny, &reference, Pose2::default(), &cfg).is_none());
    }

    #[test]
    fn depth_rows_become_body_frame_points() {
        // a wall 2 m ahead seen by a 4-column camera with f = 2 px
        let s = Scan::from_depth_row(&[2.0, 2.0, f32::INFINITY, 9.0], 2.0, 8.0).unwrap();
        assert_eq!(s.points(), &[[2.0, 1.5], [2.0, 0.5]]);
        assert!(Scan::from_depth_row(&[1.0], 0.0, 8.0).is_err());
        assert!(Scan::from_points(vec![[f64::NAN, 0.0]]).is_err());
    }
}
