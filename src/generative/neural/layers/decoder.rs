//! Nearest-neighbour upsampling decoder (paper 003, Table 1, likelihood `p_ξ`): a linear
//! layer to a `(C, H, W)` feature map, then shape-preserving convolutions interleaved with
//! ×2 nearest-neighbour upsampling, and a final convolution to the image channels.

use super::conv::{Activation, Conv2d, Conv2dConfig};
use crate::generative::neural::ops::upsample_nearest;
use candle_core::{Module, Tensor};
use candle_nn::{Linear, VarBuilder};
use serde::{Deserialize, Serialize};

/// One stage of the decoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DecoderLayer {
    /// Shape-preserving `k×k` convolution (stride 1, padding `k/2`) with this many filters,
    /// followed by the activation.
    Conv(usize),
    /// Nearest-neighbour upsampling by this integer factor.
    Upsample(usize),
}

/// Configuration of an [`UpsampleDecoder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UpsampleDecoderConfig {
    /// Latent (input vector) size.
    pub latent_dim: usize,
    /// Shape `(C, H, W)` the linear layer maps to.
    pub base: (usize, usize, usize),
    /// Stages after the linear layer.
    pub layers: Vec<DecoderLayer>,
    /// Channels of the output image.
    pub out_channels: usize,
    /// Kernel size of every convolution.
    pub kernel: usize,
    /// Activation after the linear layer and every hidden convolution.
    pub activation: Activation,
    /// Activation on the output (e.g. `Sigmoid` for images in `[0, 1]`, `Identity` for means).
    pub output_activation: Activation,
}

impl UpsampleDecoderConfig {
    /// Table 1 of paper 003: Linear → 256×H×W, Conv256, Up, Conv256, Conv128, Up, Conv128,
    /// Conv64, Up, Conv64, Conv32, Up, Conv32, then a 3×3 convolution to `out_channels`
    /// (the paper's 15×20 base gives 240×320). LeakyReLU everywhere except the output.
    pub fn paper_003(latent_dim: usize, base_hw: (usize, usize), out_channels: usize) -> Self {
        use DecoderLayer::{Conv, Upsample};
        Self {
            latent_dim,
            base: (256, base_hw.0, base_hw.1),
            layers: vec![
                Conv(256),
                Upsample(2),
                Conv(256),
                Conv(128),
                Upsample(2),
                Conv(128),
                Conv(64),
                Upsample(2),
                Conv(64),
                Conv(32),
                Upsample(2),
                Conv(32),
            ],
            out_channels,
            kernel: 3,
            activation: Activation::LeakyRelu(0.01),
            output_activation: Activation::Identity,
        }
    }
    /// Output `(C, H, W)`.
    pub fn output_shape(&self) -> (usize, usize, usize) {
        let (_, mut h, mut w) = self.base;
        for l in &self.layers {
            if let DecoderLayer::Upsample(f) = l {
                h *= f;
                w *= f;
            }
        }
        (self.out_channels, h, w)
    }
}

#[derive(Clone, Debug)]
enum Stage {
    Conv(Conv2d),
    Upsample(usize),
}

/// `z ↦ image`, input `(N, latent_dim)`, output `(N, out_channels, H, W)`.
#[derive(Clone, Debug)]
pub struct UpsampleDecoder {
    fc: Linear,
    base: (usize, usize, usize),
    stages: Vec<Stage>,
    out: Conv2d,
    act: Activation,
    out_act: Activation,
}

impl UpsampleDecoder {
    /// Creates `vb.pp("fc")`, the convolutions `vb.pp("conv{i}")` and `vb.pp("out")`.
    ///
    /// # Errors
    /// Zero sizes or an upsampling factor of zero.
    pub fn new(cfg: &UpsampleDecoderConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let (c0, h0, w0) = cfg.base;
        let fc = candle_nn::linear(cfg.latent_dim, c0 * h0 * w0, vb.pp("fc"))?;
        let mut c = c0;
        let mut stages = Vec::with_capacity(cfg.layers.len());
        for (i, l) in cfg.layers.iter().enumerate() {
            match *l {
                DecoderLayer::Conv(o) => {
                    let conv = Conv2d::new(
                        &Conv2dConfig::new(c, o, cfg.kernel, 1),
                        vb.pp(format!("conv{i}")),
                    )?;
                    stages.push(Stage::Conv(conv));
                    c = o;
                }
                DecoderLayer::Upsample(0) => {
                    candle_core::bail!("UpsampleDecoder: upsampling factor 0 at stage {i}")
                }
                DecoderLayer::Upsample(f) => stages.push(Stage::Upsample(f)),
            }
        }
        let out = Conv2d::new(
            &Conv2dConfig::new(c, cfg.out_channels, cfg.kernel, 1),
            vb.pp("out"),
        )?;
        Ok(Self {
            fc,
            base: cfg.base,
            stages,
            out,
            act: cfg.activation,
            out_act: cfg.output_activation,
        })
    }
}

impl Module for UpsampleDecoder {
    fn forward(&self, z: &Tensor) -> candle_core::Result<Tensor> {
        let n = z.dim(0)?;
        let (c, h, w) = self.base;
        let mut x = self
            .act
            .forward(&self.fc.forward(z)?.reshape((n, c, h, w))?)?;
        for s in &self.stages {
            x = match s {
                Stage::Conv(conv) => self.act.forward(&conv.forward(&x)?)?,
                Stage::Upsample(f) => {
                    let (_, _, h, w) = x.dims4()?;
                    upsample_nearest(&x, h * f, w * f)?
                }
            };
        }
        self.out_act.forward(&self.out.forward(&x)?)
    }
}
