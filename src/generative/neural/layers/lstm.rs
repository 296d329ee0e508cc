//! LSTM cell (paper 003, Table 1, dynamics `p_θ`), PyTorch `LSTMCell` layout.

use crate::generative::neural::ops::lstm_pointwise;
use candle_core::{DType, Tensor};
use candle_nn::{Init, VarBuilder};
use serde::{Deserialize, Serialize};

/// Configuration of an [`LstmCell`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LstmConfig {
    /// Input size `I`.
    pub input: usize,
    /// Hidden size `H`.
    pub hidden: usize,
}

/// Recurrent state `(h, c)`, each `(B, H)`.
#[derive(Clone, Debug)]
pub struct LstmState {
    /// Hidden state (the output).
    pub h: Tensor,
    /// Cell state.
    pub c: Tensor,
}

/// `a = x·W_ihᵀ + b_ih + h·W_hhᵀ + b_hh`, then the fused update of [`lstm_pointwise`].
///
/// Variables `weight_ih` `(4H, I)`, `weight_hh` `(4H, H)`, `bias_ih`, `bias_hh` `(4H)`, gate
/// order `i, f, g, o`, initialised uniform ±1/√H (PyTorch's convention, so weights can be
/// exchanged).
#[derive(Clone, Debug)]
pub struct LstmCell {
    w_ih: Tensor,
    w_hh: Tensor,
    b_ih: Tensor,
    b_hh: Tensor,
    hidden: usize,
}

impl LstmCell {
    /// Creates the variables under `vb`.
    ///
    /// # Errors
    /// Zero sizes.
    pub fn new(cfg: &LstmConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        if cfg.input == 0 || cfg.hidden == 0 {
            candle_core::bail!("LstmCell: zero size in {cfg:?}");
        }
        let k = 1.0 / (cfg.hidden as f64).sqrt();
        let init = Init::Uniform { lo: -k, up: k };
        let h4 = 4 * cfg.hidden;
        let w_ih = vb.get_with_hints((h4, cfg.input), "weight_ih", init)?;
        let w_hh = vb.get_with_hints((h4, cfg.hidden), "weight_hh", init)?;
        let b_ih = vb.get_with_hints(h4, "bias_ih", init)?;
        let b_hh = vb.get_with_hints(h4, "bias_hh", init)?;
        Ok(Self {
            w_ih,
            w_hh,
            b_ih,
            b_hh,
            hidden: cfg.hidden,
        })
    }

    /// The all-zero state for a batch of `b`.
    ///
    /// # Errors
    /// Only candle allocation errors.
    pub fn zero_state(&self, b: usize, dtype: DType) -> candle_core::Result<LstmState> {
        let z = Tensor::zeros((b, self.hidden), dtype, self.w_ih.device())?;
        Ok(LstmState { h: z.clone(), c: z })
    }

    /// One step: `(x (B, I), state) ↦ state'`.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn step(&self, x: &Tensor, s: &LstmState) -> candle_core::Result<LstmState> {
        let a = x
            .matmul(&self.w_ih.t()?)?
            .add(&s.h.matmul(&self.w_hh.t()?)?)?
            .broadcast_add(&(&self.b_ih + &self.b_hh)?)?;
        let hc = lstm_pointwise(&a, &s.c)?;
        let h = self.hidden;
        Ok(LstmState {
            h: hc.narrow(1, 0, h)?.contiguous()?,
            c: hc.narrow(1, h, h)?.contiguous()?,
        })
    }
}
