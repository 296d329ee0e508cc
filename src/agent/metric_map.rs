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

/// Labelled clouds of `count` frames rendered from seeded collision-free poses of a scene
/// (a stand-in for a recorded drive when only the clouds matter, as in benchmarks).
///
/// # Errors
/// An invalid camera for the scene, a scene without free space.
pub fn sampled_clouds(
    scene: &crate::world::Scene,
    camera: CameraConfig,
    count: usize,
    seed: u64,
    max_depth: f64,
) -> Result<Vec<PointCloud>> {
    use rand::SeedableRng;
    let renderer = crate::world::Renderer::new(scene, camera)?;
    let grid = crate::world::OccupancyGrid::from_scene(scene, 0.05, 0.0)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let pose = crate::world::episode::sample_free_pose(scene, &grid, 0.2, &mut rng)?;
            frame_cloud(&renderer.render(&pose), &camera, &pose, max_depth, 1)
        })
        .collect()
}
