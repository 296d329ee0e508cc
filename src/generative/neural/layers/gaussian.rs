//! Diagonal-Gaussian output heads with reparameterised sampling (Kingma & Welling 2014).

use candle_core::{DType, Module, Tensor};
use candle_nn::{Linear, VarBuilder};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Configuration of a [`GaussianHead`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaussianHeadConfig {
    /// Input features.
    pub input: usize,
    /// Dimension `d` of the Gaussian.
    pub dim: usize,
    /// Log-variances are clamped to `[-bound, bound]` for numerical safety
    /// (`f64::INFINITY` disables the clamp).
    pub log_var_bound: f64,
}

/// A diagonal Gaussian `N(μ, diag(exp(log σ²)))` as tensors `(B, d)`.
#[derive(Clone, Debug)]
pub struct GaussianParams {
    /// Mean `μ`.
    pub mean: Tensor,
    /// Log-variance `log σ²`.
    pub log_var: Tensor,
}

/// Standard-normal noise `(shape)` from our RNG (candle's CPU `randn` cannot be seeded).
///
/// # Errors
/// Only candle allocation errors.
pub fn standard_normal<R: Rng + ?Sized>(
    shape: &[usize],
    dtype: DType,
    rng: &mut R,
) -> candle_core::Result<Tensor> {
    let n: usize = shape.iter().product();
    let v: Vec<f64> = (0..n).map(|_| StandardNormal.sample(&mut *rng)).collect();
    Tensor::from_vec(v, shape, &candle_core::Device::Cpu)?.to_dtype(dtype)
}

impl GaussianParams {
    /// Reparameterised sample `z = μ + exp(½ log σ²) ⊙ ε`, `ε ~ N(0, I)` drawn from `rng`;
    /// differentiable in `μ` and `log σ²`.
    ///
    /// # Errors
    /// Only candle errors.
    pub fn rsample<R: Rng + ?Sized>(&self, rng: &mut R) -> candle_core::Result<Tensor> {
        let eps = standard_normal(self.mean.dims(), self.mean.dtype(), rng)?;
        self.mean.add(&(&self.log_var * 0.5)?.exp()?.mul(&eps)?)
    }

    /// `KL(self ‖ other)` summed over the last axis, `(B)`:
    /// `½ Σ [log σ₂² − log σ₁² + (σ₁² + (μ₁ − μ₂)²)/σ₂² − 1]`.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn kl(&self, other: &GaussianParams) -> candle_core::Result<Tensor> {
        let d = (&self.mean - &other.mean)?;
        let t = ((&other.log_var - &self.log_var)?
            + ((self.log_var.exp()? + d.sqr()?)? / other.log_var.exp()?)?)?;
        (t - 1.0)?.sum(candle_core::D::Minus1)? * 0.5
    }

    /// `KL(self ‖ N(0, I))` summed over the last axis: `½ Σ [σ² + μ² − 1 − log σ²]`.
    ///
    /// # Errors
    /// Only candle errors.
    pub fn kl_standard(&self) -> candle_core::Result<Tensor> {
        let t = ((self.log_var.exp()? + self.mean.sqr()?)? - &self.log_var)?;
        (t - 1.0)?.sum(candle_core::D::Minus1)? * 0.5
    }

    /// `log N(x; μ, σ²)` summed over the last axis:
    /// `−½ Σ [log 2π + log σ² + (x − μ)²/σ²]`.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn ln_prob(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let z = ((x - &self.mean)?.sqr()? / self.log_var.exp()?)?;
        let t = ((z + &self.log_var)? + (2.0 * std::f64::consts::PI).ln())?;
        t.sum(candle_core::D::Minus1)? * -0.5
    }
}

/// `x ↦ (μ, log σ²)` through one linear layer `Linear(input, 2d)` split in halves.
#[derive(Clone, Debug)]
pub struct GaussianHead {
    fc: Linear,
    dim: usize,
    bound: f64,
}

impl GaussianHead {
    /// Creates `vb.pp("fc")`.
    ///
    /// # Errors
    /// Zero sizes or a non-positive bound.
    pub fn new(cfg: &GaussianHeadConfig, vb: VarBuilder) -> candle_core::Result<Self> {
        if cfg.input == 0 || cfg.dim == 0 || cfg.log_var_bound.is_nan() || cfg.log_var_bound <= 0.0
        {
            candle_core::bail!("GaussianHead: invalid config {cfg:?}");
        }
        Ok(Self {
            fc: candle_nn::linear(cfg.input, 2 * cfg.dim, vb.pp("fc"))?,
            dim: cfg.dim,
            bound: cfg.log_var_bound,
        })
    }

    /// The Gaussian's parameters for input `x` `(B, input)`.
    ///
    /// # Errors
    /// Shape mismatches.
    pub fn params(&self, x: &Tensor) -> candle_core::Result<GaussianParams> {
        let y = self.fc.forward(x)?;
        let mean = y.narrow(candle_core::D::Minus1, 0, self.dim)?;
        let mut log_var = y.narrow(candle_core::D::Minus1, self.dim, self.dim)?;
        if self.bound.is_finite() {
            // Smooth clamp: b·tanh(v/b) keeps a gradient everywhere.
            log_var = ((log_var / self.bound)?.tanh()? * self.bound)?;
        }
        Ok(GaussianParams { mean, log_var })
    }
}

impl Module for GaussianHead {
    /// Returns `[μ | log σ²]` `(B, 2d)`.
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let p = self.params(x)?;
        Tensor::cat(&[&p.mean, &p.log_var], candle_core::D::Minus1)
    }
}
