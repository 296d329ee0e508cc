//! GRU cell (Cho et al. 2014) with PyTorch's `GRUCell` equations and parameter layout.

use crate::generative::neural::ops::gru_pointwise;
use candle_core::{DType, Tensor};
use candle_nn::{Init, VarBuilder};
use serde::{Deserialize, Serialize};

/// Configuration of a [`GruCell`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct GruConfig {
    /// Input size `I`.
    pub input: usize,
    /// Hidden size `H`.
    pub hidden: usize,
}

/// `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
/// `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 − z) ⊙ n + z ⊙ h`.
///
/// Variables as PyTorch's `GRUCell`: `weight_ih` `(3H, I)`, `weight_hh` `(3H, H)`, `bias_ih`
/// and `bias_hh` `(3H)`, rows in gate order `r, z, n`, all uniform `±1/√H`. The matrix
/// products are candle's; the gates run in the fused [`gru_pointwise`] op.
#[derive(Clone, Debug)]
pub struct GruCell {
    weight_ih: Tensor,
    weight_hh: Tensor,
    bias_ih: Tensor,
    bias_hh: Tensor,
    input: usize,
    hidden: usize,
}

impl GruCell {
    /// Creates `weight_ih`, `weight_hh`, `bias_ih` and `bias_hh` under `vb`.
    ///
    /// # Errors
    /// Zero sizes.
    pub fn new(cfg: &GruConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        let (i, h) = (cfg.input, cfg.hidden);
        if i == 0 || h == 0 {
            candle_core::bail!("GruCell: zero size in {cfg:?}");
        }
        let k = 1.0 / (h as f64).sqrt();
        let init = Init::Uniform { lo: -k, up: k };
        Ok(Self {
            weight_ih: vb.get_with_hints((3 * h, i), "weight_ih", init)?,
            weight_hh: vb.get_with_hints((3 * h, h), "weight_hh", init)?,
            bias_ih: vb.get_with_hints(3 * h, "bias_ih", init)?,
            bias_hh: vb.get_with_hints(3 * h, "bias_hh", init)?,
            input: i,
            hidden: h,
        })
    }

    /// The all-zero state `(b, H)`.
    ///
    /// # Errors
    /// Only candle allocation errors.
    pub fn zero_state(&self, b: usize, dtype: DType) -> candle_core::Result<Tensor> {
        Tensor::zeros((b, self.hidden), dtype, self.weight_ih.device())
    }

    /// Hidden pre-activations `h·W_hhᵀ + b_hh` `(B, 3H)`.
    fn hidden_pre(&self, h: &Tensor) -> candle_core::Result<Tensor> {
        h.matmul(&self.weight_hh.t()?)?.broadcast_add(&self.bias_hh)
    }

    fn check_state(&self, h: &Tensor, b: usize) -> candle_core::Result<()> {
        if h.dims() != [b, self.hidden] {
            candle_core::bail!(
                "GruCell: state ({b}, {}) expected, got {:?}",
                self.hidden,
                h.dims()
            );
        }
        Ok(())
    }

    /// One step: `(x (B, I), h (B, H)) ↦ h' (B, H)`.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn step(&self, x: &Tensor, h: &Tensor) -> candle_core::Result<Tensor> {
        let (b, i) = x.dims2()?;
        if i != self.input {
            candle_core::bail!(
                "GruCell: input (B, {}) expected, got {:?}",
                self.input,
                x.dims()
            );
        }
        self.check_state(h, b)?;
        let a = x
            .matmul(&self.weight_ih.t()?)?
            .broadcast_add(&self.bias_ih)?;
        gru_pointwise(&a, &self.hidden_pre(h)?, h)
    }

    /// Runs the cell over `xs` `(T, B, I)` from `h0` `(B, H)`; returns every hidden state
    /// `(T, B, H)` and the last. The input products of all steps are one matrix product.
    ///
    /// # Errors
    /// Shape mismatches or `T = 0`.
    pub fn sequence(&self, xs: &Tensor, h0: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        let (t, b, i) = xs.dims3()?;
        if i != self.input || t == 0 {
            candle_core::bail!(
                "GruCell: input (T, B, {}) with T > 0 expected, got {:?}",
                self.input,
                xs.dims()
            );
        }
        self.check_state(h0, b)?;
        let a = xs
            .reshape((t * b, i))?
            .matmul(&self.weight_ih.t()?)?
            .broadcast_add(&self.bias_ih)?
            .reshape((t, b, 3 * self.hidden))?;
        let mut h = h0.clone();
        let mut hs = Vec::with_capacity(t);
        for s in 0..t {
            h = gru_pointwise(&a.get(s)?, &self.hidden_pre(&h)?, &h)?;
            hs.push(h.clone());
        }
        Ok((Tensor::stack(&hs, 0)?, h))
    }
}
