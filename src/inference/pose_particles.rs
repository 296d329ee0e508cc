//! Monte-Carlo localisation: the pose posterior `Q(p_t)` as a weighted set of
//! particles (Thrun, Burgard & Fox, *Probabilistic Robotics*, ch. 8), on the generic
//! [`ParticleFilter`].
//!
//! Each step [`PoseParticleFilter::predict`] moves every particle by the
//! odometry with noise (the motion model `P(p_t | p_{t−1}, o_t)`), and
//! [`PoseParticleFilter::update`] weights them by an observation log-likelihood
//! `ln P(z_t | p_t)`, tempered by `τ` (neighbouring beams of one wall are not
//! independent evidence), takes the estimate and resamples (low-variance,
//! systematic). Unlike a single corrected pose, the set keeps several
//! hypotheses while repeated geometry (parallel aisles) cannot tell them
//! apart, and lets the motion and the next distinctive view decide.

use super::particles::ParticleFilter;
use crate::geometry::Pose2;
use crate::{Error, Result};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Parameters of [`PoseParticleFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleConfig {
    /// Number of particles.
    pub particles: usize,
    /// Standard deviations `(x, y, θ)` (m, m, rad) of the initial cloud.
    pub initial_sd: [f64; 3],
    /// Translation noise per step: `σ = base + per_metre · |Δ|` (m).
    pub translation_noise: [f64; 2],
    /// Rotation noise per step: `σ = base + per_radian · |Δθ| + per_metre · |Δ|` (rad).
    pub rotation_noise: [f64; 3],
    /// Tempering `τ` of the log-likelihood (1 = untempered).
    pub temper: f64,
    /// The estimate is the weighted mean of the particles within this
    /// distance (m) of the most probable one (the mode's cluster, not the
    /// mean of all hypotheses).
    pub estimate_radius: f64,
    /// Seed of the motion noise and the resampling.
    pub seed: u64,
}

impl Default for ParticleConfig {
    fn default() -> Self {
        Self {
            particles: 300,
            initial_sd: [0.1, 0.1, 0.05],
            translation_noise: [0.01, 0.1],
            rotation_noise: [0.01, 0.1, 0.05],
            temper: 0.2,
            estimate_radius: 1.0,
            seed: 0,
        }
    }
}

impl ParticleConfig {
    fn validate(&self) -> Result<()> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        let valid = self.particles > 0
            && self.initial_sd.iter().all(|&v| ok(v))
            && self.translation_noise.iter().all(|&v| ok(v))
            && self.rotation_noise.iter().all(|&v| ok(v))
            && self.temper.is_finite()
            && self.temper > 0.0
            && self.estimate_radius.is_finite()
            && self.estimate_radius > 0.0;
        if !valid {
            return Err(Error::Config(format!(
                "particle filter: at least one particle, finite non-negative noise, temper and estimate radius > 0: {self:?}"
            )));
        }
        Ok(())
    }
}

/// A particle filter over planar poses (see the module docs).
#[derive(Debug, Clone)]
pub struct PoseParticleFilter {
    cfg: ParticleConfig,
    filter: ParticleFilter<Pose2>,
    estimate: Pose2,
}

impl PoseParticleFilter {
    /// A cloud of `cfg.particles` around `start` (Gaussian, `cfg.initial_sd`).
    ///
    /// # Errors
    /// [`Error::Config`] for an invalid configuration, [`Error::Numerical`] for a
    /// non-finite start.
    pub fn new(cfg: ParticleConfig, start: Pose2) -> Result<Self> {
        cfg.validate()?;
        if !start.is_finite() {
            return Err(Error::Numerical(format!(
                "particle filter start {start:?} is not finite"
            )));
        }
        let [sx, sy, st] = cfg.initial_sd;
        let filter = ParticleFilter::from_fn(cfg.particles, cfg.temper, cfg.seed, |rng| {
            start.compose(&Pose2::new(
                sx * gauss(rng),
                sy * gauss(rng),
                st * gauss(rng),
            ))
        })?;
        Ok(Self {
            cfg,
            filter,
            estimate: start,
        })
    }

    /// The particles (equally weighted after each update).
    pub fn particles(&self) -> &[Pose2] {
        self.filter.particles()
    }

    /// The pose estimate of the last update (the start before any).
    pub fn estimate(&self) -> Pose2 {
        self.estimate
    }

    /// The motion model: every particle composed with the odometry `delta`
    /// (in its own frame) plus Gaussian noise scaled by the motion.
    ///
    /// # Errors
    /// [`Error::Numerical`] for a non-finite `delta`.
    pub fn predict(&mut self, delta: &Pose2) -> Result<()> {
        if !delta.is_finite() {
            return Err(Error::Numerical(format!(
                "particle filter motion {delta:?} is not finite"
            )));
        }
        let d = delta.norm();
        let [tb, tm] = self.cfg.translation_noise;
        let [rb, rr, rm] = self.cfg.rotation_noise;
        let st = tb + tm * d;
        let sr = rb + rr * delta.theta.abs() + rm * d;
        self.filter.predict_with(|p, rng| {
            p.compose(&Pose2::new(
                delta.x + st * gauss(rng),
                delta.y + st * gauss(rng),
                delta.theta + sr * gauss(rng),
            ))
        });
        Ok(())
    }

    /// Weights the particles by `exp(τ · log_likelihood(p))`, sets the
    /// estimate (weighted mean of the mode's cluster, circular in heading)
    /// and resamples systematically.
    ///
    /// # Errors
    /// [`Error::Numerical`], leaving the particles as they were, when no particle has a
    /// finite log-likelihood.
    pub fn update(&mut self, log_likelihood: impl Fn(&Pose2) -> f64) -> Result<Pose2> {
        let w = self.filter.weigh(log_likelihood)?.weights;
        let particles = self.filter.particles();
        let best = particles[crate::math::argmax_first(&w).unwrap_or(0)];
        let (mut sx, mut sy, mut sc, mut ss, mut sw) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (p, &wi) in particles.iter().zip(&w) {
            if p.distance(&best) <= self.cfg.estimate_radius {
                sx += wi * p.x;
                sy += wi * p.y;
                sc += wi * p.theta.cos();
                ss += wi * p.theta.sin();
                sw += wi;
            }
        }
        self.estimate = Pose2::new(sx / sw, sy / sw, ss.atan2(sc));
        self.filter.resample(&w);
        Ok(self.estimate)
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(seed: u64) -> ParticleConfig {
        ParticleConfig {
            seed,
            ..ParticleConfig::default()
        }
    }

    #[test]
    fn a_likelihood_peaked_at_the_truth_pulls_the_estimate_there() {
        // the robot drives 2 m along x in 0.1 m steps from a start believed
        // 0.3 m off in y; an observation of y (σ 0.1 m) corrects it
        let mut f = PoseParticleFilter::new(
            ParticleConfig {
                initial_sd: [0.2, 0.4, 0.05],
                ..cfg(1)
            },
            Pose2::new(0.0, 0.3, 0.0),
        )
        .unwrap();
        let mut truth = Pose2::default();
        let step = Pose2::new(0.1, 0.0, 0.0);
        for _ in 0..20 {
            truth = truth.compose(&step);
            f.predict(&step).unwrap();
            f.update(|p| -0.5 * (p.y / 0.1).powi(2) / 0.2).unwrap();
        }
        let e = f.estimate();
        assert!(e.y.abs() < 0.1, "{e:?}");
        assert!((e.x - truth.x).abs() < 0.3, "{e:?}");
    }

    #[test]
    fn two_hypotheses_survive_until_the_evidence_separates_them() {
        // a flat start cloud; evidence that y is near ±1 keeps both modes,
        // then evidence for +1 leaves one
        let mut f = PoseParticleFilter::new(
            ParticleConfig {
                initial_sd: [0.1, 1.5, 0.01],
                ..cfg(2)
            },
            Pose2::default(),
        )
        .unwrap();
        let two = |p: &Pose2| {
            let a = -0.5 * ((p.y - 1.0) / 0.2).powi(2);
            let b = -0.5 * ((p.y + 1.0) / 0.2).powi(2);
            (a.exp() + b.exp()).ln() / 0.2
        };
        for _ in 0..5 {
            f.predict(&Pose2::default()).unwrap();
            f.update(two).unwrap();
        }
        let up = f.particles().iter().filter(|p| p.y > 0.0).count();
        assert!(up > 60 && up < 240, "both modes kept: {up} of 300 above");
        for _ in 0..5 {
            f.predict(&Pose2::default()).unwrap();
            f.update(|p| -0.5 * ((p.y - 1.0) / 0.2).powi(2) / 0.2)
                .unwrap();
        }
        assert!(f.particles().iter().all(|p| p.y > 0.0));
        assert!((f.estimate().y - 1.0).abs() < 0.2, "{:?}", f.estimate());
    }

    #[test]
    fn same_seed_same_cloud_and_bad_input_is_refused() {
        let run = |seed| {
            let mut f = PoseParticleFilter::new(cfg(seed), Pose2::default()).unwrap();
            f.predict(&Pose2::new(0.1, 0.0, 0.05)).unwrap();
            f.update(|p| -p.x.abs()).unwrap();
            f.particles().to_vec()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
        let mut f = PoseParticleFilter::new(cfg(0), Pose2::default()).unwrap();
        let before = f.particles().to_vec();
        assert!(f.update(|_| f64::NAN).is_err());
        assert_eq!(
            f.particles(),
            &before[..],
            "a failed update changes nothing"
        );
        assert!(f.predict(&Pose2::new(f64::NAN, 0.0, 0.0)).is_err());
        assert!(
            PoseParticleFilter::new(
                ParticleConfig {
                    particles: 0,
                    ..cfg(0)
                },
                Pose2::default()
            )
            .is_err()
        );
        assert!(PoseParticleFilter::new(cfg(0), Pose2::new(f64::INFINITY, 0.0, 0.0)).is_err());
    }
}
