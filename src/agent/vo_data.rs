//! Data and drift figures for `F_vo` ([`generative::neural::odometry`](crate::generative::neural::odometry))
//! from expert drives in the simulated apartments: consecutive frames stacked with their
//! true relative pose, next to the two other odometry sources a map can use — the wheel
//! odometry (noisy, [`NoiseConfig`](crate::world::robot::NoiseConfig)) and the horizon-scan
//! matcher ([`match_scans`], initialised with the wheel increment).

use super::map_drive::{MapDriveConfig, expert_drive};
use super::place_data::{place_camera, place_view};
use crate::Result;
use crate::generative::neural::odometry::{VisualOdometry, VoSample};
use crate::generative::neural::place::PlaceEncoderConfig;
use crate::generative::pose::{Scan, ScanMatchConfig, match_scans};
use crate::geometry::Pose2;
use crate::world::camera::Frame;
use crate::world::scenes::{Split, apartment};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use super::odometry_source::SCAN_RANGE;

/// One drive's frame pairs with every odometry source's increment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VoDrive {
    /// Stacked consecutive views (the `F_vo` input), one per step.
    pub samples: Vec<VoSample>,
    /// The wheel odometry's increment per step.
    pub wheel: Vec<Pose2>,
    /// The scan matcher's increment per step (the wheel's where the match is refused).
    pub scan: Vec<Pose2>,
}

/// The single-view configuration of `F_vo`'s stacked input.
pub fn vo_view_config(vo: &PlaceEncoderConfig) -> PlaceEncoderConfig {
    PlaceEncoderConfig {
        channels: vo.channels / 2,
        ..vo.clone()
    }
}

fn horizon(frame: &Frame, focal: f64) -> Result<Scan> {
    Scan::horizon(&frame.depth, frame.width, frame.height, focal, SCAN_RANGE)
}

/// Drives the expert in `split` apartment `scene` and records every step's stacked pair,
/// true relative pose, wheel and scan-matched increments.
///
/// # Errors
/// As [`expert_drive`].
pub fn vo_drive(
    vo: &VisualOdometry,
    split: Split,
    scene: usize,
    cfg: &MapDriveConfig,
) -> Result<VoDrive> {
    let view_cfg = vo_view_config(&vo.config().encoder);
    let camera = place_camera(&view_cfg);
    let focal = camera.focal_px();
    let scan_cfg = ScanMatchConfig::default();
    let mut out = VoDrive::default();
    let mut prev: Option<(crate::generative::neural::ssm::SsmImage, Scan, Pose2)> = None;
    expert_drive(&apartment(split, scene)?, camera, cfg, |f| {
        let view = place_view(f.frame, &view_cfg)?;
        let scan = horizon(f.frame, focal)?;
        if let Some((pv, ps, pp)) = &prev {
            let wheel = f.odometry;
            let matched = match_scans(&scan, ps, wheel, &scan_cfg).map_or(wheel, |m| m.pose);
            out.samples.push(VoSample {
                pair: vo.stack(pv, &view)?,
                delta: f.pose.relative_to(pp),
            });
            out.wheel.push(wheel);
            out.scan.push(matched);
        }
        prev = Some((view, scan, f.pose));
        Ok(())
    })?;
    Ok(out)
}

/// Drives in apartments `scenes` of `split`, in parallel, one seed per apartment.
///
/// # Errors
/// As [`vo_drive`].
pub fn vo_drives(
    vo: &VisualOdometry,
    split: Split,
    scenes: &[usize],
    cfg: &MapDriveConfig,
) -> Result<Vec<VoDrive>> {
    scenes
        .par_iter()
        .map(|&k| {
            let c = MapDriveConfig {
                seed: cfg.seed ^ (k as u64).wrapping_mul(0x9e37_79b9),
                ..cfg.clone()
            };
            vo_drive(vo, split, k, &c)
        })
        .collect()
}

/// Error of one odometry source over drives.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OdometryError {
    /// RMS translation error per step (m).
    pub step_translation: f64,
    /// RMS heading error per step (rad).
    pub step_heading: f64,
    /// Mean final position error of the integrated trajectory as a fraction of the path
    /// length driven.
    pub drift: f64,
}

/// [`OdometryError`] of `estimates[d][t]` against the truth of `drives[d]`.
pub fn odometry_error(drives: &[VoDrive], estimates: &[Vec<Pose2>]) -> OdometryError {
    let (mut st, mut sh, mut n, mut drift) = (0.0, 0.0, 0usize, 0.0);
    for (d, est) in drives.iter().zip(estimates) {
        let (mut truth, mut integ, mut path) = (Pose2::default(), Pose2::default(), 0.0);
        for (s, e) in d.samples.iter().zip(est) {
            st += (s.delta.x - e.x).powi(2) + (s.delta.y - e.y).powi(2);
            sh += crate::geometry::wrap_angle(s.delta.theta - e.theta).powi(2);
            n += 1;
            truth = truth.compose(&s.delta);
            integ = integ.compose(e);
            path += s.delta.norm();
        }
        drift += truth.distance(&integ) / path.max(1e-9);
    }
    let nf = n.max(1) as f64;
    OdometryError {
        step_translation: (st / nf).sqrt(),
        step_heading: (sh / nf).sqrt(),
        drift: drift / drives.len().max(1) as f64,
    }
}
