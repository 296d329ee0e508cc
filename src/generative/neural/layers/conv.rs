//! Convolution layer, activations and the conv + activation block.

use crate::generative::neural::ops::{self, Conv2dParams};
use candle_core::{Module, Tensor};
use candle_nn::{Init, VarBuilder};
use serde::{Deserialize, Serialize};

/// Point-wise non-linearities used by the blocks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Activation {
    /// `max(x, 0) + slope·min(x, 0)` (the papers' default; PyTorch's slope is 0.01).
    LeakyRelu(f64),
    /// `x·σ(x)` (a.k.a. swish; MBConv).
    Silu,
    /// `max(x, 0)`.
    Relu,
    /// `tanh(x)`.
    Tanh,
    /// `σ(x) = 1/(1+e^{−x})`.
    Sigmoid,
    /// No-op.
    Identity,
}

impl Module for Activation {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        match *self {
            Activation::LeakyRelu(a) => ops::leaky_relu(x, a),
            Activation::Silu => x.silu(),
            Activation::Relu => x.relu(),
            Activation::Tanh => x.tanh(),
            Activation::Sigmoid => sigmoid(x),
            Activation::Identity => Ok(x.clone()),
        }
    }
}

/// `σ(x) = ½(1 + tanh(x/2))`, composed from primitives with working gradients.
///
/// # Errors
/// Only candle errors.
pub fn sigmoid(x: &Tensor) -> candle_core::Result<Tensor> {
    ((x * 0.5)?.tanh()? + 1.0)? * 0.5
}

/// Configuration of a [`Conv2d`] layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Conv2dConfig {
    /// Input channels `C`.
    pub in_channels: usize,
    /// Output channels `O`.
    pub out_channels: usize,
    /// Square kernel size `k`.
    pub kernel: usize,
    /// Stride (both axes).
    pub stride: usize,
    /// Zero padding (both axes).
    pub padding: usize,
    /// Channel groups (`groups == in_channels == out_channels` is depthwise).
    pub groups: usize,
    /// Whether to add a per-channel bias.
    pub bias: bool,
}

impl Conv2dConfig {
    /// `k×k` convolution with "same"-style padding `k/2`, one group, with bias.
    pub fn new(in_channels: usize, out_channels: usize, kernel: usize, stride: usize) -> Self {
        Self {
            in_channels,
            out_channels,
            kernel,
            stride,
            padding: kernel / 2,
            groups: 1,
            bias: true,
        }
    }
    /// Output spatial size for an `h×w` input: `⌊(h + 2p − k)/s⌋ + 1`.
    pub fn output_hw(&self, h: usize, w: usize) -> (usize, usize) {
        let f =
            |n: usize| (n + 2 * self.padding).saturating_sub(self.kernel) / self.stride.max(1) + 1;
        (f(h), f(w))
    }
}

/// 2-D convolution `y = W ⋆ x + b` on our im2col/GEMM op (see [`ops::conv2d`]).
///
/// Parameters `weight` `(O, C/groups, k, k)` and `bias` `(O)`, initialised as PyTorch does
/// (uniform ±1/√fan_in).
#[derive(Clone, Debug)]
pub struct Conv2d {
    weight: Tensor,
    bias: Option<Tensor>,
    params: Conv2dParams,
}

impl Conv2d {
    /// Creates the layer's variables under `vb`.
    ///
    /// # Errors
    /// Zero sizes or channels not divisible by `groups`.
    pub fn new(cfg: &Conv2dConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let g = cfg.groups;
        if cfg.in_channels == 0
            || cfg.out_channels == 0
            || cfg.kernel == 0
            || cfg.stride == 0
            || g == 0
        {
            candle_core::bail!("Conv2d: zero size in {cfg:?}");
        }
        if cfg.in_channels % g != 0 || cfg.out_channels % g != 0 {
            candle_core::bail!("Conv2d: channels not divisible by groups in {cfg:?}");
        }
        let fan_in = (cfg.in_channels / g) * cfg.kernel * cfg.kernel;
        let bound = 1.0 / (fan_in as f64).sqrt();
        let init = Init::Uniform {
            lo: -bound,
            up: bound,
        };
        let weight = vb.get_with_hints(
            (
                cfg.out_channels,
                cfg.in_channels / g,
                cfg.kernel,
                cfg.kernel,
            ),
            "weight",
            init,
        )?;
        let bias = if cfg.bias {
            Some(vb.get_with_hints(cfg.out_channels, "bias", init)?)
        } else {
            None
        };
        let params = Conv2dParams {
            stride: (cfg.stride, cfg.stride),
            padding: (cfg.padding, cfg.padding),
            groups: g,
        };
        Ok(Self {
            weight,
            bias,
            params,
        })
    }
    /// The weight tensor.
    pub fn weight(&self) -> &Tensor {
        &self.weight
    }
}

impl Module for Conv2d {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        match &self.bias {
            Some(b) => ops::conv2d_bias(x, &self.weight, b, self.params),
            None => ops::conv2d(x, &self.weight, self.params),
        }
    }
}

/// Configuration of a [`ConvBlock`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvBlockConfig {
    /// The convolution.
    pub conv: Conv2dConfig,
    /// The activation after it.
    pub activation: Activation,
}

/// `act(conv(x))`.
#[derive(Clone, Debug)]
pub struct ConvBlock {
    conv: Conv2d,
    act: Activation,
}

impl ConvBlock {
    /// Creates the block's variables under `vb` (the convolution is `vb.pp("conv")`).
    ///
    /// # Errors
    /// As [`Conv2d::new`].
    pub fn new(cfg: &ConvBlockConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        Ok(Self {
            conv: Conv2d::new(&cfg.conv, vb.pp("conv"))?,
            act: cfg.activation,
        })
    }
}

impl Module for ConvBlock {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.act.forward(&self.conv.forward(x)?)
    }
}
