//! The `F_vo` network (module docs of [`odometry`](super)).

use crate::generative::neural::place::{PlaceEncoder, PlaceEncoderConfig};
use crate::generative::neural::ssm::SsmImage;
use crate::geometry::Pose2;
use crate::{Error, Result};
use candle_core::{DType, Tensor};
use serde::{Deserialize, Serialize};

/// Sizes of `F_vo` and the scales of its outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VoConfig {
    /// The ResNet body; `channels` 6 (two RGB frames) or 8 (two RGB-D frames), `embedding_dim`
    /// 3.
    pub encoder: PlaceEncoderConfig,
    /// Scales of `(Δx, Δy, Δθ)` (m, m, rad): the network predicts each divided by its scale.
    pub scale: [f64; 3],
}

impl VoConfig {
    /// Two RGB-D 64×80 frames, ResNet blocks 1-1-1-1 at widths 16–128, scales of a 0.25 m
    /// step and a 30° turn.
    pub fn cpu() -> Self {
        Self {
            encoder: PlaceEncoderConfig {
                channels: 8,
                blocks: [1, 1, 1, 1],
                embedding_dim: 3,
                ..PlaceEncoderConfig::cpu()
            },
            scale: [0.25, 0.25, 30f64.to_radians()],
        }
    }

    /// A small network for tests on 16×20 frames.
    pub fn tiny() -> Self {
        Self {
            encoder: PlaceEncoderConfig {
                channels: 8,
                embedding_dim: 3,
                ..PlaceEncoderConfig::tiny()
            },
            scale: [0.25, 0.25, 30f64.to_radians()],
        }
    }

    /// Checks the body and the scales.
    ///
    /// # Errors
    /// [`Error::Config`] naming the problem.
    pub fn check(&self) -> Result<()> {
        self.encoder.check()?;
        if !(self.encoder.channels == 6 || self.encoder.channels == 8) {
            return Err(Error::Config(format!(
                "F_vo takes two stacked frames (6 or 8 channels), got {}",
                self.encoder.channels
            )));
        }
        if self.encoder.embedding_dim != 3 {
            return Err(Error::Config(format!(
                "F_vo predicts (dx, dy, dθ): embedding_dim must be 3, got {}",
                self.encoder.embedding_dim
            )));
        }
        if self.scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::Config(format!(
                "F_vo scales must be > 0, got {:?}",
                self.scale
            )));
        }
        Ok(())
    }
}

/// `F_vo`: stacked frame pairs → relative poses.
#[derive(Clone, Debug)]
pub struct VisualOdometry {
    cfg: VoConfig,
    body: PlaceEncoder,
}

impl VisualOdometry {
    /// A network with parameters drawn from `seed`.
    ///
    /// # Errors
    /// An invalid configuration.
    pub fn new(cfg: VoConfig, seed: u64) -> Result<Self> {
        cfg.check()?;
        Ok(Self {
            body: PlaceEncoder::new(cfg.encoder.clone(), seed)?,
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &VoConfig {
        &self.cfg
    }

    /// The ResNet body (parameters, batching, calibration).
    pub fn body(&self) -> &PlaceEncoder {
        &self.body
    }

    /// Stacks the network inputs of two consecutive frames (`previous`, then `current`)
    /// into one pair image.
    ///
    /// # Errors
    /// [`Error::Shape`] when the two differ in shape or do not make the configured channels.
    pub fn stack(&self, previous: &SsmImage, current: &SsmImage) -> Result<SsmImage> {
        let e = &self.cfg.encoder;
        let dims = |v: &SsmImage| (v.channels(), v.height(), v.width());
        if dims(previous) != dims(current) || 2 * previous.channels() != e.channels {
            return Err(Error::Shape {
                what: "F_vo frame pair".into(),
                expected: format!("two {} x {} x {} views", e.channels / 2, e.height, e.width),
                found: format!("{:?} and {:?}", dims(previous), dims(current)),
            });
        }
        let mut data = previous.data().to_vec();
        data.extend_from_slice(current.data());
        SsmImage::new(e.channels, e.height, e.width, data)
    }

    /// Scaled predictions `(N, 3)` for a batch (training: batch statistics).
    ///
    /// # Errors
    /// Candle errors.
    pub fn forward_train(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.body.forward_train(x)
    }

    /// The relative pose of the current frame in the previous frame's body axes, for each
    /// stacked pair.
    ///
    /// # Errors
    /// [`Error::Shape`] for a pair of another shape; [`Error::Numerical`] for a non-finite
    /// prediction.
    pub fn predict(&self, pairs: &[SsmImage]) -> Result<Vec<Pose2>> {
        let _g = crate::generative::neural::ops::no_grad();
        let terr = |e: candle_core::Error| Error::Numerical(format!("F_vo forward: {e}"));
        let mut out = Vec::with_capacity(pairs.len());
        for chunk in pairs.chunks(64) {
            let refs: Vec<&SsmImage> = chunk.iter().collect();
            let y = self
                .body
                .forward(&self.body.batch(&refs)?)
                .and_then(|t: Tensor| t.to_dtype(DType::F64)?.to_vec2::<f64>())
                .map_err(terr)?;
            for r in y {
                let s = self.cfg.scale;
                let p = Pose2::new(r[0] * s[0], r[1] * s[1], r[2] * s[2]);
                if !p.is_finite() {
                    return Err(Error::Numerical("F_vo prediction is not finite".into()));
                }
                out.push(p);
            }
        }
        Ok(out)
    }
}
