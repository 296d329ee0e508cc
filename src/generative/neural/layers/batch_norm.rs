//! Batch normalisation of `(N, C, H, W)` feature maps (Ioffe & Szegedy 2015) with PyTorch's
//! `BatchNorm2d` semantics.
//!
//! * Training (`forward_t(x, true)`): normalise by the batch's per-channel mean `μ_B` and
//!   biased variance `σ_B²` over `N·H·W` values, `y = (x − μ_B)/√(σ_B² + ε)·γ + β`, and update
//!   the running statistics `μ̂ ← (1 − m)·μ̂ + m·μ_B`, `σ̂² ← (1 − m)·σ̂² + m·σ_B²·M/(M − 1)`
//!   (the unbiased variance, `M = N·H·W`), momentum `m`.
//! * Evaluation (`forward_t(x, false)`): `y = (x − μ̂)/√(σ̂² + ε)·γ + β`.
//!
//! `γ` (`weight`) starts at 1 and `β` (`bias`) at 0; the running statistics `running_mean`
//! (0) and `running_var` (1) are *buffers*: they live in the same
//! [`ParamStore`](crate::generative::neural::params::ParamStore) as the parameters, so
//! bundles and checkpoints save and load them unchanged, but they are only ever read
//! detached, so they never receive a gradient and the optimiser leaves them alone
//! ([`ParamStore::trainable_vars`](crate::generative::neural::params::ParamStore::trainable_vars)
//! lists the rest). PyTorch's `num_batches_tracked` (used only without a momentum) is not kept.

use crate::generative::neural::ops;
use candle_core::{ModuleT, Tensor, Var};
use candle_nn::{Init, VarBuilder};

/// PyTorch's default `ε`.
pub const BATCH_NORM_EPS: f64 = 1e-5;
/// PyTorch's default momentum of the running statistics.
pub const BATCH_NORM_MOMENTUM: f64 = 0.1;

/// `BatchNorm2d` (module docs). Implements [`ModuleT`] only: the mode is always explicit.
#[derive(Clone, Debug)]
pub struct BatchNorm2d {
    gamma: Tensor,
    beta: Tensor,
    running_mean: Var,
    running_var: Var,
    eps: f64,
    momentum: f64,
}

impl BatchNorm2d {
    /// Creates `weight`, `bias`, `running_mean` and `running_var` of size `channels` under
    /// `vb`.
    ///
    /// # Errors
    /// `channels == 0`, `eps` not positive or `momentum` outside `[0, 1]`.
    pub fn new(
        channels: usize,
        eps: f64,
        momentum: f64,
        vb: VarBuilder,
    ) -> candle_core::Result<Self> {
        if channels == 0 || eps.is_nan() || eps <= 0.0 || !(0.0..=1.0).contains(&momentum) {
            candle_core::bail!(
                "BatchNorm2d: invalid channels {channels} / eps {eps} / momentum {momentum}"
            );
        }
        let buffer = |name, v| -> candle_core::Result<Var> {
            Var::from_tensor(&vb.get_with_hints(channels, name, Init::Const(v))?)
        };
        Ok(Self {
            gamma: vb.get_with_hints(channels, "weight", Init::Const(1.0))?,
            beta: vb.get_with_hints(channels, "bias", Init::Const(0.0))?,
            running_mean: buffer("running_mean", 0.0)?,
            running_var: buffer("running_var", 1.0)?,
            eps,
            momentum,
        })
    }

    /// [`Self::new`] with PyTorch's defaults ([`BATCH_NORM_EPS`], [`BATCH_NORM_MOMENTUM`]).
    ///
    /// # Errors
    /// `channels == 0`.
    pub fn with_defaults(channels: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        Self::new(channels, BATCH_NORM_EPS, BATCH_NORM_MOMENTUM, vb)
    }

    /// The running mean `μ̂` `(C)` (a copy).
    pub fn running_mean(&self) -> Tensor {
        self.running_mean.as_tensor().detach()
    }

    /// The running variance `σ̂²` `(C)` (a copy).
    pub fn running_var(&self) -> Tensor {
        self.running_var.as_tensor().detach()
    }

    /// Training step: normalise by the batch statistics and update the running ones.
    fn forward_train(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let (n, c, h, w) = x.dims4()?;
        let m = n * h * w;
        if m < 2 {
            candle_core::bail!(
                "BatchNorm2d: training needs more than one value per channel, got {:?}",
                x.dims()
            );
        }
        let (mu, var) = ops::batch_moments(x)?;
        let y = ops::batch_norm(x, &mu, &var, &self.gamma, &self.beta, self.eps)?;
        let k = self.momentum;
        let blend = |run: &Var, batch: Tensor| -> candle_core::Result<()> {
            let batch = batch.detach().reshape(c)?.to_dtype(run.dtype())?;
            run.set(&((run.as_tensor().detach() * (1.0 - k))? + (batch * k)?)?)
        };
        blend(&self.running_mean, mu)?;
        blend(&self.running_var, (var * (m as f64 / (m - 1) as f64))?)?;
        Ok(y)
    }
}

impl ModuleT for BatchNorm2d {
    fn forward_t(&self, x: &Tensor, train: bool) -> candle_core::Result<Tensor> {
        if train {
            return self.forward_train(x);
        }
        let dt = x.dtype();
        ops::batch_norm(
            x,
            &self.running_mean.as_tensor().detach().to_dtype(dt)?,
            &self.running_var.as_tensor().detach().to_dtype(dt)?,
            &self.gamma,
            &self.beta,
            self.eps,
        )
    }
}
