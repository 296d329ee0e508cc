//! Where a map's odometry increments come from (paper 000 §III-B-2): the wheel odometry of
//! the observation, the horizon-scan matcher initialised with it ([`match_scans`]), or the
//! learned visual odometry `F_vo` on the previous and current frames.

#[cfg(feature = "neural")]
use super::place_data::place_view;
#[cfg(feature = "neural")]
use super::vo_data::vo_view_config;
use crate::Result;
#[cfg(feature = "neural")]
use crate::generative::neural::odometry::VisualOdometry;
#[cfg(feature = "neural")]
use crate::generative::neural::ssm::SsmImage;
use crate::generative::pose::{Scan, ScanMatchConfig, match_scans};
use crate::geometry::Pose2;
use crate::world::NavObservation;
use crate::world::camera::CameraConfig;
#[cfg(feature = "neural")]
use std::sync::Arc;

/// Range beyond which depth returns are dropped from the horizon scans (m).
pub const SCAN_RANGE: f64 = 6.0;

/// The source.
#[derive(Clone, Debug)]
pub enum OdometrySource {
    /// The observation's (noisy) wheel odometry.
    Wheel,
    /// Point-to-line ICP of the horizon scans of consecutive frames from the wheel increment
    /// (the wheel increment where the match is refused).
    Scan(ScanMatchConfig),
    /// `F_vo` on consecutive frames.
    #[cfg(feature = "neural")]
    Visual(Arc<VisualOdometry>),
}

impl OdometrySource {
    /// Short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Wheel => "wheel",
            Self::Scan(_) => "scan",
            #[cfg(feature = "neural")]
            Self::Visual(_) => "F_vo",
        }
    }
}

#[derive(Clone, Debug)]
enum Previous {
    None,
    Scan(Scan),
    #[cfg(feature = "neural")]
    View(SsmImage),
}

/// Turns observations into odometry increments from one [`OdometrySource`].
#[derive(Clone, Debug)]
pub struct OdometryEstimator {
    source: OdometrySource,
    camera: CameraConfig,
    previous: Previous,
}

impl OdometryEstimator {
    /// An estimator for frames of `camera`.
    ///
    /// # Errors
    /// `F_vo` built for another frame size.
    pub fn new(source: OdometrySource, camera: CameraConfig) -> Result<Self> {
        #[cfg(feature = "neural")]
        if let OdometrySource::Visual(vo) = &source {
            let e = &vo.config().encoder;
            if (camera.height, camera.width) != (e.height, e.width) {
                return Err(crate::Error::Config(format!(
                    "camera {}x{} does not match F_vo's {}x{} input",
                    camera.height, camera.width, e.height, e.width
                )));
            }
        }
        Ok(Self {
            source,
            camera,
            previous: Previous::None,
        })
    }

    /// Forgets the previous frame (a new episode).
    pub fn reset(&mut self) {
        self.previous = Previous::None;
    }

    /// The increment since the previous frame (the wheel's for the first frame after a
    /// reset, which is zero at an episode's start).
    ///
    /// # Errors
    /// A frame of the wrong size or a non-finite `F_vo` output.
    pub fn increment(&mut self, obs: &NavObservation) -> Result<Pose2> {
        let wheel = obs.odometry;
        match &self.source {
            OdometrySource::Wheel => Ok(wheel),
            OdometrySource::Scan(cfg) => {
                let f = &obs.frame;
                let scan = Scan::horizon(
                    &f.depth,
                    f.width,
                    f.height,
                    self.camera.focal_px(),
                    SCAN_RANGE,
                )?;
                let d = match &self.previous {
                    Previous::Scan(prev) => {
                        match_scans(&scan, prev, wheel, cfg).map_or(wheel, |m| m.pose)
                    }
                    _ => wheel,
                };
                self.previous = Previous::Scan(scan);
                Ok(d)
            }
            #[cfg(feature = "neural")]
            OdometrySource::Visual(vo) => {
                let view = place_view(&obs.frame, &vo_view_config(&vo.config().encoder))?;
                let d = match &self.previous {
                    Previous::View(prev) => vo.predict(&[vo.stack(prev, &view)?])?[0],
                    _ => wheel,
                };
                self.previous = Previous::View(view);
                Ok(d)
            }
        }
    }
}
