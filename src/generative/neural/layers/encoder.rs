//! Convolutional encoder: a stack of [`ConvBlock`]s (paper 003, Table 1, posterior `q_φ`).

use super::conv::{Activation, Conv2dConfig, ConvBlock, ConvBlockConfig};
use candle_core::{Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

/// Configuration of a [`ConvEncoder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvEncoderConfig {
    /// Input channels (3 for RGB).
    pub in_channels: usize,
    /// Filters of each layer.
    pub channels: Vec<usize>,
    /// Stride of each layer (same length as `channels`).
    pub strides: Vec<usize>,
    /// Square kernel size of every layer (padding `kernel/2`).
    pub kernel: usize,
    /// Activation after every layer.
    pub activation: Activation,
}

impl ConvEncoderConfig {
    /// The 8-layer encoder of paper 003 Table 1: filters 32, 32, 64, 64, 128, 128, 256, 256,
    /// strides 2/1 alternating, LeakyReLU. The kernel size is not given in the paper; 3×3
    /// (padding 1) is used.
    pub fn paper_003(in_channels: usize) -> Self {
        Self {
            in_channels,
            channels: vec![32, 32, 64, 64, 128, 128, 256, 256],
            strides: vec![2, 1, 2, 1, 2, 1, 2, 1],
            kernel: 3,
            activation: Activation::LeakyRelu(0.01),
        }
    }
    fn layer(&self, i: usize) -> Conv2dConfig {
        let cin = if i == 0 {
            self.in_channels
        } else {
            self.channels[i - 1]
        };
        Conv2dConfig::new(cin, self.channels[i], self.kernel, self.strides[i])
    }
    /// Output `(C, H, W)` for an `h×w` input.
    pub fn output_shape(&self, h: usize, w: usize) -> (usize, usize, usize) {
        let (mut h, mut w) = (h, w);
        for i in 0..self.channels.len() {
            (h, w) = self.layer(i).output_hw(h, w);
        }
        (*self.channels.last().unwrap_or(&self.in_channels), h, w)
    }
}

/// `x ↦ act(conv_L(… act(conv_1(x))))`, input `(N, C, H, W)`.
#[derive(Clone, Debug)]
pub struct ConvEncoder {
    blocks: Vec<ConvBlock>,
}

impl ConvEncoder {
    /// Creates the layers as `vb.pp("0")`, `vb.pp("1")`, …
    ///
    /// # Errors
    /// `channels` and `strides` of different lengths, or invalid layer sizes.
    pub fn new(cfg: &ConvEncoderConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        if cfg.channels.len() != cfg.strides.len() {
            candle_core::bail!(
                "ConvEncoder: {} channels but {} strides",
                cfg.channels.len(),
                cfg.strides.len()
            );
        }
        let blocks = (0..cfg.channels.len())
            .map(|i| {
                ConvBlock::new(
                    &ConvBlockConfig {
                        conv: cfg.layer(i),
                        activation: cfg.activation,
                    },
                    vb.pp(i.to_string()),
                )
            })
            .collect::<candle_core::Result<_>>()?;
        Ok(Self { blocks })
    }
}

impl Module for ConvEncoder {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.blocks.iter().try_fold(x.clone(), |h, b| b.forward(&h))
    }
}
