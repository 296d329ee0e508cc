//! The shared-prefix rollout behind [`EfeEvaluator::evaluate`](super::EfeEvaluator::evaluate):
//! every policy's EFE terms at once, over flat belief arenas.
//!
//! Predicted beliefs are cached per factor and action history (the policy tree: policies
//! in pymdp's mixed-radix order share prefixes, and `qs` after step `t` is computed once
//! per distinct prefix), deduplicated by content when no `pB` is present (a prediction
//! bitwise equal to a known belief reuses its id), and each modality group's stacked
//! likelihood is pre-contracted with the belief of its last dependency once per belief.
//! Consecutive policies reuse their common prefix's sums; with one factor and no `pB` the
//! step terms are cached per (step, belief). No allocation per policy. The terms are turned
//! into the generic [`Efe`] once per policy, at the end.

use super::options::{ParamInfoGainForm, UtilityForm};
use super::policies::Policies;
use super::tables::EfeTables;
use crate::generative::discrete::DiscreteModel;
use crate::generative::discrete::stable::EPS;
use crate::generative::discrete::tensor::{contract_leading, contract_trailing, dot};
use crate::math::entropy_and_dots;
use crate::planning::{Efe, EfeTerms};
use std::collections::HashMap;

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

/// The EFE terms of one step, or their sum over a prefix of steps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Terms {
    utility: f64,
    state_info_gain: f64,
    novelty_a: f64,
    novelty_b: f64,
    risk: f64,
    ambiguity: f64,
    log_partition: f64,
}

impl Terms {
    fn add(&self, s: &Terms) -> Terms {
        Terms {
            utility: self.utility + s.utility,
            state_info_gain: self.state_info_gain + s.state_info_gain,
            novelty_a: self.novelty_a + s.novelty_a,
            novelty_b: self.novelty_b + s.novelty_b,
            risk: self.risk + s.risk,
            ambiguity: self.ambiguity + s.ambiguity,
            log_partition: self.log_partition + s.log_partition,
        }
    }

    /// The generic ledger (`log_partition` only for raw utility, where it links the
    /// utility to the KL risk).
    fn to_efe(self, terms: EfeTerms, utility: UtilityForm) -> Efe {
        Efe {
            utility: self.utility,
            state_info_gain: self.state_info_gain,
            novelty: self.novelty_a + self.novelty_b,
            risk: self.risk,
            ambiguity: self.ambiguity,
            log_partition: match utility {
                UtilityForm::Raw => self.log_partition,
                UtilityForm::LogSoftmax => 0.0,
            },
            terms,
            std_error: None,
        }
    }
}

/// The arenas and scratch buffers of one evaluation.
struct Rollout<'a> {
    model: &'a DiscreteModel,
    tab: &'a EfeTables,
    /// `beliefs[f][id·n..(id+1)·n]` is predicted belief `id` of factor `f`.
    beliefs: Vec<Vec<f64>>,
    /// Per belief: the pymdp and exact `pB` novelty of the edge that created it.
    pb_vals: Vec<Vec<[f64; 2]>>,
    own_only: Vec<bool>,
    /// Own-only factors: child of (parent id, u) at `children[f][id · num_controls + u]`.
    children: Vec<Vec<u32>>,
    /// Other factors: keyed by `[parent ids of the dependencies…, u]`.
    child_map: Vec<HashMap<Vec<u32>, u32>>,
    key: Vec<u32>,
    /// Partial contractions of each group's stacked `A` over its last dependency, by id.
    partial_idx: Vec<Vec<u32>>,
    partial_data: Vec<Vec<f64>>,
    partial_len: Vec<usize>,
    scratch: Vec<f64>,
    next: Vec<f64>,
    vals: Vec<f64>,
    parent_buf: Vec<f64>,
    shape: Vec<usize>,
    /// Content dedup of predicted beliefs, off with `pB` (whose novelty depends on the edge
    /// (parent, u), not only on the predicted belief). `seen[f]`: hash → first id.
    dedup: bool,
    seen: Vec<HashKeyed<u32>>,
    step_cache_on: bool,
    step_cache: Vec<Vec<Option<Terms>>>,
    /// `ids[t][f]`: the belief of factor `f` after `t` steps of the current policy.
    ids: Vec<Vec<u32>>,
    prefix: Vec<Terms>,
}

impl<'a> Rollout<'a> {
    fn new(
        model: &'a DiscreteModel,
        tab: &'a EfeTables,
        qs: &[Vec<f64>],
        policies: &Policies,
    ) -> Self {
        let nf = model.num_factors();
        let ng = tab.groups.len();
        let horizon = policies.horizon();
        let mut beliefs: Vec<Vec<f64>> = qs.to_vec();
        let mut pb_vals: Vec<Vec<[f64; 2]>> = vec![vec![[0.0, 0.0]]; nf];
        let mut children: Vec<Vec<u32>> =
            (0..nf).map(|f| vec![NONE; model.num_controls[f]]).collect();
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
        let dedup = !tab.has_pb;
        let mut seen: Vec<HashKeyed<u32>> = vec![HashKeyed::default(); nf];
        if dedup {
            for (f, q) in qs.iter().enumerate() {
                seen[f].reserve(beliefs[f].capacity() / q.len().max(1));
                seen[f].insert(bits_hash(q), 0);
            }
        }
        Self {
            model,
            tab,
            beliefs,
            pb_vals,
            own_only: (0..nf).map(|f| model.b_dependencies[f] == [f]).collect(),
            children,
            child_map: vec![HashMap::new(); nf],
            key: Vec::new(),
            partial_idx: vec![Vec::new(); ng],
            partial_data: vec![Vec::new(); ng],
            partial_len: tab.groups.iter().map(|g| g.op.width()).collect(),
            scratch: Vec::new(),
            next: Vec::new(),
            vals: vec![0.0; tab.max_rows()],
            parent_buf: Vec::new(),
            shape: Vec::new(),
            dedup,
            seen,
            step_cache_on: dedup && nf == 1,
            step_cache: vec![Vec::new(); horizon],
            ids: vec![vec![0u32; nf]; horizon + 1],
            prefix: vec![Terms::default(); horizon + 1],
        }
    }

    /// Every policy's ledger, in order.
    fn run(mut self, policies: &Policies) -> Vec<Efe> {
        let horizon = policies.horizon();
        let (terms, form) = (self.tab.opts.terms(), self.tab.opts.utility);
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
                let step = self.step(t, policies.action(p, t));
                self.prefix[t + 1] = self.prefix[t].add(&step);
            }
            out.push(self.prefix[horizon].to_efe(terms, form));
        }
        out
    }

    /// The terms of step `t` under the multi-action `u` (`ids[t]` are the parents; sets
    /// `ids[t + 1]`).
    fn step(&mut self, t: usize, u: &[usize]) -> Terms {
        let (mut pb_p, mut pb_e) = (0.0, 0.0);
        for f in 0..self.model.num_factors() {
            let id = self.child(f, t, u);
            self.ids[t + 1][f] = id;
            let pv = self.pb_vals[f][id as usize];
            pb_p += pv[0];
            pb_e += pv[1];
        }
        // one factor: the step terms are a function of (t, belief id)
        if self.step_cache_on {
            let id = self.ids[t + 1][0] as usize;
            if let Some(Some(l)) = self.step_cache[t].get(id) {
                return *l;
            }
        }
        let mut step = self.outcomes(t);
        step.novelty_b = match self.tab.opts.param_info_gain {
            ParamInfoGainForm::Pymdp => pb_p,
            ParamInfoGainForm::Exact => pb_e,
        };
        if self.step_cache_on {
            let id = self.ids[t + 1][0] as usize;
            if self.step_cache[t].len() <= id {
                self.step_cache[t].resize(id + 1, None);
            }
            self.step_cache[t][id] = Some(step);
        }
        step
    }

    /// The id of factor `f`'s predicted belief after step `t` under `u`: a known child of
    /// the parents, or a new prediction (deduplicated by content when enabled).
    fn child(&mut self, f: usize, t: usize, u: &[usize]) -> u32 {
        let model = self.model;
        let nc = model.num_controls[f];
        let existing = if self.own_only[f] {
            self.children[f][self.ids[t][f] as usize * nc + u[f]]
        } else {
            self.key.clear();
            let ids = &self.ids[t];
            self.key
                .extend(model.b_dependencies[f].iter().map(|&d| ids[d]));
            self.key.push(u[f] as u32);
            self.child_map[f]
                .get(self.key.as_slice())
                .copied()
                .unwrap_or(NONE)
        };
        if existing != NONE {
            return existing;
        }
        self.predict_into_vals(f, t, u);
        let id = self.intern(f);
        if self.own_only[f] {
            self.children[f][self.ids[t][f] as usize * nc + u[f]] = id;
        } else {
            self.child_map[f].insert(self.key.clone(), id);
        }
        id
    }

    /// Writes `B[f][…, u_f] · Π q_parents` (and, with `pB`, its novelty rows) to `vals`.
    fn predict_into_vals(&mut self, f: usize, t: usize, u: &[usize]) {
        let (model, tab) = (self.model, self.tab);
        let n = model.num_states[f];
        if self.own_only[f] {
            // leading-axis contraction of the transposed B[f][…, u]
            let op = &tab.b_ops[f][u[f]];
            let pid = self.ids[t][f] as usize;
            let v = &mut self.vals[..op.width()];
            op.apply(&self.beliefs[f][pid * n..(pid + 1) * n], v);
            return;
        }
        // contract the augmented B[f][…, u] with the parents' beliefs
        let deps = &model.b_dependencies[f];
        let rows = tab.rows_b[f];
        self.parent_buf.clear();
        for &d in deps {
            let nd = model.num_states[d];
            let start = self.ids[t][d] as usize * nd;
            self.parent_buf
                .extend_from_slice(&self.beliefs[d][start..start + nd]);
        }
        let mut xs: Vec<&[f64]> = Vec::with_capacity(deps.len());
        let mut rest = self.parent_buf.as_slice();
        for &d in deps {
            let (head, tail) = rest.split_at(model.num_states[d]);
            xs.push(head);
            rest = tail;
        }
        self.shape.clear();
        self.shape.push(rows);
        self.shape.extend(deps.iter().map(|&d| model.num_states[d]));
        contract_trailing(
            &tab.aug_b[f][u[f]],
            &self.shape,
            &xs,
            &mut self.vals[..rows],
            &mut self.scratch,
        );
    }

    /// The id of the prediction in `vals`: a bitwise-equal known belief (content dedup:
    /// commuting deterministic moves, walls; it shares its children, partial contractions
    /// and step terms) or a new arena entry.
    fn intern(&mut self, f: usize) -> u32 {
        let n = self.model.num_states[f];
        let vals = &self.vals[..n];
        let hash = if self.dedup { bits_hash(vals) } else { 0 };
        if self.dedup {
            let beliefs = &self.beliefs[f];
            let known = self.seen[f]
                .get(&hash)
                .copied()
                .filter(|&c| bits_eq(&beliefs[c as usize * n..(c as usize + 1) * n], vals));
            if let Some(c) = known {
                return c;
            }
        }
        let new_id = (self.beliefs[f].len() / n) as u32;
        self.beliefs[f].extend_from_slice(vals);
        let pv = if self.tab.has_pb {
            [dot(vals, &self.vals[n..2 * n]), self.vals[2 * n]]
        } else {
            [0.0, 0.0]
        };
        self.pb_vals[f].push(pv);
        let nc = self.model.num_controls[f];
        self.children[f].extend(std::iter::repeat_n(NONE, nc));
        if self.dedup {
            self.seen[f].entry(hash).or_insert(new_id);
        }
        new_id
    }

    /// The outcome terms of step `t` (beliefs `ids[t + 1]`): utility, information gain,
    /// risk, ambiguity, log partition and the `pA` novelty, one group at a time.
    fn outcomes(&mut self, t: usize) -> Terms {
        let tab = self.tab;
        let mut step = Terms::default();
        let (mut info_gain, mut utility, mut pa_p, mut pa_e) = (0.0, 0.0, 0.0, 0.0);
        for (gi, g) in tab.groups.iter().enumerate() {
            let res = self.group_rows(gi, t);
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
        step.utility = utility;
        step.state_info_gain = info_gain;
        step.novelty_a = match tab.opts.param_info_gain {
            ParamInfoGainForm::Pymdp => pa_p,
            ParamInfoGainForm::Exact => pa_e,
        };
        step
    }

    /// Group `gi`'s stacked rows `[qo | ambiguity | W·q | Σ A⊙W]` at the beliefs
    /// `ids[t + 1]`: the cached partial contraction over the last dependency, contracted
    /// with the beliefs of the others.
    fn group_rows(&mut self, gi: usize, t: usize) -> &[f64] {
        let (model, tab) = (self.model, self.tab);
        let g = &tab.groups[gi];
        let deps = &g.deps;
        let rows = g.rows;
        let last = *deps.last().expect("non-empty deps");
        let lid = self.ids[t + 1][last] as usize;
        let plen = self.partial_len[gi];
        if self.partial_idx[gi].len() <= lid {
            self.partial_idx[gi].resize(lid + 1, NONE);
        }
        if self.partial_idx[gi][lid] == NONE {
            let nl = model.num_states[last];
            let q = &self.beliefs[last][lid * nl..(lid + 1) * nl];
            let off = self.partial_data[gi].len();
            self.partial_data[gi].resize(off + plen, 0.0);
            g.op.apply(q, &mut self.partial_data[gi][off..off + plen]);
            self.partial_idx[gi][lid] = (off / plen) as u32;
        }
        let off = self.partial_idx[gi][lid] as usize * plen;
        let part = &self.partial_data[gi][off..off + plen];
        if deps.len() == 1 {
            return part;
        }
        let ids = &self.ids[t + 1];
        if deps.len() == 2 {
            let d = deps[0];
            let nd = model.num_states[d];
            let i = ids[d] as usize;
            contract_leading(
                part,
                &self.beliefs[d][i * nd..(i + 1) * nd],
                &mut self.vals[..rows],
            );
            return &self.vals[..rows];
        }
        // `part` is [d_0, …, d_{k−2}, row]: contract the leading axes in turn
        let mut len = plen;
        self.scratch.clear();
        self.scratch.extend_from_slice(part);
        for &d in &deps[..deps.len() - 1] {
            let nd = model.num_states[d];
            let i = ids[d] as usize;
            let q = &self.beliefs[d][i * nd..(i + 1) * nd];
            len /= nd;
            if len == rows {
                contract_leading(&self.scratch, q, &mut self.vals[..rows]);
            } else {
                self.next.clear();
                self.next.resize(len, 0.0);
                contract_leading(&self.scratch, q, &mut self.next);
                std::mem::swap(&mut self.scratch, &mut self.next);
            }
        }
        &self.vals[..rows]
    }
}

/// Every policy's [`Efe`] at the marginals `qs` (see the module docs).
///
/// Internal invariants: `qs` and `policies` fit the model the tables were built from
/// (checked by [`EfeEvaluator::evaluate`](super::EfeEvaluator::evaluate)).
pub(crate) fn evaluate(
    model: &DiscreteModel,
    tab: &EfeTables,
    qs: &[Vec<f64>],
    policies: &Policies,
) -> Vec<Efe> {
    Rollout::new(model, tab, qs, policies).run(policies)
}
