//! The bridge from rendered frames to the metric map: a frame's depth and labels
//! back-projected through the camera's intrinsics and the robot's pose (paper `001`, §3.2).

use crate::Result;
use crate::generative::map::{DepthKind, Intrinsics, PointCloud, RigidTransform, back_project};
use crate::geometry::Pose2;
use crate::world::{CameraConfig, Frame};

/// The intrinsics of our renderer's camera: a centred pinhole with `f = (W/2) / tan(hfov/2)`.
pub fn camera_intrinsics(camera: &CameraConfig) -> Intrinsics {
    Intrinsics::centred(camera.width, camera.height, camera.focal_px())
}

/// The labelled world-frame cloud of one frame seen from `pose` (the renderer's depth is
/// z-depth); depths beyond `max_depth` and holes are dropped, every `stride`-th pixel kept.
///
/// # Errors
/// A frame whose size is not the camera's, a zero stride.
pub fn frame_cloud(
    frame: &Frame,
    camera: &CameraConfig,
    pose: &Pose2,
    max_depth: f64,
    stride: usize,
) -> Result<PointCloud> {
    let to_world = RigidTransform::level_camera(pose.x, pose.y, pose.theta, camera.height_m);
    back_project(
        &frame.depth,
        Some(&frame.semantic),
        &camera_intrinsics(camera),
        DepthKind::ZDepth,
        &to_world,
        max_depth,
        stride,
    )
}
