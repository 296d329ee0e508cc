//! The residual basic block of ResNet-18/34 (He et al. 2016, "Deep residual learning for
//! image recognition", Fig. 2 left):
//! `y = ReLU(N₂(conv₂(ReLU(N₁(conv₁(x))))) + shortcut(x))`, both convolutions `3×3`
//! without bias, the first with the block's stride; the shortcut is the identity when the
//! shape is kept and a `1×1` strided convolution + normalisation (option B) otherwise.
//! The normalisation is group normalisation instead of batch normalisation, so the block
//! computes the same function for a training batch and for one frame.

use super::conv::{Conv2d, Conv2dConfig};
use super::norm::GroupNorm;
use candle_core::{Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

/// Configuration of a [`BasicBlock`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BasicBlockConfig {
    /// Input channels.
    pub in_channels: usize,
    /// Output channels.
    pub out_channels: usize,
    /// Stride of the first convolution (and of the projection shortcut).
    pub stride: usize,
    /// Groups of each group normalisation (clamped to divide the channels).
    pub norm_groups: usize,
}

/// The largest group count `≤ wanted` that divides `channels` (at least 1).
pub fn norm_groups_for(channels: usize, wanted: usize) -> usize {
    (1..=wanted.max(1).min(channels.max(1)))
        .rev()
        .find(|g| channels % g == 0)
        .unwrap_or(1)
}

/// The basic residual block (module docs).
#[derive(Clone, Debug)]
pub struct BasicBlock {
    conv1: Conv2d,
    norm1: GroupNorm,
    conv2: Conv2d,
    norm2: GroupNorm,
    shortcut: Option<(Conv2d, GroupNorm)>,
}

fn conv(c_in: usize, c_out: usize, k: usize, stride: usize) -> Conv2dConfig {
    Conv2dConfig {
        bias: false,
        ..Conv2dConfig::new(c_in, c_out, k, stride)
    }
}

impl BasicBlock {
    /// Creates `conv1`, `norm1`, `conv2`, `norm2` (and `down.conv`, `down.norm` for a
    /// projection shortcut) under `vb`.
    ///
    /// # Errors
    /// Zero channels or stride.
    pub fn new(cfg: &BasicBlockConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let (ci, co, s) = (cfg.in_channels, cfg.out_channels, cfg.stride);
        if ci == 0 || co == 0 || s == 0 {
            candle_core::bail!("BasicBlock: invalid config {cfg:?}");
        }
        let g = norm_groups_for(co, cfg.norm_groups);
        let shortcut = if s != 1 || ci != co {
            Some((
                Conv2d::new(&conv(ci, co, 1, s), vb.pp("down").pp("conv"))?,
                GroupNorm::new(co, g, 1e-5, vb.pp("down").pp("norm"))?,
            ))
        } else {
            None
        };
        Ok(Self {
            conv1: Conv2d::new(&conv(ci, co, 3, s), vb.pp("conv1"))?,
            norm1: GroupNorm::new(co, g, 1e-5, vb.pp("norm1"))?,
            conv2: Conv2d::new(&conv(co, co, 3, 1), vb.pp("conv2"))?,
            norm2: GroupNorm::new(co, g, 1e-5, vb.pp("norm2"))?,
            shortcut,
        })
    }
}

impl Module for BasicBlock {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let h = self.norm1.forward(&self.conv1.forward(x)?)?.relu()?;
        let h = self.norm2.forward(&self.conv2.forward(&h)?)?;
        let skip = match &self.shortcut {
            Some((c, n)) => n.forward(&c.forward(x)?)?,
            None => x.clone(),
        };
        (h + skip)?.relu()
    }
}
