//! Per-pixel cross-entropy and its class weights.

use crate::{Error, Result};
use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

/// How the cross-entropy weighs the pixels of each class.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ClassWeighting {
    /// Every pixel counts once (the plain mean cross-entropy).
    Uniform,
    /// Class `c` weighs `1/√f_c` (`f_c` its share of the training pixels), rescaled so that
    /// the average pixel weighs 1 and capped at `cap`; classes absent from the training
    /// labels weigh 0. Softer than inverse frequency: rare classes (tables, beds) count
    /// more without the floor and walls being ignored.
    InverseSqrtFrequency {
        /// Largest weight.
        cap: f64,
    },
}

/// The weight of each of `classes` classes for pixels `labels` under `weighting`.
///
/// # Errors
/// [`Error::OutOfRange`] for a label `≥ classes`; [`Error::Config`] for no labels or a cap
/// that is not positive.
pub fn class_weights<'a>(
    labels: impl IntoIterator<Item = &'a [u8]>,
    classes: usize,
    weighting: ClassWeighting,
) -> Result<Vec<f64>> {
    let mut counts = vec![0u64; classes];
    for (i, img) in labels.into_iter().enumerate() {
        for &l in img {
            let slot = counts.get_mut(l as usize).ok_or(Error::OutOfRange {
                what: format!("label in image {i}"),
                index: l as usize,
                bound: classes,
            })?;
            *slot += 1;
        }
    }
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return Err(Error::Config("class weights need labelled pixels".into()));
    }
    match weighting {
        ClassWeighting::Uniform => Ok(vec![1.0; classes]),
        ClassWeighting::InverseSqrtFrequency { cap } => {
            if !(cap.is_finite() && cap > 0.0) {
                return Err(Error::Config(format!("weight cap must be > 0, got {cap}")));
            }
            let raw: Vec<f64> = counts
                .iter()
                .map(|&n| {
                    if n == 0 {
                        0.0
                    } else {
                        (total as f64 / n as f64).sqrt()
                    }
                })
                .collect();
            let mean: f64 = raw
                .iter()
                .zip(&counts)
                .map(|(w, &n)| w * n as f64)
                .sum::<f64>()
                / total as f64;
            Ok(raw.iter().map(|w| (w / mean).min(cap)).collect())
        }
    }
}

/// The weighted mean cross-entropy `−Σ_p w_{y_p} ln softmax(s_p)_{y_p} / Σ_p w_{y_p}` of the
/// logits `(N, K, H, W)` against labels `labels[n]` (`H·W` each), with
/// [`ops::log_softmax`](crate::generative::neural::ops::log_softmax) over the class
/// dimension (differentiable in the logits).
///
/// # Errors
/// Candle errors; labels of the wrong count or `≥ K`; zero total weight.
pub fn cross_entropy(
    logits: &Tensor,
    labels: &[&[u8]],
    weights: &[f64],
) -> candle_core::Result<Tensor> {
    let (n, k, h, w) = logits.dims4()?;
    let hw = h * w;
    if labels.len() != n || weights.len() != k || labels.iter().any(|l| l.len() != hw) {
        candle_core::bail!(
            "cross-entropy: {n} label images of {hw} pixels and {k} weights expected, got {} \
             images and {} weights",
            labels.len(),
            weights.len()
        );
    }
    let mut target = vec![0f32; n * k * hw];
    let mut total = 0.0;
    for (i, img) in labels.iter().enumerate() {
        for (p, &l) in img.iter().enumerate() {
            let c = l as usize;
            if c >= k {
                candle_core::bail!("cross-entropy: label {c} at pixel {p} of image {i} ≥ {k}");
            }
            target[(i * k + c) * hw + p] = weights[c] as f32;
            total += weights[c];
        }
    }
    if total <= 0.0 {
        candle_core::bail!("cross-entropy: the labels carry no weight");
    }
    let t = Tensor::from_vec(target, (n, k, h, w), &Device::Cpu)?.to_dtype(logits.dtype())?;
    let ln_p = crate::generative::neural::ops::log_softmax(logits, 1)?;
    (t * ln_p)?.sum_all()?.affine(-1.0 / total, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Var};

    #[test]
    fn uniform_scores_cost_ln_k_and_the_gradient_is_softmax_minus_target() {
        let x = Var::zeros((1, 4, 1, 2), DType::F64, &Device::Cpu).unwrap();
        let loss = cross_entropy(x.as_tensor(), &[&[1, 3]], &[1.0; 4]).unwrap();
        let l = loss.to_scalar::<f64>().unwrap();
        assert!((l - 4f64.ln()).abs() < 1e-12);
        let g = loss.backward().unwrap();
        let g = g
            .get(&x)
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f64>()
            .unwrap();
        // (softmax − one-hot) / pixels: pixel 0 is class 1, pixel 1 class 3
        assert!((g[2] - (0.25 - 1.0) / 2.0).abs() < 1e-12);
        assert!((g[0] - 0.25 / 2.0).abs() < 1e-12);
        assert!((g[7] - (0.25 - 1.0) / 2.0).abs() < 1e-12);
        assert!(cross_entropy(x.as_tensor(), &[&[1, 4]], &[1.0; 4]).is_err());
        assert!(cross_entropy(x.as_tensor(), &[&[1]], &[1.0; 4]).is_err());
    }

    #[test]
    fn inverse_sqrt_weights_average_one_and_skip_absent_classes() {
        let labels: Vec<u8> = [vec![0u8; 90], vec![1u8; 10]].concat();
        let w = class_weights(
            [labels.as_slice()],
            3,
            ClassWeighting::InverseSqrtFrequency { cap: 10.0 },
        )
        .unwrap();
        assert_eq!(w[2], 0.0);
        assert!(((90.0 * w[0] + 10.0 * w[1]) / 100.0 - 1.0).abs() < 1e-12);
        assert!((w[1] / w[0] - 3.0).abs() < 1e-12);
        assert!(class_weights([&[5u8][..]], 3, ClassWeighting::Uniform).is_err());
        assert!(class_weights([&[][..]], 3, ClassWeighting::Uniform).is_err());
    }
}
