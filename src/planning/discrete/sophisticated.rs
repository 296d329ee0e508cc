//! Sophisticated inference: recursive tree search over actions and outcomes
//! (Friston, Da Costa, Hafner, Hesp & Parr 2021, *Sophisticated inference*, Neural
//! Computation 33(3), eqs. 6–9; SPM's `spm_forwards`; pymdp's `planning/si`).
//!
//! Instead of scoring fixed action sequences, the agent asks "if I do `u` and then see
//! `o`, what will I believe, and what will I then do?". The expected free energy of an
//! action at a belief node `q(s_τ)` is
//!
//! `G(u_τ | q_τ) = G₁(u_τ | q_τ) + E_{q(o_{τ+1} | u_τ)} [ Σ_{u_{τ+1}} q(u_{τ+1} | o_{τ+1}) G(u_{τ+1} | q_{τ+1}) ]`
//!
//! where `G₁` is the one-step expected free energy (utility, state and parameter
//! information gain — the [`EfeEvaluator`] with a one-step policy), `q_{τ+1}` is the
//! Bayesian (FPI) posterior after observing `o_{τ+1}` from the predicted prior
//! `B(u_τ) q_τ`, and the next action is chosen by `q(u | o) = σ(−γ G(u | q_{τ+1}))`
//! ([`Aggregation::Softmax`], Friston et al. 2021 eq. 9) or by its `γ → ∞` limit, the
//! minimum ([`Aggregation::Min`], an expectimin tree).
//!
//! Every term of the ledger (the KL risk and the log partition included) is averaged with
//! the same weights, so each node's [`Efe`] ledger keeps the preference identity and both
//! decompositions consistent.
//!
//! [`SophisticatedEvaluator`] is the search as the generic [`PolicyEvaluator`] over
//! one-step [`DiscretePolicy`]s: each policy's `G` is its root branch.
//!
//! **Pruning.** The tree is cut three ways:
//! * *Occam's window over outcomes*: joint outcomes with predictive probability below
//!   [`SophisticatedOptions::outcome_threshold`] are not expanded (SPM and Friston et al.
//!   2021 use 1/16). Their (small) mass contributes no future EFE; with
//!   `renormalise_outcomes` the retained outcomes are re-weighted to sum to one instead.
//! * *Occam's window over actions*: below the root, actions with `q(u | o)` (from their
//!   one-step EFE) below [`SophisticatedOptions::action_threshold`] are not expanded; they
//!   keep their one-step ledger and receive [`SophisticatedOptions::prune_penalty`] nats
//!   in the aggregation (pymdp's `prune_penalty`), so they are effectively never chosen.
//! * *Node budget*: at most [`SophisticatedOptions::max_nodes`] belief nodes are created,
//!   in depth-first order (first action, first outcome first); once spent, remaining
//!   branches are leaves and [`SophisticatedTree::truncated`] is set.
//!
//! The predictive distribution over joint outcomes is the exact one under the mean-field
//! prior, `q(o) = Σ_s Π_m A_m(o_m | s) Π_f q(s_f)` ([`OutcomeDistribution::Joint`]) or,
//! as SPM, the product of the per-modality marginals
//! ([`OutcomeDistribution::ProductOfMarginals`]); they coincide for one modality.
//!
//! Complexity: `O(b^d)` nodes for branching factor `b = (#actions × #kept outcomes)` and
//! depth `d`, each costing one FPI and one one-step EFE evaluation of every action.
//!
//! ```
//! use actinf::generative::discrete::DiscreteModel;
//! use actinf::planning::discrete::sophisticated::{sophisticated_search, SophisticatedOptions};
//! // the agent sees where it is; action 1 moves to state 1, which it prefers
//! let m = DiscreteModel::from_json_str(r#"{
//!   "A": [[[1.0, 0.0], [0.0, 1.0]]],
//!   "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]],
//!   "C": [[0.0, 2.0]]}"#).unwrap();
//! let tree = sophisticated_search(&m, &[vec![1.0, 0.0]], &SophisticatedOptions::with_depth(3)).unwrap();
//! assert_eq!(tree.best_action(), &[1]);
//! // three steps of utility 2 (and no ambiguity): G = −6 (+ the constant C partition)
//! assert!((tree.root.branches[1].efe.utility - 6.0).abs() < 1e-9);
//! ```

use super::efe::EfeEvaluator;
use super::options::EfeOptions;
use super::policies::{DiscretePolicy, Policies};
use crate::belief::{Categorical, MeanField};
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::traits::belief_to_vecs;
use crate::inference::discrete::{FpiOptions, fpi, one_hot};
use crate::planning::{Efe, PolicyEvaluator};

/// How the next action is chosen inside the tree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aggregation {
    /// `q(u | o) = σ(−γ G(u))` (Friston et al. 2021, eq. 9).
    Softmax {
        /// Precision `γ` of the action posterior inside the tree.
        gamma: f64,
    },
    /// The minimum-`G` action (first on ties): an expectimin tree (`γ → ∞`).
    Min,
}

/// Which predictive distribution over joint outcomes weights the branches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutcomeDistribution {
    /// Exact under the mean-field state prior (default).
    #[default]
    Joint,
    /// Product of per-modality marginals `Π_m q(o_m)` (SPM `spm_forwards`).
    ProductOfMarginals,
}

/// Options of [`sophisticated_search`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SophisticatedOptions {
    /// Planning depth in steps (≥ 1); depth 1 is one-step policy enumeration.
    pub depth: usize,
    /// Maximum number of belief nodes (the root included).
    pub max_nodes: usize,
    /// Occam's window for outcomes: prune joint outcomes with probability below this.
    pub outcome_threshold: f64,
    /// Occam's window for actions below the root: an action is not expanded when its
    /// one-step probability `σ(−γ G₁)` (γ of the aggregation; γ = 1 under
    /// [`Aggregation::Min`]) is below this.
    pub action_threshold: f64,
    /// Nats added to the `G` of pruned actions when aggregating (pymdp: 512).
    pub prune_penalty: f64,
    /// Re-weight retained outcomes to sum to one.
    pub renormalise_outcomes: bool,
    /// Choice rule for subsequent actions.
    pub aggregation: Aggregation,
    /// Which EFE terms enter (pymdp's flags and forms).
    pub efe: EfeOptions,
    /// State inference at every node.
    pub fpi: FpiOptions,
    /// Outcome distribution used to weight branches.
    pub outcomes: OutcomeDistribution,
}

impl Default for SophisticatedOptions {
    /// Depth 3, 10⁵ nodes, Occam's windows of 1/16 (Friston et al. 2021), penalty 512,
    /// softmax with `γ = 16`, pymdp's default EFE terms and FPI.
    fn default() -> Self {
        Self {
            depth: 3,
            max_nodes: 100_000,
            outcome_threshold: 1.0 / 16.0,
            action_threshold: 1.0 / 16.0,
            prune_penalty: 512.0,
            renormalise_outcomes: false,
            aggregation: Aggregation::Softmax { gamma: 16.0 },
            efe: EfeOptions::default(),
            fpi: FpiOptions::default(),
            outcomes: OutcomeDistribution::Joint,
        }
    }
}

impl SophisticatedOptions {
    /// Defaults with the given depth.
    pub fn with_depth(depth: usize) -> Self {
        Self {
            depth,
            ..Self::default()
        }
    }

    /// No pruning at all: thresholds 0, unlimited nodes (for exact checks).
    pub fn exhaustive(depth: usize, aggregation: Aggregation) -> Self {
        Self {
            depth,
            max_nodes: usize::MAX,
            outcome_threshold: 0.0,
            action_threshold: 0.0,
            aggregation,
            ..Self::default()
        }
    }
}

/// One action at a belief node.
#[derive(Debug, Clone, PartialEq)]
pub struct SiBranch {
    /// The multi-action (one entry per factor).
    pub action: Vec<usize>,
    /// One-step ledger `G₁(u | q)`.
    pub immediate: Efe,
    /// Recursive ledger `G(u | q)` = immediate + expected future.
    pub efe: Efe,
    /// Whether the action was cut by the action window (not expanded).
    pub pruned: bool,
    /// The expanded outcomes (empty at the horizon, when pruned or out of budget).
    pub outcomes: Vec<SiOutcome>,
}

/// One outcome after an action.
#[derive(Debug, Clone, PartialEq)]
pub struct SiOutcome {
    /// Outcome index per modality.
    pub observation: Vec<usize>,
    /// Predictive probability (before any renormalisation).
    pub prob: f64,
    /// The belief node reached.
    pub node: SiNode,
}

/// A belief node of the search tree.
#[derive(Debug, Clone, PartialEq)]
pub struct SiNode {
    /// State marginals at this node.
    pub qs: Vec<Vec<f64>>,
    /// One branch per action, in pymdp's one-step enumeration order.
    pub branches: Vec<SiBranch>,
    /// `q(u)` over the branches by the aggregation rule (the node's action posterior).
    pub q_u: Vec<f64>,
    /// The node's expected ledger `Σ_u q(u) G(u)`.
    pub expected: Efe,
}

/// The result of [`sophisticated_search`].
#[derive(Debug, Clone, PartialEq)]
pub struct SophisticatedTree {
    /// The root node (at the current belief).
    pub root: SiNode,
    /// Belief nodes created (root included).
    pub nodes: usize,
    /// Whether the node budget cut the search.
    pub truncated: bool,
}

impl SophisticatedTree {
    /// `G(u)` of every root action (lower is better), penalties included.
    pub fn efe(&self) -> Vec<f64> {
        self.root.branches.iter().map(|b| b.efe.total()).collect()
    }

    /// The root action with the lowest `G` (first on ties).
    pub fn best_action(&self) -> &[usize] {
        let g = self.efe();
        let mut best = 0;
        for (i, v) in g.iter().enumerate() {
            if *v < g[best] {
                best = i;
            }
        }
        &self.root.branches[best].action
    }
}

struct Search<'a> {
    model: &'a DiscreteModel,
    opts: &'a SophisticatedOptions,
    evaluator: EfeEvaluator<'a>,
    actions: Policies,
    nodes: usize,
    truncated: bool,
}

impl Search<'_> {
    fn action_probs(&self, g: &[f64]) -> Vec<f64> {
        match self.opts.aggregation {
            Aggregation::Softmax { gamma } => {
                let mut x: Vec<f64> = g.iter().map(|v| -gamma * v).collect();
                crate::math::softmax_in_place(&mut x);
                x
            }
            Aggregation::Min => {
                let mut best = 0;
                for (i, v) in g.iter().enumerate() {
                    if *v < g[best] {
                        best = i;
                    }
                }
                let mut p = vec![0.0; g.len()];
                p[best] = 1.0;
                p
            }
        }
    }

    /// Joint outcomes with their predictive probabilities (all of them; pruning is the
    /// caller's).
    fn outcome_distribution(&self, qs: &[Vec<f64>]) -> Vec<(Vec<usize>, f64)> {
        let m = self.model;
        let nm = m.num_modalities();
        let radices = &m.num_obs;
        let total: usize = radices.iter().product();
        let mut probs = vec![0.0; total];
        match self.opts.outcomes {
            OutcomeDistribution::ProductOfMarginals => {
                let qo: Vec<Vec<f64>> = (0..nm).map(|g| predict_outcome(m, g, qs)).collect();
                for (k, p) in probs.iter_mut().enumerate() {
                    let o = unravel(k, radices);
                    *p = (0..nm).map(|g| qo[g][o[g]]).product();
                }
            }
            OutcomeDistribution::Joint => {
                let ns = &m.num_states;
                let nstates: usize = ns.iter().product();
                let mut col = vec![0.0; total];
                for sk in 0..nstates {
                    let s = unravel(sk, ns);
                    let w: f64 = (0..ns.len()).map(|f| qs[f][s[f]]).product();
                    if w == 0.0 {
                        continue;
                    }
                    // p(o | s) = Π_m A_m[o_m, s_deps]
                    let lik: Vec<Vec<f64>> = (0..nm)
                        .map(|g| {
                            let a = &m.a[g];
                            let inner = a.len() / m.num_obs[g];
                            let mut off = 0;
                            for (&d, st) in m.a_dependencies[g].iter().zip(&a.strides()[1..]) {
                                off += s[d] * st;
                            }
                            (0..m.num_obs[g])
                                .map(|o| a.data()[o * inner + off])
                                .collect()
                        })
                        .collect();
                    for (k, c) in col.iter_mut().enumerate() {
                        let o = unravel(k, radices);
                        *c = (0..nm).map(|g| lik[g][o[g]]).product();
                    }
                    for (p, c) in probs.iter_mut().zip(&col) {
                        *p += w * c;
                    }
                }
            }
        }
        probs
            .into_iter()
            .enumerate()
            .map(|(k, p)| (unravel(k, radices), p))
            .collect()
    }

    fn node(&mut self, qs: Vec<Vec<f64>>, depth: usize, is_root: bool) -> Result<SiNode> {
        self.nodes += 1;
        let immediate = self.evaluator.evaluate(&qs, &self.actions)?;
        let g1: Vec<f64> = immediate.iter().map(Efe::total).collect();
        // the action window uses one-step probabilities (softmax with the tree's γ, or
        // γ = 1 for Min, where only the best survives otherwise)
        let p1 = match self.opts.aggregation {
            Aggregation::Softmax { .. } => self.action_probs(&g1),
            Aggregation::Min => {
                let mut x: Vec<f64> = g1.iter().map(|v| -v).collect();
                crate::math::softmax_in_place(&mut x);
                x
            }
        };
        let mut branches = Vec::with_capacity(self.actions.len());
        for (a, imm) in immediate.iter().enumerate() {
            let action = self.actions.action(a, 0).to_vec();
            let pruned = !is_root && p1[a] < self.opts.action_threshold;
            let mut efe = *imm;
            let mut outcomes = Vec::new();
            if depth > 1 && !pruned {
                let prior = self.model.predict_states(&qs, &action);
                let dist = self.outcome_distribution(&prior);
                let kept: Vec<(Vec<usize>, f64)> = dist
                    .into_iter()
                    .filter(|(_, p)| *p > 0.0 && *p >= self.opts.outcome_threshold)
                    .collect();
                let mass: f64 = kept.iter().map(|(_, p)| p).sum();
                for (o, p) in kept {
                    if self.nodes >= self.opts.max_nodes {
                        self.truncated = true;
                        break;
                    }
                    let obs = one_hot(self.model, &o)?;
                    let post = fpi(self.model, &obs, &prior, &self.opts.fpi)?;
                    let child = self.node(post.belief, depth - 1, false)?;
                    let w = if self.opts.renormalise_outcomes {
                        p / mass
                    } else {
                        p
                    };
                    efe.accumulate(&child.expected.scaled(w));
                    outcomes.push(SiOutcome {
                        observation: o,
                        prob: p,
                        node: child,
                    });
                }
            }
            branches.push(SiBranch {
                action,
                immediate: *imm,
                efe,
                pruned,
                outcomes,
            });
        }
        let g: Vec<f64> = branches
            .iter()
            .map(|b| {
                b.efe.total()
                    + if b.pruned {
                        self.opts.prune_penalty
                    } else {
                        0.0
                    }
            })
            .collect();
        let q_u = self.action_probs(&g);
        let mut expected = Efe {
            terms: self.opts.efe.terms(),
            ..Efe::default()
        };
        for (b, &q) in branches.iter().zip(&q_u) {
            if q > 0.0 {
                expected.accumulate(&b.efe.scaled(q));
            }
        }
        Ok(SiNode {
            qs,
            branches,
            q_u,
            expected,
        })
    }
}

/// `q(o_m) = A_m · Π_{d ∈ A_deps[m]} q(s_d)`.
fn predict_outcome(m: &DiscreteModel, g: usize, qs: &[Vec<f64>]) -> Vec<f64> {
    let xs: Vec<&[f64]> = m.a_dependencies[g]
        .iter()
        .map(|&d| qs[d].as_slice())
        .collect();
    let mut out = vec![0.0; m.num_obs[g]];
    let mut scratch = Vec::new();
    crate::generative::discrete::tensor::contract_trailing(
        m.a[g].data(),
        m.a[g].shape(),
        &xs,
        &mut out,
        &mut scratch,
    );
    out
}

/// Mixed-radix digits of `k` (last digit fastest).
fn unravel(mut k: usize, radices: &[usize]) -> Vec<usize> {
    let mut d = vec![0; radices.len()];
    for i in (0..radices.len()).rev() {
        d[i] = k % radices[i];
        k /= radices[i];
    }
    d
}

/// Runs the sophisticated-inference tree search from the marginals `qs`.
///
/// Returns the whole tree with a ledger at every branch; [`SophisticatedTree::efe`] and
/// [`SophisticatedTree::best_action`] summarise the root.
///
/// # Errors
/// [`Error::Config`] for depth 0, `max_nodes` 0 or a negative/NaN threshold or γ;
/// shape errors for `qs`; as [`EfeEvaluator::new`] for the EFE options.
pub fn sophisticated_search(
    model: &DiscreteModel,
    qs: &[Vec<f64>],
    opts: &SophisticatedOptions,
) -> Result<SophisticatedTree> {
    if opts.depth == 0 || opts.max_nodes == 0 {
        return Err(Error::Config(format!(
            "sophisticated search needs depth ≥ 1 and max_nodes ≥ 1 (got {} and {})",
            opts.depth, opts.max_nodes
        )));
    }
    for (name, v) in [
        ("outcome_threshold", opts.outcome_threshold),
        ("action_threshold", opts.action_threshold),
        ("prune_penalty", opts.prune_penalty),
    ] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(Error::InvalidValue {
                what: format!("sophisticated {name}"),
                index: "-".into(),
                value: format!("{v}"),
                reason: "must be finite and ≥ 0".into(),
            });
        }
    }
    if let Aggregation::Softmax { gamma } = opts.aggregation
        && !(gamma >= 0.0 && gamma.is_finite())
    {
        return Err(Error::InvalidValue {
            what: "sophisticated gamma".into(),
            index: "-".into(),
            value: format!("{gamma}"),
            reason: "must be finite and ≥ 0".into(),
        });
    }
    model.validate_prior(qs)?;
    let mut search = Search {
        model,
        opts,
        evaluator: EfeEvaluator::new(model, opts.efe)?,
        actions: Policies::enumerate(&model.num_controls, 1)?,
        nodes: 0,
        truncated: false,
    };
    let root = search.node(qs.to_vec(), opts.depth, true)?;
    Ok(SophisticatedTree {
        root,
        nodes: search.nodes,
        truncated: search.truncated,
    })
}

/// Sophisticated inference as a policy evaluator over one-step policies: one tree from the
/// belief per [`PolicyEvaluator::evaluate_all`] call.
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

    /// One tree from `belief`; each policy's ledger is the recursive `G(u | q)` of the root
    /// branch of its action (policies must be one step long: the tree chooses later actions
    /// itself).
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
