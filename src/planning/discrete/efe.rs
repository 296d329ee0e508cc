//! Expected free energy of policies (pymdp 1.0.4 `control.compute_neg_efe_policy`).
//!
//! Every policy gets the generic [`Efe`] ledger. **Sign convention.** actinf's `G`
//! ([`Efe::total`]) is the expected free energy, to be *minimised*; pymdp's `neg_efe`
//! (which pymdp's docs also call "G") is its negative, [`Efe::neg_efe`].
//!
//! For a policy `π = (u_0 … u_{L−1})` and current marginals `q` (mean-field rollout):
//!
//! * `qs_{t+1}[f] = B[f][…, u_{t,f}] · Π_{d ∈ B_deps[f]} qs_t[d]`, `qs_0 = q`;
//! * `qo_{t+1}[m] = A[m] · Π_{d ∈ A_deps[m]} qs_{t+1}[d]`;
//! * utility `U_t = Σ_m qo · C[m]` (pymdp default, [`UtilityForm::Raw`]) or
//!   `Σ_m qo · ln softmax(C[m])` ([`UtilityForm::LogSoftmax`]); time-indexed `C[m]` uses row
//!   `min(t, rows−1)` (JAX's clamped indexing);
//! * ambiguity `Amb_t = Σ_m E_{qs_{t+1}}[H(A[m][:, s…])]`, state information gain
//!   `IG_t = Σ_m H(qo_{t+1}[m]) − Amb_t`;
//! * risk `R_t = Σ_m KL[qo_{t+1}[m] ‖ softmax(C[m])]`;
//! * parameter information gain (novelty) from the Dirichlet weights
//!   `W = KL[Dir(a + e_o) ‖ Dir(a)]` of [`super::dirichlet::kl_weights`]:
//!   - [`ParamInfoGainForm::Pymdp`] (pymdp 1.0.4, SPM): `PA_t = Σ_m qo · (W(pA[m]) · Π qs_{t+1})`,
//!     `PB_t = Σ_f qs_{t+1}[f] · (W(pB[f][…, u]) · Π_{B_deps} qs_t)` — outcome and state
//!     weighted by their *marginals*;
//!   - [`ParamInfoGainForm::Exact`]: the expected KL under the joint predictive
//!     `q(o, s) = A[o, s] q(s)`: `PA_t = Σ_m Σ_{o,s} A[m][o, s] W[o, s] Π q(s)`,
//!     `PB_t = Σ_f Σ_{s', s} B[f][s', s, u] W[s', s] Π q(s)`. The two coincide when the
//!     state beliefs are certain (one-hot `q`) and `A`, `B` equal the Dirichlet means.
//!
//! The ledger holds `U`, `IG`, novelty `PA + PB`, `R`, `Amb` and (raw utility)
//! `log_partition = Σ_{t,m} logsumexp(C[m][t])`, each summed over t, whatever the flags say;
//! the flags become [`Efe::terms`], so that
//! `G = −Σ_t [use_utility·U_t + use_states_info_gain·IG_t + use_param_info_gain·(PA_t + PB_t)] = −neg_efe(π)`.
//!
//! **Identities** (per policy, summed over t; tested):
//! * `IG = H[qo] − Amb`, `R = −H[qo] − Σ qo · ln softmax(C)`, hence
//!   `R + Amb = −Σ qo·ln softmax(C) − IG`;
//! * with [`UtilityForm::LogSoftmax`]: `R + Amb = −U − IG` exactly (risk + ambiguity is the
//!   `−utility − information gain` view of the state part of the EFE);
//! * with [`UtilityForm::Raw`]: `R + Amb = −U − IG + Σ_{t,m} logsumexp(C[m][t])`
//!   ([`Efe::log_partition`]), a policy-independent constant, so both views give the
//!   same policy posterior (this is [`Efe`]'s preference identity).
//!
//! Evaluation shares work between policies (`rollout.rs`): predicted beliefs are cached
//! per factor and action history (the policy tree), modalities with the same
//! `A_dependencies` are stacked and contracted together (`tables.rs`), and consecutive
//! policies reuse their common prefix's sums. Cost is roughly the number of distinct action
//! prefixes times one register-blocked contraction and one vectorised entropy per modality
//! group, with no per-policy allocation. The model-dependent tables are built once per
//! model ([`EfeEvaluator::new`]) and shared; [`ExactEfe`], the closed-form EFE as the
//! generic [`PolicyEvaluator`], caches them across calls and rebuilds them when the model
//! changes.
//!
//! ```
//! use actinf::generative::GenerativeModel;
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::planning::PolicyEvaluator;
//! use actinf::planning::discrete::{DiscretePolicy, ExactEfe};
//! // two states, the agent sees where it is; action 1 moves to state 1, which it prefers
//! let m = DiscreteModel::from_json_str(r#"{
//!   "A": [[[1.0, 0.0], [0.0, 1.0]]],
//!   "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]],
//!   "C": [[0.0, 2.0]]}"#).unwrap();
//! let pols = DiscretePolicy::enumerate(&m, 1).unwrap();
//! let g = ExactEfe::default().evaluate_all(&m, &m.prior(), &pols).unwrap();
//! assert!((g[1].total() + 2.0).abs() < 1e-12); // utility qo·C = 2, no ambiguity
//! assert!(g[1].total() < g[0].total());
//! g[1].check_consistency(1e-12).unwrap(); // KL risk + ambiguity = −U − IG + log partition
//! ```
//!
//! [`UtilityForm::Raw`]: super::UtilityForm::Raw
//! [`UtilityForm::LogSoftmax`]: super::UtilityForm::LogSoftmax
//! [`ParamInfoGainForm::Pymdp`]: super::ParamInfoGainForm::Pymdp
//! [`ParamInfoGainForm::Exact`]: super::ParamInfoGainForm::Exact

use super::options::EfeOptions;
use super::policies::{DiscretePolicy, Policies};
use super::rollout;
use super::tables::EfeTables;
use crate::belief::{Categorical, MeanField};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::belief_to_vecs;
use crate::planning::{Efe, PolicyEvaluator};
use std::sync::{Arc, Mutex};

/// Evaluates many policies against one model: a model reference plus the shared,
/// model-dependent `EfeTables` (stacked likelihoods per modality group, preferences,
/// augmented transitions; see `tables.rs`). Cloning is cheap (the tables are
/// reference-counted).
#[derive(Debug, Clone)]
pub struct EfeEvaluator<'m> {
    model: &'m DiscreteModel,
    tables: Arc<EfeTables>,
}

impl<'m> EfeEvaluator<'m> {
    /// Precomputes everything that does not depend on the current beliefs.
    ///
    /// Complexity: `O(size of A and B)` (with `pA`/`pB`: digammas of their entries).
    ///
    /// # Errors
    /// [`Error::Config`] when `use_param_info_gain` is set but the model has neither
    /// `pA` nor `pB` (as pymdp).
    pub fn new(model: &'m DiscreteModel, opts: EfeOptions) -> Result<Self> {
        Ok(Self {
            model,
            tables: Arc::new(EfeTables::new(model, opts)?),
        })
    }

    /// An evaluator over tables built for a model equal to `model` (the caller's
    /// invariant; [`ExactEfe`] checks it).
    pub(crate) fn with_tables(model: &'m DiscreteModel, tables: Arc<EfeTables>) -> Self {
        Self { model, tables }
    }

    /// The model this evaluator was built for.
    pub fn model(&self) -> &'m DiscreteModel {
        self.model
    }

    /// The options in use.
    pub fn options(&self) -> &EfeOptions {
        &self.tables.opts
    }

    /// The [`Efe`] ledger of every policy at the current marginals `qs` (module docs).
    ///
    /// # Errors
    /// [`Error::Shape`] when `qs` or the policies do not fit the model,
    /// [`Error::OutOfRange`] for actions outside `num_controls`.
    pub fn evaluate(&self, qs: &[Vec<f64>], policies: &Policies) -> Result<Vec<Efe>> {
        let model = self.model;
        let nf = model.num_factors();
        model.validate_prior(qs)?;
        if policies.num_factors() != nf {
            return Err(Error::Shape {
                what: "policies".into(),
                expected: format!("{nf} factors per action"),
                found: format!("{}", policies.num_factors()),
            });
        }
        for p in 0..policies.len() {
            for t in 0..policies.horizon() {
                let u = policies.action(p, t);
                if u.iter().zip(&model.num_controls).any(|(&a, &n)| a >= n) {
                    model.check_action(&format!("policies[{p}][{t}]"), u)?;
                }
            }
        }
        Ok(rollout::evaluate(model, &self.tables, qs, policies))
    }
}

/// Whether two models give the same [`EfeEvaluator`] tables: equal shapes, dependencies,
/// `A`, `B`, `C`, `pA` and `pB` (`D`, `E` and `pD` do not enter the EFE).
fn same_efe_inputs(x: &DiscreteModel, y: &DiscreteModel) -> bool {
    x.num_states == y.num_states
        && x.num_obs == y.num_obs
        && x.num_controls == y.num_controls
        && x.a_dependencies == y.a_dependencies
        && x.b_dependencies == y.b_dependencies
        && x.a == y.a
        && x.b == y.b
        && x.c == y.c
        && x.pa == y.pa
        && x.pb == y.pb
}

/// What [`ExactEfe`] keeps between calls.
#[derive(Debug, Clone, Default)]
struct ExactEfeCache {
    /// The model (its EFE inputs) and options the tables were built from, and the tables.
    tables: Option<(DiscreteModel, EfeOptions, Arc<EfeTables>)>,
    /// The last policy list, the `num_controls` it was checked against, and its set.
    policies: Option<(Vec<DiscretePolicy>, Vec<usize>, Arc<Policies>)>,
}

/// pymdp's closed-form expected free energy of whole policies ([`EfeEvaluator`]) as the
/// generic [`PolicyEvaluator`], for the [`Planner`](crate::planning::Planner) and
/// [`Agent`](crate::agent::Agent).
///
/// The evaluator's model-dependent tables (stacked likelihoods, `H[A]`, Dirichlet weights,
/// preferences) and the converted policy set are **cached** between calls: a call whose
/// model has the same shapes, dependencies, `A`, `B`, `C`, `pA` and `pB` as the cached one
/// (compared exactly, `O(model size)`, far cheaper than a rebuild) and the same options
/// reuses them; any difference (e.g. after Dirichlet learning updates `A` or `pA`, or a
/// change of [`ExactEfe::options`]) rebuilds them. Results are identical with or without
/// the cache. Clones start with a copy of the cache and then evolve independently.
#[derive(Debug, Default)]
pub struct ExactEfe {
    /// Terms and forms (pymdp defaults).
    pub options: EfeOptions,
    cache: Mutex<ExactEfeCache>,
}

impl ExactEfe {
    /// An evaluator with the given options (and an empty cache).
    pub fn new(options: EfeOptions) -> Self {
        Self {
            options,
            cache: Mutex::default(),
        }
    }

    /// The tables for `model` (cached or rebuilt) and the policy set for `policies`.
    fn prepared(
        &self,
        model: &DiscreteModel,
        policies: &[DiscretePolicy],
    ) -> Result<(Arc<EfeTables>, Arc<Policies>)> {
        // a poisoned lock only means another thread panicked mid-update: start afresh
        let mut cache = self.cache.lock().unwrap_or_else(|e| {
            let mut g = e.into_inner();
            *g = ExactEfeCache::default();
            g
        });
        let tables = match &cache.tables {
            Some((m, o, t)) if *o == self.options && same_efe_inputs(m, model) => t.clone(),
            _ => {
                let t = Arc::new(EfeTables::new(model, self.options)?);
                cache.tables = Some((model.clone(), self.options, t.clone()));
                t
            }
        };
        let set = match &cache.policies {
            Some((p, nc, s)) if *nc == model.num_controls && p.as_slice() == policies => s.clone(),
            _ => {
                let s = Arc::new(Policies::from_discrete(policies, &model.num_controls)?);
                cache.policies = Some((policies.to_vec(), model.num_controls.clone(), s.clone()));
                s
            }
        };
        Ok((tables, set))
    }
}

impl Clone for ExactEfe {
    fn clone(&self) -> Self {
        let cache = self.cache.lock().map(|c| c.clone()).unwrap_or_default();
        Self {
            options: self.options,
            cache: Mutex::new(cache),
        }
    }
}

impl PartialEq for ExactEfe {
    /// Equal options (the cache is not part of the value).
    fn eq(&self, other: &Self) -> bool {
        self.options == other.options
    }
}

impl Eq for ExactEfe {}

impl PolicyEvaluator<DiscreteModel> for ExactEfe {
    type Policy = DiscretePolicy;

    fn evaluate(
        &self,
        model: &DiscreteModel,
        belief: &MeanField<Categorical>,
        policy: &DiscretePolicy,
        _stream: u64,
    ) -> Result<Efe> {
        let mut v = self.evaluate_all(model, belief, std::slice::from_ref(policy))?;
        Ok(v.remove(0))
    }

    /// One shared pass over the whole set (prefix and belief caching), with the cached
    /// model tables (see the type's docs).
    fn evaluate_all(
        &self,
        model: &DiscreteModel,
        belief: &MeanField<Categorical>,
        policies: &[DiscretePolicy],
    ) -> Result<Vec<Efe>> {
        let (tables, set) = self.prepared(model, policies)?;
        EfeEvaluator::with_tables(model, tables).evaluate(&belief_to_vecs(belief), &set)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::GenerativeModel;
    use crate::inference::discrete::learning::{Experience, LearningOptions, learn};
    use crate::inference::discrete::one_hot;
    use crate::pymdp::BenchCase;
    use std::path::Path;

    /// Shared prefixes, content dedup of predicted beliefs (the grid's commuting moves and
    /// walls) and the one-factor step cache must give exactly what evaluating each policy
    /// on its own gives.
    #[test]
    fn shared_evaluation_equals_policy_by_policy() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bench");
        for name in ["grid5x5", "tmaze"] {
            let case = BenchCase::load(&dir, name).unwrap();
            let qs = case.infer_states().unwrap();
            let ev = case.evaluator().unwrap();
            let all = ev.evaluate(&qs, &case.policies).unwrap();
            let nested = case.policies.to_nested();
            for (p, want) in nested.iter().zip(&all) {
                let one =
                    Policies::from_list(std::slice::from_ref(p), &case.model.num_controls).unwrap();
                assert_eq!(ev.evaluate(&qs, &one).unwrap()[0], *want, "{name} {p:?}");
            }
        }
    }

    #[test]
    fn cached_tables_follow_model_option_and_policy_changes() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bench");
        let mut m = BenchCase::load(&dir, "tmaze").unwrap().model;
        m.pa = Some(m.a.iter().map(|a| a.map(|x| 2.0 * x + 0.5)).collect());
        let opts = EfeOptions {
            use_param_info_gain: true,
            ..EfeOptions::default()
        };
        let pols = DiscretePolicy::enumerate(&m, 2).unwrap();
        let belief = m.prior();
        let fresh = |m: &DiscreteModel, o: EfeOptions, p: &[DiscretePolicy]| {
            ExactEfe::new(o).evaluate_all(m, &belief, p).unwrap()
        };
        let mut cached = ExactEfe::new(opts);
        let g0 = cached.evaluate_all(&m, &belief, &pols).unwrap();
        assert_eq!(g0, fresh(&m, opts, &pols));
        assert_eq!(cached.evaluate_all(&m, &belief, &pols).unwrap(), g0);
        // one step of Dirichlet learning changes pA and A: the cache must follow
        let qs = vec![belief_to_vecs(&belief)];
        let obs = vec![one_hot(&m, &[1, 0, 1]).unwrap()];
        let exp = Experience {
            qs: &qs,
            obs: &obs,
            actions: &[],
        };
        learn(&mut m, exp, &LearningOptions::default()).unwrap();
        let g1 = cached.evaluate_all(&m, &belief, &pols).unwrap();
        assert_ne!(g1, g0);
        assert_eq!(g1, fresh(&m, opts, &pols));
        // only C changes
        m.c[0].data_mut()[1] += 1.0;
        let g2 = cached.evaluate_all(&m, &belief, &pols).unwrap();
        assert_ne!(g2, g1);
        assert_eq!(g2, fresh(&m, opts, &pols));
        // options and the policy list
        cached.options.use_states_info_gain = false;
        let o2 = cached.options;
        assert_eq!(
            cached.evaluate_all(&m, &belief, &pols).unwrap(),
            fresh(&m, o2, &pols)
        );
        let short = DiscretePolicy::enumerate(&m, 1).unwrap();
        let g3 = cached.evaluate_all(&m, &belief, &short).unwrap();
        assert_eq!(g3, fresh(&m, o2, &short));
        // a clone starts from the cache and gives the same numbers
        assert_eq!(
            cached.clone().evaluate_all(&m, &belief, &short).unwrap(),
            g3
        );
        assert_eq!(cached, ExactEfe::new(o2));
    }
}
