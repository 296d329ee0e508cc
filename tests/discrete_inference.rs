//! Discrete state inference against closed forms and brute force.
#![allow(clippy::needless_range_loop)] // brute-force reference loops index explicitly

use actinf::generative::discrete::{DiscreteModel, ModelSpec, Tensor};
use actinf::inference::discrete::likelihood::neg_entropy;
use actinf::inference::discrete::mmp::transition_cross_entropy;
use actinf::inference::discrete::{FpiOptions, fpi, hmm_filter, hmm_smoother, mmp, one_hot};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random column-stochastic tensor with axis 0 normalised.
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

fn random_dist(n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let v: Vec<f64> = (0..n).map(|_| rng.random::<f64>() + 0.05).collect();
    let s: f64 = v.iter().sum();
    v.iter().map(|x| x / s).collect()
}

fn hmm_model(rng: &mut ChaCha8Rng) -> DiscreteModel {
    let a = vec![
        random_stochastic(vec![3, 4], rng),
        random_stochastic(vec![2, 4], rng),
    ];
    let b = vec![random_stochastic(vec![4, 4, 2], rng)];
    DiscreteModel::new(ModelSpec {
        a,
        b,
        d: Some(vec![random_dist(4, rng)]),
        ..Default::default()
    })
    .unwrap()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Single-factor FPI with the empirical prior `B·q` is the exact Bayes filter, and the
/// free energies sum to −ln p(o_0..o_T).
#[test]
fn single_factor_fpi_is_the_exact_filter() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let m = hmm_model(&mut rng);
    let obs: Vec<Vec<usize>> = (0..6)
        .map(|_| vec![rng.random_range(0..3), rng.random_range(0..2)])
        .collect();
    let acts: Vec<Vec<usize>> = (0..5).map(|_| vec![rng.random_range(0..2)]).collect();
    let o: Vec<Vec<Vec<f64>>> = obs.iter().map(|x| one_hot(&m, x).unwrap()).collect();
    let filt = hmm_filter(&m, &o, &acts, &m.d[0]).unwrap();
    let mut prior = m.d.clone();
    let mut total_f = 0.0;
    for t in 0..6 {
        let post = fpi(&m, &o[t], &prior, &FpiOptions::default()).unwrap();
        assert!(
            max_diff(&post.belief[0], &filt.filtered[t]) < 1e-13,
            "t={t}"
        );
        total_f += post.free_energy.total();
        if t < 5 {
            prior = m.predict_states(&post.belief, &acts[t]);
        }
    }
    assert!(
        (total_f + filt.log_evidence).abs() < 1e-11,
        "{total_f} vs {}",
        -filt.log_evidence
    );
}

/// Smoothed marginals and pairwise joints equal brute-force enumeration of all state paths.
#[test]
fn smoother_matches_path_enumeration() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let m = hmm_model(&mut rng);
    let t_len = 4;
    let obs: Vec<Vec<usize>> = (0..t_len)
        .map(|_| vec![rng.random_range(0..3), rng.random_range(0..2)])
        .collect();
    let acts: Vec<Vec<usize>> = (0..t_len - 1)
        .map(|_| vec![rng.random_range(0..2)])
        .collect();
    let o: Vec<Vec<Vec<f64>>> = obs.iter().map(|x| one_hot(&m, x).unwrap()).collect();
    let (filt, sm) = hmm_smoother(&m, &o, &acts, &m.d[0]).unwrap();
    let n = 4;
    let lik = |t: usize, s: usize| m.a[0].get(&[obs[t][0], s]) * m.a[1].get(&[obs[t][1], s]);
    let mut marg = vec![vec![0.0; n]; t_len];
    let mut joint = vec![vec![vec![0.0; n]; n]; t_len - 1];
    let mut z = 0.0;
    for path in 0..n.pow(t_len as u32) {
        let s: Vec<usize> = (0..t_len).map(|t| (path / n.pow(t as u32)) % n).collect();
        let mut p = m.d[0][s[0]] * lik(0, s[0]);
        for t in 1..t_len {
            p *= m.b[0].get(&[s[t], s[t - 1], acts[t - 1][0]]) * lik(t, s[t]);
        }
        z += p;
        for t in 0..t_len {
            marg[t][s[t]] += p;
        }
        for t in 0..t_len - 1 {
            joint[t][s[t + 1]][s[t]] += p;
        }
    }
    assert!((filt.log_evidence - z.ln()).abs() < 1e-12);
    for t in 0..t_len {
        let e: Vec<f64> = marg[t].iter().map(|x| x / z).collect();
        assert!(max_diff(&e, &sm.marginals[t]) < 1e-13);
    }
    for t in 0..t_len - 1 {
        for j in 0..n {
            let e: Vec<f64> = joint[t][j].iter().map(|x| x / z).collect();
            assert!(max_diff(&e, &sm.joints[t][j]) < 1e-13);
        }
    }
    // filtering at the last step equals smoothing there
    assert!(max_diff(&filt.filtered[t_len - 1], &sm.marginals[t_len - 1]) < 1e-15);
}

/// Brute-force joint posterior over two factors.
fn joint_posterior(m: &DiscreteModel, obs: &[usize], prior: &[Vec<f64>]) -> (Vec<Vec<f64>>, f64) {
    let (n0, n1) = (m.num_states[0], m.num_states[1]);
    let mut marg = vec![vec![0.0; n0], vec![0.0; n1]];
    let mut z = 0.0;
    for s0 in 0..n0 {
        for s1 in 0..n1 {
            let mut p = prior[0][s0] * prior[1][s1];
            for (k, &o) in obs.iter().enumerate() {
                let s = [s0, s1];
                let mut idx = vec![o];
                idx.extend(m.a_dependencies[k].iter().map(|&f| s[f]));
                p *= m.a[k].get(&idx);
            }
            z += p;
            marg[0][s0] += p;
            marg[1][s1] += p;
        }
    }
    for v in marg.iter_mut() {
        v.iter_mut().for_each(|x| *x /= z);
    }
    (marg, z)
}

/// When each modality depends on one factor the posterior factorises, so mean-field FPI is
/// exact: it must equal brute-force Bayes, and F = −ln p(o).
#[test]
fn factorised_likelihood_fpi_is_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let a = vec![
        random_stochastic(vec![3, 3], &mut rng),
        random_stochastic(vec![4, 5], &mut rng),
        random_stochastic(vec![2, 3], &mut rng),
    ];
    let b = vec![
        random_stochastic(vec![3, 3, 2], &mut rng),
        random_stochastic(vec![5, 5, 1], &mut rng),
    ];
    let m = DiscreteModel::new(ModelSpec {
        a,
        b,
        a_dependencies: Some(vec![vec![0], vec![1], vec![0]]),
        ..Default::default()
    })
    .unwrap();
    let prior = vec![random_dist(3, &mut rng), random_dist(5, &mut rng)];
    let obs = [2, 1, 0];
    let post = fpi(
        &m,
        &one_hot(&m, &obs).unwrap(),
        &prior,
        &FpiOptions {
            num_iter: 4,
            df_tol: None,
        },
    )
    .unwrap();
    let (exact, z) = joint_posterior(&m, &obs, &prior);
    for f in 0..2 {
        assert!(max_diff(&post.belief[f], &exact[f]) < 1e-13);
    }
    assert!((post.free_energy.total() + z.ln()).abs() < 1e-12);
}

/// With a coupled likelihood, converged FPI is a fixed point of the mean-field update and
/// its free energy bounds the surprise: F ≥ −ln p(o).
#[test]
fn coupled_fpi_bounds_surprise_and_converges() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for trial in 0..20 {
        let a = vec![
            random_stochastic(vec![4, 3, 2], &mut rng),
            random_stochastic(vec![3, 3, 2], &mut rng),
        ];
        let b = vec![
            random_stochastic(vec![3, 3, 1], &mut rng),
            random_stochastic(vec![2, 2, 1], &mut rng),
        ];
        let m = DiscreteModel::new(ModelSpec {
            a,
            b,
            ..Default::default()
        })
        .unwrap();
        let prior = vec![random_dist(3, &mut rng), random_dist(2, &mut rng)];
        let obs = [rng.random_range(0..4), rng.random_range(0..3)];
        let o = one_hot(&m, &obs).unwrap();
        let (_, z) = joint_posterior(&m, &obs, &prior);
        let p200 = fpi(
            &m,
            &o,
            &prior,
            &FpiOptions {
                num_iter: 200,
                df_tol: None,
            },
        )
        .unwrap();
        let p201 = fpi(
            &m,
            &o,
            &prior,
            &FpiOptions {
                num_iter: 201,
                df_tol: None,
            },
        )
        .unwrap();
        assert!(p200.free_energy.total() >= -z.ln() - 1e-12, "trial {trial}");
        // converged (or at least F stable) -- parallel updates can oscillate in rare
        // cases, so require either a fixed point or equal free energies
        let moved = max_diff(&p200.belief[0], &p201.belief[0])
            .max(max_diff(&p200.belief[1], &p201.belief[1]));
        assert!(
            moved < 1e-9 || (p200.free_energy.total() - p201.free_energy.total()).abs() < 1e-9,
            "trial {trial}: {moved}"
        );
        // complexity is a KL divergence and accuracy an expected log-likelihood
        assert!(p200.free_energy.complexity >= -1e-12);
        assert!(p200.free_energy.accuracy <= 1e-12);
    }
}

/// The ΔF stopping rule stops early but lands on the same fixed point.
#[test]
fn df_tolerance_stops_early() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let a = vec![random_stochastic(vec![4, 3, 2], &mut rng)];
    let b = vec![
        random_stochastic(vec![3, 3, 1], &mut rng),
        random_stochastic(vec![2, 2, 1], &mut rng),
    ];
    let m = DiscreteModel::new(ModelSpec {
        a,
        b,
        ..Default::default()
    })
    .unwrap();
    let o = one_hot(&m, &[1]).unwrap();
    let full = fpi(
        &m,
        &o,
        &m.d,
        &FpiOptions {
            num_iter: 100,
            df_tol: None,
        },
    )
    .unwrap();
    let early = fpi(
        &m,
        &o,
        &m.d,
        &FpiOptions {
            num_iter: 100,
            df_tol: Some(1e-12),
        },
    )
    .unwrap();
    assert_eq!(full.iterations, 100);
    assert!(early.iterations < 100);
    assert!((full.free_energy.total() - early.free_energy.total()).abs() < 1e-10);
}

/// Soft observations use E[ln A]: a one-hot soft observation equals the index form, and a
/// mixed one gives ll = Σ_o o ln A.
#[test]
fn soft_observations_use_expected_log_likelihood() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let m = hmm_model(&mut rng);
    let hard = fpi(
        &m,
        &one_hot(&m, &[1, 0]).unwrap(),
        &m.d,
        &FpiOptions::default(),
    )
    .unwrap();
    let soft = fpi(
        &m,
        &[vec![0.0, 1.0, 0.0], vec![1.0, 0.0]],
        &m.d,
        &FpiOptions::default(),
    )
    .unwrap();
    assert_eq!(hard.belief, soft.belief);
    let w = [0.2, 0.5, 0.3];
    let post = fpi(
        &m,
        &[w.to_vec(), vec![0.5, 0.5]],
        &m.d,
        &FpiOptions::default(),
    )
    .unwrap();
    let mut lq: Vec<f64> = (0..4)
        .map(|s| {
            let l0: f64 = (0..3).map(|o| w[o] * m.a[0].get(&[o, s]).ln()).sum();
            let l1: f64 = (0..2).map(|o| 0.5 * m.a[1].get(&[o, s]).ln()).sum();
            l0 + l1 + m.d[0][s].ln()
        })
        .collect();
    let mx = lq.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    lq.iter_mut().for_each(|x| *x = (*x - mx).exp());
    let zs: f64 = lq.iter().sum();
    let e: Vec<f64> = lq.iter().map(|x| x / zs).collect();
    assert!(max_diff(&post.belief[0], &e) < 1e-14);
}

/// MMP over a one-step window is single-factor exact Bayes; over longer windows its
/// last-slot marginal is a proper distribution and F is reported per slot.
#[test]
fn mmp_one_slot_window_is_bayes() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let m = hmm_model(&mut rng);
    let o = one_hot(&m, &[2, 1]).unwrap();
    let exact = fpi(&m, &o, &m.d, &FpiOptions::default()).unwrap();
    let seq = mmp(&m, std::slice::from_ref(&o), &[], &m.d, 16).unwrap();
    assert!(max_diff(&seq.qs[0][0], &exact.belief[0]) < 1e-14);
    assert!((seq.free_energy() - exact.free_energy.total()).abs() < 1e-13);
    let obs: Vec<Vec<Vec<f64>>> = (0..5)
        .map(|t| one_hot(&m, &[t % 3, t % 2]).unwrap())
        .collect();
    let acts: Vec<Vec<usize>> = (0..4).map(|t| vec![t % 2]).collect();
    let seq = mmp(&m, &obs, &acts, &m.d, 16).unwrap();
    assert_eq!(seq.qs.len(), 5);
    assert_eq!(seq.free_energy_t.len(), 5);
    for q in &seq.qs {
        assert!((q[0].iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
    // slot 1 pays the transition cross-entropy, not the prior's
    let tce = transition_cross_entropy(&m, &seq.qs[1], &seq.qs[0], &acts[0]);
    assert!(tce > 0.0);
    assert_eq!(
        seq.free_energy_t[1].complexity,
        neg_entropy(&seq.qs[1]) + tce
    );
    // wrong number of actions is a typed error
    assert!(mmp(&m, &obs, &acts[..3], &m.d, 16).is_err());
    assert!(mmp(&m, &obs, &[vec![0], vec![2], vec![0], vec![0]], &m.d, 16).is_err());
}

#[test]
fn bad_inference_inputs_are_typed_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let m = hmm_model(&mut rng);
    assert!(
        one_hot(&m, &[3, 0])
            .unwrap_err()
            .to_string()
            .contains("modality 0")
    );
    assert!(one_hot(&m, &[0]).is_err());
    assert!(
        fpi(
            &m,
            &[vec![1.0, 0.0], vec![1.0, 0.0]],
            &m.d,
            &FpiOptions::default()
        )
        .is_err()
    );
    assert!(
        fpi(
            &m,
            &one_hot(&m, &[0, 0]).unwrap(),
            &[vec![0.5, 0.5]],
            &FpiOptions::default()
        )
        .is_err()
    );
    assert!(
        fpi(
            &m,
            &[vec![f64::NAN, 0.0, 1.0], vec![1.0, 0.0]],
            &m.d,
            &FpiOptions::default()
        )
        .is_err()
    );
}
