//! The segmentation network (module docs of [`segment`](super)).

use crate::generative::neural::layers::{Activation, Conv2d, Conv2dConfig, ConvNorm};
use crate::generative::neural::ops;
use crate::generative::neural::params::ParamStore;
use crate::generative::neural::ssm::SsmImage;
use crate::{Error, Result};
use candle_core::{DType, Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

/// Sizes of a [`SegNet`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegNetConfig {
    /// Input channels: 3 (RGB) or 4 (RGB + depth / `max_depth`).
    pub channels: usize,
    /// Input height (pixels).
    pub height: usize,
    /// Input width (pixels).
    pub width: usize,
    /// Number of classes `K` (label values `0..K`). The worlds' renderer has 11; the count
    /// lives here because this layer does not know the worlds.
    pub classes: usize,
    /// Channels of each encoder level, full resolution first; level `i > 0` is reached by a
    /// stride-2 convolution, so the bottleneck is `2^(L−1)` times smaller per side.
    pub widths: Vec<usize>,
    /// Groups of the group normalisations (clamped to divide each width).
    pub norm_groups: usize,
    /// Depth (m) mapped to 1 in the depth channel; farther is clamped.
    pub max_depth: f64,
}

impl SegNetConfig {
    /// The CPU network: RGB-D 64×80 (the worlds' default camera), 11 classes, four levels of
    /// 8–64 channels (64×80 → 8×10; 0.12 M parameters, 0.5 MB), 8 norm groups, depth scaled
    /// by 10 m. Sized so that training fits 15 minutes on 2 shared CPU cores.
    pub fn cpu() -> Self {
        Self {
            channels: 4,
            height: 64,
            width: 80,
            classes: 11,
            widths: vec![8, 16, 32, 64],
            norm_groups: 8,
            max_depth: 10.0,
        }
    }

    /// A small network for tests: RGB-D 16×20, 11 classes, three levels of 8–16 channels.
    pub fn tiny() -> Self {
        Self {
            channels: 4,
            height: 16,
            width: 20,
            classes: 11,
            widths: vec![8, 12, 16],
            norm_groups: 4,
            max_depth: 10.0,
        }
    }

    /// Values per input image, `C·H·W`.
    pub fn values(&self) -> usize {
        self.channels * self.height * self.width
    }

    /// Pixels per image, `H·W`.
    pub fn pixels(&self) -> usize {
        self.height * self.width
    }

    /// Errors on a configuration no network can be built for.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Config(format!("segmentation network: {m}")));
        if !(self.channels == 3 || self.channels == 4) {
            return bad(format!("channels must be 3 or 4, got {}", self.channels));
        }
        if !(2..=256).contains(&self.classes) {
            return bad(format!("classes must be in 2..=256, got {}", self.classes));
        }
        if self.widths.is_empty() || self.widths.len() > 6 || self.widths.contains(&0) {
            return bad(format!(
                "widths must be 1 to 6 positive channel counts, got {:?}",
                self.widths
            ));
        }
        let min_side = 1usize << (self.widths.len() - 1);
        if self.height < min_side.max(4) || self.width < min_side.max(4) {
            return bad(format!(
                "input {}x{} too small for {} levels (each side ≥ {})",
                self.height,
                self.width,
                self.widths.len(),
                min_side.max(4)
            ));
        }
        if self.height > 1024 || self.width > 1024 {
            return bad(format!(
                "input {}x{} above 1024 pixels per side",
                self.height, self.width
            ));
        }
        if self.norm_groups == 0 {
            return bad("norm_groups must be at least 1".into());
        }
        if !(self.max_depth.is_finite() && self.max_depth > 0.0) {
            return bad(format!("max_depth must be > 0, got {}", self.max_depth));
        }
        Ok(())
    }
}

/// `ReLU(GroupNorm(conv₃ₓ₃(x)))`, the network's one building unit (the convolution has no
/// bias: the norm's shift replaces it).
fn unit(
    c_in: usize,
    c_out: usize,
    stride: usize,
    groups: usize,
    vb: VarBuilder,
) -> candle_core::Result<ConvNorm> {
    let conv = Conv2dConfig {
        bias: false,
        ..Conv2dConfig::new(c_in, c_out, 3, stride)
    };
    ConvNorm::new(&conv, groups, Activation::Relu, vb)
}

/// A U-Net-style encoder–decoder for per-pixel classification (module docs).
#[derive(Clone, Debug)]
pub struct SegNet {
    cfg: SegNetConfig,
    store: ParamStore,
    /// Per level: the entry unit (stride 2 below level 0) and a second unit.
    encoder: Vec<[ConvNorm; 2]>,
    /// Per level `0..L−1`: the two units after the concatenation of the upsampled level below
    /// with this level's skip.
    decoder: Vec<[ConvNorm; 2]>,
    head: Conv2d,
}

pub(super) fn terr(what: &'static str) -> impl Fn(candle_core::Error) -> Error {
    move |e| Error::Numerical(format!("segmentation network {what}: {e}"))
}

impl SegNet {
    /// A network with parameters drawn from `seed` (He-uniform convolutions as PyTorch).
    ///
    /// # Errors
    /// An invalid configuration ([`SegNetConfig::check`]).
    pub fn new(cfg: SegNetConfig, seed: u64) -> Result<Self> {
        cfg.check()?;
        let store = ParamStore::new(seed);
        let vb = store.var_builder(DType::F32);
        Self::build(cfg, store, vb).map_err(terr("construction"))
    }

    fn build(cfg: SegNetConfig, store: ParamStore, vb: VarBuilder) -> candle_core::Result<Self> {
        let (w, g) = (&cfg.widths, cfg.norm_groups);
        let mut encoder = Vec::with_capacity(w.len());
        for (i, &c) in w.iter().enumerate() {
            let (c_in, stride) = if i == 0 {
                (cfg.channels, 1)
            } else {
                (w[i - 1], 2)
            };
            let vb = vb.pp(format!("enc{i}"));
            encoder.push([
                unit(c_in, c, stride, g, vb.pp("a"))?,
                unit(c, c, 1, g, vb.pp("b"))?,
            ]);
        }
        let mut decoder = Vec::with_capacity(w.len() - 1);
        for i in 0..w.len() - 1 {
            let vb = vb.pp(format!("dec{i}"));
            decoder.push([
                unit(w[i] + w[i + 1], w[i], 1, g, vb.pp("a"))?,
                unit(w[i], w[i], 1, g, vb.pp("b"))?,
            ]);
        }
        let head = Conv2d::new(&Conv2dConfig::new(w[0], cfg.classes, 1, 1), vb.pp("head"))?;
        Ok(Self {
            cfg,
            store,
            encoder,
            decoder,
            head,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SegNetConfig {
        &self.cfg
    }

    /// The parameters (for training and saving).
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    /// Class scores (logits) `(N, K, H, W)` for a batch `x` `(N, C, H, W)` (f32). Group
    /// normalisation makes training and inference the same function, so this serves both.
    ///
    /// # Errors
    /// Candle errors (e.g. a wrong input shape).
    pub fn forward_train(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut skips = Vec::with_capacity(self.encoder.len());
        let mut h = x.clone();
        for [a, b] in &self.encoder {
            h = b.forward(&a.forward(&h)?)?;
            skips.push(h.clone());
        }
        for (i, [a, b]) in self.decoder.iter().enumerate().rev() {
            let skip = &skips[i];
            let (sh, sw) = (skip.dim(2)?, skip.dim(3)?);
            let up = ops::upsample_nearest(&h, sh, sw)?;
            h = b.forward(&a.forward(&Tensor::cat(&[&up, skip], 1)?)?)?;
        }
        self.head.forward(&h)
    }

    /// Stacks `views` into an `(N, C, H, W)` tensor after checking their shape.
    ///
    /// # Errors
    /// [`Error::Shape`] naming the first view whose shape differs from the configuration.
    pub fn batch(&self, views: &[&SsmImage]) -> Result<Tensor> {
        let c = &self.cfg;
        SsmImage::stack(views, (c.channels, c.height, c.width), "segmentation")
    }

    /// The most probable class of every pixel (row-major `H·W` labels per view), without
    /// gradients, in chunks of 32 views.
    ///
    /// # Errors
    /// [`Error::Shape`] for a view of another shape; [`Error::Numerical`] for non-finite
    /// scores (corrupt weights).
    pub fn predict(&self, views: &[SsmImage]) -> Result<Vec<Vec<u8>>> {
        let _g = ops::no_grad();
        let (k, hw) = (self.cfg.classes, self.cfg.pixels());
        let mut out = Vec::with_capacity(views.len());
        for chunk in views.chunks(32) {
            let refs: Vec<&SsmImage> = chunk.iter().collect();
            let scores = self
                .forward_train(&self.batch(&refs)?)
                .and_then(|t| t.flatten_all()?.to_vec1::<f32>())
                .map_err(terr("forward"))?;
            for s in scores.chunks_exact(k * hw) {
                out.push(argmax_labels(s, k, hw)?);
            }
        }
        Ok(out)
    }
}

/// Per-pixel argmax over the `k` channel-major score planes of one image.
fn argmax_labels(scores: &[f32], k: usize, hw: usize) -> Result<Vec<u8>> {
    if let Some(i) = scores.iter().position(|v| !v.is_finite()) {
        return Err(Error::Numerical(format!(
            "segmentation score {i} is not finite"
        )));
    }
    Ok((0..hw)
        .map(|p| {
            let mut best = 0;
            for c in 1..k {
                if scores[c * hw + p] > scores[best * hw + p] {
                    best = c;
                }
            }
            best as u8
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logits_have_the_input_size_also_for_odd_sides() {
        let cfg = SegNetConfig {
            height: 17,
            width: 21,
            ..SegNetConfig::tiny()
        };
        let net = SegNet::new(cfg.clone(), 0).unwrap();
        let x = Tensor::zeros((2, 4, 17, 21), DType::F32, &candle_core::Device::Cpu).unwrap();
        assert_eq!(net.forward_train(&x).unwrap().dims(), &[2, 11, 17, 21]);
        let v = SsmImage::new(4, 17, 21, vec![0.3; 4 * 17 * 21]).unwrap();
        assert_eq!(net.predict(&[v]).unwrap()[0].len(), 17 * 21);
    }

    #[test]
    fn argmax_takes_the_first_best_class_and_refuses_nan() {
        // two pixels, three classes, channel-major
        let s = [0.0, 5.0, 1.0, 5.0, 1.0, -1.0];
        assert_eq!(argmax_labels(&s, 3, 2).unwrap(), vec![1, 0]);
        let t = [1.0, 1.0, 1.0, 1.0];
        assert_eq!(argmax_labels(&t, 2, 2).unwrap(), vec![0, 0]);
        assert!(argmax_labels(&[f32::NAN, 0.0], 2, 1).is_err());
    }
}
