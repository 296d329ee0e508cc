//! Correlative scan-to-map localisation: the pose posterior given a range
//! scan and a map of obstacle points, evaluated exhaustively on a grid of
//! pose offsets around the predicted pose (the idea of Olson, "Real-time
//! correlative scan matching", ICRA 2009).
//!
//! The observation model is a likelihood field: a scan point that lands at
//! distance `d` from the nearest map point has likelihood
//! `ε + (1 − ε) exp(−d² / 2σ²)` ([`LikelihoodField`]). With the predicted
//! pose as a Gaussian prior `N(p̂, Σ)`, the posterior over the offsets
//! `δ = (δx, δy, δθ)` of a window around `p̂` is
//!
//! `Q(δ) ∝ exp(−½ δᵀ Σ⁻¹ δ + (n_eff / n) Σᵢ ln ℓ(R(δ) zᵢ))`,
//!
//! where the `n` scan points count as `n_eff` independent ones (neighbouring
//! beams of one wall are not independent evidence). [`scan_posterior`]
//! returns its mean and covariance. Where the scan does not constrain a
//! direction (along an aisle of parallel racks) the posterior stays at the
//! prior there; where it does, the mean moves to the map. Unlike ICP, the
//! search does not depend on a basin of convergence, so a prediction that
//! is off by most of the window is still pulled back.

use crate::geometry::Pose2;
use crate::{Error, Result};

/// Obstacle-point likelihood on a regular grid (map frame).
#[derive(Debug, Clone)]
pub struct LikelihoodField {
    origin: [f64; 2],
    resolution: f64,
    width: usize,
    height: usize,
    /// `ln(ε + (1 − ε) exp(−d² / 2σ²))` per cell.
    log_likelihood: Vec<f32>,
    floor: f32,
}

impl LikelihoodField {
    /// The field of `points` (map frame, m) on cells of `resolution` m,
    /// spreading each point over `3σ`, with the floor `ε` for a scan point
    /// far from every map point (a return the map does not explain: a
    /// moved object, an unmapped corner). The grid covers the points'
    /// bounding box plus `margin` m. Errors on an empty or non-finite point
    /// set and on non-positive parameters.
    pub fn new(
        points: &[[f64; 2]],
        resolution: f64,
        sigma: f64,
        floor: f64,
        margin: f64,
    ) -> Result<Self> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !(pos(resolution) && pos(sigma) && pos(floor) && floor < 1.0 && margin >= 0.0) {
            return Err(Error::Config(format!(
                "likelihood field: resolution {resolution}, sigma {sigma} must be > 0, floor {floor} in (0, 1), margin {margin} ≥ 0"
            )));
        }
        if points.is_empty() {
            return Err(Error::Config("likelihood field of no points".into()));
        }
        if let Some(i) = points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(Error::InvalidValue {
                what: "likelihood-field point".into(),
                index: format!("[{i}]"),
                value: format!("{:?}", points[i]),
                reason: "map points must be finite".into(),
            });
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let pad = margin + 3.0 * sigma;
        let origin = [lo[0] - pad, lo[1] - pad];
        let cells = |k: usize| ((hi[k] - lo[k] + 2.0 * pad) / resolution).ceil() as usize + 1;
        let (width, height) = (cells(0), cells(1));
        if width.saturating_mul(height) > 50_000_000 {
            return Err(Error::Config(format!(
                "likelihood field of {width} × {height} cells is too large; coarsen the resolution"
            )));
        }
        // squared distance to the nearest point, within 3σ of some point
        let mut d2 = vec![f64::INFINITY; width * height];
        let reach = (3.0 * sigma / resolution).ceil() as isize;
        for p in points {
            let ci = ((p[0] - origin[0]) / resolution).floor() as isize;
            let cj = ((p[1] - origin[1]) / resolution).floor() as isize;
            for j in (cj - reach).max(0)..=(cj + reach).min(height as isize - 1) {
                for i in (ci - reach).max(0)..=(ci + reach).min(width as isize - 1) {
                    let cx = origin[0] + (i as f64 + 0.5) * resolution;
                    let cy = origin[1] + (j as f64 + 0.5) * resolution;
                    let e = (cx - p[0]).powi(2) + (cy - p[1]).powi(2);
                    let cell = &mut d2[j as usize * width + i as usize];
                    *cell = cell.min(e);
                }
            }
        }
        let log_likelihood = d2
            .iter()
            .map(|&e| (floor + (1.0 - floor) * (-e / (2.0 * sigma * sigma)).exp()).ln() as f32)
            .collect();
        Ok(Self {
            origin,
            resolution,
            width,
            height,
            log_likelihood,
            floor: floor.ln() as f32,
        })
    }

    /// `ln ℓ` at a map-frame point (the floor outside the grid).
    pub fn log_likelihood(&self, p: [f64; 2]) -> f64 {
        let [i, j] = self.cell_index(p);
        self.at(i, j)
    }

    /// `Σᵢ ln ℓ(pose ⊕ zᵢ)`: the log-likelihood of body-frame scan points
    /// `z` seen from `pose` (map frame). `O(points)`.
    pub fn scan_log_likelihood(&self, pose: &Pose2, points: &[[f64; 2]]) -> f64 {
        points
            .iter()
            .map(|q| {
                let w = pose.compose(&Pose2::new(q[0], q[1], 0.0));
                self.log_likelihood([w.x, w.y])
            })
            .sum()
    }

    /// Grid resolution (m).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The (possibly outside) cell of a map-frame point.
    fn cell_index(&self, p: [f64; 2]) -> [isize; 2] {
        [
            ((p[0] - self.origin[0]) / self.resolution).floor() as isize,
            ((p[1] - self.origin[1]) / self.resolution).floor() as isize,
        ]
    }

    /// `ln ℓ` of cell `(i, j)` (the floor outside the grid).
    fn at(&self, i: isize, j: isize) -> f64 {
        if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
            return f64::from(self.floor);
        }
        f64::from(self.log_likelihood[j as usize * self.width + i as usize])
    }
}

/// Parameters of [`scan_posterior`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrelativeConfig {
    /// Half width (m) of the x and y offset window.
    pub linear_window: f64,
    /// Half width (rad) of the heading window.
    pub angular_window: f64,
    /// Heading step (rad); the x–y step is the field's resolution.
    pub angular_step: f64,
    /// Prior standard deviations `(σx, σy, σθ)` of the prediction (m, m, rad).
    pub prior_sd: [f64; 3],
    /// How many independent points the scan counts as (`n_eff`).
    pub effective_points: f64,
    /// Fewest scan points for an update.
    pub min_points: usize,
}

impl Default for CorrelativeConfig {
    fn default() -> Self {
        Self {
            linear_window: 0.6,
            angular_window: 0.25,
            angular_step: 0.025,
            prior_sd: [0.4, 0.4, 0.15],
            effective_points: 20.0,
            min_points: 20,
        }
    }
}

impl CorrelativeConfig {
    fn validate(&self) -> Result<()> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !(pos(self.linear_window)
            && pos(self.angular_window)
            && pos(self.angular_step)
            && self.prior_sd.iter().all(|&s| pos(s))
            && pos(self.effective_points)
            && self.min_points > 0)
        {
            return Err(Error::Config(format!(
                "correlative matching parameters must be finite and > 0: {self:?}"
            )));
        }
        Ok(())
    }
}

/// The pose posterior of [`scan_posterior`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanPosterior {
    /// Posterior mean pose (map frame).
    pub mean: Pose2,
    /// The most probable pose on the grid.
    pub mode: Pose2,
    /// Posterior covariance of `(x, y, θ)`.
    pub covariance: [[f64; 3]; 3],
    /// Mean `ln ℓ` per scan point at the prediction and at the mode: how much
    /// better the map explains the scan after the update.
    pub fit: [f64; 2],
}

/// The posterior over poses near `prior` given body-frame scan `points`
/// (see the module documentation); `None` with fewer than
/// [`CorrelativeConfig::min_points`] points. The scan points are subsampled
/// evenly to at most 400. Errors on invalid parameters or a non-finite prior.
pub fn scan_posterior(
    field: &LikelihoodField,
    points: &[[f64; 2]],
    prior: &Pose2,
    cfg: &CorrelativeConfig,
) -> Result<Option<ScanPosterior>> {
    cfg.validate()?;
    if !prior.is_finite() {
        return Err(Error::Config(format!(
            "scan posterior: prior {prior:?} is not finite"
        )));
    }
    if points.len() < cfg.min_points {
        return Ok(None);
    }
    let stride = points.len().div_ceil(400);
    let pts: Vec<[f64; 2]> = points.iter().step_by(stride).copied().collect();
    let n = pts.len() as f64;
    let weight = cfg.effective_points / n;
    let r = field.resolution;
    let nl = (cfg.linear_window / r).round() as isize;
    let na = (cfg.angular_window / cfg.angular_step).round() as isize;
    let [sx, sy, st] = cfg.prior_sd;
    // log posterior per (δθ, δx, δy) offset
    let mut grid = Vec::with_capacity(((2 * na + 1) * (2 * nl + 1).pow(2)) as usize);
    // the x–y offsets are whole cells, so each rotated point's cell is found once
    let mut cells = vec![[0isize; 2]; pts.len()];
    for a in -na..=na {
        let dth = a as f64 * cfg.angular_step;
        let (s, c) = (prior.theta + dth).sin_cos();
        for (q, p) in cells.iter_mut().zip(&pts) {
            *q = field.cell_index([prior.x + c * p[0] - s * p[1], prior.y + s * p[0] + c * p[1]]);
        }
        for i in -nl..=nl {
            let dx = i as f64 * r;
            for j in -nl..=nl {
                let dy = j as f64 * r;
                let ll: f64 = cells.iter().map(|q| field.at(q[0] + i, q[1] + j)).sum();
                let lp = -0.5 * ((dx / sx).powi(2) + (dy / sy).powi(2) + (dth / st).powi(2));
                grid.push(([dx, dy, dth], lp + weight * ll, ll / n));
            }
        }
    }
    let best = grid
        .iter()
        .copied()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("the window has at least one offset");
    let at_prior = grid
        .iter()
        .find(|g| g.0 == [0.0, 0.0, 0.0])
        .map_or(best.2, |g| g.2);
    let mut z = 0.0;
    let mut m = [0.0; 3];
    let mut mm = [[0.0; 3]; 3];
    for (d, lp, _) in &grid {
        let w = (lp - best.1).exp();
        z += w;
        for a in 0..3 {
            m[a] += w * d[a];
            for b in 0..3 {
                mm[a][b] += w * d[a] * d[b];
            }
        }
    }
    let mut covariance = [[0.0; 3]; 3];
    for v in &mut m {
        *v /= z;
    }
    for a in 0..3 {
        for b in 0..3 {
            covariance[a][b] = mm[a][b] / z - m[a] * m[b];
        }
    }
    let offset = |d: [f64; 3]| Pose2::new(prior.x + d[0], prior.y + d[1], prior.theta + d[2]);
    Ok(Some(ScanPosterior {
        mean: offset(m),
        mode: offset(best.0),
        covariance,
        fit: [at_prior, best.2],
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L-shaped corner: walls along x = 2 and y = −1.5 (map frame).
    fn corner() -> Vec<[f64; 2]> {
        let mut p: Vec<[f64; 2]> = (0..60).map(|k| [2.0, -1.5 + 0.05 * k as f64]).collect();
        p.extend((0..50).map(|k| [-0.5 + 0.05 * k as f64, -1.5]));
        p
    }

    /// `points` (map frame) seen from `pose`, in the body frame.
    fn seen_from(pose: &Pose2, points: &[[f64; 2]]) -> Vec<[f64; 2]> {
        points
            .iter()
            .map(|p| {
                let b = Pose2::new(p[0], p[1], 0.0).relative_to(pose);
                [b.x, b.y]
            })
            .collect()
    }

    fn field(points: &[[f64; 2]]) -> LikelihoodField {
        LikelihoodField::new(points, 0.05, 0.05, 0.05, 1.0).unwrap()
    }

    #[test]
    fn a_scan_is_most_likely_from_where_it_was_seen() {
        let map = corner();
        let f = field(&map);
        let truth = Pose2::new(0.3, 0.2, 0.1);
        let scan = seen_from(&truth, &map);
        let at = f.scan_log_likelihood(&truth, &scan);
        // each point on a map point: ln ℓ = ln 1 = 0 up to the cell's offset
        assert!(at > -0.5 * scan.len() as f64, "{at}");
        for off in [
            Pose2::new(0.4, 0.2, 0.1),
            Pose2::new(0.3, 0.35, 0.1),
            Pose2::new(0.3, 0.2, 0.2),
        ] {
            assert!(f.scan_log_likelihood(&off, &scan) < at - 5.0, "{off:?}");
        }
        assert_eq!(f.scan_log_likelihood(&truth, &[]), 0.0);
    }

    #[test]
    fn a_corner_pulls_an_offset_prediction_back_to_the_truth() {
        let map = corner();
        let truth = Pose2::new(0.3, 0.2, 0.1);
        let scan = seen_from(&truth, &map);
        let prior = Pose2::new(0.7, -0.15, 0.22);
        let cfg = CorrelativeConfig {
            prior_sd: [1.0, 1.0, 0.5],
            ..CorrelativeConfig::default()
        };
        let post = scan_posterior(&field(&map), &scan, &prior, &cfg)
            .unwrap()
            .unwrap();
        assert!(post.mode.distance(&truth) < 0.08, "{:?}", post.mode);
        assert!(
            (post.mode.theta - truth.theta).abs() < 0.03,
            "{:?}",
            post.mode
        );
        assert!(post.mean.distance(&truth) < 0.1, "{:?}", post.mean);
        assert!(post.fit[1] > post.fit[0] + 1.0, "{:?}", post.fit);
        // both directions are constrained: a sharp posterior
        assert!(post.covariance[0][0] < 0.01 && post.covariance[1][1] < 0.01);
    }

    #[test]
    fn a_single_wall_leaves_the_along_wall_offset_at_the_prior() {
        // wall x = 2 only: y is unconstrained, x and θ are
        let map: Vec<[f64; 2]> = (0..200).map(|k| [2.0, -5.0 + 0.05 * k as f64]).collect();
        let truth = Pose2::new(0.0, 0.0, 0.0);
        let scan: Vec<[f64; 2]> = seen_from(&truth, &map)
            .into_iter()
            .filter(|p| p[1].abs() < 1.5)
            .collect();
        let prior = Pose2::new(0.3, 0.25, 0.0);
        let post = scan_posterior(&field(&map), &scan, &prior, &CorrelativeConfig::default())
            .unwrap()
            .unwrap();
        assert!(post.mean.x.abs() < 0.06, "{:?}", post.mean);
        assert!((post.mean.y - 0.25).abs() < 0.05, "{:?}", post.mean);
        // the posterior spread along the wall stays near the prior's (0.4 m,
        // truncated by the ±0.6 m window), across it is small
        assert!(post.covariance[1][1] > 0.05, "{:?}", post.covariance);
        assert!(post.covariance[0][0] < 0.005, "{:?}", post.covariance);
    }

    #[test]
    fn too_few_points_give_no_update_and_bad_input_is_refused() {
        let f = field(&corner());
        let cfg = CorrelativeConfig::default();
        let prior = Pose2::default();
        assert!(
            scan_posterior(&f, &[[1.0, 0.0]; 5], &prior, &cfg)
                .unwrap()
                .is_none()
        );
        let bad = Pose2::new(f64::NAN, 0.0, 0.0);
        assert!(scan_posterior(&f, &corner(), &bad, &cfg).is_err());
        let cfg_bad = CorrelativeConfig {
            angular_step: 0.0,
            ..cfg
        };
        assert!(scan_posterior(&f, &corner(), &prior, &cfg_bad).is_err());
        assert!(LikelihoodField::new(&[], 0.1, 0.1, 0.05, 0.0).is_err());
        assert!(LikelihoodField::new(&[[f64::NAN, 0.0]], 0.1, 0.1, 0.05, 0.0).is_err());
        assert!(LikelihoodField::new(&[[0.0, 0.0]], 0.1, 0.1, 1.0, 0.0).is_err());
    }

    #[test]
    fn the_field_peaks_on_points_and_floors_far_away() {
        let f = LikelihoodField::new(&[[1.0, 1.0]], 0.05, 0.1, 0.01, 0.5).unwrap();
        // the cell holding the point: its centre is at most r/√2 away
        let peak = (0.01 + 0.99 * (-(0.05f64.powi(2) / 2.0) / (2.0 * 0.01)).exp()).ln();
        let at = f.log_likelihood([1.0, 1.0]);
        assert!(at >= peak - 1e-6 && at < 0.0, "{at} vs {peak}");
        assert!((f.log_likelihood([5.0, 5.0]) - 0.01f64.ln()).abs() < 1e-6);
        // 0.1 m away: the Gaussian at 0.1 m give or take the cell's r/√2
        let mid = f.log_likelihood([1.1, 1.0]);
        let ll = |d: f64| (0.01 + 0.99 * (-d * d / (2.0 * 0.01)).exp()).ln();
        let h = 0.05 / 2f64.sqrt();
        assert!(mid <= ll(0.1 - h) && mid >= ll(0.1 + h), "{mid}");
    }
}
