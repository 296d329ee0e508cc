//! The cosine embedding loss of paper 000 §III-D (PyTorch's `CosineEmbeddingLoss`):
//! for a pair `(h_a, h_b)` with label `y ∈ {+1, −1}` and `c = cos(h_a, h_b)`,
//! `ℓ = 1 − c` when `y = +1` and `ℓ = max(0, c − margin)` when `y = −1`; the batch mean.

use candle_core::{D, Tensor};

/// Mean cosine embedding loss of the rows of `a` and `b` (`(N, D)`) under `labels` (`(N)`,
/// `+1` same place, `−1` different). The norms are floored at `1e-8` as PyTorch does.
///
/// # Errors
/// Shape mismatches.
pub fn cosine_embedding_loss(
    a: &Tensor,
    b: &Tensor,
    labels: &Tensor,
    margin: f64,
) -> candle_core::Result<Tensor> {
    let dot = (a * b)?.sum(D::Minus1)?;
    let na = a.sqr()?.sum(D::Minus1)?;
    let nb = b.sqr()?.sum(D::Minus1)?;
    let cos = (dot / ((na * nb)?.sqrt()? + 1e-8)?)?;
    let pos = ((labels + 1.0)? * 0.5)?;
    let neg = ((1.0 - labels)? * 0.5)?;
    let l_pos = (pos * (1.0 - &cos)?)?;
    let l_neg = (neg * (cos - margin)?.relu()?)?;
    (l_pos + l_neg)?.mean_all()
}
