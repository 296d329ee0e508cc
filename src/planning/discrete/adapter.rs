//! Discrete policy evaluators behind the generic [`PolicyEvaluator`] trait, for the
//! [`Agent`](crate::agent::Agent) loop and [`Planner`](crate::planning::Planner).
//!
//! * [`ExactEfe`]: pymdp's closed-form EFE of whole action sequences
//!   ([`EfeEvaluator`]); `evaluate_all` evaluates the whole set in one shared pass.
//! * [`SophisticatedEvaluator`]: the tree search of [`super::sophisticated`]; policies are
//!   one-step ([`DiscretePolicy::single`]) and `evaluate_all` runs one tree.
//!
//! The `G` of both is actinf's (lower is better), `= −neg_efe` of pymdp.
//!
//! ```
//! use actinf::generative::GenerativeModel;
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::planning::PolicyEvaluator;
//! use actinf::planning::discrete::adapter::{DiscretePolicy, ExactEfe};
//! let m = DiscreteModel::from_json_str(r#"{
//!   "A": [[[1.0, 0.0], [0.0, 1.0]]],
//!   "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]],
//!   "C": [[0.0, 2.0]]}"#).unwrap();
//! let pols = DiscretePolicy::enumerate(&m, 1).unwrap();
//! let g = ExactEfe::default().evaluate_all(&m, &m.prior(), &pols).unwrap();
//! assert!(g[1].total() < g[0].total());
//! ```

use super::efe::{EfeEvaluator, EfeOptions};
use super::policies::Policies;
use super::sophisticated::{SophisticatedOptions, ledger_to_efe, sophisticated_search};
use super::tables::EfeTables;
use crate::belief::{Categorical, MeanField};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::belief_to_vecs;
use crate::planning::{Efe, Policy, PolicyEvaluator};
use std::sync::{Arc, Mutex};

/// A discrete policy: `[t][factor]` actions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DiscretePolicy(pub Vec<Vec<usize>>);

impl DiscretePolicy {
    /// A one-step policy.
    pub fn single(action: Vec<usize>) -> Self {
        Self(vec![action])
    }

    /// Every policy of length `len` in pymdp's enumeration order.
    ///
    /// # Errors
    /// As [`Policies::enumerate`].
    pub fn enumerate(model: &DiscreteModel, len: usize) -> Result<Vec<Self>> {
        Ok(Policies::enumerate(&model.num_controls, len)?
            .to_nested()
            .into_iter()
            .map(Self)
            .collect())
    }
}

impl Policy for DiscretePolicy {
    type Action = Vec<usize>;
    fn first_action(&self) -> Vec<usize> {
        self.0[0].clone()
    }
    fn horizon(&self) -> usize {
        self.0.len()
    }
}

fn policy_set(model: &DiscreteModel, policies: &[DiscretePolicy]) -> Result<Policies> {
    let nested: Vec<Vec<Vec<usize>>> = policies.iter().map(|p| p.0.clone()).collect();
    Policies::from_list(&nested, &model.num_controls)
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

/// pymdp's expected free energy of whole policies ([`EfeEvaluator`]), for the generic
/// [`Planner`](crate::planning::Planner) and [`Agent`](crate::agent::Agent).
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
                let s = Arc::new(policy_set(model, policies)?);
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
        let ledgers =
            EfeEvaluator::with_tables(model, tables).evaluate(&belief_to_vecs(belief), &set)?;
        Ok(ledgers
            .iter()
            .map(|l| ledger_to_efe(l, &self.options))
            .collect())
    }
}

/// Sophisticated inference as a policy evaluator over one-step policies.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SophisticatedEvaluator {
    /// Depth, pruning, aggregation, EFE and FPI options.
    pub options: SophisticatedOptions,
}

impl PolicyEvaluator<DiscreteModel> for SophisticatedEvaluator {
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

    /// One tree from `belief`; each policy's value is the root branch of its first
    /// action (policies must be one step long: the tree chooses later actions itself).
    fn evaluate_all(
        &self,
        model: &DiscreteModel,
        belief: &MeanField<Categorical>,
        policies: &[DiscretePolicy],
    ) -> Result<Vec<Efe>> {
        if let Some((i, p)) = policies.iter().enumerate().find(|(_, p)| p.0.len() != 1) {
            return Err(Error::Config(format!(
                "sophisticated inference scores one-step policies; policy {i} has {} steps",
                p.0.len()
            )));
        }
        let tree = sophisticated_search(model, &belief_to_vecs(belief), &self.options)?;
        policies
            .iter()
            .enumerate()
            .map(|(i, p)| {
                model.check_action(&format!("policy {i}"), &p.0[0])?;
                tree.root
                    .branches
                    .iter()
                    .find(|b| b.action == p.0[0])
                    .map(|b| b.efe)
                    .ok_or_else(|| Error::Config(format!("policy {i}: action not in the tree")))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::GenerativeModel;
    use crate::inference::discrete::learning::{Experience, LearningOptions, learn};
    use crate::inference::discrete::one_hot;
    use crate::planning::discrete::bench::BenchCase;
    use std::path::Path;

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
