//! Transposed convolution layer (PyTorch's `ConvTranspose2d`, dilation 1).

use crate::generative::neural::ops::{self, ConvTranspose2dParams};
use candle_core::{Module, Tensor};
use candle_nn::{Init, VarBuilder};
use serde::{Deserialize, Serialize};

/// Configuration of a [`ConvTranspose2d`] layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConvTranspose2dConfig {
    /// Input channels `C_in`.
    pub in_channels: usize,
    /// Output channels `C_out`.
    pub out_channels: usize,
    /// Square kernel size `k`.
    pub kernel: usize,
    /// Stride (both axes).
    pub stride: usize,
    /// Padding removed from each side of the full output (both axes).
    pub padding: usize,
    /// Extra rows and columns at the bottom/right (both axes, `< stride`).
    pub output_padding: usize,
    /// Channel groups.
    pub groups: usize,
    /// Whether to add a per-channel bias.
    pub bias: bool,
}

impl ConvTranspose2dConfig {
    /// `k×k` transposed convolution with stride `s`, padding `(k − s)/2` (so an `h×w` input
    /// becomes `s·h × s·w` when `k − s` is even: the decoder's 4×4 stride-2 upsampling), one
    /// group, with bias.
    pub fn new(in_channels: usize, out_channels: usize, kernel: usize, stride: usize) -> Self {
        Self {
            in_channels,
            out_channels,
            kernel,
            stride,
            padding: kernel.saturating_sub(stride) / 2,
            output_padding: 0,
            groups: 1,
            bias: true,
        }
    }

    /// Output spatial size for an `h×w` input: `(h − 1)·s − 2p + k + output_padding`
    /// (0 where that is not positive).
    pub fn output_hw(&self, h: usize, w: usize) -> (usize, usize) {
        let f = |n: usize| {
            (n.saturating_sub(1) * self.stride + self.kernel + self.output_padding)
                .saturating_sub(2 * self.padding)
        };
        (f(h), f(w))
    }
}

/// Transposed 2-D convolution `y = Wᵀ ⋆ x + b`, the adjoint of [`Conv2d`](super::Conv2d)
/// (see [`ops::conv_transpose2d`]).
///
/// Parameters `weight` `(C_in, C_out/groups, k, k)` (PyTorch's layout) and `bias` `(C_out)`,
/// initialised as PyTorch does: uniform `±1/√fan_in` with `fan_in = C_out/groups · k²`
/// (PyTorch computes the fan from the weight's second axis).
#[derive(Clone, Debug)]
pub struct ConvTranspose2d {
    weight: Tensor,
    bias: Option<Tensor>,
    params: ConvTranspose2dParams,
}

impl ConvTranspose2d {
    /// Creates the layer's variables under `vb`.
    ///
    /// # Errors
    /// Zero sizes, channels not divisible by `groups`, or an output padding not below the
    /// stride.
    pub fn new(cfg: &ConvTranspose2dConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let g = cfg.groups;
        let (ci, co, k, s) = (cfg.in_channels, cfg.out_channels, cfg.kernel, cfg.stride);
        if ci == 0 || co == 0 || k == 0 || s == 0 || g == 0 {
            candle_core::bail!("ConvTranspose2d: zero size in {cfg:?}");
        }
        if ci % g != 0 || co % g != 0 || cfg.output_padding >= s {
            candle_core::bail!(
                "ConvTranspose2d: channels not divisible by groups or output padding not below the stride in {cfg:?}"
            );
        }
        let bound = 1.0 / (((co / g) * k * k) as f64).sqrt();
        let init = Init::Uniform {
            lo: -bound,
            up: bound,
        };
        let weight = vb.get_with_hints((ci, co / g, k, k), "weight", init)?;
        let bias = if cfg.bias {
            Some(vb.get_with_hints(co, "bias", init)?)
        } else {
            None
        };
        let params = ConvTranspose2dParams {
            stride: (s, s),
            padding: (cfg.padding, cfg.padding),
            output_padding: (cfg.output_padding, cfg.output_padding),
            groups: g,
        };
        Ok(Self {
            weight,
            bias,
            params,
        })
    }

    /// The weight tensor `(C_in, C_out/groups, k, k)`.
    pub fn weight(&self) -> &Tensor {
        &self.weight
    }
}

impl Module for ConvTranspose2d {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let y = ops::conv_transpose2d(x, &self.weight, self.params)?;
        match &self.bias {
            Some(b) => y.broadcast_add(&b.reshape((1, b.elem_count(), 1, 1))?),
            None => Ok(y),
        }
    }
}
