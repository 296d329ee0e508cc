//! Multi-head (cross-)attention (Vaswani et al. 2017, §3.2):
//! `Attention(Q, K, V) = softmax(QKᵀ/√d_k) V`, heads concatenated and projected.

use crate::generative::neural::ops::softmax;
use candle_core::{D, Module, Tensor};
use candle_nn::{Linear, VarBuilder};
use serde::{Deserialize, Serialize};

/// Configuration of a [`MultiHeadAttention`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AttentionConfig {
    /// Query/model width `D` (input and output of the layer).
    pub dim: usize,
    /// Width of the context the keys and values come from (`= dim` for self-attention).
    pub context_dim: usize,
    /// Number of heads `h` (`dim % h == 0`; each head has `d_k = dim / h`).
    pub heads: usize,
}

/// Multi-head attention with projections `q = xW_q`, `k = cW_k`, `v = cW_v`, output `W_o`.
#[derive(Clone, Debug)]
pub struct MultiHeadAttention {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    heads: usize,
}

impl MultiHeadAttention {
    /// Creates `q`, `k`, `v`, `o` under `vb`.
    ///
    /// # Errors
    /// Zero sizes or `dim` not divisible by `heads`.
    pub fn new(cfg: &AttentionConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        if cfg.dim == 0 || cfg.context_dim == 0 || cfg.heads == 0 || cfg.dim % cfg.heads != 0 {
            candle_core::bail!("MultiHeadAttention: invalid config {cfg:?}");
        }
        Ok(Self {
            q: candle_nn::linear(cfg.dim, cfg.dim, vb.pp("q"))?,
            k: candle_nn::linear(cfg.context_dim, cfg.dim, vb.pp("k"))?,
            v: candle_nn::linear(cfg.context_dim, cfg.dim, vb.pp("v"))?,
            o: candle_nn::linear(cfg.dim, cfg.dim, vb.pp("o"))?,
            heads: cfg.heads,
        })
    }

    fn split(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let (b, t, d) = x.dims3()?;
        x.reshape((b, t, self.heads, d / self.heads))?
            .transpose(1, 2)?
            .contiguous()
    }

    /// Attends from `x` `(B, Tq, D)` to `context` `(B, Tk, context_dim)`. `mask`, if given,
    /// is additive, broadcastable to `(B, heads, Tq, Tk)` (use `-inf`/large negative to block).
    /// Returns `(output (B, Tq, D), attention weights (B, heads, Tq, Tk))`.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn attend(
        &self,
        x: &Tensor,
        context: &Tensor,
        mask: Option<&Tensor>,
    ) -> candle_core::Result<(Tensor, Tensor)> {
        let (b, tq, d) = x.dims3()?;
        let q = self.split(&self.q.forward(x)?)?;
        let k = self.split(&self.k.forward(context)?)?;
        let v = self.split(&self.v.forward(context)?)?;
        let dk = (d / self.heads) as f64;
        let mut s = (q.matmul(&k.t()?.contiguous()?)? / dk.sqrt())?;
        if let Some(m) = mask {
            s = s.broadcast_add(m)?;
        }
        let a = softmax(&s, D::Minus1)?;
        let y = a
            .matmul(&v)?
            .transpose(1, 2)?
            .contiguous()?
            .reshape((b, tq, d))?;
        Ok((self.o.forward(&y)?, a))
    }
}

impl Module for MultiHeadAttention {
    /// Self-attention.
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        Ok(self.attend(x, x, None)?.0)
    }
}
