//! Softmax and layer normalisation composed from candle primitives so that autograd
//! reaches the input (candle_nn's fused `softmax_last_dim` and `LayerNorm` return no
//! gradient).

use candle_core::{D, Tensor};

/// `softmax(x)_i = exp(x_i − m) / Σ_j exp(x_j − m)` along `dim`, with `m = max_j x_j`
/// treated as a constant (it cancels, so the gradient is exact).
///
/// # Errors
/// An invalid `dim`.
///
/// # Example
/// ```
/// use actinf::generative::neural::ops::softmax;
/// use candle_core::{Device, Tensor, D};
/// let p = softmax(&Tensor::new(&[0f64, 0.], &Device::Cpu)?, D::Minus1)?;
/// assert_eq!(p.to_vec1::<f64>()?, [0.5, 0.5]);
/// # Ok::<(), candle_core::Error>(())
/// ```
pub fn softmax<I: candle_core::shape::Dim>(x: &Tensor, dim: I) -> candle_core::Result<Tensor> {
    let dim = dim.to_index(x.shape(), "softmax")?;
    let m = x.max_keepdim(dim)?.detach();
    let e = x.broadcast_sub(&m)?.exp()?;
    e.broadcast_div(&e.sum_keepdim(dim)?)
}

/// `log softmax(x)_i = x_i − m − ln Σ_j exp(x_j − m)` along `dim`.
///
/// # Errors
/// An invalid `dim`.
pub fn log_softmax<I: candle_core::shape::Dim>(x: &Tensor, dim: I) -> candle_core::Result<Tensor> {
    let dim = dim.to_index(x.shape(), "log_softmax")?;
    let m = x.max_keepdim(dim)?.detach();
    let z = x.broadcast_sub(&m)?;
    z.broadcast_sub(&z.exp()?.sum_keepdim(dim)?.log()?)
}

/// Layer normalisation over the last dimension (Ba et al. 2016):
/// `y = (x − μ) / √(σ² + ε) · γ + β` with `μ`, `σ²` the mean and biased variance of the
/// last axis. `gamma`/`beta` have the size of the last axis.
///
/// # Errors
/// Shape mismatches between `x` and `gamma`/`beta`.
pub fn layer_norm(
    x: &Tensor,
    gamma: &Tensor,
    beta: &Tensor,
    eps: f64,
) -> candle_core::Result<Tensor> {
    let mu = x.mean_keepdim(D::Minus1)?;
    let xc = x.broadcast_sub(&mu)?;
    let var = xc.sqr()?.mean_keepdim(D::Minus1)?;
    let xn = xc.broadcast_div(&(var + eps)?.sqrt()?)?;
    xn.broadcast_mul(gamma)?.broadcast_add(beta)
}

/// Group normalisation (Wu & He 2018) of an `(N, C, H, W)` tensor: the `C` channels are
/// split into `G` groups and each sample's group is normalised over its `C/G · H · W`
/// values, `y = (x − μ_g) / √(σ_g² + ε) · γ_c + β_c` (biased variance). Unlike batch
/// normalisation it does not depend on the batch, so training on small CPU batches and
/// inference on one frame compute the same function. `gamma`/`beta` have `C` elements.
///
/// # Errors
/// A non-4-D input, `G` zero or not dividing `C`, or `gamma`/`beta` of the wrong size.
pub fn group_norm(
    x: &Tensor,
    groups: usize,
    gamma: &Tensor,
    beta: &Tensor,
    eps: f64,
) -> candle_core::Result<Tensor> {
    let (n, c, h, w) = x.dims4()?;
    if groups == 0 || c % groups != 0 {
        candle_core::bail!("group_norm: {groups} groups do not divide {c} channels");
    }
    if gamma.elem_count() != c || beta.elem_count() != c {
        candle_core::bail!("group_norm: gamma/beta need {c} elements");
    }
    let xg = x.reshape((n, groups, (c / groups) * h * w))?;
    let mu = xg.mean_keepdim(2)?;
    let xc = xg.broadcast_sub(&mu)?;
    let var = xc.sqr()?.mean_keepdim(2)?;
    let xn = xc
        .broadcast_div(&(var + eps)?.sqrt()?)?
        .reshape((n, c, h, w))?;
    xn.broadcast_mul(&gamma.reshape((1, c, 1, 1))?)?
        .broadcast_add(&beta.reshape((1, c, 1, 1))?)
}

/// Batch statistics of an `(N, C, H, W)` tensor for batch normalisation: the per-channel mean
/// `μ_c` and biased variance `σ_c² = mean((x − μ_c)²)` over `N·H·W` values, each
/// `(1, C, 1, 1)`, differentiable.
///
/// # Errors
/// A non-4-D input.
pub fn batch_moments(x: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
    x.dims4()?;
    let mu = x.mean_keepdim((0, 2, 3))?;
    let var = x.broadcast_sub(&mu)?.sqr()?.mean_keepdim((0, 2, 3))?;
    Ok((mu, var))
}

/// Batch normalisation (Ioffe & Szegedy 2015) of an `(N, C, H, W)` tensor by given statistics
/// `mean`, `var` (`C` elements each): `y = (x − μ_c) / √(σ_c² + ε) · γ_c + β_c`. Training
/// passes the batch's own [`batch_moments`] (the gradient then flows through them);
/// evaluation passes the running statistics, detached.
///
/// # Errors
/// A non-4-D input or statistics / `gamma` / `beta` without `C` elements.
pub fn batch_norm(
    x: &Tensor,
    mean: &Tensor,
    var: &Tensor,
    gamma: &Tensor,
    beta: &Tensor,
    eps: f64,
) -> candle_core::Result<Tensor> {
    let (_, c, _, _) = x.dims4()?;
    if [mean, var, gamma, beta].iter().any(|t| t.elem_count() != c) {
        candle_core::bail!("batch_norm: mean, var, gamma and beta need {c} elements");
    }
    let per_c = |t: &Tensor| t.reshape((1, c, 1, 1));
    let scale = per_c(gamma)?.broadcast_div(&(per_c(var)? + eps)?.sqrt()?)?;
    let shift = (per_c(beta)? - per_c(mean)?.broadcast_mul(&scale)?)?;
    x.broadcast_mul(&scale)?.broadcast_add(&shift)
}
