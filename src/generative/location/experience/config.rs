//! The parameters of the experience map (paper 003 §4.3 and §5.2; RatSLAM's relaxation
//! constants) and its pose metric on the wrapping pose-cell coordinates.

use crate::generative::location::relax_schedule::RelaxationSchedule;
use crate::geometry::wrap_angle;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Parameters of the experience map. Defaults: paper 003 §5.2 (δ_s = 0.04,
/// δ_p = 6 pose cells, over the default 61 × 61 × 36 pose-cell cube) and
/// RatSLAM (correction 0.5, 20 relaxation loops).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExperienceConfig {
    /// States match when their cosine distance is below δ_s.
    pub state_threshold: f64,
    /// Poses match when their (wrapped) Euclidean distance is below δ_p.
    pub pose_threshold: f64,
    /// Period of each pose axis (`None`: no wrap), so pose-cell coordinates
    /// are compared across the cube's edges.
    pub pose_periods: [Option<f64>; 3],
    /// Relaxation correction factor (eq. 16's ½).
    pub correction: f64,
    /// Relaxation passes after each map change.
    pub relax_loops: usize,
    /// Relaxation stops early, and the map counts as settled, once no pose
    /// moves by more than this in a pass.
    pub relax_tolerance: f64,
    /// Order of the relaxation corrections (default link by link, RatSLAM's
    /// Gauss–Seidel order; see [`RelaxationSchedule`]). Absent in older
    /// saved maps, which load with the default.
    #[serde(default)]
    pub relax_schedule: RelaxationSchedule,
    /// `ε` in the localisation `Q(l) ∝ 1 / (D + ε)` (keeps an exact match finite).
    pub distance_floor: f64,
    /// Keep the heading offset on a re-localisation (OpenRatSLAM's
    /// `relative_rad`): the robot matched to a node is not assumed to face
    /// the node's heading. Its map heading becomes the node's plus the offset
    /// between its pose-cell heading and the node's (axis 2 of the pose, one
    /// `pose_periods[2]` = 2π, or radians without a period), and a
    /// loop-closure link carries that offset in its heading change. Without it
    /// (`false`, and in maps saved before the field existed) a match within
    /// δ_p, which admits up to δ_p of heading difference, rotates the map at
    /// each re-localisation during a turn.
    #[serde(default)]
    pub relative_heading: bool,
}

impl Default for ExperienceConfig {
    fn default() -> Self {
        Self {
            state_threshold: 0.04,
            pose_threshold: 6.0,
            pose_periods: [Some(61.0), Some(61.0), Some(36.0)],
            correction: 0.5,
            relax_loops: 20,
            relax_tolerance: 1e-9,
            relax_schedule: RelaxationSchedule::GaussSeidel,
            distance_floor: 1e-6,
            relative_heading: true,
        }
    }
}

impl ExperienceConfig {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        let pos = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::InvalidValue {
                    what: format!("experience map config {name}"),
                    index: String::new(),
                    value: v.to_string(),
                    reason: "must be finite and > 0".into(),
                })
            }
        };
        pos("state_threshold", self.state_threshold)?;
        pos("pose_threshold", self.pose_threshold)?;
        pos("distance_floor", self.distance_floor)?;
        pos("correction", self.correction)?;
        if self.correction > 1.0 {
            return Err(Error::Config(format!(
                "relaxation correction {} must be in (0, 1]",
                self.correction
            )));
        }
        if !(self.relax_tolerance.is_finite() && self.relax_tolerance >= 0.0) {
            return Err(Error::Config(format!(
                "relaxation tolerance {} must be finite and ≥ 0",
                self.relax_tolerance
            )));
        }
        for (a, p) in self.pose_periods.iter().enumerate() {
            if let Some(p) = p {
                pos(&format!("pose_periods[{a}]"), *p)?;
            }
        }
        Ok(())
    }

    /// Pose distance `√Σ_a d_a²` with `d_a` the wrapped difference on periodic axes.
    pub fn pose_distance(&self, a: &[f64; 3], b: &[f64; 3]) -> f64 {
        let mut s = 0.0;
        for k in 0..3 {
            let mut d = (a[k] - b[k]).abs();
            if let Some(p) = self.pose_periods[k] {
                d = d.rem_euclid(p);
                d = d.min(p - d);
            }
            s += d * d;
        }
        s.sqrt()
    }

    /// Heading of pose `a` relative to pose `b` in radians: the wrapped
    /// difference on axis 2 scaled so one `pose_periods[2]` is 2π (radians
    /// as they are without a period); 0 when `relative_heading` is off.
    pub fn relative_heading(&self, a: &[f64; 3], b: &[f64; 3]) -> f64 {
        if !self.relative_heading {
            return 0.0;
        }
        match self.pose_periods[2] {
            Some(p) => wrap_angle((a[2] - b[2]) * std::f64::consts::TAU / p),
            None => wrap_angle(a[2] - b[2]),
        }
    }
}
