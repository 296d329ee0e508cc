//! Navigation and exploration metrics as Habitat-Lab and Active Neural SLAM define
//! them, as pure functions over an [`EpisodeLog`].
//!
//! * Success `S = 1[STOP called ∧ d_T < r]` (Habitat `Success`, `r` = success distance).
//! * SPL `= S · l / max(l, p)` (Anderson et al. 2018), `l` the geodesic start–goal
//!   distance, `p` the agent's path length `Σ_t ‖x_t − x_{t−1}‖`.
//! * Soft-SPL `= max(0, 1 − d_T/l) · l / max(l, p)` (Habitat `SoftSPL`).
//! * Distance to goal `d_T` (geodesic, at the end of the episode).
//! * DTS, distance to success `= max(d_T − r, 0)`.
//! * Coverage: explored free area in m² and as a fraction of the explorable area
//!   (ANS, Chaplot et al. 2020).

use crate::geometry::Vec2;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// What metrics need from one navigation episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeLog {
    /// True positions `x_0 … x_T` (m).
    pub positions: Vec<Vec2>,
    /// Whether the agent called STOP.
    pub called_stop: bool,
    /// Geodesic start–goal distance `l` (m).
    pub start_distance: f64,
    /// Geodesic distance to the goal at the end `d_T` (m).
    pub final_distance: f64,
    /// Success radius `r` (m).
    pub success_distance: f64,
}

/// All navigation metrics of an episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavMetrics {
    /// Success (0 or 1).
    pub success: f64,
    /// SPL.
    pub spl: f64,
    /// Soft-SPL.
    pub soft_spl: f64,
    /// Final geodesic distance to goal (m).
    pub distance_to_goal: f64,
    /// Distance to success (m).
    pub dts: f64,
    /// Path length (m).
    pub path_length: f64,
}

/// Path length `p = Σ_t ‖x_t − x_{t−1}‖`.
pub fn path_length(positions: &[Vec2]) -> f64 {
    positions.windows(2).map(|w| w[0].dist(w[1])).sum()
}

/// Success: STOP called strictly within the success distance.
pub fn success(log: &EpisodeLog) -> f64 {
    if log.called_stop && log.final_distance < log.success_distance {
        1.0
    } else {
        0.0
    }
}

fn efficiency(log: &EpisodeLog) -> f64 {
    let l = log.start_distance;
    let p = path_length(&log.positions);
    if l.max(p) > 0.0 { l / l.max(p) } else { 1.0 }
}

/// SPL `= S · l / max(l, p)`.
pub fn spl(log: &EpisodeLog) -> f64 {
    success(log) * efficiency(log)
}

/// Soft-SPL `= max(0, 1 − d_T / l) · l / max(l, p)`.
pub fn soft_spl(log: &EpisodeLog) -> f64 {
    let soft = if log.start_distance > 0.0 {
        (1.0 - log.final_distance / log.start_distance).max(0.0)
    } else {
        1.0
    };
    soft * efficiency(log)
}

/// Distance to success `max(d_T − r, 0)`.
pub fn dts(log: &EpisodeLog) -> f64 {
    (log.final_distance - log.success_distance).max(0.0)
}

/// All navigation metrics; errors on a log with no positions or non-finite distances.
pub fn nav_metrics(log: &EpisodeLog) -> Result<NavMetrics> {
    if log.positions.is_empty() {
        return Err(Error::InvalidValue {
            what: "episode log".into(),
            index: "positions".into(),
            value: "[]".into(),
            reason: "needs at least the start position".into(),
        });
    }
    for (name, v) in [
        ("start_distance", log.start_distance),
        ("final_distance", log.final_distance),
        ("success_distance", log.success_distance),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::InvalidValue {
                what: "episode log".into(),
                index: name.into(),
                value: format!("{v}"),
                reason: "must be finite and >= 0".into(),
            });
        }
    }
    Ok(NavMetrics {
        success: success(log),
        spl: spl(log),
        soft_spl: soft_spl(log),
        distance_to_goal: log.final_distance,
        dts: dts(log),
        path_length: path_length(&log.positions),
    })
}

/// Explored area and fraction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Explored explorable area (m²).
    pub area_m2: f64,
    /// Explored / explorable area.
    pub fraction: f64,
}

/// Coverage from per-cell masks: `area = |explored ∧ explorable| · cell_area`,
/// `fraction = |explored ∧ explorable| / |explorable|`.
pub fn coverage(explored: &[bool], explorable: &[bool], cell_area: f64) -> Result<Coverage> {
    if explored.len() != explorable.len() {
        return Err(Error::Shape {
            what: "coverage masks".into(),
            expected: format!("{}", explorable.len()),
            found: format!("{}", explored.len()),
        });
    }
    let total = explorable.iter().filter(|b| **b).count();
    let seen = explored
        .iter()
        .zip(explorable)
        .filter(|(a, b)| **a && **b)
        .count();
    Ok(Coverage {
        area_m2: seen as f64 * cell_area,
        fraction: if total > 0 {
            seen as f64 / total as f64
        } else {
            0.0
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(called_stop: bool, d_t: f64, pts: &[(f64, f64)]) -> EpisodeLog {
        EpisodeLog {
            positions: pts.iter().map(|&(x, y)| Vec2::new(x, y)).collect(),
            called_stop,
            start_distance: 4.0,
            final_distance: d_t,
            success_distance: 1.0,
        }
    }

    #[test]
    fn hand_computed_episodes() {
        // Path (0,0)->(3,0)->(3,4): p = 3 + 4 = 7; l = 4; stopped at d_T = 0.5.
        let a = log(true, 0.5, &[(0.0, 0.0), (3.0, 0.0), (3.0, 4.0)]);
        let m = nav_metrics(&a).unwrap();
        assert_eq!(m.success, 1.0);
        assert!((m.path_length - 7.0).abs() < 1e-12);
        assert!((m.spl - 4.0 / 7.0).abs() < 1e-12);
        assert!((m.soft_spl - (1.0 - 0.5 / 4.0) * 4.0 / 7.0).abs() < 1e-12);
        assert_eq!(m.dts, 0.0);
        // Same path, no STOP: failure, SPL 0, Soft-SPL unchanged.
        let b = log(false, 0.5, &[(0.0, 0.0), (3.0, 0.0), (3.0, 4.0)]);
        let m = nav_metrics(&b).unwrap();
        assert_eq!((m.success, m.spl), (0.0, 0.0));
        assert!((m.soft_spl - 0.875 * 4.0 / 7.0).abs() < 1e-12);
        // STOP exactly at the radius is not a success (strict <); DTS = 0.
        let c = log(true, 1.0, &[(0.0, 0.0), (1.0, 0.0)]);
        assert_eq!(success(&c), 0.0);
        assert_eq!(dts(&c), 0.0);
        // Short path (p = 1 < l = 4): efficiency capped at 1; stopped 2.5 m away: DTS 1.5.
        let d = log(true, 2.5, &[(0.0, 0.0), (1.0, 0.0)]);
        assert_eq!(spl(&d), 0.0);
        assert!((soft_spl(&d) - (1.0 - 2.5 / 4.0)).abs() < 1e-12);
        assert!((dts(&d) - 1.5).abs() < 1e-12);
        // Ended farther than it started: Soft-SPL clipped to 0.
        assert_eq!(soft_spl(&log(true, 6.0, &[(0.0, 0.0)])), 0.0);
        assert!(nav_metrics(&log(true, f64::NAN, &[(0.0, 0.0)])).is_err());
        assert!(nav_metrics(&log(true, 1.0, &[])).is_err());
    }

    #[test]
    fn coverage_counts_only_explorable_cells() {
        let explored = [true, true, false, true];
        let explorable = [true, false, true, true];
        let c = coverage(&explored, &explorable, 0.25).unwrap();
        assert!((c.area_m2 - 0.5).abs() < 1e-12);
        assert!((c.fraction - 2.0 / 3.0).abs() < 1e-12);
        assert!(coverage(&explored, &explorable[..3], 0.25).is_err());
    }
}
