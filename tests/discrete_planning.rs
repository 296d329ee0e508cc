//! Discrete planning against brute force: every EFE ledger term, both decompositions,
//! policy enumeration order, the policy posterior and action selection.
//!
//! The novelty about `A` and about `B` are checked one at a time by evaluating the model
//! with only `pA` or only `pB` (the ledger's `novelty` is their sum).
#![allow(clippy::needless_range_loop)] // brute-force reference loops index explicitly

use actinf::Error;
use actinf::generative::discrete::{DiscreteModel, ModelSpec, Tensor};
use actinf::math::digamma;
use actinf::planning::ActionSelection;
use actinf::planning::discrete::{
    EfeEvaluator, EfeOptions, ParamInfoGainForm, Policies, UtilityForm,
};
use actinf::pymdp::{
    SamplingMode, action_marginals, infer_policies, neg_efe, precision_weighted, replay_value,
    sample_action,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

fn random_stochastic(shape: Vec<usize>, rng: &mut ChaCha8Rng) -> Tensor {
    let n0 = shape[0];
    let mut t = Tensor::zeros(shape);
    let inner = t.len() / n0;
    let d = t.data_mut();
    for j in 0..inner {
        let col: Vec<f64> = (0..n0).map(|_| rng.random::<f64>() + 0.05).collect();
        let s: f64 = col.iter().sum();
        for (o, v) in col.iter().enumerate() {
            d[o * inner + j] = v / s;
        }
    }
    t
}

fn random_positive(shape: Vec<usize>, rng: &mut ChaCha8Rng) -> Tensor {
    let mut t = Tensor::zeros(shape);
    t.data_mut()
        .iter_mut()
        .for_each(|x| *x = 0.2 + 3.0 * rng.random::<f64>());
    t
}

/// Two factors (3 and 2 states), factor 1's transition depends on both factors,
/// modality 0 on both factors (time-indexed C), modality 1 on factor 1; pA (with a
/// structural zero) and pB.
fn coupled_model(rng: &mut ChaCha8Rng) -> DiscreteModel {
    let a = vec![
        random_stochastic(vec![4, 3, 2], rng),
        random_stochastic(vec![3, 2], rng),
    ];
    let b = vec![
        random_stochastic(vec![3, 3, 2], rng),
        random_stochastic(vec![2, 3, 2, 3], rng),
    ];
    let mut pa = vec![
        random_positive(vec![4, 3, 2], rng),
        random_positive(vec![3, 2], rng),
    ];
    pa[0].set(&[1, 2, 0], 0.0);
    let pb = vec![
        random_positive(vec![3, 3, 2], rng),
        random_positive(vec![2, 3, 2, 3], rng),
    ];
    let c0 = Tensor::new(
        vec![2, 4],
        (0..8).map(|_| 3.0 * rng.random::<f64>() - 1.5).collect(),
    )
    .unwrap();
    let c1 = Tensor::new(vec![3], vec![0.5, -1.0, 2.0]).unwrap();
    DiscreteModel::new(ModelSpec {
        a,
        b,
        c: Some(vec![c0, c1]),
        pa: Some(pa),
        pb: Some(pb),
        a_dependencies: Some(vec![vec![0, 1], vec![1]]),
        b_dependencies: Some(vec![vec![0], vec![0, 1]]),
        ..Default::default()
    })
    .unwrap()
}

fn kl_w(a: &[f64], o: usize) -> f64 {
    // KL[Dir(a + e_o) || Dir(a)] for one column `a`, 0 for a structural zero
    if a[o] == 0.0 {
        return 0.0;
    }
    let a0: f64 = a.iter().map(|x| x.max(f64::EPSILON)).sum();
    a0.ln() - a[o].ln() + digamma(a[o] + 1.0) - digamma(a0 + 1.0)
}

fn xlnx(x: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x * x.ln() }
}

#[derive(Default, Debug)]
struct Brute {
    utility_raw: f64,
    utility_ls: f64,
    ig: f64,
    risk: f64,
    amb: f64,
    pa_pymdp: f64,
    pa_exact: f64,
    pb_pymdp: f64,
    pb_exact: f64,
    lse: f64,
}

/// Straight-line per-policy rollout with explicit loops over joint states.
fn brute_force(m: &DiscreteModel, q0: &[Vec<f64>], policy: &[Vec<usize>]) -> Brute {
    let pa = m.pa.as_ref().unwrap();
    let pb = m.pb.as_ref().unwrap();
    let mut q = q0.to_vec();
    let mut r = Brute::default();
    for (t, u) in policy.iter().enumerate() {
        // factor 0: B0[s', s0, u0]; factor 1: B1[s', s0, s1, u1]
        let mut n0 = vec![0.0; 3];
        let mut n1 = vec![0.0; 2];
        for sp in 0..3 {
            for s0 in 0..3 {
                n0[sp] += m.b[0].get(&[sp, s0, u[0]]) * q[0][s0];
                let col: Vec<f64> = (0..3).map(|x| pb[0].get(&[x, s0, u[0]])).collect();
                let w = kl_w(&col, sp) * q[0][s0];
                r.pb_exact += m.b[0].get(&[sp, s0, u[0]]) * w;
            }
        }
        for sp in 0..2 {
            for s0 in 0..3 {
                for s1 in 0..2 {
                    let p = q[0][s0] * q[1][s1];
                    n1[sp] += m.b[1].get(&[sp, s0, s1, u[1]]) * p;
                    let col: Vec<f64> = (0..2).map(|x| pb[1].get(&[x, s0, s1, u[1]])).collect();
                    r.pb_exact += m.b[1].get(&[sp, s0, s1, u[1]]) * kl_w(&col, sp) * p;
                }
            }
        }
        // pymdp form for B: q_next · (W · q_prev)
        for sp in 0..3 {
            let wq: f64 = (0..3)
                .map(|s0| {
                    kl_w(
                        &(0..3)
                            .map(|x| pb[0].get(&[x, s0, u[0]]))
                            .collect::<Vec<_>>(),
                        sp,
                    ) * q[0][s0]
                })
                .sum();
            r.pb_pymdp += n0[sp] * wq;
        }
        for sp in 0..2 {
            let mut wq = 0.0;
            for s0 in 0..3 {
                for s1 in 0..2 {
                    wq += kl_w(
                        &(0..2)
                            .map(|x| pb[1].get(&[x, s0, s1, u[1]]))
                            .collect::<Vec<_>>(),
                        sp,
                    ) * q[0][s0]
                        * q[1][s1];
                }
            }
            r.pb_pymdp += n1[sp] * wq;
        }
        q = vec![n0, n1];
        // modality 0 over (s0, s1), modality 1 over s1
        let mut qo0 = vec![0.0; 4];
        let mut amb = 0.0;
        for s0 in 0..3 {
            for s1 in 0..2 {
                let p = q[0][s0] * q[1][s1];
                let col: Vec<f64> = (0..4).map(|o| m.a[0].get(&[o, s0, s1])).collect();
                let pcol: Vec<f64> = (0..4).map(|o| pa[0].get(&[o, s0, s1])).collect();
                for o in 0..4 {
                    qo0[o] += col[o] * p;
                    r.pa_exact += col[o] * kl_w(&pcol, o) * p;
                }
                amb -= p * col.iter().map(|&x| xlnx(x)).sum::<f64>();
            }
        }
        for o in 0..4 {
            let mut wq = 0.0;
            for s0 in 0..3 {
                for s1 in 0..2 {
                    wq += kl_w(
                        &(0..4).map(|x| pa[0].get(&[x, s0, s1])).collect::<Vec<_>>(),
                        o,
                    ) * q[0][s0]
                        * q[1][s1];
                }
            }
            r.pa_pymdp += qo0[o] * wq;
        }
        let mut qo1 = vec![0.0; 3];
        for s1 in 0..2 {
            let col: Vec<f64> = (0..3).map(|o| m.a[1].get(&[o, s1])).collect();
            let pcol: Vec<f64> = (0..3).map(|o| pa[1].get(&[o, s1])).collect();
            for o in 0..3 {
                qo1[o] += col[o] * q[1][s1];
                r.pa_exact += col[o] * kl_w(&pcol, o) * q[1][s1];
            }
            amb -= q[1][s1] * col.iter().map(|&x| xlnx(x)).sum::<f64>();
        }
        for o in 0..3 {
            let wq: f64 = (0..2)
                .map(|s1| {
                    kl_w(&(0..3).map(|x| pa[1].get(&[x, s1])).collect::<Vec<_>>(), o) * q[1][s1]
                })
                .sum();
            r.pa_pymdp += qo1[o] * wq;
        }
        r.amb += amb;
        for (qo, c) in [
            (&qo0, m.c[0].data()[t * 4..t * 4 + 4].to_vec()),
            (&qo1, m.c[1].data().to_vec()),
        ] {
            let lse = c.iter().map(|x| x.exp()).sum::<f64>().ln();
            let h: f64 = -qo.iter().map(|&x| xlnx(x)).sum::<f64>();
            r.ig += h;
            r.utility_raw += qo.iter().zip(&c).map(|(a, b)| a * b).sum::<f64>();
            r.utility_ls += qo.iter().zip(&c).map(|(a, b)| a * (b - lse)).sum::<f64>();
            r.risk += qo
                .iter()
                .zip(&c)
                .map(|(&a, &b)| {
                    if a == 0.0 {
                        0.0
                    } else {
                        a * (a.ln() - (b - lse))
                    }
                })
                .sum::<f64>();
            r.lse += lse;
        }
        r.ig -= amb;
    }
    r
}

#[test]
fn efe_ledger_matches_brute_force_and_both_views_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let m = coupled_model(&mut rng);
    let pa_only = DiscreteModel {
        pb: None,
        ..m.clone()
    };
    let pb_only = DiscreteModel {
        pa: None,
        ..m.clone()
    };
    let q0 = vec![vec![0.2, 0.5, 0.3], vec![0.6, 0.4]];
    let pols = Policies::enumerate(&m.num_controls, 2).unwrap();
    assert_eq!(pols.len(), 36);
    for utility in [UtilityForm::Raw, UtilityForm::LogSoftmax] {
        for form in [ParamInfoGainForm::Pymdp, ParamInfoGainForm::Exact] {
            let opts = EfeOptions {
                use_utility: true,
                use_states_info_gain: true,
                use_param_info_gain: true,
                utility,
                param_info_gain: form,
            };
            let ev = EfeEvaluator::new(&m, opts).unwrap();
            let ledgers = ev.evaluate(&q0, &pols).unwrap();
            let a_only = EfeEvaluator::new(&pa_only, opts).unwrap();
            let a_only = a_only.evaluate(&q0, &pols).unwrap();
            let b_only = EfeEvaluator::new(&pb_only, opts).unwrap();
            let b_only = b_only.evaluate(&q0, &pols).unwrap();
            for (p, l) in ledgers.iter().enumerate() {
                let nested = &pols.to_nested()[p];
                let b = brute_force(&m, &q0, nested);
                let u = if utility == UtilityForm::Raw {
                    b.utility_raw
                } else {
                    b.utility_ls
                };
                let (pa, pb) = if form == ParamInfoGainForm::Pymdp {
                    (b.pa_pymdp, b.pb_pymdp)
                } else {
                    (b.pa_exact, b.pb_exact)
                };
                let close = |x: f64, y: f64| (x - y).abs() < 1e-12;
                assert!(
                    close(l.utility, u),
                    "policy {p}: utility {} vs {u}",
                    l.utility
                );
                assert!(close(l.state_info_gain, b.ig), "policy {p}: ig");
                assert!(close(l.ambiguity, b.amb), "policy {p}: ambiguity");
                assert!(close(l.risk, b.risk), "policy {p}: risk");
                assert!(
                    close(a_only[p].novelty, pa),
                    "policy {p}: pA {} vs {pa}",
                    a_only[p].novelty
                );
                assert!(
                    close(b_only[p].novelty, pb),
                    "policy {p}: pB {} vs {pb}",
                    b_only[p].novelty
                );
                assert!(close(l.novelty, pa + pb), "policy {p}: novelty");
                let lse = if utility == UtilityForm::Raw {
                    b.lse
                } else {
                    0.0
                };
                assert!(close(l.log_partition, lse));
                assert!(close(l.neg_efe(), u + b.ig + pa + pb));
                assert!(close(l.total(), -(u + b.ig + pa + pb)));
                l.check_consistency(1e-12).unwrap();
                // the risk + ambiguity view of the state part of G
                let rhs = -l.utility - l.state_info_gain + lse;
                assert!(
                    close(l.risk + l.ambiguity, rhs),
                    "policy {p}: risk+ambiguity {} vs {rhs}",
                    l.risk + l.ambiguity
                );
                assert!(
                    l.state_info_gain >= -1e-12
                        && a_only[p].novelty >= 0.0
                        && b_only[p].novelty >= 0.0
                        && l.risk >= -1e-12
                );
            }
        }
    }
}

#[test]
fn explicit_lists_in_any_order_give_the_same_ledgers() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let m = coupled_model(&mut rng);
    let q0 = vec![vec![0.1, 0.1, 0.8], vec![0.5, 0.5]];
    let all = Policies::enumerate(&m.num_controls, 2).unwrap();
    let mut nested = all.to_nested();
    nested.reverse();
    nested.swap(3, 17);
    let shuffled = Policies::from_list(&nested, &m.num_controls).unwrap();
    let ev = EfeEvaluator::new(
        &m,
        EfeOptions {
            use_param_info_gain: true,
            ..Default::default()
        },
    )
    .unwrap();
    let a = ev.evaluate(&q0, &all).unwrap();
    let b = ev.evaluate(&q0, &shuffled).unwrap();
    for (i, pol) in nested.iter().enumerate() {
        let j = all.to_nested().iter().position(|x| x == pol).unwrap();
        assert!((a[j].neg_efe() - b[i].neg_efe()).abs() < 1e-14);
        assert!((a[j].risk - b[i].risk).abs() < 1e-14);
    }
}

#[test]
fn exact_and_pymdp_novelty_coincide_for_certain_states_only() {
    // one factor, A = E[pA], B = E[pB], deterministic B for action 0
    let pa = Tensor::new(vec![2, 3], vec![3.0, 1.0, 0.5, 1.0, 2.0, 1.5]).unwrap();
    let a = Tensor::new(
        vec![2, 3],
        vec![0.75, 1.0 / 3.0, 0.25, 0.25, 2.0 / 3.0, 0.75],
    )
    .unwrap();
    let mut bd = vec![0.0; 18];
    let mut pbd = vec![0.0; 18];
    for s in 0..3 {
        // action 0: stay (deterministic); action 1: a random-ish mixing matrix
        bd[(s * 3 + s) * 2] = 1.0;
        pbd[(s * 3 + s) * 2] = 4.0;
        for sp in 0..3 {
            let w = 1.0 + ((sp + 2 * s) % 3) as f64;
            pbd[(sp * 3 + s) * 2 + 1] = w;
        }
    }
    for s in 0..3 {
        let col: f64 = (0..3).map(|sp| pbd[(sp * 3 + s) * 2 + 1]).sum();
        for sp in 0..3 {
            bd[(sp * 3 + s) * 2 + 1] = pbd[(sp * 3 + s) * 2 + 1] / col;
        }
    }
    // structural zeros of pB[.., 0] stay zero, so the masked weights only see the diagonal
    let m = DiscreteModel::new(ModelSpec {
        a: vec![a],
        b: vec![Tensor::new(vec![3, 3, 2], bd).unwrap()],
        pa: Some(vec![pa]),
        pb: Some(vec![Tensor::new(vec![3, 3, 2], pbd).unwrap()]),
        ..Default::default()
    })
    .unwrap();
    let pols = Policies::enumerate(&m.num_controls, 1).unwrap();
    let opts = |f| EfeOptions {
        use_param_info_gain: true,
        param_info_gain: f,
        ..Default::default()
    };
    // novelty about A (model with pA only) or about B (pB only), per policy
    let pa_only = DiscreteModel {
        pb: None,
        ..m.clone()
    };
    let pb_only = DiscreteModel {
        pa: None,
        ..m.clone()
    };
    let novelty = |m: &DiscreteModel, f, q: &[Vec<f64>]| -> Vec<f64> {
        let ev = EfeEvaluator::new(m, opts(f)).unwrap();
        ev.evaluate(q, &pols)
            .unwrap()
            .iter()
            .map(|e| e.novelty)
            .collect()
    };
    let (pymdp, exact) = (ParamInfoGainForm::Pymdp, ParamInfoGainForm::Exact);
    let certain = vec![vec![0.0, 1.0, 0.0]];
    let (pa_p, pa_e) = (
        novelty(&pa_only, pymdp, &certain),
        novelty(&pa_only, exact, &certain),
    );
    let (pb_p, pb_e) = (
        novelty(&pb_only, pymdp, &certain),
        novelty(&pb_only, exact, &certain),
    );
    // action 0 keeps the state certain: both A and B terms coincide
    assert!((pa_p[0] - pa_e[0]).abs() < 1e-14);
    assert!((pb_p[0] - pb_e[0]).abs() < 1e-14);
    // action 1: the previous state is certain, so the B terms coincide, the A terms do not
    assert!((pb_p[1] - pb_e[1]).abs() < 1e-14);
    assert!((pa_p[1] - pa_e[1]).abs() > 1e-4);
    // uncertain beliefs: they differ in general
    let vague = vec![vec![0.3, 0.3, 0.4]];
    let (pb_p, pb_e) = (
        novelty(&pb_only, pymdp, &vague),
        novelty(&pb_only, exact, &vague),
    );
    assert!((pb_p[1] - pb_e[1]).abs() > 1e-4);
    // needs pA or pB
    let bare = DiscreteModel::new(ModelSpec {
        a: m.a.clone(),
        b: m.b.clone(),
        ..Default::default()
    })
    .unwrap();
    assert!(matches!(
        EfeEvaluator::new(&bare, opts(ParamInfoGainForm::Exact)),
        Err(Error::Config(_))
    ));
}

#[test]
fn enumeration_is_pymdp_mixed_radix_order() {
    let nc = [2usize, 1, 3];
    let p = Policies::enumerate(&nc, 2).unwrap();
    assert_eq!(p.len(), 36);
    // itertools.product over (t0f0, t0f1, t0f2, t1f0, t1f1, t1f2), last fastest
    let radix = [2usize, 1, 3, 2, 1, 3];
    for i in 0..36 {
        let mut rem = i;
        let mut digits = [0usize; 6];
        for k in (0..6).rev() {
            digits[k] = rem % radix[k];
            rem /= radix[k];
        }
        assert_eq!(p.policy(i), &digits, "policy {i}");
        assert_eq!(p.action(i, 1), &digits[3..]);
    }
    assert!(Policies::enumerate(&nc, 0).is_err());
    let e = Policies::from_list(&[vec![vec![0, 0, 3]]], &nc).unwrap_err();
    assert!(e.to_string().contains("policies[0][0][2]"), "{e}");
    assert!(
        Policies::from_list(
            &[vec![vec![0, 0, 1]], vec![vec![0, 0, 1], vec![1, 0, 0]]],
            &nc
        )
        .is_err()
    );
}

#[test]
fn posterior_marginals_and_selection() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    let m = coupled_model(&mut rng);
    let q0 = vec![vec![0.2, 0.5, 0.3], vec![0.6, 0.4]];
    let pols = Policies::enumerate(&m.num_controls, 1).unwrap();
    let post = infer_policies(&m, &q0, &pols, EfeOptions::default(), 2.5).unwrap();
    // q_pi = softmax(gamma * neg_efe + ln(1/N))
    let z: f64 = neg_efe(&post).iter().map(|g| (2.5 * g).exp()).sum();
    for (q, g) in post.q_pi.iter().zip(&neg_efe(&post)) {
        assert!((q - (2.5 * g).exp() / z).abs() < 1e-14);
    }
    let marg = action_marginals(&post.q_pi, &pols, &m.num_controls);
    assert!((marg[0].iter().sum::<f64>() - 1.0).abs() < 1e-14 && marg[1].len() == 3);
    let mut r = ChaCha8Rng::seed_from_u64(1);
    let full = sample_action(
        &post.q_pi,
        &pols,
        &m.num_controls,
        SamplingMode::Full,
        ActionSelection::Deterministic,
        &mut r,
    )
    .unwrap();
    let best = (0..pols.len())
        .max_by(|&a, &b| post.q_pi[a].partial_cmp(&post.q_pi[b]).unwrap())
        .unwrap();
    assert_eq!(full, pols.action(best, 0));
    let mg = sample_action(
        &post.q_pi,
        &pols,
        &m.num_controls,
        SamplingMode::Marginal,
        ActionSelection::Deterministic,
        &mut r,
    )
    .unwrap();
    for f in 0..2 {
        assert!(marg[f].iter().all(|&x| x <= marg[f][mg[f]]));
    }
    // ties resolve to the first maximum
    let flat = vec![1.0 / 6.0; 6];
    assert_eq!(
        sample_action(
            &flat,
            &pols,
            &m.num_controls,
            SamplingMode::Full,
            ActionSelection::Deterministic,
            &mut r
        )
        .unwrap(),
        vec![0, 0]
    );
    // stochastic: seeded, reproducible, with the precision-weighted frequencies
    let draw = |seed: u64, mode| {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        (0..20_000)
            .map(|_| {
                sample_action(
                    &post.q_pi,
                    &pols,
                    &m.num_controls,
                    mode,
                    ActionSelection::Stochastic { alpha: 3.0 },
                    &mut r,
                )
                .unwrap()
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(draw(5, SamplingMode::Full), draw(5, SamplingMode::Full));
    let d = draw(6, SamplingMode::Full);
    let probs = precision_weighted(&post.q_pi, 3.0);
    for (p, &pr) in probs.iter().enumerate() {
        let freq = d
            .iter()
            .filter(|a| a.as_slice() == pols.action(p, 0))
            .count() as f64
            / d.len() as f64;
        assert!((freq - pr).abs() < 0.015, "policy {p}: {freq} vs {pr}");
    }
    let d = draw(7, SamplingMode::Marginal);
    let pm = precision_weighted(&marg[1], 3.0);
    for (u, &pr) in pm.iter().enumerate() {
        let freq = d.iter().filter(|a| a[1] == u).count() as f64 / d.len() as f64;
        assert!((freq - pr).abs() < 0.015);
    }
}

fn tiny_replay() -> serde_json::Value {
    json!({
        "model": {"A": [[[0.9, 0.2], [0.1, 0.8]]], "B": [[[[1.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [0.0, 1.0]]]], "C": [[0.0, 1.0]]},
        "params": {"policy_len": 2, "gamma": 2.0},
        "observations": [[0], [1], [[0.3, 0.7]]],
        "actions": [[1], [0]]
    })
}

#[test]
fn replay_runs_and_rejects_bad_input_with_named_errors() {
    let out = replay_value(&tiny_replay()).unwrap();
    assert_eq!(out["steps"].as_array().unwrap().len(), 3);
    assert_eq!(out["policies"].as_array().unwrap().len(), 4);
    let q: f64 = out["steps"][2]["q_pi"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .sum();
    assert!((q - 1.0).abs() < 1e-12);
    let e = out["steps"][0]["efe"][3].clone();
    assert!((e["efe"].as_f64().unwrap() + e["neg_efe"].as_f64().unwrap()).abs() < 1e-15);

    let mut bad = tiny_replay();
    bad["actions"][1][0] = json!(2);
    let err = replay_value(&bad).unwrap_err();
    assert!(
        matches!(
            err,
            Error::OutOfRange {
                index: 2,
                bound: 2,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("actions[1][0]"), "{err}");
    let mut bad = tiny_replay();
    bad["observations"][1][0] = json!(5);
    assert!(
        replay_value(&bad)
            .unwrap_err()
            .to_string()
            .contains("observations[1][0]")
    );
    let mut bad = tiny_replay();
    bad["actions"] = json!([[1]]);
    assert!(matches!(replay_value(&bad), Err(Error::Shape { .. })));
    let mut bad = tiny_replay();
    bad["model"]["E"] = json!([0.5, 0.5]);
    assert!(replay_value(&bad).unwrap_err().to_string().contains("E"));
    let mut bad = tiny_replay();
    bad["params"]["inference"] = json!({"algo": "bp"});
    assert!(matches!(replay_value(&bad), Err(Error::Parse { .. })));
    let mut bad = tiny_replay();
    bad["params"]["policies"] = json!([[[0]], [[2]]]);
    assert!(
        replay_value(&bad)
            .unwrap_err()
            .to_string()
            .contains("policies[1][0][0]")
    );
}
