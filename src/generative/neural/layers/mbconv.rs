//! MBConv inverted-residual block (Sandler et al. 2018; with squeeze-excitation as in
//! EfficientNet, Tan & Le 2019):
//! `x ↦ x + proj(SE(dw(expand(x))))` when the stride is 1 and `C_in = C_out`, else without
//! the skip. `expand` is a 1×1 conv to `t·C_in` + SiLU (skipped for `t = 1`), `dw` a
//! depthwise `k×k` conv + SiLU, `SE` scales channels by `σ(W₂ SiLU(W₁ avg(x)))`, `proj` a
//! linear 1×1 conv. EfficientNet normalises after each of the three convolutions with batch
//! normalisation; here `norm_groups > 0` puts a group normalisation in those places (the
//! project's small-batch stand-in for BN) and `norm_groups = 0` leaves them out.

use super::conv::{Activation, Conv2d, Conv2dConfig, sigmoid};
use super::norm::GroupNorm;
use super::residual::norm_groups_for;
use candle_core::{Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

/// Configuration of an [`MbConv`] block.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MbConvConfig {
    /// Input channels.
    pub in_channels: usize,
    /// Output channels.
    pub out_channels: usize,
    /// Expansion ratio `t` (1, 4 or 6 typically).
    pub expand: usize,
    /// Depthwise kernel size.
    pub kernel: usize,
    /// Depthwise stride.
    pub stride: usize,
    /// Squeeze-excitation ratio relative to `C_in` (0.25 in EfficientNet; 0 disables SE).
    pub se_ratio: f64,
    /// Groups of the group normalisation after `expand`, `dw` and `proj` (clamped to divide
    /// the channels; 0: no normalisation).
    pub norm_groups: usize,
}

/// The MBConv block.
#[derive(Clone, Debug)]
pub struct MbConv {
    expand: Option<(Conv2d, Option<GroupNorm>)>,
    dw: (Conv2d, Option<GroupNorm>),
    se: Option<(Conv2d, Conv2d)>,
    proj: (Conv2d, Option<GroupNorm>),
    residual: bool,
}

/// A convolution with its optional group normalisation (`{name}` and `{name}_norm`).
fn conv_norm(
    cfg: &Conv2dConfig,
    groups: usize,
    vb: &VarBuilder,
    name: &str,
) -> candle_core::Result<(Conv2d, Option<GroupNorm>)> {
    let norm = if groups > 0 {
        let c = cfg.out_channels;
        let g = norm_groups_for(c, groups);
        Some(GroupNorm::new(c, g, 1e-5, vb.pp(format!("{name}_norm")))?)
    } else {
        None
    };
    Ok((Conv2d::new(cfg, vb.pp(name))?, norm))
}

fn apply(layer: &(Conv2d, Option<GroupNorm>), x: &Tensor) -> candle_core::Result<Tensor> {
    let y = layer.0.forward(x)?;
    match &layer.1 {
        Some(n) => n.forward(&y),
        None => Ok(y),
    }
}

impl MbConv {
    /// Creates `expand`, `dw`, `se_reduce`, `se_expand`, `proj` (and `expand_norm`,
    /// `dw_norm`, `proj_norm` when normalised) under `vb`.
    ///
    /// # Errors
    /// Zero sizes or a negative SE ratio.
    pub fn new(cfg: &MbConvConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        if cfg.in_channels == 0
            || cfg.out_channels == 0
            || cfg.expand == 0
            || cfg.se_ratio.is_nan()
            || cfg.se_ratio < 0.0
        {
            candle_core::bail!("MbConv: invalid config {cfg:?}");
        }
        let mid = cfg.in_channels * cfg.expand;
        let g = cfg.norm_groups;
        let expand = if cfg.expand != 1 {
            Some(conv_norm(
                &Conv2dConfig::new(cfg.in_channels, mid, 1, 1),
                g,
                &vb,
                "expand",
            )?)
        } else {
            None
        };
        let dw_cfg = Conv2dConfig {
            groups: mid,
            ..Conv2dConfig::new(mid, mid, cfg.kernel, cfg.stride)
        };
        let dw = conv_norm(&dw_cfg, g, &vb, "dw")?;
        let se = if cfg.se_ratio > 0.0 {
            let s = ((cfg.in_channels as f64 * cfg.se_ratio) as usize).max(1);
            Some((
                Conv2d::new(&Conv2dConfig::new(mid, s, 1, 1), vb.pp("se_reduce"))?,
                Conv2d::new(&Conv2dConfig::new(s, mid, 1, 1), vb.pp("se_expand"))?,
            ))
        } else {
            None
        };
        let proj = conv_norm(
            &Conv2dConfig::new(mid, cfg.out_channels, 1, 1),
            g,
            &vb,
            "proj",
        )?;
        Ok(Self {
            expand,
            dw,
            se,
            proj,
            residual: cfg.stride == 1 && cfg.in_channels == cfg.out_channels,
        })
    }
}

impl Module for MbConv {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let silu = Activation::Silu;
        let mut h = match &self.expand {
            Some(e) => silu.forward(&apply(e, x)?)?,
            None => x.clone(),
        };
        h = silu.forward(&apply(&self.dw, &h)?)?;
        if let Some((r, e)) = &self.se {
            let s = h.mean_keepdim(3)?.mean_keepdim(2)?;
            let s = sigmoid(&e.forward(&silu.forward(&r.forward(&s)?)?)?)?;
            h = h.broadcast_mul(&s)?;
        }
        let y = apply(&self.proj, &h)?;
        if self.residual { y + x } else { Ok(y) }
    }
}
