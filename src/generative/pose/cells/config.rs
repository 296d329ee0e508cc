//! The parameters of the pose-cell network (paper 003 §5.2; OpenRatSLAM's constants).

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Parameters of the pose-cell network. Defaults are paper 003 §5.2 (a
/// 61 × 61 × 36 cube) and OpenRatSLAM's (excitation 7³ cells σ 1, inhibition
/// 5³ cells σ 2, global inhibition 2·10⁻⁵, 1 m cells, packet centre averaged
/// over ±3 cells).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseCellConfig {
    /// Cells along `(x, y, θ)`; every axis wraps.
    pub dims: [usize; 3],
    /// Size of one x–y cell in metres.
    pub cell_size: f64,
    /// Excitation kernel width in cells (odd).
    pub excite_size: usize,
    /// Excitation kernel standard deviation in cells.
    pub excite_sigma: f64,
    /// Inhibition kernel width in cells (odd).
    pub inhibit_size: usize,
    /// Inhibition kernel standard deviation in cells.
    pub inhibit_sigma: f64,
    /// Global inhibition subtracted from every cell (activity is clamped at 0).
    pub global_inhibition: f64,
    /// Half-width (cells) of the window around the maximum used to decode the packet centre.
    pub decode_radius: usize,
    /// Mixing weight `ε` of a uniform floor in the prior of the pose-estimation
    /// term: `P_ε = (1 − ε) P + ε / N` keeps the KL finite when evidence puts
    /// activity where odometry predicted none.
    pub prior_floor: f64,
}

impl Default for PoseCellConfig {
    fn default() -> Self {
        Self {
            dims: [61, 61, 36],
            cell_size: 1.0,
            excite_size: 7,
            excite_sigma: 1.0,
            inhibit_size: 5,
            inhibit_sigma: 2.0,
            global_inhibition: 2e-5,
            decode_radius: 3,
            prior_floor: 1e-9,
        }
    }
}

impl PoseCellConfig {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        for (a, &d) in self.dims.iter().enumerate() {
            if d == 0 {
                return Err(bad("pose-cell dims", &format!("[{a}]"), d, "must be ≥ 1"));
            }
        }
        for (name, k) in [
            ("excite_size", self.excite_size),
            ("inhibit_size", self.inhibit_size),
        ] {
            if k % 2 == 0 {
                return Err(bad(name, "", k, "kernel width must be odd"));
            }
        }
        for (name, v) in [
            ("cell_size", self.cell_size),
            ("excite_sigma", self.excite_sigma),
            ("inhibit_sigma", self.inhibit_sigma),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, "", v, "must be finite and > 0"));
            }
        }
        if !(self.global_inhibition.is_finite() && self.global_inhibition >= 0.0) {
            return Err(bad(
                "global_inhibition",
                "",
                self.global_inhibition,
                "must be finite and ≥ 0",
            ));
        }
        if !(self.prior_floor > 0.0 && self.prior_floor < 1.0) {
            return Err(bad(
                "prior_floor",
                "",
                self.prior_floor,
                "must be in (0, 1)",
            ));
        }
        Ok(())
    }

    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// Always false for a validated configuration.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

pub(super) fn bad(what: &str, index: &str, value: impl std::fmt::Display, reason: &str) -> Error {
    Error::InvalidValue {
        what: what.into(),
        index: index.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}
