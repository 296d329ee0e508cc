//! Unit tests of Dirichlet learning and precision inference.

use super::*;

fn model() -> DiscreteModel {
    DiscreteModel::from_json_str(
        r#"{"A": [[[0.8, 0.0], [0.2, 1.0]]],
            "B": [[[[0.9, 0.5], [0.0, 0.5]], [[0.1, 0.5], [1.0, 0.5]]]],
            "pA": [[[4.0, 0.0], [1.0, 2.0]]],
            "pB": [[[[9.0, 1.0], [0.0, 0.0]], [[1.0, 1.0], [2.0, 1.0]]]],
            "pD": [[2.0, 0.0]], "D": [[1.0, 0.0]]}"#,
    )
    .unwrap()
}

#[test]
fn structural_zeros_and_forgetting() {
    let m = model();
    let qs = vec![vec![vec![0.5, 0.5]], vec![vec![0.25, 0.75]]];
    let obs = vec![vec![vec![1.0, 0.0]], vec![vec![0.0, 1.0]]];
    let masked = DirichletOptions {
        learning_rate: 2.0,
        retention: 0.5,
        keep_structural_zeros: true,
    };
    let pa = update_pa(&m, &qs, &obs, &masked).unwrap();
    // pA[0] = [[4, 0], [1, 2]]; counts o⊗q: t0 → row 0 += [.5, .5]; t1 → row 1 += [.25, .75]
    let want = [
        0.5 * 4.0 + 2.0 * 0.5,
        0.0,
        0.5 * 1.0 + 2.0 * 0.25,
        0.5 * 2.0 + 2.0 * 0.75,
    ];
    for (a, b) in pa[0].data().iter().zip(want) {
        assert!((a - b).abs() < 1e-15, "{a} vs {b}");
    }
    let unmasked = DirichletOptions::with_rate(1.0);
    let pa = update_pa(&m, &qs, &obs, &unmasked).unwrap();
    assert!((pa[0].get(&[0, 1]) - 0.5).abs() < 1e-15);
    // B: one transition 0→1 under u = 1; pB[s', s, u]
    let pb = update_pb(&m, &qs, &[vec![1]], &masked).unwrap();
    let q0 = [0.5, 0.5];
    let q1 = [0.25, 0.75];
    let orig = m.pb.as_ref().unwrap()[0].clone();
    for (s1, &x1) in q1.iter().enumerate() {
        for (s0, &x0) in q0.iter().enumerate() {
            for u in 0..2 {
                let p = orig.get(&[s1, s0, u]);
                let inc = if u == 1 && p > 0.0 {
                    2.0 * x1 * x0
                } else {
                    0.0
                };
                assert!((pb[0].get(&[s1, s0, u]) - (0.5 * p + inc)).abs() < 1e-15);
            }
        }
    }
    assert_eq!(pb[0].get(&[0, 1, 1]), 0.0);
    // too few actions is a typed error
    assert!(update_pb(&m, &qs, &[], &masked).is_err());
    assert!(update_pb(&m, &qs, &[vec![2]], &masked).is_err());
}

#[test]
fn learn_in_place_keeps_the_model_valid() {
    let mut m = model();
    let qs = vec![vec![vec![0.9, 0.1]], vec![vec![0.2, 0.8]]];
    let obs = vec![vec![vec![1.0, 0.0]], vec![vec![0.0, 1.0]]];
    let opts = LearningOptions::default();
    learn(
        &mut m,
        Experience {
            qs: &qs,
            obs: &obs,
            actions: &[vec![1]],
        },
        &opts,
    )
    .unwrap();
    m.validate().unwrap();
    assert_eq!(m.pd.as_ref().unwrap()[0], vec![2.9, 0.0]);
    assert!((m.d[0][0] - 1.0).abs() < 1e-12);
    // bad learning rate is a typed error
    let bad = DirichletOptions::with_rate(f64::NAN);
    assert!(update_pa(&m, &qs, &obs, &bad).is_err());
}

#[test]
fn habits_accumulate_policy_posteriors() {
    let e = update_habits(
        &[1.0, 1.0, 2.0],
        &[0.5, 0.25, 0.25],
        &DirichletOptions::with_rate(2.0),
    )
    .unwrap();
    assert_eq!(e, vec![2.0, 1.5, 2.5]);
    let h = habits_from_counts(&e);
    assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    assert!(update_habits(&[1.0], &[0.5, 0.5], &DirichletOptions::default()).is_err());
}

#[test]
fn precision_reaches_spm_fixed_point() {
    let g = [1.0, 2.0, 4.0];
    // evidence favours the best (lowest-G) policy → confidence rises
    let f = [0.0, 2.0, 2.0];
    let opts = PrecisionOptions {
        iterations: 200,
        ..PrecisionOptions::default()
    };
    let p = infer_precision(&g, Some(&f), None, &opts).unwrap();
    // fixed point β = β₀ + (π − π₀)·G
    let eg: f64 = (0..3).map(|i| (p.q_pi[i] - p.q_pi_prior[i]) * g[i]).sum();
    assert!((p.beta - (opts.beta0 + eg)).abs() < 1e-10);
    assert!(p.gamma > 1.0 / opts.beta0);
    // evidence against the best policy → confidence falls
    let p2 = infer_precision(&g, Some(&[2.0, 0.0, 0.0]), None, &opts).unwrap();
    assert!(p2.gamma < 1.0 / opts.beta0);
    // no policy-specific evidence → the prior precision
    let p3 = infer_precision(&g, None, None, &opts).unwrap();
    assert!((p3.gamma - 1.0).abs() < 1e-15);
    assert_eq!(p3.q_pi, p3.q_pi_prior);
    assert!(infer_precision(&g, Some(&[0.0]), None, &opts).is_err());
}
