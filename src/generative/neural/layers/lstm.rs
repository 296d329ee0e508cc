//! LSTM cell (paper 003, Table 1, dynamics `p_θ`), PyTorch `LSTMCell` equations.

use crate::generative::neural::ops::lstm_sequence;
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

/// `a = x·W_ihᵀ + h·W_hhᵀ + b`, then `c' = σ(a_f)⊙c + σ(a_i)⊙tanh(a_g)`,
/// `h' = σ(a_o)⊙tanh(c')` (gate order `i, f, g, o` as PyTorch's `LSTMCell`).
///
/// One variable `weight` `(4H, I + H + 1)` holds `[W_ih | W_hh | b]` (PyTorch's
/// `b_ih + b_hh` is the last column), initialised uniform ±1/√H. Both [`step`](Self::step)
/// and [`sequence`](Self::sequence) run the fused [`lstm_sequence`] op; training over a
/// sequence should use `sequence` (back-propagation through time inside one op).
#[derive(Clone, Debug)]
pub struct LstmCell {
    weight: Tensor,
    input: usize,
    hidden: usize,
}

impl LstmCell {
    /// Creates the variable `weight` under `vb`.
    ///
    /// # Errors
    /// Zero sizes.
    pub fn new(cfg: &LstmConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        if cfg.input == 0 || cfg.hidden == 0 {
            candle_core::bail!("LstmCell: zero size in {cfg:?}");
        }
        let k = 1.0 / (cfg.hidden as f64).sqrt();
        let weight = vb.get_with_hints(
            (4 * cfg.hidden, cfg.input + cfg.hidden + 1),
            "weight",
            Init::Uniform { lo: -k, up: k },
        )?;
        Ok(Self {
            weight,
            input: cfg.input,
            hidden: cfg.hidden,
        })
    }

    /// The all-zero state for a batch of `b`.
    ///
    /// # Errors
    /// Only candle allocation errors.
    pub fn zero_state(&self, b: usize, dtype: DType) -> candle_core::Result<LstmState> {
        let z = Tensor::zeros((b, self.hidden), dtype, self.weight.device())?;
        Ok(LstmState { h: z.clone(), c: z })
    }

    /// Runs the cell over `xs` `(T, B, I)` from `state`; returns every hidden state
    /// `(T, B, H)` and the final state.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn sequence(
        &self,
        xs: &Tensor,
        state: &LstmState,
    ) -> candle_core::Result<(Tensor, LstmState)> {
        let (t, _, i) = xs.dims3()?;
        if i != self.input || t == 0 {
            candle_core::bail!(
                "LstmCell: input (T, B, {}) with T > 0 expected, got {:?}",
                self.input,
                xs.dims()
            );
        }
        let s0 = Tensor::cat(&[&state.h, &state.c], 1)?;
        let out = lstm_sequence(xs, &s0, &self.weight)?;
        let h = self.hidden;
        let hs = out.narrow(2, 0, h)?;
        let last = out.get(t - 1)?;
        Ok((
            hs,
            LstmState {
                h: last.narrow(1, 0, h)?.contiguous()?,
                c: last.narrow(1, h, h)?.contiguous()?,
            },
        ))
    }

    /// One step: `(x (B, I), state) ↦ state'`.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn step(&self, x: &Tensor, s: &LstmState) -> candle_core::Result<LstmState> {
        Ok(self.sequence(&x.unsqueeze(0)?, s)?.1)
    }
}
