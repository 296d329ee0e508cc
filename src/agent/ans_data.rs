//! Data for paper 002's neural mapper
//! ([`generative::neural::ans`](crate::generative::neural::ans)): RGB frames at seeded free
//! poses of the procedural apartments with their ground-truth egocentric maps, computed
//! geometrically from the frame's depth at the same pose — Active Neural SLAM's geometric
//! projection (Chaplot et al. 2020, §3.1 and appendix: the depth back-projected to a point
//! cloud, the points in the robot's height band binned into the obstacle map, the area up
//! to the first obstacle into the explored map). It is the mapper's training target and the
//! reference its map IoU is measured against.
//!
//! Geometry. A pixel `(u, v)` of z-depth `d` lies at `forward = d`,
//! `right = (u − c_x)/f · d`, height `h_cam − (v − c_y)/f · d` above the floor (paper 001
//! eq. 1–3 in the robot's frame: [`back_project`](crate::generative::map::back_project) with
//! a level camera, as [`frame_cloud`](super::metric_map::frame_cloud) does in the world
//! frame). Obstacle cells hold at least one point whose height is in the band
//! ([`EgoProjection::band`], 0.05–0.7 m by default). Explored cells are those along each
//! image column's ray `t·(1, (u − c_x)/f)`, `t ∈ [0, t_max]`, with `t_max` the nearest
//! forward distance of the column's obstacle points or the vision range (3.2 m) — the
//! egocentric version of [`ExploredMap::observe`](crate::world::explored::ExploredMap::observe),
//! which stops at the first non-floor surface instead.

use super::segment_data::{Augment, PoseSource, SegScene, augmented_view, scene_frames};
use crate::generative::neural::ans::{AnsMapperConfig, AnsSample, EgoGrid};
use crate::world::camera::{CameraConfig, Frame};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The geometric projection's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EgoProjection {
    /// Heights (m) above the floor whose points are obstacles: the robot's body.
    pub band: (f64, f64),
    /// Vision range (m) along the forward axis: explored rays stop here.
    pub range: f64,
}

impl Default for EgoProjection {
    /// Band 0.05–0.7 m, range 3.2 m (ANS's vision range).
    fn default() -> Self {
        Self {
            band: (0.05, 0.7),
            range: 3.2,
        }
    }
}

fn check_frame(frame: &Frame, camera: &CameraConfig, p: &EgoProjection) -> Result<()> {
    let n = frame.width * frame.height;
    if (frame.width, frame.height) != (camera.width, camera.height) || frame.depth.len() != n {
        return Err(Error::Shape {
            what: "frame for the egocentric projection".into(),
            expected: format!("{} x {} depth", camera.height, camera.width),
            found: format!(
                "{} x {} frame, {} depths",
                frame.height,
                frame.width,
                frame.depth.len()
            ),
        });
    }
    let ok = p.band.0.is_finite() && p.band.1.is_finite() && p.band.0 < p.band.1;
    if !(ok && p.range.is_finite() && p.range > 0.0) {
        return Err(Error::Config(format!(
            "egocentric projection: band must be an interval and range > 0, got {p:?}"
        )));
    }
    Ok(())
}

/// The true egocentric maps of `frame` (taken by `camera`) on `grid`: `2·cells²` values in
/// {0, 1}, the obstacle plane then the explored plane (module docs for the geometry).
///
/// # Errors
/// [`Error::Shape`] for a frame of another size than the camera's; [`Error::Config`] for an
/// empty band or a range that is not positive.
pub fn ego_target(
    frame: &Frame,
    camera: &CameraConfig,
    grid: &EgoGrid,
    proj: &EgoProjection,
) -> Result<Vec<u8>> {
    check_frame(frame, camera, proj)?;
    let (w, h) = (frame.width, frame.height);
    let f = camera.focal_px();
    let (cx, cy) = (w as f64 / 2.0 - 0.5, h as f64 / 2.0 - 0.5);
    let n = grid.len();
    let mut out = vec![0u8; 2 * n];
    for u in 0..w {
        let slope = (u as f64 - cx) / f;
        let mut t_max = proj.range;
        for v in 0..h {
            let d = f64::from(frame.depth[v * w + u]);
            if !(d.is_finite() && d > 0.0) {
                continue;
            }
            let z = camera.height_m - (v as f64 - cy) / f * d;
            if z < proj.band.0 || z > proj.band.1 {
                continue;
            }
            t_max = t_max.min(d);
            if let Some((r, c)) = grid.cell(d, slope * d) {
                out[r * grid.cells + c] = 1;
            }
        }
        let step = grid.cell_m / 2.0 / (1.0 + slope * slope).sqrt();
        let k_max = (t_max / step).ceil() as usize;
        for k in 0..=k_max {
            let t = (k as f64 * step).min(t_max);
            if let Some((r, c)) = grid.cell(t, slope * t) {
                out[n + r * grid.cells + c] = 1;
            }
        }
    }
    Ok(out)
}

/// The camera that renders frames for `cfg` (the worlds' default camera at its input size).
pub fn mapper_camera(cfg: &AnsMapperConfig) -> CameraConfig {
    CameraConfig {
        width: cfg.width,
        height: cfg.height,
        ..CameraConfig::default()
    }
}

/// Which frames [`ans_samples`] renders.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnsDataConfig {
    /// The scenes (training apartments for training, test apartments for held-out frames).
    pub scenes: Vec<SegScene>,
    /// Frames per scene, at seeded collision-free poses (0.2 m clearance).
    pub frames_per_scene: usize,
    /// Brightness/contrast/colour augmentation of the input (the target is geometric and
    /// does not change).
    pub augment: Augment,
    /// The projection of the targets.
    pub projection: EgoProjection,
    /// Seed of poses and augmentation (each scene draws from `(seed, position)`).
    pub seed: u64,
}

/// The seed of the `k`-th scene of a data set.
fn scene_seed(seed: u64, k: usize) -> u64 {
    seed ^ (k as u64 + 1).wrapping_mul(0xbf58_476d_1ce4_e5b9)
}

/// Renders the frames of every scene of `cfg` and their true egocentric maps
/// (scene-parallel, in scene order; the same configuration gives the same samples).
///
/// # Errors
/// An invalid mapper configuration, augmentation or projection, an apartment outside its
/// split, or the errors of pose sampling and rendering.
pub fn ans_samples(cfg: &AnsDataConfig, net: &AnsMapperConfig) -> Result<Vec<AnsSample>> {
    net.check()?;
    cfg.augment.check()?;
    let camera = mapper_camera(net);
    let per_scene: Vec<Vec<AnsSample>> = cfg
        .scenes
        .par_iter()
        .enumerate()
        .map(|(k, s)| {
            let seed = scene_seed(cfg.seed, k);
            let frames = scene_frames(
                &s.scene()?,
                camera,
                PoseSource::Free,
                cfg.frames_per_scene,
                seed,
            )?;
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5a5a);
            frames
                .into_iter()
                .map(|(f, _)| {
                    Ok(AnsSample {
                        view: augmented_view(&f, 3, 1.0, &cfg.augment, &mut rng)?,
                        target: ego_target(&f, &camera, &net.grid, &cfg.projection)?,
                    })
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    Ok(per_scene.into_iter().flatten().collect())
}
