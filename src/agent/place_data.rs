//! Data for `F_sim` ([`generative::neural::place`](crate::generative::neural::place)) from the
//! simulated apartments: views rendered at labelled pose pairs
//! ([`world::place_pairs`](crate::world::place_pairs)), and the conversion of a rendered
//! frame into the network's RGB-D input.

use crate::generative::neural::place::{PlaceEncoder, PlaceEncoderConfig, PlacePair};
use crate::generative::neural::ssm::SsmImage;
use crate::world::OccupancyGrid;
use crate::world::camera::{CameraConfig, Frame};
use crate::world::place_pairs::{PairSampling, PosePair, sample_pose_pairs};
use crate::world::render::Renderer;
use crate::world::scenes::{Split, apartment};
use crate::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The network input for `frame`: RGB in `[0, 1]` and, for 4 channels, depth / `max_depth`
/// clamped to `[0, 1]` (0 where nothing was hit).
///
/// # Errors
/// [`Error::Shape`] when the frame's size differs from the configuration's.
pub fn place_view(frame: &Frame, cfg: &PlaceEncoderConfig) -> Result<SsmImage> {
    if (frame.height, frame.width) != (cfg.height, cfg.width) {
        return Err(Error::Shape {
            what: "frame for the place encoder".into(),
            expected: format!("{} x {}", cfg.height, cfg.width),
            found: format!("{} x {}", frame.height, frame.width),
        });
    }
    if cfg.channels == 3 {
        return SsmImage::from_rgb8(frame.width, frame.height, &frame.rgb);
    }
    rgbd_image(frame, cfg.max_depth)
}

/// A frame as a 4-channel image: RGB in `[0, 1]` and z-depth / `max_depth` clamped to
/// `[0, 1]` (0 where nothing was hit).
///
/// # Errors
/// [`Error::Shape`] for a frame whose buffers do not match its size.
pub fn rgbd_image(frame: &Frame, max_depth: f64) -> Result<SsmImage> {
    let rgb = SsmImage::from_rgb8(frame.width, frame.height, &frame.rgb)?;
    let mut data = rgb.data().to_vec();
    data.extend(
        frame
            .depth
            .iter()
            .map(|d| (f64::from(*d) / max_depth).clamp(0.0, 1.0) as f32),
    );
    SsmImage::new(4, frame.height, frame.width, data)
}

/// Checks that `camera` renders frames of `cfg`'s input size.
///
/// # Errors
/// [`Error::Config`] naming both sizes.
pub fn check_camera(camera: &CameraConfig, cfg: &PlaceEncoderConfig) -> Result<()> {
    if (camera.height, camera.width) != (cfg.height, cfg.width) {
        return Err(Error::Config(format!(
            "camera {}x{} does not match the place encoder's {}x{} input",
            camera.height, camera.width, cfg.height, cfg.width
        )));
    }
    Ok(())
}

/// The `F_sim` embedding `h` of one rendered frame.
///
/// # Errors
/// As [`place_view`] and [`PlaceEncoder::embed`].
pub fn embed_frame(encoder: &PlaceEncoder, frame: &Frame) -> Result<Vec<f64>> {
    let v = place_view(frame, encoder.config())?;
    Ok(encoder.embed(&[v])?.remove(0))
}

/// The camera that renders views for `cfg` (90° HFOV, the worlds' camera height).
pub fn place_camera(cfg: &PlaceEncoderConfig) -> CameraConfig {
    CameraConfig {
        width: cfg.width,
        height: cfg.height,
        ..CameraConfig::default()
    }
}

/// Which apartments and how many pairs in each.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaceDataConfig {
    /// Train or test apartments.
    pub split: Split,
    /// First apartment index.
    pub first_scene: usize,
    /// Number of apartments.
    pub scenes: usize,
    /// Pairs per apartment.
    pub pairs_per_scene: usize,
    /// How pairs are drawn.
    pub sampling: PairSampling,
    /// Seed (each apartment draws from `(seed, index)`).
    pub seed: u64,
}

impl PlaceDataConfig {
    /// `pairs` pairs in each of apartments `0..scenes` of `split`, default sampling.
    pub fn new(split: Split, scenes: usize, pairs: usize, seed: u64) -> Self {
        Self {
            split,
            first_scene: 0,
            scenes,
            pairs_per_scene: pairs,
            sampling: PairSampling::default(),
            seed,
        }
    }
}

/// The labelled pose pairs of one apartment and its views (scene-parallel, deterministic).
fn scene_pairs(
    cfg: &PlaceDataConfig,
    enc: &PlaceEncoderConfig,
    index: usize,
) -> Result<(Vec<PosePair>, Vec<PlacePair>)> {
    let scene = apartment(cfg.split, index)?;
    let grid = OccupancyGrid::from_scene(&scene, 0.05, cfg.sampling.robot_radius)?;
    let renderer = Renderer::new(&scene, place_camera(enc))?;
    let mut rng =
        ChaCha8Rng::seed_from_u64(cfg.seed ^ (index as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let poses = sample_pose_pairs(&scene, &grid, &cfg.sampling, cfg.pairs_per_scene, &mut rng)?;
    let views = poses
        .iter()
        .map(|p| {
            Ok(PlacePair {
                a: place_view(&renderer.render(&p.a), enc)?,
                b: place_view(&renderer.render(&p.b), enc)?,
                same: p.same,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((poses, views))
}

/// Renders the pairs of every apartment in `cfg`, in apartment order, with their poses.
///
/// # Errors
/// An apartment index outside the split, or the errors of pair sampling and rendering.
pub fn place_pairs(
    cfg: &PlaceDataConfig,
    enc: &PlaceEncoderConfig,
) -> Result<(Vec<PosePair>, Vec<PlacePair>)> {
    enc.check()?;
    let per_scene: Vec<_> = (cfg.first_scene..cfg.first_scene + cfg.scenes)
        .into_par_iter()
        .map(|i| scene_pairs(cfg, enc, i))
        .collect::<Result<_>>()?;
    let mut poses = Vec::new();
    let mut views = Vec::new();
    for (p, v) in per_scene {
        poses.extend(p);
        views.extend(v);
    }
    Ok((poses, views))
}
