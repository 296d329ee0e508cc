//! MBConv inverted-residual block (Sandler et al. 2018; with squeeze-excitation as in
//! EfficientNet, Tan & Le 2019):
//! `x ↦ x + proj(SE(dw(expand(x))))` when the stride is 1 and `C_in = C_out`, else without
//! the skip. `expand` is a 1×1 conv to `t·C_in` + SiLU (skipped for `t = 1`), `dw` a
//! depthwise `k×k` conv + SiLU, `SE` scales channels by `σ(W₂ SiLU(W₁ avg(x)))`, `proj` a
//! linear 1×1 conv. Batch normalisation is not included (small-batch training on CPU); the
//! block is otherwise the published one.

use super::conv::{Activation, Conv2d, Conv2dConfig, sigmoid};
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
}

/// The MBConv block.
#[derive(Clone, Debug)]
pub struct MbConv {
    expand: Option<Conv2d>,
    dw: Conv2d,
    se: Option<(Conv2d, Conv2d)>,
    proj: Conv2d,
    residual: bool,
}

impl MbConv {
    /// Creates `expand`, `dw`, `se_reduce`, `se_expand`, `proj` under `vb`.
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
        let expand = if cfg.expand != 1 {
            Some(Conv2d::new(
                &Conv2dConfig::new(cfg.in_channels, mid, 1, 1),
                vb.pp("expand"),
            )?)
        } else {
            None
        };
        let dw_cfg = Conv2dConfig {
            groups: mid,
            ..Conv2dConfig::new(mid, mid, cfg.kernel, cfg.stride)
        };
        let dw = Conv2d::new(&dw_cfg, vb.pp("dw"))?;
        let se = if cfg.se_ratio > 0.0 {
            let s = ((cfg.in_channels as f64 * cfg.se_ratio) as usize).max(1);
            Some((
                Conv2d::new(&Conv2dConfig::new(mid, s, 1, 1), vb.pp("se_reduce"))?,
                Conv2d::new(&Conv2dConfig::new(s, mid, 1, 1), vb.pp("se_expand"))?,
            ))
        } else {
            None
        };
        let proj = Conv2d::new(
            &Conv2dConfig::new(mid, cfg.out_channels, 1, 1),
            vb.pp("proj"),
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
            Some(e) => silu.forward(&e.forward(x)?)?,
            None => x.clone(),
        };
        h = silu.forward(&self.dw.forward(&h)?)?;
        if let Some((r, e)) = &self.se {
            let s = h.mean_keepdim(3)?.mean_keepdim(2)?;
            let s = sigmoid(&e.forward(&silu.forward(&r.forward(&s)?)?)?)?;
            h = h.broadcast_mul(&s)?;
        }
        let y = self.proj.forward(&h)?;
        if self.residual { y + x } else { Ok(y) }
    }
}
