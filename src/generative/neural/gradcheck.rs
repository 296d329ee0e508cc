//! Finite-difference gradient checking for candle graphs.
//!
//! For a scalar function `L(θ)` of variables `θ`, compares the autograd gradient with the
//! central difference `(L(θ + h·e_i) − L(θ − h·e_i)) / 2h` for every element `i`
//! (truncation error `O(h²)`). Use f64 variables.
//!
//! ```
//! use actinf::generative::neural::gradcheck::check_gradients;
//! use candle_core::{Device, Var};
//! let x = Var::new(&[0.3f64, -1.2, 2.0], &Device::Cpu)?;
//! let report = check_gradients(&[x], |v| v[0].as_tensor().sqr()?.sum_all(), 1e-5)?;
//! assert!(report.max_rel_error < 1e-6);
//! # Ok::<(), candle_core::Error>(())
//! ```

use candle_core::{DType, Tensor, Var};

/// Outcome of [`check_gradients`].
#[derive(Clone, Debug)]
pub struct GradReport {
    /// Largest `|g_auto − g_fd| / max(1, |g_auto|, |g_fd|)` over all checked elements.
    pub max_rel_error: f64,
    /// Where it occurred: `(variable index, flat element index, autograd, finite difference)`.
    pub worst: (usize, usize, f64, f64),
    /// Number of elements checked.
    pub checked: usize,
    /// For every variable, the largest `|g_auto|` (a zero means the variable got no gradient).
    pub max_abs_grad: Vec<f64>,
}

/// Checks autograd against central finite differences for every element of every variable.
///
/// `loss` must return a scalar tensor. Variables must be f64 (finite differences in f32 are
/// too noisy to be a test). A variable that autograd leaves without a gradient is compared as
/// an all-zero gradient, so a missing gradient shows up as an error.
///
/// # Errors
/// A non-f64 variable, a non-scalar loss, or any candle error from `loss`.
pub fn check_gradients<F>(vars: &[Var], loss: F, h: f64) -> candle_core::Result<GradReport>
where
    F: Fn(&[Var]) -> candle_core::Result<Tensor>,
{
    for (i, v) in vars.iter().enumerate() {
        if v.dtype() != DType::F64 {
            candle_core::bail!("check_gradients: variable {i} is {:?}, need f64", v.dtype());
        }
    }
    let l = loss(vars)?;
    let grads = l.backward()?;
    let mut report = GradReport {
        max_rel_error: 0.0,
        worst: (0, 0, 0.0, 0.0),
        checked: 0,
        max_abs_grad: vec![],
    };
    for (vi, v) in vars.iter().enumerate() {
        let g = match grads.get(v) {
            Some(g) => g.flatten_all()?.to_vec1::<f64>()?,
            None => vec![0.0; v.elem_count()],
        };
        report
            .max_abs_grad
            .push(g.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        let base = v.as_tensor().flatten_all()?.to_vec1::<f64>()?;
        let shape = v.shape().clone();
        let mut probe = base.clone();
        for (i, &ga) in g.iter().enumerate() {
            probe[i] = base[i] + h;
            v.set(&Tensor::from_vec(probe.clone(), &shape, v.device())?)?;
            let lp = loss(vars)?.to_scalar::<f64>()?;
            probe[i] = base[i] - h;
            v.set(&Tensor::from_vec(probe.clone(), &shape, v.device())?)?;
            let lm = loss(vars)?.to_scalar::<f64>()?;
            probe[i] = base[i];
            let fd = (lp - lm) / (2.0 * h);
            let rel = (ga - fd).abs() / 1f64.max(ga.abs()).max(fd.abs());
            if rel > report.max_rel_error || rel.is_nan() {
                report.max_rel_error = if rel.is_nan() { f64::INFINITY } else { rel };
                report.worst = (vi, i, ga, fd);
            }
            report.checked += 1;
        }
        v.set(&Tensor::from_vec(base, &shape, v.device())?)?;
    }
    Ok(report)
}

/// A fixed, sign-varying weighting tensor `r_i = sin(1.3·i + 0.2)` of `shape`, for turning an
/// output into the scalar `Σ r ⊙ y` in gradient checks (a plain sum hides errors that cancel).
///
/// # Errors
/// Only candle allocation errors.
pub fn probe_weights(shape: &[usize], dtype: DType) -> candle_core::Result<Tensor> {
    let n: usize = shape.iter().product();
    let v: Vec<f64> = (0..n).map(|i| (1.3 * i as f64 + 0.2).sin()).collect();
    Tensor::from_vec(v, shape, &candle_core::Device::Cpu)?.to_dtype(dtype)
}

/// `Σ probe_weights(y.shape) ⊙ y`.
///
/// # Errors
/// Only candle errors.
pub fn probe_loss(y: &Tensor) -> candle_core::Result<Tensor> {
    (y * probe_weights(y.dims(), y.dtype())?)?.sum_all()
}
