//! The mapper's loss: binary cross-entropy per cell of both map channels (Active Neural
//! SLAM §3.1 trains its projection channels this way; paper 002 keeps the mapper's loss).

use candle_core::Tensor;

/// The mean binary cross-entropy of logits `z` against targets `y ∈ [0, 1]` of the same
/// shape, `mean(−y ln σ(z) − (1 − y) ln(1 − σ(z)))`, in the stable form
/// `max(z, 0) − y·z + ln(1 + e^{−|z|})` (differentiable in `z`).
///
/// # Errors
/// Shapes that differ, or candle errors.
pub fn map_bce(logits: &Tensor, targets: &Tensor) -> candle_core::Result<Tensor> {
    if logits.dims() != targets.dims() {
        candle_core::bail!(
            "map_bce: logits {:?} and targets {:?} differ in shape",
            logits.dims(),
            targets.dims()
        );
    }
    let soft = (logits.abs()?.neg()?.exp()? + 1.0)?.log()?;
    let per = ((logits.relu()? - logits.mul(targets)?)? + soft)?;
    per.mean_all()
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn matches_the_textbook_value_and_gradient() {
        let z = [-3.0f64, -0.5, 0.0, 0.7, 4.0, 30.0];
        let y = [0.0f64, 1.0, 1.0, 0.0, 1.0, 0.0];
        let zv = Var::from_slice(&z, 6, &Device::Cpu).unwrap();
        let yt = Tensor::from_slice(&y, 6, &Device::Cpu).unwrap();
        let loss = map_bce(zv.as_tensor(), &yt).unwrap();
        let s = |v: f64| 1.0 / (1.0 + (-v).exp());
        let want: f64 = z
            .iter()
            .zip(&y)
            .map(|(&z, &y)| {
                // ln(1 − σ(z)) = −z − ln(1 + e^{−z}) keeps z = 30 finite
                let l1 = -(1.0 + (-z).exp()).ln();
                let l0 = -z - (1.0 + (-z).exp()).ln();
                -(y * l1 + (1.0 - y) * l0)
            })
            .sum::<f64>()
            / 6.0;
        assert!((loss.to_scalar::<f64>().unwrap() - want).abs() < 1e-12);
        let g = loss.backward().unwrap();
        let g = g.get(&zv).unwrap().to_vec1::<f64>().unwrap();
        for i in 0..6 {
            assert!((g[i] - (s(z[i]) - y[i]) / 6.0).abs() < 1e-12, "{i}");
        }
        assert!(map_bce(zv.as_tensor(), &yt.narrow(0, 0, 5).unwrap()).is_err());
    }
}
