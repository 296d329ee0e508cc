//! Inverted dropout (Srivastava et al. 2014, "Dropout: a simple way to prevent neural
//! networks from overfitting", §2, with the `1/(1 − p)` rescaling at training time so that
//! inference is the identity), with the mask drawn from a caller's seeded RNG.

use candle_core::Tensor;
use rand::Rng;

/// `x ⊙ m / (1 − p)` with `m_i ~ Bernoulli(1 − p)` drawn from `rng` (one draw per element,
/// row-major): the training-time dropout of a layer; at inference do not call it. The mask
/// is a constant, so the gradient flows to the kept elements only. `p = 0` returns `x`.
///
/// # Errors
/// `p` outside `[0, 1)`, or candle errors.
pub fn dropout<R: Rng + ?Sized>(x: &Tensor, p: f64, rng: &mut R) -> candle_core::Result<Tensor> {
    if !(0.0..1.0).contains(&p) {
        candle_core::bail!("dropout: probability {p} outside [0, 1)");
    }
    if p == 0.0 {
        return Ok(x.clone());
    }
    let scale = (1.0 / (1.0 - p)) as f32;
    let mask: Vec<f32> = (0..x.elem_count())
        .map(|_| if rng.random::<f64>() < p { 0.0 } else { scale })
        .collect();
    let mask = Tensor::from_vec(mask, x.shape(), x.device())?.to_dtype(x.dtype())?;
    x.mul(&mask)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::DType;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn keeps_about_half_scaled_by_two_and_is_seeded() {
        let x = Tensor::ones((4, 256), DType::F32, &candle_core::Device::Cpu).unwrap();
        let a = dropout(&x, 0.5, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let b = dropout(&x, 0.5, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let va = a.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(va, b.flatten_all().unwrap().to_vec1::<f32>().unwrap());
        assert!(va.iter().all(|&v| v == 0.0 || v == 2.0));
        let kept = va.iter().filter(|&&v| v != 0.0).count() as f64 / va.len() as f64;
        assert!((kept - 0.5).abs() < 0.06, "{kept}");
        assert!(dropout(&x, 1.0, &mut ChaCha8Rng::seed_from_u64(0)).is_err());
        let same = dropout(&x, 0.0, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        assert_eq!(same.sum_all().unwrap().to_scalar::<f32>().unwrap(), 1024.0);
    }
}
