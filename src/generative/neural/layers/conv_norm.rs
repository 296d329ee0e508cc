//! `act(GroupNorm(conv(x)))`: the convolution–normalisation–activation unit (EfficientNet's
//! CBS with group normalisation in batch normalisation's place; the segmentation U-Net's
//! unit with ReLU).

use super::conv::{Activation, Conv2d, Conv2dConfig};
use super::norm::GroupNorm;
use super::residual::norm_groups_for;
use candle_core::{Module, Tensor};
use candle_nn::VarBuilder;

/// A convolution, a group normalisation over its output channels and an activation.
#[derive(Clone, Debug)]
pub struct ConvNorm {
    conv: Conv2d,
    norm: GroupNorm,
    act: Activation,
}

impl ConvNorm {
    /// Creates `conv` and `norm` under `vb`; `groups` is clamped to divide the output
    /// channels ([`norm_groups_for`]).
    ///
    /// # Errors
    /// Invalid convolution sizes or a zero group count.
    pub fn new(
        cfg: &Conv2dConfig,
        groups: usize,
        act: Activation,
        vb: VarBuilder,
    ) -> candle_core::Result<Self> {
        let c = cfg.out_channels;
        Ok(Self {
            conv: Conv2d::new(cfg, vb.pp("conv"))?,
            norm: GroupNorm::new(c, norm_groups_for(c, groups), 1e-5, vb.pp("norm"))?,
            act,
        })
    }
}

impl Module for ConvNorm {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.act
            .forward(&self.norm.forward(&self.conv.forward(x)?)?)
    }
}
