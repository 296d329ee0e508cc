//! CBAM: convolutional block attention module (Woo et al. 2018), channel attention followed
//! by spatial attention.
//!
//! Channel: `M_c = σ(MLP(AvgPool(F)) + MLP(MaxPool(F)))`, `F' = M_c ⊙ F`, with the shared
//! MLP `C → C/r → C` (ReLU). Spatial: `M_s = σ(conv_{7×7}([mean_c F'; max_c F']))`,
//! `F'' = M_s ⊙ F'`.

use super::conv::{Conv2d, Conv2dConfig, sigmoid};
use candle_core::{Module, Tensor};
use candle_nn::{Linear, VarBuilder};
use serde::{Deserialize, Serialize};

/// Configuration of a [`Cbam`] block.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CbamConfig {
    /// Channels `C`.
    pub channels: usize,
    /// MLP reduction ratio `r` (16 in the paper; hidden width `max(C/r, 1)`).
    pub reduction: usize,
    /// Spatial-attention kernel (7 in the paper).
    pub spatial_kernel: usize,
}

/// Channel attention `F ↦ M_c(F) ⊙ F`.
#[derive(Clone, Debug)]
pub struct ChannelAttention {
    fc1: Linear,
    fc2: Linear,
}

impl ChannelAttention {
    /// Creates `fc1`, `fc2` under `vb`.
    ///
    /// # Errors
    /// Zero sizes.
    pub fn new(channels: usize, reduction: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        if channels == 0 || reduction == 0 {
            candle_core::bail!(
                "ChannelAttention: zero size (channels {channels}, reduction {reduction})"
            );
        }
        let hid = (channels / reduction).max(1);
        Ok(Self {
            fc1: candle_nn::linear(channels, hid, vb.pp("fc1"))?,
            fc2: candle_nn::linear(hid, channels, vb.pp("fc2"))?,
        })
    }

    /// The attention map `M_c` `(N, C, 1, 1)`.
    ///
    /// # Errors
    /// Non-4-D input.
    pub fn map(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let (n, c, _, _) = x.dims4()?;
        let flat = x.flatten_from(2)?;
        let avg = flat.mean(2)?;
        let max = flat.max(2)?;
        let mlp = |v: &Tensor| self.fc2.forward(&self.fc1.forward(v)?.relu()?);
        sigmoid(&(mlp(&avg)? + mlp(&max)?)?)?.reshape((n, c, 1, 1))
    }
}

impl Module for ChannelAttention {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        x.broadcast_mul(&self.map(x)?)
    }
}

/// Spatial attention `F ↦ M_s(F) ⊙ F`.
#[derive(Clone, Debug)]
pub struct SpatialAttention {
    conv: Conv2d,
}

impl SpatialAttention {
    /// Creates `conv` (2 → 1 channels, `kernel×kernel`, padding `kernel/2`).
    ///
    /// # Errors
    /// A zero kernel.
    pub fn new(kernel: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(Self {
            conv: Conv2d::new(&Conv2dConfig::new(2, 1, kernel, 1), vb.pp("conv"))?,
        })
    }

    /// The attention map `M_s` `(N, 1, H, W)`.
    ///
    /// # Errors
    /// Non-4-D input.
    pub fn map(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let avg = x.mean_keepdim(1)?;
        let max = x.max_keepdim(1)?;
        sigmoid(&self.conv.forward(&Tensor::cat(&[&avg, &max], 1)?)?)
    }
}

impl Module for SpatialAttention {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        x.broadcast_mul(&self.map(x)?)
    }
}

/// Channel then spatial attention.
#[derive(Clone, Debug)]
pub struct Cbam {
    channel: ChannelAttention,
    spatial: SpatialAttention,
}

impl Cbam {
    /// Creates `channel` and `spatial` under `vb`.
    ///
    /// # Errors
    /// Zero sizes.
    pub fn new(cfg: &CbamConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(Self {
            channel: ChannelAttention::new(cfg.channels, cfg.reduction, vb.pp("channel"))?,
            spatial: SpatialAttention::new(cfg.spatial_kernel, vb.pp("spatial"))?,
        })
    }
}

impl Module for Cbam {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.spatial.forward(&self.channel.forward(x)?)
    }
}
