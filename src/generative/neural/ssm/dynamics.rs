//! The deep state-space model as a framework generative model: beliefs, prediction and
//! ancestral sampling through the prior (perception by filtering is
//! [`crate::inference::ssm`], eq. (12) planning is [`crate::planning::g_low`]).
//!
//! Belief = Gaussian over the latent `s_t` (mean, log-variance) plus the prior LSTM's memory
//! `(h, c)` after predicting `s_t`; a sampled state carries its own memory, so
//! `sample_transition` is exact ancestral sampling through `p_θ`.

use super::{DeepSsm, SsmImage, model::terr};
use crate::generative::neural::layers::{GaussianParams, LstmState};
use crate::generative::{GenerativeModel, LikelihoodEntropy, LogLikelihood, SampleModel};
use crate::{Error, Result};
use candle_core::{DType, Device, Tensor};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// A belief `q(s_t) = N(mean, diag(exp(log_var)))` with the prior's LSTM memory.
#[derive(Clone, Debug, PartialEq)]
pub struct SsmBelief {
    /// Mean of `s_t`.
    pub mean: Vec<f32>,
    /// Log-variance of `s_t`.
    pub log_var: Vec<f32>,
    /// LSTM hidden state after predicting `s_t`.
    pub h: Vec<f32>,
    /// LSTM cell state after predicting `s_t`.
    pub c: Vec<f32>,
}

/// A sampled latent state with the LSTM memory that produced it.
#[derive(Clone, Debug, PartialEq)]
pub struct SsmState {
    /// `s_t`.
    pub s: Vec<f32>,
    /// LSTM hidden state.
    pub h: Vec<f32>,
    /// LSTM cell state.
    pub c: Vec<f32>,
}

/// Predicted observations `N(mean, σ² I)`.
#[derive(Clone, Debug, PartialEq)]
pub struct PredictedImage {
    /// Mean image.
    pub mean: SsmImage,
    /// Pixel standard deviation.
    pub sigma: f64,
}

pub(crate) fn row(t: &Tensor) -> Vec<f32> {
    t.flatten_all()
        .and_then(|t| t.to_vec1::<f32>())
        .expect("internal: f32 tensor")
}

pub(crate) fn vec_tensor(v: &[f32], n: usize) -> candle_core::Result<Tensor> {
    Tensor::from_slice(v, (n, v.len() / n), &Device::Cpu)
}

pub(crate) fn check_twist(a: &[f64; 2]) -> Result<()> {
    if let Some(i) = a.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidValue {
            what: "SSM action (v, ω)".into(),
            index: format!("[{i}]"),
            value: a[i].to_string(),
            reason: "twists must be finite".into(),
        });
    }
    Ok(())
}

impl DeepSsm {
    pub(crate) fn action_tensor(&self, a: &[f64; 2], n: usize) -> candle_core::Result<Tensor> {
        let v: Vec<f32> = (0..n).flat_map(|_| [a[0] as f32, a[1] as f32]).collect();
        Tensor::from_vec(v, (n, 2), &Device::Cpu)
    }

    pub(crate) fn mem_of(h: &[f32], c: &[f32], n: usize) -> candle_core::Result<LstmState> {
        Ok(LstmState {
            h: vec_tensor(h, n)?,
            c: vec_tensor(c, n)?,
        })
    }

    /// Decodes a batch of latent vectors (each of length `d`) to mean images.
    ///
    /// # Errors
    /// [`Error::Shape`] for a vector of the wrong length.
    pub fn decode_states(&self, states: &[Vec<f32>]) -> Result<Vec<SsmImage>> {
        let c = self.config();
        if let Some(s) = states.iter().find(|s| s.len() != c.state_dim) {
            return Err(Error::Shape {
                what: "latent state".into(),
                expected: c.state_dim.to_string(),
                found: s.len().to_string(),
            });
        }
        if states.is_empty() {
            return Ok(Vec::new());
        }
        let _g = crate::generative::neural::ops::no_grad();
        let flat: Vec<f32> = states.iter().flatten().copied().collect();
        let e = terr("SSM decode");
        let t = vec_tensor(&flat, states.len()).map_err(&e)?;
        let img = self.decode(&t).map_err(&e)?;
        (0..states.len())
            .map(|i| {
                let v = row(&img.get(i).map_err(&e)?);
                SsmImage::new(c.channels, c.height, c.width, v)
            })
            .collect()
    }

    /// Prior rollout ("imagination") from a belief's mean under a twist sequence, using the
    /// prior means (no sampling): the mean latent of every step.
    ///
    /// # Errors
    /// Non-finite actions.
    pub fn imagine(&self, belief: &SsmBelief, actions: &[[f64; 2]]) -> Result<Vec<Vec<f32>>> {
        let mut b = belief.clone();
        let mut out = Vec::with_capacity(actions.len());
        for a in actions {
            b = self.predict(&b, a)?;
            out.push(b.mean.clone());
        }
        Ok(out)
    }

    pub(crate) fn prior_step(
        &self,
        s: &Tensor,
        a: &[f64; 2],
        mem: &LstmState,
    ) -> candle_core::Result<(GaussianParams, LstmState)> {
        let n = s.dim(0)?;
        self.transition(s, &self.action_tensor(a, n)?, mem)
    }
}

impl GenerativeModel for DeepSsm {
    type State = SsmState;
    type Observation = SsmImage;
    type Action = [f64; 2];
    type Belief = SsmBelief;
    type ObservationBelief = PredictedImage;

    /// `p(s_0) = p_θ(s_0 | s_{−1} = 0, a_{−1} = 0)` from zero LSTM memory.
    fn prior(&self) -> SsmBelief {
        let _g = crate::generative::neural::ops::no_grad();
        let d = self.config().state_dim;
        let z = Tensor::zeros((1, d), DType::F32, &Device::Cpu).expect("internal: zeros");
        let mem = self.zero_memory(1).expect("internal: zero memory");
        let (p, m) = self
            .prior_step(&z, &[0.0, 0.0], &mem)
            .expect("internal: prior of a validated model");
        SsmBelief {
            mean: row(&p.mean),
            log_var: row(&p.log_var),
            h: row(&m.h),
            c: row(&m.c),
        }
    }

    /// `p_θ(s_{t+1} | μ_t, u)` with the belief's memory (plug-in at the mean).
    fn predict(&self, belief: &SsmBelief, action: &[f64; 2]) -> Result<SsmBelief> {
        check_twist(action)?;
        let _g = crate::generative::neural::ops::no_grad();
        let e = terr("SSM predict");
        let s = vec_tensor(&belief.mean, 1).map_err(&e)?;
        let mem = Self::mem_of(&belief.h, &belief.c, 1).map_err(&e)?;
        let (p, m) = self.prior_step(&s, action, &mem).map_err(&e)?;
        Ok(SsmBelief {
            mean: row(&p.mean),
            log_var: row(&p.log_var),
            h: row(&m.h),
            c: row(&m.c),
        })
    }

    /// `N(dec(μ), σ² I)` (plug-in at the mean).
    fn predict_observation(&self, belief: &SsmBelief) -> Result<PredictedImage> {
        let mean = self
            .decode_states(std::slice::from_ref(&belief.mean))?
            .remove(0);
        Ok(PredictedImage {
            mean,
            sigma: self.config().obs_sigma,
        })
    }
}

impl SampleModel for DeepSsm {
    fn sample_state<R: Rng + ?Sized>(&self, b: &SsmBelief, rng: &mut R) -> SsmState {
        let s = b
            .mean
            .iter()
            .zip(&b.log_var)
            .map(|(m, lv)| {
                let eps: f64 = StandardNormal.sample(&mut *rng);
                m + (0.5 * lv).exp() * eps as f32
            })
            .collect();
        SsmState {
            s,
            h: b.h.clone(),
            c: b.c.clone(),
        }
    }

    fn sample_transition<R: Rng + ?Sized>(
        &self,
        x: &SsmState,
        a: &[f64; 2],
        rng: &mut R,
    ) -> SsmState {
        let b = SsmBelief {
            mean: x.s.clone(),
            log_var: vec![f32::NEG_INFINITY; x.s.len()],
            h: x.h.clone(),
            c: x.c.clone(),
        };
        let p = self
            .predict(&b, a)
            .expect("internal: action checked by check_action");
        self.sample_state(&p, rng)
    }

    fn sample_observation<R: Rng + ?Sized>(&self, x: &SsmState, rng: &mut R) -> SsmImage {
        let mean = self
            .decode_states(std::slice::from_ref(&x.s))
            .expect("internal: state of the model's dimension")
            .remove(0);
        let sigma = self.config().obs_sigma as f32;
        let data = mean
            .data()
            .iter()
            .map(|m| {
                let eps: f64 = StandardNormal.sample(&mut *rng);
                m + sigma * eps as f32
            })
            .collect();
        SsmImage::new(mean.channels(), mean.height(), mean.width(), data)
            .expect("internal: finite sample")
    }

    fn check_action(&self, a: &[f64; 2]) -> Result<()> {
        check_twist(a)
    }
}

impl LikelihoodEntropy for DeepSsm {
    fn likelihood_entropy(&self, _state: &SsmState) -> f64 {
        DeepSsm::likelihood_entropy(self)
    }
}

impl LogLikelihood for DeepSsm {
    fn ln_likelihood(&self, o: &SsmImage, x: &SsmState) -> f64 {
        let mean = self
            .decode_states(std::slice::from_ref(&x.s))
            .expect("internal: state of the model's dimension")
            .remove(0);
        let s = self.config().obs_sigma;
        let sq: f64 = o
            .data()
            .iter()
            .zip(mean.data())
            .map(|(a, b)| ((a - b) as f64).powi(2))
            .sum();
        -0.5 * sq / (s * s)
            - self.config().pixels() as f64 * (s.ln() + 0.5 * (2.0 * std::f64::consts::PI).ln())
    }
}
