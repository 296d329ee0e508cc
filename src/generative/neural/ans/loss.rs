//! The mapper's loss: binary cross-entropy per cell of both map channels (Active Neural
//! SLAM §3.1 trains its projection channels this way; paper 002 keeps the mapper's loss),
//! optionally with a weight on each channel's positive cells (PyTorch's
//! `BCEWithLogitsLoss(pos_weight)`): obstacle cells are 3 % of a 0.1 m map and plain BCE
//! left every one of them below 0.5 after our CPU budget.

use candle_core::Tensor;

/// The mean binary cross-entropy of logits `z` against targets `y ∈ [0, 1]` of the same
/// shape, `mean(−y ln σ(z) − (1 − y) ln(1 − σ(z)))`, in the stable form
/// `max(z, 0) − y·z + ln(1 + e^{−|z|})` (differentiable in `z`).
///
/// # Errors
/// Shapes that differ, or candle errors.
pub fn map_bce(logits: &Tensor, targets: &Tensor) -> candle_core::Result<Tensor> {
    per_cell(logits, targets)?.mean_all()
}

/// [`map_bce`] on `(N, C, H, W)` maps with the positive cells of channel `c` weighted by
/// `pos_weight[c]`: `mean(−w_c y ln σ(z) − (1 − y) ln(1 − σ(z)))` (all weights 1 is
/// [`map_bce`]).
///
/// # Errors
/// Shapes that differ, a channel count other than `pos_weight.len()`, or candle errors.
pub fn map_bce_weighted(
    logits: &Tensor,
    targets: &Tensor,
    pos_weight: &[f64],
) -> candle_core::Result<Tensor> {
    let (_, c, _, _) = targets.dims4()?;
    if c != pos_weight.len() {
        candle_core::bail!(
            "map_bce_weighted: {c} channels, {} weights",
            pos_weight.len()
        );
    }
    let y = targets;
    let z = logits;
    // −w y ln σ(z) − (1 − y) ln(1 − σ(z)) = (1 − y)·z + (1 + (w − 1) y)·softplus(−z)
    let pw: Vec<f32> = pos_weight.iter().map(|&w| (w - 1.0) as f32).collect();
    let pw = Tensor::from_vec(pw, (1, c, 1, 1), y.device())?.to_dtype(y.dtype())?;
    let scale = (y.broadcast_mul(&pw)? + 1.0)?;
    let neg = (per_cell(z, y)? - z.mul(&(1.0 - y)?)?)?; // softplus(−z)
    (z.mul(&(1.0 - y)?)? + scale.mul(&neg)?)?.mean_all()
}

/// The per-cell cross-entropy `max(z, 0) − y·z + ln(1 + e^{−|z|})`.
fn per_cell(logits: &Tensor, targets: &Tensor) -> candle_core::Result<Tensor> {
    if logits.dims() != targets.dims() {
        candle_core::bail!(
            "map_bce: logits {:?} and targets {:?} differ in shape",
            logits.dims(),
            targets.dims()
        );
    }
    let soft = (logits.abs()?.neg()?.exp()? + 1.0)?.log()?;
    (logits.relu()? - logits.mul(targets)?)? + soft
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
        // weights 1 are the plain loss; weight 3 on channel 0's positives triples their terms
        let z4 = zv.as_tensor().reshape((1, 2, 1, 3)).unwrap();
        let y4 = yt.reshape((1, 2, 1, 3)).unwrap();
        let plain = map_bce_weighted(&z4, &y4, &[1.0, 1.0]).unwrap();
        assert!((plain.to_scalar::<f64>().unwrap() - want).abs() < 1e-12);
        let w = map_bce_weighted(&z4, &y4, &[3.0, 1.0]).unwrap();
        // channel 0 = z[0..3], y = 0 1 1: the two positives (z = −0.5, 0) weigh 3
        let sp = |z: f64| (1.0 + (-z).exp()).ln();
        let extra = 2.0 * (sp(-0.5) + sp(0.0)) / 6.0;
        assert!((w.to_scalar::<f64>().unwrap() - want - extra).abs() < 1e-12);
        assert!(map_bce_weighted(&z4, &y4, &[1.0]).is_err());
    }
}
