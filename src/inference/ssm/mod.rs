//! Perception with the deep state-space model of paper 003: filtering `q(s_t | s_{t−1},
//! a_{t−1}, o_t)` by the amortised posterior encoder, with the free-energy ledger of each
//! step (eq. 13's terms at one time step), and training of its parameters
//! ([`training`]: eq. 13 minimised over sequences, inference over parameters); [`places`]
//! measures how well the posterior means recognise places.

pub mod places;
pub mod training;

use crate::Result;
use crate::generative::neural::layers::LstmState;
use crate::generative::neural::ssm::dynamics::{check_twist, row, vec_tensor};
use crate::generative::neural::ssm::{DeepSsm, SsmBelief, SsmImage, terr};
use crate::inference::FreeEnergy;
use candle_core::{DType, Device, Tensor};

impl DeepSsm {
    /// One filtering step, `q(s_t | μ_{t−1}, a_{t−1}, o_t)` with its ledger: the prior
    /// `p_θ(s_t | μ_{t−1}, a_{t−1})` is evaluated at the previous mean (plug-in), complexity
    /// is the closed-form `KL[q ‖ p]`, accuracy `ln p_ξ(o_t | μ_t)` at the posterior mean.
    /// `prev = None` starts a sequence (`s_{−1} = 0`, `a_{−1} = 0`, zero memory).
    ///
    /// # Errors
    /// Wrong image size ([`Error::Shape`]), non-finite action ([`Error::InvalidValue`]).
    pub fn filter(
        &self,
        prev: Option<&SsmBelief>,
        action: &[f64; 2],
        obs: &SsmImage,
    ) -> Result<(SsmBelief, FreeEnergy)> {
        check_twist(action)?;
        let o = self.images_tensor(&[obs])?;
        let _g = crate::generative::neural::ops::no_grad();
        let e = terr("SSM filter step");
        let (s, a, mem) = self.filter_inputs(prev, action).map_err(&e)?;
        let (p, m) = self.transition(&s, &a, &mem).map_err(&e)?;
        let q = self
            .posterior(&self.encode(&o).map_err(&e)?, &s, &a)
            .map_err(&e)?;
        let kl = q
            .kl(&p)
            .and_then(|k| k.sum_all()?.to_scalar::<f32>())
            .map_err(&e)? as f64;
        let rec = self.decode(&q.mean).map_err(&e)?;
        let nll = self
            .nll(&o, &rec)
            .and_then(|k| k.sum_all()?.to_scalar::<f32>())
            .map_err(&e)? as f64;
        Ok((
            SsmBelief {
                mean: row(&q.mean),
                log_var: row(&q.log_var),
                h: row(&m.h),
                c: row(&m.c),
            },
            FreeEnergy {
                complexity: kl,
                accuracy: -nll,
            },
        ))
    }

    /// The posterior alone, `q(s_t | μ_{t−1}, a_{t−1}, o_t)`, without the free-energy ledger
    /// (no decoding: the fast path for perception loops). Same belief as [`Self::filter`].
    ///
    /// # Errors
    /// As [`Self::filter`].
    pub fn filter_posterior(
        &self,
        prev: Option<&SsmBelief>,
        action: &[f64; 2],
        obs: &SsmImage,
    ) -> Result<SsmBelief> {
        check_twist(action)?;
        let o = self.images_tensor(&[obs])?;
        let _g = crate::generative::neural::ops::no_grad();
        let e = terr("SSM filter step");
        let (s, a, mem) = self.filter_inputs(prev, action).map_err(&e)?;
        let (_, m) = self.transition(&s, &a, &mem).map_err(&e)?;
        let q = self
            .posterior(&self.encode(&o).map_err(&e)?, &s, &a)
            .map_err(&e)?;
        Ok(SsmBelief {
            mean: row(&q.mean),
            log_var: row(&q.log_var),
            h: row(&m.h),
            c: row(&m.c),
        })
    }

    fn filter_inputs(
        &self,
        prev: Option<&SsmBelief>,
        action: &[f64; 2],
    ) -> candle_core::Result<(Tensor, Tensor, LstmState)> {
        let d = self.config().state_dim;
        let (s, mem) = match prev {
            Some(b) => (vec_tensor(&b.mean, 1)?, Self::mem_of(&b.h, &b.c, 1)?),
            None => (
                Tensor::zeros((1, d), DType::F32, &Device::Cpu)?,
                self.zero_memory(1)?,
            ),
        };
        let a = self.action_tensor(if prev.is_some() { action } else { &[0.0, 0.0] }, 1)?;
        Ok((s, a, mem))
    }
}
