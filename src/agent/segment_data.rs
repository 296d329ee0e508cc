//! Data and map figures for the segmentation network
//! ([`generative::neural::segment`](crate::generative::neural::segment), paper 001 §4.1):
//! labelled frames rendered in the procedural apartments and the 7×7 m room, at poses of
//! expert drives or at sampled free poses, with seeded lighting and sensor augmentation;
//! and the comparison of the semantic map built from predicted labels with the one built
//! from the renderer's labels.
//!
//! Colour alone nearly gives the renderer's classes away: every material is a fixed base
//! colour (furniture: a per-class colour plus up to 40 per channel; floors one wood colour;
//! ceilings near-white; walls ten palette colours) times a brightness factor (light
//! direction, distance), so the chromaticity of a pixel names its class. The augmentation
//! therefore changes the chromaticity too (a per-channel gain per frame), besides brightness
//! and contrast, and adds sensor noise to colour and depth; `actinf train seg` reports a
//! colour look-up baseline ([`ColourLookup`]) on clean and augmented frames to show what
//! is left of the shortcut.

use super::map_drive::{MapDriveConfig, expert_drive};
use super::metric_map::frame_cloud;
use crate::generative::map::{KeyCoder, OcTreeKey, OccupancyParams, SemanticOctree, TREE_DEPTH};
use crate::generative::neural::segment::{ConfusionMatrix, SegNetConfig, SegSample};
use crate::generative::neural::ssm::SsmImage;
use crate::world::camera::{CameraConfig, Frame};
use crate::world::scenes::{Split, apartment, room};
use crate::world::{OccupancyGrid, Renderer, Scene};
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Seeded per-frame augmentation of a rendered frame: lighting (brightness, contrast,
/// per-channel colour gain) and sensor noise (Gaussian RGB noise; multiplicative Gaussian
/// depth noise and dropout of depth returns to 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Augment {
    /// Brightness factor drawn from `[1 − b, 1 + b]`.
    pub brightness: f64,
    /// Contrast factor (about the frame's mean) drawn from `[1 − c, 1 + c]`.
    pub contrast: f64,
    /// Per-channel gain drawn from `[1 − g, 1 + g]` (changes the hue of the whole frame).
    pub colour_gain: f64,
    /// Standard deviation of the additive RGB noise (values in `[0, 1]`).
    pub rgb_noise: f64,
    /// Relative standard deviation of the multiplicative depth noise.
    pub depth_noise: f64,
    /// Probability that a depth return is dropped (set to 0, as a missing return).
    pub depth_dropout: f64,
}

impl Augment {
    /// No augmentation: the renderer's frame as it is.
    pub fn none() -> Self {
        Self {
            brightness: 0.0,
            contrast: 0.0,
            colour_gain: 0.0,
            rgb_noise: 0.0,
            depth_noise: 0.0,
            depth_dropout: 0.0,
        }
    }

    /// Sensor noise only (no lighting change): RGB noise 0.03, depth noise 2 %, 3 % dropout.
    pub fn sensor() -> Self {
        Self {
            rgb_noise: 0.03,
            depth_noise: 0.02,
            depth_dropout: 0.03,
            ..Self::none()
        }
    }

    /// Lighting and sensor noise: brightness ±40 %, contrast ±30 %, colour gain ±25 %, and
    /// [`Self::sensor`]'s noise.
    pub fn standard() -> Self {
        Self {
            brightness: 0.4,
            contrast: 0.3,
            colour_gain: 0.25,
            ..Self::sensor()
        }
    }

    /// Checks that every amount is finite, the factors below 1 and the dropout a probability.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn check(&self) -> Result<()> {
        let f = [
            ("brightness", self.brightness),
            ("contrast", self.contrast),
            ("colour_gain", self.colour_gain),
            ("depth_noise", self.depth_noise),
        ];
        for (name, v) in f {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(Error::Config(format!(
                    "augmentation {name} must be in [0, 1), got {v}"
                )));
            }
        }
        if !(self.rgb_noise.is_finite() && self.rgb_noise >= 0.0) {
            return Err(Error::Config(format!(
                "augmentation rgb_noise must be ≥ 0, got {}",
                self.rgb_noise
            )));
        }
        if !(0.0..=1.0).contains(&self.depth_dropout) {
            return Err(Error::Config(format!(
                "augmentation depth_dropout must be in [0, 1], got {}",
                self.depth_dropout
            )));
        }
        Ok(())
    }
}

/// The network input for `frame` under `aug` (draws from `rng`): RGB in `[0, 1]` and, for 4
/// channels, depth / `max_depth` clamped to `[0, 1]` (0 where nothing was hit or the return
/// was dropped).
///
/// # Errors
/// [`Error::Shape`] when the frame's size differs from the network's input.
pub fn seg_view<R: Rng + ?Sized>(
    frame: &Frame,
    cfg: &SegNetConfig,
    aug: &Augment,
    rng: &mut R,
) -> Result<SsmImage> {
    if (frame.height, frame.width) != (cfg.height, cfg.width) {
        return Err(Error::Shape {
            what: "frame for the segmentation network".into(),
            expected: format!("{} x {}", cfg.height, cfg.width),
            found: format!("{} x {}", frame.height, frame.width),
        });
    }
    augmented_view(frame, cfg.channels, cfg.max_depth, aug, rng)
}

/// [`seg_view`] for any network: `frame` under `aug` as RGB in `[0, 1]` (`channels = 3`)
/// or RGB + depth / `max_depth` (`channels = 4`), drawing from `rng` in the same order.
///
/// # Errors
/// [`Error::Config`] for another channel count; [`Error::Shape`] for a frame whose buffers
/// do not match its size.
pub fn augmented_view<R: Rng + ?Sized>(
    frame: &Frame,
    channels: usize,
    max_depth: f64,
    aug: &Augment,
    rng: &mut R,
) -> Result<SsmImage> {
    if channels != 3 && channels != 4 {
        return Err(Error::Config(format!(
            "an augmented view has 3 or 4 channels, not {channels}"
        )));
    }
    let u = |rng: &mut R, a: f64| 1.0 + a * (2.0 * rng.random::<f64>() - 1.0);
    let b = u(rng, aug.brightness);
    let c = u(rng, aug.contrast);
    let gain: [f64; 3] = std::array::from_fn(|_| u(rng, aug.colour_gain));
    let rgb = SsmImage::from_rgb8(frame.width, frame.height, &frame.rgb)?;
    let n = frame.width * frame.height;
    let mut data: Vec<f32> = rgb.data().to_vec();
    for (ch, plane) in data.chunks_mut(n).enumerate() {
        plane
            .iter_mut()
            .for_each(|v| *v = (*v as f64 * gain[ch] * b) as f32);
    }
    let mean = data.iter().map(|&v| v as f64).sum::<f64>() / data.len() as f64;
    for v in &mut data {
        let noise = if aug.rgb_noise > 0.0 {
            aug.rgb_noise * Distribution::<f64>::sample(&StandardNormal, rng)
        } else {
            0.0
        };
        *v = ((*v as f64 - mean) * c + mean + noise).clamp(0.0, 1.0) as f32;
    }
    if channels == 4 {
        for &d in &frame.depth {
            let dropped = aug.depth_dropout > 0.0 && rng.random::<f64>() < aug.depth_dropout;
            let k = if aug.depth_noise > 0.0 {
                1.0 + aug.depth_noise * Distribution::<f64>::sample(&StandardNormal, rng)
            } else {
                1.0
            };
            let v = if dropped { 0.0 } else { f64::from(d) * k };
            data.push((v / max_depth).clamp(0.0, 1.0) as f32);
        }
    }
    SsmImage::new(channels, frame.height, frame.width, data)
}

/// The camera that renders frames for `cfg` (the worlds' default camera at its input size).
pub fn seg_camera(cfg: &SegNetConfig) -> CameraConfig {
    CameraConfig {
        width: cfg.width,
        height: cfg.height,
        ..CameraConfig::default()
    }
}

/// A scene frames are rendered in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SegScene {
    /// Procedural apartment `index` of a split.
    Apartment(Split, usize),
    /// Paper 001's 7×7 m room.
    Room,
}

impl SegScene {
    /// The scene.
    ///
    /// # Errors
    /// An apartment index outside its split.
    pub fn scene(&self) -> Result<Scene> {
        match *self {
            SegScene::Apartment(split, i) => apartment(split, i),
            SegScene::Room => Ok(room()),
        }
    }
}

/// Where the frames of a scene are rendered from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PoseSource {
    /// Every `every`-th frame of an expert drive between random goals.
    Drive {
        /// Frames skipped between two kept ones, plus one.
        every: usize,
    },
    /// Seeded collision-free poses (0.2 m clearance), uniform heading.
    Free,
}

/// Which frames [`segment_samples`] renders.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegDataConfig {
    /// The scenes.
    pub scenes: Vec<SegScene>,
    /// Frames per scene.
    pub frames_per_scene: usize,
    /// Their poses.
    pub poses: PoseSource,
    /// Augmentation of every frame.
    pub augment: Augment,
    /// Seed of drives, poses and augmentation (each scene draws from `(seed, position)`).
    pub seed: u64,
}

/// The seed of the `k`-th scene of a data set.
fn scene_seed(seed: u64, k: usize) -> u64 {
    seed ^ (k as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// The clean frames of one scene with their true poses.
///
/// # Errors
/// As [`expert_drive`] and free-pose sampling.
pub fn scene_frames(
    scene: &Scene,
    camera: CameraConfig,
    poses: PoseSource,
    count: usize,
    seed: u64,
) -> Result<Vec<(Frame, crate::geometry::Pose2)>> {
    let mut out = Vec::with_capacity(count);
    match poses {
        PoseSource::Drive { every } => {
            let every = every.max(1);
            let cfg = MapDriveConfig {
                steps: count * every,
                seed,
                ..MapDriveConfig::default()
            };
            let mut k = 0usize;
            expert_drive(scene, camera, &cfg, |f| {
                if k % every == 0 && out.len() < count {
                    out.push((f.frame.clone(), f.pose));
                }
                k += 1;
                Ok(())
            })?;
        }
        PoseSource::Free => {
            let renderer = Renderer::new(scene, camera)?;
            let grid = OccupancyGrid::from_scene(scene, 0.05, 0.0)?;
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for _ in 0..count {
                let pose = crate::world::episode::sample_free_pose(scene, &grid, 0.2, &mut rng)?;
                out.push((renderer.render(&pose), pose));
            }
        }
    }
    Ok(out)
}

/// Renders and augments the labelled frames of every scene of `cfg` (scene-parallel, in
/// scene order; the same configuration gives the same samples).
///
/// # Errors
/// An invalid network configuration or augmentation, an apartment outside its split, or
/// the errors of driving and rendering.
pub fn segment_samples(cfg: &SegDataConfig, net: &SegNetConfig) -> Result<Vec<SegSample>> {
    net.check()?;
    cfg.augment.check()?;
    let per_scene: Vec<Vec<SegSample>> = cfg
        .scenes
        .par_iter()
        .enumerate()
        .map(|(k, s)| {
            let seed = scene_seed(cfg.seed, k);
            let frames = scene_frames(
                &s.scene()?,
                seg_camera(net),
                cfg.poses,
                cfg.frames_per_scene,
                seed,
            )?;
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xa5a5);
            frames
                .into_iter()
                .map(|(f, _)| {
                    Ok(SegSample {
                        view: seg_view(&f, net, &cfg.augment, &mut rng)?,
                        labels: f.semantic,
                    })
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    Ok(per_scene.into_iter().flatten().collect())
}

/// A per-pixel colour look-up baseline: the RGB cube cut into `levels³` bins, each bin
/// predicting the most frequent training label of its pixels (bins never seen predict the
/// overall majority). It measures how much of the task colour alone solves.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourLookup {
    levels: usize,
    table: Vec<u8>,
}

impl ColourLookup {
    fn bin(levels: usize, view: &SsmImage, p: usize) -> usize {
        let n = view.height() * view.width();
        let q = |c: usize| ((view.data()[c * n + p] * levels as f32) as usize).min(levels - 1);
        (q(0) * levels + q(1)) * levels + q(2)
    }

    /// Fits the table on `samples` with `levels` bins per channel (2 to 64).
    ///
    /// # Errors
    /// [`Error::Config`] for a level count outside 2..=64, no samples or a sample with fewer
    /// than 3 channels; [`Error::Shape`] for labels of the wrong count.
    pub fn fit(samples: &[SegSample], levels: usize, classes: usize) -> Result<Self> {
        if !(2..=64).contains(&levels) || samples.is_empty() || classes == 0 {
            return Err(Error::Config(format!(
                "colour look-up: levels in 2..=64, samples and classes needed (got {levels}, \
                 {}, {classes})",
                samples.len()
            )));
        }
        let bins = levels * levels * levels;
        let mut counts = vec![0u32; bins * classes];
        let mut overall = vec![0u64; classes];
        for s in samples {
            check_view(s)?;
            for (p, &l) in s.labels.iter().enumerate() {
                let l = (l as usize).min(classes - 1);
                counts[Self::bin(levels, &s.view, p) * classes + l] += 1;
                overall[l] += 1;
            }
        }
        let majority = argmax(&overall);
        let table = counts
            .chunks(classes)
            .map(|c| {
                if c.iter().all(|&n| n == 0) {
                    majority
                } else {
                    argmax(c)
                }
            })
            .collect();
        Ok(Self { levels, table })
    }

    /// The confusion matrix of the look-up on `samples`.
    ///
    /// # Errors
    /// As [`Self::fit`]'s sample checks and [`ConfusionMatrix::add`].
    pub fn evaluate(&self, samples: &[SegSample], classes: usize) -> Result<ConfusionMatrix> {
        let mut m = ConfusionMatrix::new(classes);
        for s in samples {
            check_view(s)?;
            let pred: Vec<u8> = (0..s.labels.len())
                .map(|p| self.table[Self::bin(self.levels, &s.view, p)])
                .collect();
            m.add(&s.labels, &pred)?;
        }
        Ok(m)
    }
}

fn check_view(s: &SegSample) -> Result<()> {
    if s.view.channels() < 3 || s.labels.len() != s.view.height() * s.view.width() {
        return Err(Error::Shape {
            what: "colour look-up sample".into(),
            expected: "an RGB(-D) view with one label per pixel".into(),
            found: format!(
                "{} channels, {} labels for {} pixels",
                s.view.channels(),
                s.labels.len(),
                s.view.height() * s.view.width()
            ),
        });
    }
    Ok(())
}

fn argmax<T: Copy + PartialOrd>(v: &[T]) -> u8 {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best as u8
}

/// Options of [`map_label_agreement`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapCompareConfig {
    /// Octree resolution (m).
    pub resolution: f64,
    /// Depths beyond this (m) are dropped, and the insertion's range.
    pub max_depth: f64,
    /// Every `stride`-th pixel in both directions.
    pub stride: usize,
}

impl Default for MapCompareConfig {
    /// 5 cm voxels, 4 m, every pixel (as [`SequenceMapConfig`](super::metric_map::SequenceMapConfig)).
    fn default() -> Self {
        Self {
            resolution: 0.05,
            max_depth: 4.0,
            stride: 1,
        }
    }
}

/// The two maps of [`map_label_agreement`] compared.
#[derive(Clone, Debug, PartialEq)]
pub struct MapAgreement {
    /// Frames inserted.
    pub frames: usize,
    /// Occupied, labelled voxels of the map from the true labels.
    pub voxels: u64,
    /// Those whose MAP label in the map from the predicted labels is the same.
    pub agreeing: u64,
    /// The per-pixel confusion of the predictions on the same frames.
    pub pixels: ConfusionMatrix,
}

impl MapAgreement {
    /// Voxel label accuracy `agreeing / voxels` (NaN for an empty map).
    pub fn accuracy(&self) -> f64 {
        self.agreeing as f64 / self.voxels as f64
    }
}

/// Builds two semantic octrees along `frames` (clean frames with their true poses), one from
/// the renderer's labels and one from `label(frame)` (a prediction, `H·W` labels), the
/// same depth in both (labels do not change occupancy), and compares the MAP labels of the
/// occupied voxels of the first (a pruned leaf counts for every voxel it covers).
///
/// # Errors
/// [`Error::Shape`] for predictions of the wrong count; the errors of `label`, the
/// back-projection and the insertion.
pub fn map_label_agreement(
    frames: &[(Frame, crate::geometry::Pose2)],
    camera: &CameraConfig,
    cfg: &MapCompareConfig,
    classes: usize,
    mut label: impl FnMut(&Frame) -> Result<Vec<u8>>,
) -> Result<MapAgreement> {
    let new_tree = || -> Result<SemanticOctree> {
        Ok(SemanticOctree::new(
            KeyCoder::new(cfg.resolution)?,
            OccupancyParams::default(),
        ))
    };
    let (mut truth, mut pred) = (new_tree()?, new_tree()?);
    let mut pixels = ConfusionMatrix::new(classes);
    for (frame, pose) in frames {
        let labels = label(frame)?;
        pixels.add(&frame.semantic, &labels)?;
        let predicted = Frame {
            semantic: labels,
            ..frame.clone()
        };
        let c = frame_cloud(frame, camera, pose, cfg.max_depth, cfg.stride)?;
        truth.insert_cloud(&c, cfg.max_depth)?;
        let c = frame_cloud(&predicted, camera, pose, cfg.max_depth, cfg.stride)?;
        pred.insert_cloud(&c, cfg.max_depth)?;
    }
    let (voxels, agreeing) = compare_labels(&truth, &pred);
    Ok(MapAgreement {
        frames: frames.len(),
        voxels,
        agreeing,
        pixels,
    })
}

/// Occupied labelled voxels of `truth` and how many carry the same MAP label in `pred`.
fn compare_labels(truth: &SemanticOctree, pred: &SemanticOctree) -> (u64, u64) {
    let (mut voxels, mut agreeing) = (0u64, 0u64);
    for leaf in truth.leaves() {
        let d = truth.data(leaf.id);
        let Some(t) = d.label() else { continue };
        if !truth.params().is_occupied(d.log_odds) {
            continue;
        }
        let span = 1u32 << (TREE_DEPTH - leaf.depth);
        let k = leaf.key.0.map(u32::from);
        for x in 0..span {
            for y in 0..span {
                for z in 0..span {
                    let key = OcTreeKey([(k[0] + x) as u16, (k[1] + y) as u16, (k[2] + z) as u16]);
                    voxels += 1;
                    agreeing += u64::from(pred.label_at(key) == Some(t));
                }
            }
        }
    }
    (voxels, agreeing)
}
