//! Expected free energy of policies (pymdp 1.0.4 `control.compute_neg_efe_policy`).
//!
//! **Sign convention.** actinf's `G` is the expected free energy, to be *minimised*.
//! pymdp's `neg_efe` (which pymdp's docs also call "G") is its negative. The ledger keeps
//! both: [`EfeLedger::neg_efe`] is pymdp's number and [`EfeLedger::efe`] = `−neg_efe`.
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
//! `neg_efe(π) = Σ_t [use_utility·U_t + use_states_info_gain·IG_t + use_param_info_gain·(PA_t + PB_t)]`.
//!
//! **Identities** (per policy, summed over t; tested):
//! * `IG = H[qo] − Amb`, `R = −H[qo] − Σ qo · ln softmax(C)`, hence
//!   `R + Amb = −Σ qo·ln softmax(C) − IG`;
//! * with [`UtilityForm::LogSoftmax`]: `R + Amb = −U − IG` exactly (risk + ambiguity is the
//!   `−utility − information gain` view of the state part of the EFE);
//! * with [`UtilityForm::Raw`]: `R + Amb = −U − IG + Σ_{t,m} logsumexp(C[m][t])`
//!   ([`EfeLedger::log_partition`]), a policy-independent constant, so both views give the
//!   same policy posterior.
//!
//! Evaluation shares work between policies: predicted beliefs are cached per factor and
//! action history (the policy tree: policies in pymdp's mixed-radix order share prefixes,
//! and `qs` after step `t` is computed once per distinct prefix), modalities with the same
//! `A_dependencies` are stacked and contracted together, pre-contracted with the last
//! dependency's belief once per belief (`tables.rs`), and consecutive policies reuse
//! their common prefix's ledger. Cost is roughly the number of distinct action prefixes
//! times one register-blocked contraction and one vectorised entropy per modality group,
//! with no per-policy allocation. The model-dependent tables are built once per model
//! ([`EfeEvaluator::new`]) and shared; [`ExactEfe`](super::adapter::ExactEfe) caches them
//! across calls and rebuilds them when the model changes.

use super::policies::Policies;
use super::tables::EfeTables;
use crate::error::{Error, Result};
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::tensor::{contract_leading, contract_trailing, dot};
use crate::inference::discrete::EPS;
use crate::math::entropy_and_dots;
use std::collections::HashMap;
use std::sync::Arc;

/// How expected utility is computed from `C`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UtilityForm {
    /// `qo · C` (pymdp 1.x default).
    #[default]
    Raw,
    /// `qo · ln softmax(C)` (so that risk + ambiguity = −utility − information gain).
    LogSoftmax,
}

/// Which parameter-information-gain expression to use (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ParamInfoGainForm {
    /// pymdp 1.0.4: Dirichlet KL weights contracted with the marginals `qo ⊗ qs`.
    #[default]
    Pymdp,
    /// Expected Dirichlet KL under the joint predictive `A[o, s] q(s)`.
    Exact,
}

/// Which terms enter `neg_efe` and in which form (defaults equal pymdp 1.x's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EfeOptions {
    /// Include expected utility (default true).
    pub use_utility: bool,
    /// Include state information gain (default true).
    pub use_states_info_gain: bool,
    /// Include parameter information gain (default false; needs `pA` or `pB`).
    pub use_param_info_gain: bool,
    /// Utility form (default raw `qo · C`).
    pub utility: UtilityForm,
    /// Parameter-information-gain form (default pymdp's).
    pub param_info_gain: ParamInfoGainForm,
}

impl Default for EfeOptions {
    fn default() -> Self {
        Self {
            use_utility: true,
            use_states_info_gain: true,
            use_param_info_gain: false,
            utility: UtilityForm::Raw,
            param_info_gain: ParamInfoGainForm::Pymdp,
        }
    }
}

/// Every term of one policy's expected free energy, summed over its horizon. All terms are
/// computed whatever the `use_*` flags say; only [`EfeLedger::neg_efe`] applies them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EfeLedger {
    /// Expected utility `Σ qo · C` (or `Σ qo · ln softmax C`).
    pub utility: f64,
    /// State information gain `Σ (H[qo] − ambiguity)` (≥ 0).
    pub state_info_gain: f64,
    /// Parameter information gain about `A` (0 without `pA`).
    pub param_info_gain_a: f64,
    /// Parameter information gain about `B` (0 without `pB`).
    pub param_info_gain_b: f64,
    /// Risk `Σ KL[qo ‖ softmax C]`.
    pub risk: f64,
    /// Ambiguity `Σ E_qs[H(A)]`.
    pub ambiguity: f64,
    /// `Σ_{t,m} logsumexp(C[m][t])`, the constant linking raw utility to risk.
    pub log_partition: f64,
    /// pymdp's score: the flag-weighted `utility + state_info_gain + param_info_gain`.
    pub neg_efe: f64,
}

impl EfeLedger {
    /// The expected free energy `G = −neg_efe` (to be minimised).
    pub fn efe(&self) -> f64 {
        -self.neg_efe
    }

    /// `param_info_gain_a + param_info_gain_b`.
    pub fn param_info_gain(&self) -> f64 {
        self.param_info_gain_a + self.param_info_gain_b
    }

    fn add_step(&self, s: &EfeLedger) -> EfeLedger {
        EfeLedger {
            utility: self.utility + s.utility,
            state_info_gain: self.state_info_gain + s.state_info_gain,
            param_info_gain_a: self.param_info_gain_a + s.param_info_gain_a,
            param_info_gain_b: self.param_info_gain_b + s.param_info_gain_b,
            risk: self.risk + s.risk,
            ambiguity: self.ambiguity + s.ambiguity,
            log_partition: self.log_partition + s.log_partition,
            neg_efe: self.neg_efe + s.neg_efe,
        }
    }
}

const NONE: u32 = u32::MAX;

/// Multiplicative hash of the bit patterns of a belief, four independent lanes (a key for
/// content dedup; equality is always confirmed by [`bits_eq`], so collisions only cost a
/// comparison).
fn bits_hash(x: &[f64]) -> u64 {
    const K: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut h = [1u64, 2, 3, 4];
    let mut chunks = x.chunks_exact(4);
    for c in &mut chunks {
        for (hi, v) in h.iter_mut().zip(c) {
            *hi = (*hi ^ v.to_bits()).wrapping_mul(K).rotate_left(29);
        }
    }
    for (hi, v) in h.iter_mut().zip(chunks.remainder()) {
        *hi = (*hi ^ v.to_bits()).wrapping_mul(K).rotate_left(29);
    }
    let m = (h[0] ^ h[1].rotate_left(17)) ^ (h[2].rotate_left(31) ^ h[3].rotate_left(47));
    m.wrapping_mul(K) ^ (m >> 32)
}

/// Hasher for keys that already are hashes ([`bits_hash`]): passes the `u64` through.
#[derive(Default)]
struct PassThrough(u64);

impl std::hash::Hasher for PassThrough {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) ^ u64::from(b);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}

type HashKeyed<V> = HashMap<u64, V, std::hash::BuildHasherDefault<PassThrough>>;

/// Bitwise equality (identical beliefs give identical predictions).
fn bits_eq(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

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
    /// invariant; [`ExactEfe`](super::adapter::ExactEfe) checks it).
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

    /// Evaluates every policy at the current marginals `qs`.
    ///
    /// # Errors
    /// [`Error::Shape`] when `qs` or the policies do not fit the model,
    /// [`Error::OutOfRange`] for actions outside `num_controls`.
    pub fn evaluate(&self, qs: &[Vec<f64>], policies: &Policies) -> Result<Vec<EfeLedger>> {
        let model = self.model;
        let nf = model.num_factors();
        crate::inference::discrete::fpi::validate_prior(model, qs)?;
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
        let tab = &*self.tables;
        let horizon = policies.horizon();
        let ng = tab.groups.len();
        // belief arenas: beliefs[f][id·n..(id+1)·n] is predicted belief `id` of factor f
        let mut beliefs: Vec<Vec<f64>> = qs.to_vec();
        let mut pb_vals: Vec<Vec<[f64; 2]>> = vec![vec![[0.0, 0.0]]; nf];
        let own_only: Vec<bool> = (0..nf).map(|f| model.b_dependencies[f] == [f]).collect();
        // own-only factors: child of (parent id, u) at children[f][id · num_controls + u]
        let mut children: Vec<Vec<u32>> =
            (0..nf).map(|f| vec![NONE; model.num_controls[f]]).collect();
        // other factors: keyed by [parent ids of the dependencies…, u]
        let mut child_map: Vec<HashMap<Vec<u32>, u32>> = vec![HashMap::new(); nf];
        let mut key: Vec<u32> = Vec::new();
        // arena capacity hint: at most min(P, Π controls) new beliefs per step and factor
        for f in 0..nf {
            let nc = model.num_controls[f];
            let (mut width, mut nodes) = (1usize, 0usize);
            for _ in 0..horizon {
                width = width.saturating_mul(nc).min(policies.len());
                nodes += width;
            }
            beliefs[f].reserve(nodes * model.num_states[f]);
            children[f].reserve(nodes * nc);
            pb_vals[f].reserve(nodes);
        }
        // partial contractions of each group's stacked A over its last dependency, keyed
        // by belief id
        let mut partial_idx: Vec<Vec<u32>> = vec![Vec::new(); ng];
        let mut partial_data: Vec<Vec<f64>> = vec![Vec::new(); ng];
        let partial_len: Vec<usize> = tab.groups.iter().map(|g| g.op.width()).collect();
        let max_rows = tab.max_rows();
        let mut scratch = Vec::new();
        let mut next = Vec::new();
        let mut vals = vec![0.0; max_rows];
        let mut parent_buf: Vec<f64> = Vec::new();
        let mut shape: Vec<usize> = Vec::new();
        // Content dedup of predicted beliefs, off with pB (whose novelty term depends on
        // the edge (parent, u), not only on the predicted belief). seen[f]: hash → first id.
        let dedup = !tab.has_pb;
        let mut seen: Vec<HashKeyed<u32>> = vec![HashKeyed::default(); nf];
        if dedup {
            for (f, q) in qs.iter().enumerate() {
                seen[f].reserve(beliefs[f].capacity() / q.len().max(1));
                seen[f].insert(bits_hash(q), 0);
            }
        }
        let step_cache_on = dedup && nf == 1;
        let mut step_cache: Vec<Vec<Option<EfeLedger>>> = vec![Vec::new(); horizon];
        let mut ids = vec![vec![0u32; nf]; horizon + 1];
        let mut prefix = vec![EfeLedger::default(); horizon + 1];
        let mut out = Vec::with_capacity(policies.len());
        for p in 0..policies.len() {
            let t_start = if p == 0 {
                0
            } else {
                (0..horizon)
                    .find(|&t| policies.action(p, t) != policies.action(p - 1, t))
                    .unwrap_or(horizon)
            };
            for t in t_start..horizon {
                let u = policies.action(p, t);
                // predicted beliefs (ids[t] are the parents, ids[t+1] the children)
                let mut step = EfeLedger::default();
                let mut neg_pig = 0.0;
                let mut pb_p = 0.0;
                let mut pb_e = 0.0;
                for f in 0..nf {
                    let n = model.num_states[f];
                    let nc = model.num_controls[f];
                    let deps = &model.b_dependencies[f];
                    let existing = if own_only[f] {
                        children[f][ids[t][f] as usize * nc + u[f]]
                    } else {
                        key.clear();
                        key.extend(deps.iter().map(|&d| ids[t][d]));
                        key.push(u[f] as u32);
                        child_map[f].get(key.as_slice()).copied().unwrap_or(NONE)
                    };
                    let id = if existing != NONE {
                        existing
                    } else {
                        let rows = tab.rows_b[f];
                        if own_only[f] {
                            // leading-axis contraction of the transposed B[f][…, u]
                            let op = &tab.b_ops[f][u[f]];
                            let pid = ids[t][f] as usize;
                            let v = &mut vals[..op.width()];
                            op.apply(&beliefs[f][pid * n..(pid + 1) * n], v);
                        } else {
                            // contract the augmented B[f][…, u] with the parents' beliefs
                            parent_buf.clear();
                            for &d in deps {
                                let nd = model.num_states[d];
                                let start = ids[t][d] as usize * nd;
                                parent_buf.extend_from_slice(&beliefs[d][start..start + nd]);
                            }
                            let mut xs: Vec<&[f64]> = Vec::with_capacity(deps.len());
                            let mut rest = parent_buf.as_slice();
                            for &d in deps {
                                let (head, tail) = rest.split_at(model.num_states[d]);
                                xs.push(head);
                                rest = tail;
                            }
                            shape.clear();
                            shape.push(rows);
                            shape.extend(deps.iter().map(|&d| model.num_states[d]));
                            contract_trailing(
                                &tab.aug_b[f][u[f]],
                                &shape,
                                &xs,
                                &mut vals[..rows],
                                &mut scratch,
                            );
                        }
                        // content dedup: a prediction bitwise equal to a known belief
                        // (commuting deterministic moves, walls) reuses its id, hence its
                        // children, partial contractions and (one factor) step ledgers
                        let hash = if dedup { bits_hash(&vals[..n]) } else { 0 };
                        let merged = if dedup {
                            seen[f].get(&hash).copied().filter(|&c| {
                                let c = c as usize;
                                bits_eq(&beliefs[f][c * n..(c + 1) * n], &vals[..n])
                            })
                        } else {
                            None
                        };
                        let id = match merged {
                            Some(c) => c,
                            None => {
                                let new_id = (beliefs[f].len() / n) as u32;
                                beliefs[f].extend_from_slice(&vals[..n]);
                                let pv = if tab.has_pb {
                                    [dot(&vals[..n], &vals[n..2 * n]), vals[2 * n]]
                                } else {
                                    [0.0, 0.0]
                                };
                                pb_vals[f].push(pv);
                                children[f].extend(std::iter::repeat_n(NONE, nc));
                                if dedup {
                                    seen[f].entry(hash).or_insert(new_id);
                                }
                                new_id
                            }
                        };
                        if own_only[f] {
                            children[f][ids[t][f] as usize * nc + u[f]] = id;
                        } else {
                            child_map[f].insert(key.clone(), id);
                        }
                        id
                    };
                    ids[t + 1][f] = id;
                    let pv = pb_vals[f][id as usize];
                    pb_p += pv[0];
                    pb_e += pv[1];
                }
                // one factor: the step ledger is a function of (t, belief id)
                if step_cache_on {
                    let id = ids[t + 1][0] as usize;
                    if let Some(Some(l)) = step_cache[t].get(id) {
                        prefix[t + 1] = prefix[t].add_step(l);
                        continue;
                    }
                }
                // outcomes
                let mut info_gain = 0.0;
                let mut utility = 0.0;
                let mut pa_p = 0.0;
                let mut pa_e = 0.0;
                for (gi, g) in tab.groups.iter().enumerate() {
                    let deps = &g.deps;
                    let rows = g.rows;
                    let last = *deps.last().expect("non-empty deps");
                    let lid = ids[t + 1][last] as usize;
                    let plen = partial_len[gi];
                    if partial_idx[gi].len() <= lid {
                        partial_idx[gi].resize(lid + 1, NONE);
                    }
                    if partial_idx[gi][lid] == NONE {
                        let nl = model.num_states[last];
                        let q = &beliefs[last][lid * nl..(lid + 1) * nl];
                        let off = partial_data[gi].len();
                        partial_data[gi].resize(off + plen, 0.0);
                        g.op.apply(q, &mut partial_data[gi][off..off + plen]);
                        partial_idx[gi][lid] = (off / plen) as u32;
                    }
                    let off = partial_idx[gi][lid] as usize * plen;
                    let part = &partial_data[gi][off..off + plen];
                    let res: &[f64] = if deps.len() == 1 {
                        part
                    } else if deps.len() == 2 {
                        let d = deps[0];
                        let nd = model.num_states[d];
                        let i = ids[t + 1][d] as usize;
                        contract_leading(
                            part,
                            &beliefs[d][i * nd..(i + 1) * nd],
                            &mut vals[..rows],
                        );
                        &vals[..rows]
                    } else {
                        // `part` is [d_0, …, d_{k−2}, row]: contract the leading axes in turn
                        let others = &deps[..deps.len() - 1];
                        let mut len = plen;
                        scratch.clear();
                        scratch.extend_from_slice(part);
                        for &d in others {
                            let nd = model.num_states[d];
                            let i = ids[t + 1][d] as usize;
                            let q = &beliefs[d][i * nd..(i + 1) * nd];
                            len /= nd;
                            if len == rows {
                                contract_leading(&scratch, q, &mut vals[..rows]);
                            } else {
                                next.clear();
                                next.resize(len, 0.0);
                                contract_leading(&scratch, q, &mut next);
                                std::mem::swap(&mut scratch, &mut next);
                            }
                        }
                        &vals[..rows]
                    };
                    // the group's stacked outcomes (zero-padded blocks, see `tables`)
                    let qo = &res[..g.qo_len];
                    let amb: f64 = res[g.amb_off..g.amb_off + g.len].iter().sum();
                    let crow = g.c_row(t);
                    // one pass: Σ_m H[qo_m] (−Σ q ln max(q, ε), 0 ln 0 = 0) and both
                    // utilities (vectorised fdlibm log, ≤ 1 ulp from libm's)
                    let (h, u_raw, u_ls) = entropy_and_dots(qo, &g.c_raw[crow], &g.c_ls[crow], EPS);
                    info_gain += h - amb;
                    utility += match tab.opts.utility {
                        UtilityForm::Raw => u_raw,
                        UtilityForm::LogSoftmax => u_ls,
                    };
                    step.ambiguity += amb;
                    step.risk += -h - u_ls;
                    step.log_partition += g.c_lse[crow];
                    if tab.has_pa {
                        pa_p += dot(qo, &res[g.w_off..g.w_off + g.qo_len]);
                        pa_e += res[g.aw_off..g.aw_off + g.len].iter().sum::<f64>();
                    }
                }
                let (pa, pb) = match tab.opts.param_info_gain {
                    ParamInfoGainForm::Pymdp => (pa_p, pb_p),
                    ParamInfoGainForm::Exact => (pa_e, pb_e),
                };
                if tab.has_pa {
                    neg_pig += -pa;
                }
                if tab.has_pb {
                    neg_pig += -pb;
                }
                step.utility = utility;
                step.state_info_gain = info_gain;
                step.param_info_gain_a = pa;
                step.param_info_gain_b = pb;
                let ig_term = if tab.opts.use_states_info_gain {
                    info_gain
                } else {
                    0.0
                };
                let u_term = if tab.opts.use_utility { utility } else { 0.0 };
                let p_term = if tab.opts.use_param_info_gain {
                    neg_pig
                } else {
                    0.0
                };
                step.neg_efe = ig_term + u_term - p_term;
                if step_cache_on {
                    let id = ids[t + 1][0] as usize;
                    if step_cache[t].len() <= id {
                        step_cache[t].resize(id + 1, None);
                    }
                    step_cache[t][id] = Some(step);
                }
                prefix[t + 1] = prefix[t].add_step(&step);
            }
            out.push(prefix[horizon]);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::discrete::bench::BenchCase;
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
}
