//! [`DiscreteModel`] behind the generic [`GenerativeModel`] / [`SampleModel`] traits, so
//! that the generic [`Agent`](crate::agent::Agent) loop and Monte-Carlo evaluators can
//! drive categorical POMDPs.
//!
//! * `State`, `Observation`, `Action`: one index per factor / modality / factor;
//! * `Belief`: a [`MeanField`] of one [`Categorical`] per hidden-state factor;
//! * `ObservationBelief`: a [`MeanField`] of the per-modality predictive marginals
//!   `q(o_m) = A_m · Π_{d ∈ A_deps[m]} q(s_d)`.
//!
//! The `Inference` and `PolicyEvaluator` implementations live beside their algorithms
//! (`inference::discrete::Fpi`, `planning::discrete::{ExactEfe, SophisticatedEvaluator}`).
//!
//! ```
//! use actinf::generative::{GenerativeModel, SampleModel};
//! use actinf::generative::discrete::DiscreteModel;
//! use rand::SeedableRng;
//! let m = DiscreteModel::from_json_str(
//!     r#"{"A": [[[0.9, 0.2], [0.1, 0.8]]], "B": [[[[0.0, 1.0], [1.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]]]]}"#).unwrap();
//! let q = m.prior();
//! let next = m.predict(&q, &vec![1]).unwrap();
//! assert_eq!(next.factors()[0].probs(), &[0.5, 0.5]);
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let s = m.sample_state(&q, &mut rng);
//! assert!(s[0] < 2);
//! ```

use super::DiscreteModel;
use crate::belief::{Categorical, MeanField};
use crate::generative::{GenerativeModel, LikelihoodEntropy, SampleModel};
use crate::{Error, Result};
use rand::Rng;

/// Marginals of a mean-field belief as plain vectors (`[f][s]`).
pub fn belief_to_vecs(b: &MeanField<Categorical>) -> Vec<Vec<f64>> {
    b.factors().iter().map(|c| c.probs().to_vec()).collect()
}

/// Plain marginals (`[f][s]`, each normalised) as a mean-field belief.
///
/// # Errors
/// As [`Categorical::new`] for a vector that is not a distribution.
pub fn vecs_to_belief(qs: &[Vec<f64>]) -> Result<MeanField<Categorical>> {
    MeanField::new(
        qs.iter()
            .map(|q| Categorical::new(q.clone()))
            .collect::<Result<Vec<_>>>()?,
    )
}

fn unchecked(qs: Vec<Vec<f64>>) -> MeanField<Categorical> {
    MeanField::new(
        qs.into_iter()
            .map(Categorical::from_normalised_unchecked)
            .collect(),
    )
    .expect("a model has at least one factor")
}

fn sample_index<R: Rng + ?Sized>(p: &[f64], rng: &mut R) -> usize {
    let r: f64 = rng.random::<f64>();
    let mut acc = 0.0;
    for (i, &v) in p.iter().enumerate() {
        acc += v;
        if r < acc {
            return i;
        }
    }
    p.len() - 1
}

impl DiscreteModel {
    /// Checks state marginals (a prior or a posterior): one finite, non-negative vector of
    /// length `num_states[f]` per factor.
    ///
    /// # Errors
    /// [`Error::Shape`] for a wrong factor count or length, [`Error::InvalidValue`] naming
    /// the factor and entry of a negative or non-finite value.
    pub fn validate_prior(&self, prior: &[Vec<f64>]) -> Result<()> {
        if prior.len() != self.num_factors() {
            return Err(Error::Shape {
                what: "prior".into(),
                expected: format!("{} factors", self.num_factors()),
                found: format!("{}", prior.len()),
            });
        }
        for (f, p) in prior.iter().enumerate() {
            if p.len() != self.num_states[f] {
                return Err(Error::Shape {
                    what: format!("prior[{f}]"),
                    expected: format!("[{}]", self.num_states[f]),
                    found: format!("[{}]", p.len()),
                });
            }
            if let Some(i) = p.iter().position(|x| !x.is_finite() || *x < 0.0) {
                return Err(Error::InvalidValue {
                    what: format!("prior[{f}]"),
                    index: format!("[{i}]"),
                    value: format!("{}", p[i]),
                    reason: "must be finite and non-negative".into(),
                });
            }
        }
        Ok(())
    }

    /// Column `A_m[:, s_deps]` for a joint state `s` (one index per factor).
    pub fn likelihood_column(&self, m: usize, s: &[usize]) -> Vec<f64> {
        let a = &self.a[m];
        let inner = a.len() / self.num_obs[m];
        let off: usize = self.a_dependencies[m]
            .iter()
            .zip(&a.strides()[1..])
            .map(|(&d, st)| s[d] * st)
            .sum();
        (0..self.num_obs[m])
            .map(|o| a.data()[o * inner + off])
            .collect()
    }

    /// Column `B_f[:, s_deps, u_f]` for a joint state `s` and action `u`.
    pub fn transition_column(&self, f: usize, s: &[usize], u: &[usize]) -> Vec<f64> {
        let b = &self.b[f];
        let n = self.num_states[f];
        let inner = b.len() / n;
        let st = b.strides();
        let mut off: usize = self.b_dependencies[f]
            .iter()
            .zip(&st[1..])
            .map(|(&d, k)| s[d] * k)
            .sum();
        off += u[f] * st[st.len() - 1];
        (0..n).map(|x| b.data()[x * inner + off]).collect()
    }
}

impl GenerativeModel for DiscreteModel {
    type State = Vec<usize>;
    type Observation = Vec<usize>;
    type Action = Vec<usize>;
    type Belief = MeanField<Categorical>;
    type ObservationBelief = MeanField<Categorical>;

    /// `p(s_0) = D`.
    fn prior(&self) -> Self::Belief {
        unchecked(self.d.clone())
    }

    /// `q(s'_f) = Σ B[f][s', s_deps…, u_f] Π_d q(s_d)` (pymdp's `compute_expected_state`).
    fn predict(&self, belief: &Self::Belief, action: &Self::Action) -> Result<Self::Belief> {
        self.check_action("action", action)?;
        let qs = belief_to_vecs(belief);
        self.validate_prior(&qs)?;
        Ok(unchecked(self.predict_states(&qs, action)))
    }

    /// `q(o_m) = A_m · Π_{d ∈ A_deps[m]} q(s_d)` per modality.
    fn predict_observation(&self, belief: &Self::Belief) -> Result<Self::ObservationBelief> {
        let qs = belief_to_vecs(belief);
        self.validate_prior(&qs)?;
        let mut scratch = Vec::new();
        let qo = (0..self.num_modalities())
            .map(|m| {
                let xs: Vec<&[f64]> = self.a_dependencies[m]
                    .iter()
                    .map(|&d| qs[d].as_slice())
                    .collect();
                let mut out = vec![0.0; self.num_obs[m]];
                super::tensor::contract_trailing(
                    self.a[m].data(),
                    self.a[m].shape(),
                    &xs,
                    &mut out,
                    &mut scratch,
                );
                out
            })
            .collect();
        Ok(unchecked(qo))
    }
}

impl SampleModel for DiscreteModel {
    fn sample_state<R: Rng + ?Sized>(&self, belief: &Self::Belief, rng: &mut R) -> Vec<usize> {
        belief
            .factors()
            .iter()
            .map(|q| sample_index(q.probs(), rng))
            .collect()
    }

    fn sample_transition<R: Rng + ?Sized>(
        &self,
        state: &Vec<usize>,
        action: &Vec<usize>,
        rng: &mut R,
    ) -> Vec<usize> {
        (0..self.num_factors())
            .map(|f| sample_index(&self.transition_column(f, state, action), rng))
            .collect()
    }

    fn sample_observation<R: Rng + ?Sized>(&self, state: &Vec<usize>, rng: &mut R) -> Vec<usize> {
        (0..self.num_modalities())
            .map(|m| sample_index(&self.likelihood_column(m, state), rng))
            .collect()
    }
}

impl LikelihoodEntropy for DiscreteModel {
    /// `Σ_m H[A_m[:, s]]` (modalities are conditionally independent given `s`).
    fn likelihood_entropy(&self, state: &Vec<usize>) -> f64 {
        (0..self.num_modalities())
            .map(|m| super::stable::entropy(&self.likelihood_column(m, state)))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn sampling_follows_the_columns() {
        let m = DiscreteModel::from_json_str(
            r#"{"A": [[[0.9, 0.2], [0.1, 0.8]]],
                "B": [[[[0.0, 1.0], [1.0, 0.0]], [[1.0, 0.0], [0.0, 1.0]]]]}"#,
        )
        .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 20_000;
        let hits = (0..n)
            .filter(|_| m.sample_observation(&vec![1], &mut rng)[0] == 1)
            .count();
        assert!((hits as f64 / n as f64 - 0.8).abs() < 0.02);
        // action 0 swaps deterministically, action 1 keeps
        assert_eq!(m.sample_transition(&vec![0], &vec![0], &mut rng), vec![1]);
        assert_eq!(m.sample_transition(&vec![0], &vec![1], &mut rng), vec![0]);
        let qo = m.predict_observation(&m.prior()).unwrap();
        assert!((qo.factors()[0].probs()[0] - 0.55).abs() < 1e-12);
        assert!(m.predict(&m.prior(), &vec![2]).is_err());
    }
}
