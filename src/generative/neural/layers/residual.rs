//! The residual basic block of ResNet-18/34 (He et al. 2016, "Deep residual learning for
//! image recognition", Fig. 2 left):
//! `y = ReLU(N₂(conv₂(ReLU(N₁(conv₁(x))))) + shortcut(x))`, both convolutions `3×3`
//! without bias, the first with the block's stride; the shortcut is the identity when the
//! shape is kept and a `1×1` strided convolution + normalisation (option B) otherwise.
//! The normalisation `N` is a choice ([`BlockNorm`]): group normalisation (the same function
//! for a training batch and for one frame; the place encoder's) or ResNet's batch
//! normalisation ([`BatchNorm2d`]: batch statistics in training, running statistics in
//! evaluation). The block is a [`ModuleT`], so the mode is always explicit; with group
//! normalisation it has no effect.

use super::batch_norm::BatchNorm2d;
use super::conv::{Conv2d, Conv2dConfig};
use super::norm::GroupNorm;
use candle_core::{Module, ModuleT, Tensor};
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
    /// The normalisation after each convolution.
    pub norm: BlockNorm,
}

/// The normalisation of a [`BasicBlock`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BlockNorm {
    /// Group normalisation with this many groups (clamped to divide the channels by
    /// [`norm_groups_for`]).
    Group(usize),
    /// Batch normalisation with PyTorch's defaults (`ε = 10⁻⁵`, momentum 0.1).
    Batch,
}

/// One normalisation layer of either kind.
#[derive(Clone, Debug)]
enum Norm {
    Group(GroupNorm),
    Batch(BatchNorm2d),
}

impl Norm {
    fn new(kind: BlockNorm, channels: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(match kind {
            BlockNorm::Group(g) => Norm::Group(GroupNorm::new(
                channels,
                norm_groups_for(channels, g),
                1e-5,
                vb,
            )?),
            BlockNorm::Batch => Norm::Batch(BatchNorm2d::with_defaults(channels, vb)?),
        })
    }
}

impl ModuleT for Norm {
    fn forward_t(&self, x: &Tensor, train: bool) -> candle_core::Result<Tensor> {
        match self {
            Norm::Group(n) => n.forward(x),
            Norm::Batch(n) => n.forward_t(x, train),
        }
    }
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
    norm1: Norm,
    conv2: Conv2d,
    norm2: Norm,
    shortcut: Option<(Conv2d, Norm)>,
}

fn conv(c_in: usize, c_out: usize, k: usize, stride: usize) -> Conv2dConfig {
    Conv2dConfig {
        bias: false,
        ..Conv2dConfig::new(c_in, c_out, k, stride)
    }
}

impl BasicBlock {
    /// Creates `conv1`, `norm1`, `conv2`, `norm2` (and `down.conv`, `down.norm` for a
    /// projection shortcut) under `vb`; a batch-normalised block's norms also hold the
    /// `running_mean` and `running_var` buffers.
    ///
    /// # Errors
    /// Zero channels or stride.
    pub fn new(cfg: &BasicBlockConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let (ci, co, s) = (cfg.in_channels, cfg.out_channels, cfg.stride);
        if ci == 0 || co == 0 || s == 0 {
            candle_core::bail!("BasicBlock: invalid config {cfg:?}");
        }
        let norm = |vb| Norm::new(cfg.norm, co, vb);
        let shortcut = if s != 1 || ci != co {
            Some((
                Conv2d::new(&conv(ci, co, 1, s), vb.pp("down").pp("conv"))?,
                norm(vb.pp("down").pp("norm"))?,
            ))
        } else {
            None
        };
        Ok(Self {
            conv1: Conv2d::new(&conv(ci, co, 3, s), vb.pp("conv1"))?,
            norm1: norm(vb.pp("norm1"))?,
            conv2: Conv2d::new(&conv(co, co, 3, 1), vb.pp("conv2"))?,
            norm2: norm(vb.pp("norm2"))?,
            shortcut,
        })
    }
}

impl ModuleT for BasicBlock {
    fn forward_t(&self, x: &Tensor, train: bool) -> candle_core::Result<Tensor> {
        let h = self
            .norm1
            .forward_t(&self.conv1.forward(x)?, train)?
            .relu()?;
        let h = self.norm2.forward_t(&self.conv2.forward(&h)?, train)?;
        let skip = match &self.shortcut {
            Some((c, n)) => n.forward_t(&c.forward(x)?, train)?,
            None => x.clone(),
        };
        (h + skip)?.relu()
    }
}
