//! Particle filtering for any model that can sample transitions and score observations
//! (sequential importance resampling; Thrun, Burgard & Fox, *Probabilistic Robotics*,
//! ch. 4.3).
//!
//! The posterior `q(s_t)` is a set of equally weighted samples. [`ParticleFilter::predict`]
//! moves each through the transition `p(s_t | s_{t−1}, a)` ([`SampleModel`]);
//! [`ParticleFilter::update`] weighs them by `p(o_t | s_t)^τ` ([`LogLikelihood`], tempered by
//! `τ`) and resamples (low-variance, systematic). The free-energy ledger of an update is that
//! of the weighted sample set: with weights `w_i ∝ ℓ_i` over `N` prior samples,
//! complexity `= Σ w_i ln(N w_i)` (the KL from the uniform prior weights), accuracy
//! `= Σ w_i ln ℓ_i`, so `F = −ln((1/N) Σ ℓ_i)`, the negative log of the importance-sampling
//! estimate of the evidence `p(o_t)`.
//!
//! [`ParticleInference`] packages one predict–update step as an [`Inference`] scheme for any
//! model whose belief can be summarised from weighted samples ([`FromSamples`]), so a user's
//! own model runs in the [`Agent`](crate::agent::Agent) loop with no filter of its own.
//!
//! ```
//! use actinf::inference::particles::ParticleFilter;
//! // Two hypotheses, ±1; the evidence favours +1.
//! let mut pf = ParticleFilter::from_fn(1000, 1.0, 7, |rng| {
//!     if rand::Rng::random_bool(rng, 0.5) { 1.0 } else { -1.0 }
//! })?;
//! let f = pf.update(|s: &f64| if *s > 0.0 { 0.9f64.ln() } else { 0.1f64.ln() })?;
//! let share = pf.particles().iter().filter(|s| **s > 0.0).count() as f64 / 1000.0;
//! assert!((share - 0.9).abs() < 0.05);
//! assert!((f.total() + 0.5f64.ln()).abs() < 0.05); // F = −ln p(o), p(o) ≈ 0.5
//! # Ok::<(), actinf::Error>(())
//! ```

use crate::belief::DiagGaussian;
use crate::generative::{LogLikelihood, SampleModel};
use crate::inference::{FreeEnergy, Inference, Posterior};
use crate::{Error, Result};
use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicU64, Ordering};

/// A set of equally weighted samples `{s_i}` of `q(s_t)` with its own seeded RNG.
#[derive(Debug, Clone)]
pub struct ParticleFilter<S> {
    particles: Vec<S>,
    temper: f64,
    rng: ChaCha8Rng,
}

/// The normalised importance weights of one update and the ledger they imply.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights {
    /// `w_i`, summing to 1.
    pub weights: Vec<f64>,
    /// The free-energy ledger of the weighted set (module docs).
    pub free_energy: FreeEnergy,
}

fn check_temper(temper: f64) -> Result<()> {
    if temper.is_finite() && temper > 0.0 {
        Ok(())
    } else {
        Err(Error::Config(format!(
            "particle filter: the likelihood temper must be finite and > 0, found {temper}"
        )))
    }
}

impl<S: Clone> ParticleFilter<S> {
    /// `n` particles drawn by `draw` from a seeded stream; `temper` is `τ` (1 = untempered).
    ///
    /// # Errors
    /// [`Error::Config`] for no particles or a temper that is not finite and positive.
    pub fn from_fn(
        n: usize,
        temper: f64,
        seed: u64,
        mut draw: impl FnMut(&mut ChaCha8Rng) -> S,
    ) -> Result<Self> {
        check_temper(temper)?;
        if n == 0 {
            return Err(Error::Config(
                "particle filter: at least one particle".into(),
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let particles = (0..n).map(|_| draw(&mut rng)).collect();
        Ok(Self {
            particles,
            temper,
            rng,
        })
    }

    /// `n` particles sampled from a model's belief (`SampleModel::sample_state`).
    ///
    /// # Errors
    /// As [`Self::from_fn`].
    pub fn from_belief<M: SampleModel<State = S>>(
        model: &M,
        belief: &M::Belief,
        n: usize,
        temper: f64,
        seed: u64,
    ) -> Result<Self> {
        Self::from_fn(n, temper, seed, |rng| model.sample_state(belief, rng))
    }

    /// The particles (equally weighted after each update).
    pub fn particles(&self) -> &[S] {
        &self.particles
    }

    /// Moves every particle, in order, by `step(particle, rng)` (a motion model).
    pub fn predict_with(&mut self, mut step: impl FnMut(&S, &mut ChaCha8Rng) -> S) {
        for p in &mut self.particles {
            *p = step(p, &mut self.rng);
        }
    }

    /// The prediction step through the model's transition `p(s_t | s_{t−1}, a)`.
    ///
    /// # Errors
    /// The model's `check_action` error for an invalid action.
    pub fn predict<M: SampleModel<State = S>>(
        &mut self,
        model: &M,
        action: &M::Action,
    ) -> Result<()> {
        model.check_action(action)?;
        self.predict_with(|s, rng| model.sample_transition(s, action, rng));
        Ok(())
    }

    /// The normalised weights `w_i ∝ exp(τ · ln ℓ(s_i))`; particles with a non-finite
    /// log-likelihood get weight 0.
    ///
    /// # Errors
    /// [`Error::Numerical`] when no particle has a finite log-likelihood.
    pub fn weigh(&self, ln_likelihood: impl Fn(&S) -> f64) -> Result<Weights> {
        let lw: Vec<f64> = self
            .particles
            .iter()
            .map(|p| self.temper * ln_likelihood(p))
            .collect();
        let mx = lw
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        if !mx.is_finite() {
            return Err(Error::Numerical(
                "particle filter: no particle has a finite likelihood".into(),
            ));
        }
        let mut w: Vec<f64> = lw
            .iter()
            .map(|&v| if v.is_finite() { (v - mx).exp() } else { 0.0 })
            .collect();
        let sum: f64 = w.iter().sum();
        for v in &mut w {
            *v /= sum;
        }
        let n = w.len() as f64;
        let (mut complexity, mut accuracy) = (0.0, 0.0);
        for (&wi, &l) in w.iter().zip(&lw) {
            if wi > 0.0 {
                complexity += wi * (n * wi).ln();
                accuracy += wi * l;
            }
        }
        Ok(Weights {
            weights: w,
            free_energy: FreeEnergy {
                complexity,
                accuracy,
            },
        })
    }

    /// Low-variance (systematic) resampling by `weights` (one random offset, `n` equally
    /// spaced pointers); afterwards the particles are equally weighted.
    ///
    /// # Panics
    /// If `weights` is shorter than the particle set (an internal invariant: use the
    /// weights [`Self::weigh`] returned).
    pub fn resample(&mut self, weights: &[f64]) {
        let n = self.particles.len();
        let step = 1.0 / n as f64;
        let mut u = self.rng.random::<f64>() * step;
        let (mut c, mut i) = (weights[0], 0);
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            while u > c && i + 1 < n {
                i += 1;
                c += weights[i];
            }
            out.push(self.particles[i].clone());
            u += step;
        }
        self.particles = out;
    }

    /// Weighs by `ln_likelihood` and resamples; returns the ledger of the update. On error
    /// the particles are left as they were.
    ///
    /// # Errors
    /// As [`Self::weigh`].
    pub fn update(&mut self, ln_likelihood: impl Fn(&S) -> f64) -> Result<FreeEnergy> {
        let w = self.weigh(ln_likelihood)?;
        self.resample(&w.weights);
        Ok(w.free_energy)
    }

    /// [`Self::update`] with the model's likelihood `p(o | s)`.
    ///
    /// # Errors
    /// As [`Self::weigh`].
    pub fn update_with_model<M: LogLikelihood<State = S>>(
        &mut self,
        model: &M,
        observation: &M::Observation,
    ) -> Result<FreeEnergy> {
        self.update(|s| model.ln_likelihood(observation, s))
    }
}

/// A belief that can be summarised from weighted samples of its state.
pub trait FromSamples<S>: Sized {
    /// The belief matching the weighted samples (`weights` sum to 1).
    ///
    /// # Errors
    /// When the samples cannot form such a belief (e.g. zero variance).
    fn from_weighted_samples(samples: &[S], weights: &[f64]) -> Result<Self>;
}

/// Moment matching: the weighted mean and variance of scalar samples (a floor of 1e-12
/// keeps the variance positive when every sample agrees).
impl FromSamples<f64> for DiagGaussian {
    fn from_weighted_samples(samples: &[f64], weights: &[f64]) -> Result<Self> {
        let mean: f64 = samples.iter().zip(weights).map(|(s, w)| s * w).sum();
        let var: f64 = samples
            .iter()
            .zip(weights)
            .map(|(s, w)| w * (s - mean) * (s - mean))
            .sum();
        DiagGaussian::new(
            DVector::from_element(1, mean),
            DVector::from_element(1, var.max(1e-12)),
        )
    }
}

/// Moment matching per component for vector samples.
impl FromSamples<DVector<f64>> for DiagGaussian {
    fn from_weighted_samples(samples: &[DVector<f64>], weights: &[f64]) -> Result<Self> {
        let d = samples.first().map_or(0, |s| s.len());
        let mut mean = DVector::zeros(d);
        for (s, w) in samples.iter().zip(weights) {
            mean += s * *w;
        }
        let mut var = DVector::zeros(d);
        for (s, w) in samples.iter().zip(weights) {
            let e = s - &mean;
            var += e.component_mul(&e) * *w;
        }
        DiagGaussian::new(mean, var.map(|v| v.max(1e-12)))
    }
}

/// One predict-free step of importance sampling as an [`Inference`] scheme: `particles`
/// samples of the predictive prior, weighted by the likelihood, summarised into the model's
/// belief type. Each call draws from its own seeded stream (`seed`, call count), so a run is
/// reproducible.
#[derive(Debug)]
pub struct ParticleInference {
    /// Samples per step.
    pub particles: usize,
    /// Likelihood temper `τ` (1 = exact importance weights).
    pub temper: f64,
    /// Seed of the sample streams.
    pub seed: u64,
    calls: AtomicU64,
}

impl ParticleInference {
    /// `particles` samples per step, untempered, seeded.
    pub fn new(particles: usize, seed: u64) -> Self {
        Self {
            particles,
            temper: 1.0,
            seed,
            calls: AtomicU64::new(0),
        }
    }
}

impl<M> Inference<M> for ParticleInference
where
    M: SampleModel + LogLikelihood,
    M::State: Clone,
    M::Belief: FromSamples<M::State>,
{
    /// Samples the prior, weighs by `p(o | s)^τ`, summarises; the ledger is the weighted
    /// set's (module docs), so `F` estimates `−ln p(o)` when `τ = 1`.
    fn infer(
        &self,
        model: &M,
        prior: &M::Belief,
        observation: &M::Observation,
    ) -> Result<Posterior<M::Belief>> {
        let call = self.calls.fetch_add(1, Ordering::Relaxed);
        let stream = self.seed ^ call.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let pf = ParticleFilter::from_belief(model, prior, self.particles, self.temper, stream)?;
        let w = pf.weigh(|s| model.ln_likelihood(observation, s))?;
        Ok(Posterior {
            belief: M::Belief::from_weighted_samples(pf.particles(), &w.weights)?,
            free_energy: w.free_energy,
            iterations: 1,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ledger_is_minus_the_log_of_the_evidence_estimate() {
        // F = −ln((1/N) Σ ℓ_i), computed here directly from the same particles.
        let pf = ParticleFilter::from_fn(50, 1.0, 3, |rng| rng.random::<f64>()).unwrap();
        let ln_l = |s: &f64| -0.5 * (s - 0.3) * (s - 0.3) / 0.01;
        let w = pf.weigh(ln_l).unwrap();
        let evidence: f64 = pf.particles().iter().map(|s| ln_l(s).exp()).sum::<f64>() / 50.0;
        assert!((w.free_energy.total() + evidence.ln()).abs() < 1e-10);
        assert!((w.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn no_finite_likelihood_is_an_error_and_keeps_the_particles() {
        let mut pf = ParticleFilter::from_fn(10, 1.0, 1, |rng| rng.random::<f64>()).unwrap();
        let before = pf.particles().to_vec();
        assert!(matches!(
            pf.update(|_| f64::NEG_INFINITY),
            Err(Error::Numerical(_))
        ));
        assert_eq!(pf.particles(), &before[..]);
        assert!(ParticleFilter::from_fn(0, 1.0, 1, |_| 0.0).is_err());
        assert!(ParticleFilter::from_fn(3, f64::NAN, 1, |_| 0.0).is_err());
    }

    #[test]
    fn moment_matching_recovers_weighted_mean_and_variance() {
        let g = DiagGaussian::from_weighted_samples(&[0.0, 2.0], &[0.25, 0.75]).unwrap();
        assert!((g.mean()[0] - 1.5).abs() < 1e-15);
        assert!((g.var()[0] - 0.75).abs() < 1e-15);
    }
}
