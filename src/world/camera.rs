//! Pinhole camera configuration and the rendered frame buffers.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// A level pinhole camera mounted on the robot.
///
/// Focal length in pixels `f = (W/2) / tan(hfov/2)`, square pixels, principal point at
/// the image centre; the vertical field of view follows from the aspect ratio.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraConfig {
    /// Image width (pixels).
    pub width: usize,
    /// Image height (pixels).
    pub height: usize,
    /// Horizontal field of view (degrees).
    pub hfov_deg: f64,
    /// Height of the optical centre above the floor (m).
    pub height_m: f64,
}

impl Default for CameraConfig {
    /// 64 × 80 (H × W), 90° HFOV, camera 0.88 m above the floor (Habitat's default agent).
    fn default() -> Self {
        Self {
            width: 80,
            height: 64,
            hfov_deg: 90.0,
            height_m: 0.88,
        }
    }
}

impl CameraConfig {
    /// Checks the configuration against a scene's ceiling height.
    pub fn validate(&self, ceiling: f64) -> Result<()> {
        if self.width == 0 || self.height == 0 || self.width > 4096 || self.height > 4096 {
            return Err(Error::InvalidValue {
                what: "camera resolution".into(),
                index: "height x width".into(),
                value: format!("{} x {}", self.height, self.width),
                reason: "each side must be in 1..=4096".into(),
            });
        }
        if !(self.hfov_deg.is_finite() && self.hfov_deg > 1.0 && self.hfov_deg < 179.0) {
            return Err(Error::InvalidValue {
                what: "camera hfov_deg".into(),
                index: "-".into(),
                value: format!("{}", self.hfov_deg),
                reason: "must be in (1, 179) degrees".into(),
            });
        }
        if !(self.height_m.is_finite() && self.height_m > 0.0 && self.height_m < ceiling) {
            return Err(Error::InvalidValue {
                what: "camera height_m".into(),
                index: "-".into(),
                value: format!("{}", self.height_m),
                reason: format!("must be in (0, ceiling height {ceiling})"),
            });
        }
        Ok(())
    }

    /// Focal length in pixels.
    pub fn focal_px(&self) -> f64 {
        self.width as f64 / 2.0 / (self.hfov_deg.to_radians() / 2.0).tan()
    }
}

/// One rendered egocentric frame, row-major, row 0 at the top, column 0 at the left.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// Interleaved sRGB, `3 · W · H` bytes.
    pub rgb: Vec<u8>,
    /// Metric z-depth along the optical axis (m), `W · H`; 0 where nothing was hit.
    pub depth: Vec<f32>,
    /// Semantic labels ([`SemanticClass`](super::SemanticClass) values), `W · H`.
    pub semantic: Vec<u8>,
}

impl Frame {
    /// A black frame of the given size.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            rgb: vec![0; 3 * width * height],
            depth: vec![0.0; width * height],
            semantic: vec![0; width * height],
        }
    }

    /// Mean absolute difference of the RGB bytes of two frames of equal size (0–255).
    pub fn rgb_mad(&self, other: &Frame) -> f64 {
        assert_eq!(self.rgb.len(), other.rgb.len(), "frames of different size");
        let s: u64 = self
            .rgb
            .iter()
            .zip(&other.rgb)
            .map(|(a, b)| (*a as i32 - *b as i32).unsigned_abs() as u64)
            .sum();
        s as f64 / self.rgb.len() as f64
    }
}
