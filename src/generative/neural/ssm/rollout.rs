//! Batched prior rollouts of the deep state-space model: the
//! [`BatchedStateSampling`] capability that eq. (12) of paper `003` is
//! estimated through (all plans and samples in one LSTM call per step).

use super::dynamics::{check_twist, vec_tensor};
use super::{DeepSsm, SsmBelief, SsmState, terr};
use crate::generative::neural::layers::standard_normal;
use crate::generative::{BatchedStateSampling, StateVector, check_rngs};
use crate::{Error, Result};
use candle_core::{DType, Device, Tensor};
use nalgebra::DVector;
use rand::Rng;

impl StateVector for DeepSsm {
    /// The latent `s_t` (the LSTM memory is not part of the vector).
    fn state_vector(&self, state: &SsmState) -> DVector<f64> {
        DVector::from_iterator(state.s.len(), state.s.iter().map(|&v| v as f64))
    }
}

/// The rows of a `(rows, k)` tensor.
fn rows_of(t: &Tensor) -> candle_core::Result<Vec<Vec<f32>>> {
    t.to_dtype(DType::F32)?.to_vec2::<f32>()
}

impl BatchedStateSampling for DeepSsm {
    /// `s_0 ~ N(μ, diag σ²)` of the belief, then `s_τ ~ p_θ(s_τ | s_{τ−1}, u_τ, h_{τ−1})`
    /// for all plans (equal lengths) stacked in one `(P·N, d)` batch. Plan `k`
    /// draws an `(N, d)` block of standard normals from `rngs[k]` per step, in
    /// the order a batch of that plan alone would, so batching does not change
    /// a plan's samples. Plans of different lengths are sampled one by one.
    fn sample_state_batches<R: Rng>(
        &self,
        belief: &SsmBelief,
        plans: &[&[[f64; 2]]],
        samples: usize,
        rngs: &mut [R],
    ) -> Result<Vec<Vec<Vec<SsmState>>>> {
        check_rngs(plans.len(), rngs.len())?;
        for a in plans.iter().flat_map(|p| p.iter()) {
            check_twist(a)?;
        }
        if plans.is_empty() {
            return Ok(Vec::new());
        }
        if plans.iter().any(|p| p.len() != plans[0].len()) {
            let mut out = Vec::with_capacity(plans.len());
            for (p, r) in plans.iter().zip(rngs.iter_mut()) {
                out.extend(self.sample_state_batches(
                    belief,
                    &[*p],
                    samples,
                    std::slice::from_mut(r),
                )?);
            }
            return Ok(out);
        }
        self.rollout(belief, plans, samples, rngs)
    }
}

impl DeepSsm {
    /// The batched rollout of equal-length plans (see
    /// [`BatchedStateSampling::sample_state_batches`]).
    fn rollout<R: Rng>(
        &self,
        belief: &SsmBelief,
        plans: &[&[[f64; 2]]],
        n: usize,
        rngs: &mut [R],
    ) -> Result<Vec<Vec<Vec<SsmState>>>> {
        let d = self.config().state_dim;
        let (np, horizon) = (plans.len(), plans[0].len());
        let _g = crate::generative::neural::ops::no_grad();
        let e = terr("batched SSM rollout");
        let noise = |rngs: &mut [R]| -> candle_core::Result<Tensor> {
            let parts = rngs
                .iter_mut()
                .map(|r| standard_normal(&[n, d], DType::F32, r))
                .collect::<candle_core::Result<Vec<_>>>()?;
            Tensor::cat(&parts, 0)
        };
        let mean = vec_tensor(&belief.mean, 1).map_err(&e)?;
        let std = vec_tensor(&belief.log_var, 1)
            .and_then(|t| (t * 0.5)?.exp())
            .map_err(&e)?;
        let mut s = noise(rngs)
            .and_then(|eps| eps.broadcast_mul(&std)?.broadcast_add(&mean))
            .map_err(&e)?;
        let rows = np * n;
        let h: Vec<f32> = (0..rows).flat_map(|_| belief.h.iter().copied()).collect();
        let c: Vec<f32> = (0..rows).flat_map(|_| belief.c.iter().copied()).collect();
        let mut mem = DeepSsm::mem_of(&h, &c, rows).map_err(&e)?;
        let mut out: Vec<Vec<Vec<SsmState>>> = vec![Vec::with_capacity(horizon); np];
        for k in 0..horizon {
            let act: Vec<f32> = plans
                .iter()
                .flat_map(|p| {
                    let a = p[k];
                    (0..n).flat_map(move |_| [a[0] as f32, a[1] as f32])
                })
                .collect();
            let a = Tensor::from_vec(act, (rows, 2), &Device::Cpu).map_err(&e)?;
            let (p, m) = self.transition(&s, &a, &mem).map_err(&e)?;
            s = noise(rngs)
                .and_then(|eps| p.mean.add(&(&p.log_var * 0.5)?.exp()?.mul(&eps)?))
                .map_err(&e)?;
            mem = m;
            let (sv, hv, cv) = (
                rows_of(&s).map_err(&e)?,
                rows_of(&mem.h).map_err(&e)?,
                rows_of(&mem.c).map_err(&e)?,
            );
            if sv.iter().flatten().any(|x| !x.is_finite()) {
                return Err(Error::Numerical(
                    "non-finite sampled state in a batched SSM rollout".into(),
                ));
            }
            let mut states = sv
                .into_iter()
                .zip(hv.into_iter().zip(cv))
                .map(|(s, (h, c))| SsmState { s, h, c });
            for plan_out in out.iter_mut() {
                plan_out.push(states.by_ref().take(n).collect());
            }
        }
        Ok(out)
    }
}
