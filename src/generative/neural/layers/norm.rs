//! Layer normalisation module with a working gradient (see [`ops::layer_norm`]).

use crate::generative::neural::ops;
use candle_core::{Module, Tensor};
use candle_nn::{Init, VarBuilder};

/// `y = (x − μ)/√(σ² + ε) ⊙ γ + β` over the last axis (Ba et al. 2016); `γ` starts at 1,
/// `β` at 0.
#[derive(Clone, Debug)]
pub struct LayerNorm {
    gamma: Tensor,
    beta: Tensor,
    eps: f64,
}

impl LayerNorm {
    /// Creates `weight` and `bias` of size `dim` under `vb`.
    ///
    /// # Errors
    /// `dim == 0` or `eps` not positive.
    pub fn new(dim: usize, eps: f64, vb: VarBuilder) -> candle_core::Result<Self> {
        if dim == 0 || eps.is_nan() || eps <= 0.0 {
            candle_core::bail!("LayerNorm: invalid dim {dim} / eps {eps}");
        }
        Ok(Self {
            gamma: vb.get_with_hints(dim, "weight", Init::Const(1.0))?,
            beta: vb.get_with_hints(dim, "bias", Init::Const(0.0))?,
            eps,
        })
    }
}

impl Module for LayerNorm {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        ops::layer_norm(x, &self.gamma, &self.beta, self.eps)
    }
}

/// Group normalisation of `(N, C, H, W)` feature maps (Wu & He 2018, see
/// [`ops::group_norm`]); `γ` starts at 1, `β` at 0.
#[derive(Clone, Debug)]
pub struct GroupNorm {
    groups: usize,
    gamma: Tensor,
    beta: Tensor,
    eps: f64,
}

impl GroupNorm {
    /// Creates `weight` and `bias` of size `channels` under `vb`.
    ///
    /// # Errors
    /// `channels == 0`, `groups` zero or not dividing `channels`, or `eps` not positive.
    pub fn new(
        channels: usize,
        groups: usize,
        eps: f64,
        vb: VarBuilder,
    ) -> candle_core::Result<Self> {
        if channels == 0 || groups == 0 || channels % groups != 0 || eps.is_nan() || eps <= 0.0 {
            candle_core::bail!(
                "GroupNorm: invalid channels {channels} / groups {groups} / eps {eps}"
            );
        }
        Ok(Self {
            groups,
            gamma: vb.get_with_hints(channels, "weight", Init::Const(1.0))?,
            beta: vb.get_with_hints(channels, "bias", Init::Const(0.0))?,
            eps,
        })
    }
}

impl Module for GroupNorm {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        ops::group_norm(x, self.groups, &self.gamma, &self.beta, self.eps)
    }
}
