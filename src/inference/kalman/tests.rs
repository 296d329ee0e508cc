use super::*;
use nalgebra::{dmatrix, dvector};
use rand::SeedableRng;

fn model() -> LinearGaussian {
    LinearGaussian::new(
        dmatrix![1.0, 0.2; -0.1, 0.9],
        dmatrix![0.0; 0.5],
        dmatrix![1.0, 0.0; 0.5, 1.0],
        dmatrix![0.05, 0.01; 0.01, 0.08],
        dmatrix![0.3, 0.05; 0.05, 0.2],
        Gaussian::new(dvector![0.5, -0.3], dmatrix![1.0, 0.2; 0.2, 0.7]).unwrap(),
    )
    .unwrap()
}

fn gauss_nll(x: &DVector<f64>, mean: &DVector<f64>, cov: &DMatrix<f64>) -> f64 {
    let d = x - mean;
    let n = x.len() as f64;
    let inv = cov.clone().try_inverse().unwrap();
    0.5 * (n * (2.0 * PI).ln() + cov.determinant().ln() + (d.transpose() * inv * &d)[(0, 0)])
}

/// `KL[N(m, s) ‖ N(pm, ps)] = ½ (tr(ps⁻¹ s) + (pm − m)ᵀ ps⁻¹ (pm − m) − n + ln det ps − ln det s)`.
fn gauss_kl(m: &DVector<f64>, s: &DMatrix<f64>, pm: &DVector<f64>, ps: &DMatrix<f64>) -> f64 {
    let inv = ps.clone().try_inverse().unwrap();
    let d = pm - m;
    let n = m.len() as f64;
    0.5 * ((&inv * s).trace() + (d.transpose() * &inv * &d)[(0, 0)] - n + ps.determinant().ln()
        - s.determinant().ln())
}

fn simulate(m: &LinearGaussian, t: usize, seed: u64) -> (Vec<DVector<f64>>, Vec<DVector<f64>>) {
    use crate::generative::SampleModel;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut x = m.sample_state(&m.prior(), &mut rng);
    let mut obs = Vec::new();
    let mut acts = Vec::new();
    for k in 0..t {
        obs.push(m.sample_observation(&x, &mut rng));
        if k + 1 < t {
            let u = dvector![(k as f64 * 0.7).sin()];
            x = m.sample_transition(&x, &u, &mut rng);
            acts.push(u);
        }
    }
    (obs, acts)
}

#[test]
fn free_energy_equals_negative_log_evidence_at_exact_posterior() {
    let m = model();
    let (obs, acts) = simulate(&m, 6, 11);
    let posts = Kalman.filter(&m, &m.prior(), &obs, &acts).unwrap();
    let mut prior = m.prior();
    for (t, post) in posts.iter().enumerate() {
        // −ln p(o_t | o_<t) = −ln N(o_t; C μ⁻, C Σ⁻ Cᵀ + R), computed independently.
        let s = m.c() * prior.cov() * m.c().transpose() + m.noise().at(prior.mean());
        let nle = gauss_nll(&obs[t], &(m.c() * prior.mean()), &s);
        let f = post.free_energy.total();
        assert!((f - nle).abs() < 1e-10, "t={t}: F={f} −ln p={nle}");
        // complexity = KL[q ‖ prior], by the Gaussian formula on plain matrices
        let kl = gauss_kl(
            post.belief.mean(),
            post.belief.cov(),
            prior.mean(),
            prior.cov(),
        );
        let c = post.free_energy.complexity;
        assert!(
            kl > 1e-3 && (c - kl).abs() < 1e-10,
            "t={t}: complexity {c} KL {kl}"
        );
        if t + 1 < posts.len() {
            prior = m.predict(&post.belief, &acts[t]).unwrap();
        }
    }
}

/// Joint Gaussian over (x_0..x_{T−1}) given o_0..o_{T−1}, by brute-force conditioning.
fn batch_posterior(
    m: &LinearGaussian,
    obs: &[DVector<f64>],
    acts: &[DVector<f64>],
) -> (DVector<f64>, DMatrix<f64>) {
    let (n, k, t) = (m.state_dim(), m.obs_dim(), obs.len());
    let mut mean = DVector::zeros(n * t);
    let mut cov = DMatrix::zeros(n * t, n * t);
    let p0 = m.prior();
    mean.rows_mut(0, n).copy_from(p0.mean());
    cov.view_mut((0, 0), (n, n)).copy_from(p0.cov());
    for s in 1..t {
        let prev = mean.rows(n * (s - 1), n).clone_owned();
        mean.rows_mut(n * s, n)
            .copy_from(&(m.a() * prev + m.b() * &acts[s - 1]));
        // Cov(x_s, x_j) = A Cov(x_{s−1}, x_j) for j < s; Var(x_s) = A Var A' + Q.
        for j in 0..s {
            let c = m.a() * cov.view((n * (s - 1), n * j), (n, n));
            cov.view_mut((n * s, n * j), (n, n)).copy_from(&c);
            cov.view_mut((n * j, n * s), (n, n))
                .copy_from(&c.transpose());
        }
        let v = m.a() * cov.view((n * (s - 1), n * (s - 1)), (n, n)) * m.a().transpose() + m.q();
        cov.view_mut((n * s, n * s), (n, n)).copy_from(&v);
    }
    let mut cbig = DMatrix::zeros(k * t, n * t);
    let mut rbig = DMatrix::zeros(k * t, k * t);
    let r = m.noise().at(&DVector::zeros(n));
    for s in 0..t {
        cbig.view_mut((k * s, n * s), (k, n)).copy_from(m.c());
        rbig.view_mut((k * s, k * s), (k, k)).copy_from(&r);
    }
    let y = DVector::from_iterator(k * t, obs.iter().flat_map(|o| o.iter().copied()));
    let s = &cbig * &cov * cbig.transpose() + rbig;
    let sinv = s.try_inverse().unwrap();
    let gain = &cov * cbig.transpose() * sinv;
    let pm = &mean + &gain * (y - &cbig * &mean);
    let pc = &cov - &gain * &cbig * &cov;
    (pm, pc)
}

#[test]
fn rts_smoother_matches_batch_conditioning() {
    let m = model();
    let (obs, acts) = simulate(&m, 5, 5);
    let posts = Kalman.filter(&m, &m.prior(), &obs, &acts).unwrap();
    let filtered: Vec<Gaussian> = posts.into_iter().map(|p| p.belief).collect();
    let smoothed = rts_smooth(&m, &filtered, &acts).unwrap();
    let (pm, pc) = batch_posterior(&m, &obs, &acts);
    let n = m.state_dim();
    for (t, s) in smoothed.iter().enumerate() {
        let bm = pm.rows(n * t, n);
        let bc = pc.view((n * t, n * t), (n, n));
        assert!((s.mean() - bm).amax() < 1e-10, "mean t={t}");
        assert!((s.cov() - bc).amax() < 1e-10, "cov t={t}");
    }
    // The last filtered belief is already the smoothed one (and the batch marginal).
    assert_eq!(smoothed.last(), filtered.last());
    assert!(matches!(
        rts_smooth(&m, &filtered, &acts[1..]),
        Err(Error::Shape { .. })
    ));
}

#[test]
fn nan_entries_are_missing_and_never_poison_the_belief() {
    let m = model();
    let prior = m.prior();
    let o = dvector![f64::NAN, 0.7];
    let post = Kalman.infer(&m, &prior, &o).unwrap();
    assert!(post.belief.mean().iter().all(|v| v.is_finite()));
    // Same as a model observing only the second row.
    let m1 = LinearGaussian::new(
        m.a().clone(),
        m.b().clone(),
        m.c().rows(1, 1).clone_owned(),
        m.q().clone(),
        dmatrix![0.2],
        prior.clone(),
    )
    .unwrap();
    let p1 = Kalman.infer(&m1, &prior, &dvector![0.7]).unwrap();
    assert!((post.belief.mean() - p1.belief.mean()).amax() < 1e-14);
    assert!((post.belief.cov() - p1.belief.cov()).amax() < 1e-14);
    assert!((post.free_energy.total() - p1.free_energy.total()).abs() < 1e-13);
    // All missing: the prior is kept, F = 0.
    let none = Kalman
        .infer(&m, &prior, &dvector![f64::NAN, f64::NAN])
        .unwrap();
    assert_eq!(none.belief, prior);
    assert_eq!(none.free_energy.total(), 0.0);
    // Infinite entries and wrong lengths are typed errors.
    assert!(matches!(
        Kalman.infer(&m, &prior, &dvector![f64::INFINITY, 0.0]),
        Err(Error::InvalidValue { .. })
    ));
    assert!(matches!(
        Kalman.infer(&m, &prior, &dvector![1.0]),
        Err(Error::Shape { .. })
    ));
    let wrong = Gaussian::new(dvector![0.0], dmatrix![1.0]).unwrap();
    assert!(matches!(
        Kalman.infer(&m, &wrong, &dvector![1.0, 1.0]),
        Err(Error::Shape { .. })
    ));
}

#[test]
fn expected_noise_kalman_equals_kalman_for_a_constant_sensor() {
    let m = model();
    let o = dvector![0.7, -0.2];
    let a = Kalman.infer(&m, &m.prior(), &o).unwrap();
    let b = ExpectedNoiseKalman.infer(&m, &m.prior(), &o).unwrap();
    assert_eq!(a.belief, b.belief);
    assert_eq!(a.free_energy, b.free_energy);
}

/// `E_q[R(x)]` of both beacon sensors against a seeded Monte-Carlo average
/// (within 4 standard errors), and the Kalman update that uses it.
#[test]
fn expected_sensor_noise_matches_monte_carlo() {
    use crate::generative::gaussian::ObservationNoise;
    use rand::distr::Distribution;
    let q = Gaussian::new(dvector![1.2, 0.4], dmatrix![0.5, 0.15; 0.15, 0.3]).unwrap();
    let sensors = [
        ObservationNoise::beacon_saturating_diag(
            dvector![0.01, 0.02],
            dvector![1.0, 2.0],
            dvector![2.0, 1.5],
            0.7,
            2,
            2,
        )
        .unwrap(),
        ObservationNoise::beacon_quadratic_diag(
            dvector![0.01, 0.02],
            dvector![0.5, 0.1],
            dvector![2.0, 1.5],
            2,
            2,
        )
        .unwrap(),
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let xs: Vec<DVector<f64>> = (0..200_000).map(|_| q.sample(&mut rng)).collect();
    for s in &sensors {
        let want = s.expected_variances(q.mean(), q.cov()).unwrap();
        for i in 0..2 {
            let v: Vec<f64> = xs.iter().map(|x| s.variances_at(x).unwrap()[i]).collect();
            let (mean, se) = crate::math::mean_and_std_error(&v);
            assert!(
                (mean - want[i]).abs() < 4.0 * se,
                "{s:?} [{i}]: closed form {} vs MC {mean} ± {se}",
                want[i]
            );
        }
        assert_eq!(
            s.expected_at(q.mean(), q.cov()),
            DMatrix::from_diagonal(&want)
        );
    }
    // The moment-matched update is less confident than the plug-in one when the
    // prior mean sits at the sharp spot but the prior is broad.
    let m = LinearGaussian::with_noise(
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2),
        DMatrix::identity(2, 2) * 1e-3,
        sensors[0].clone(),
        Gaussian::new(dvector![2.0, 1.5], DMatrix::identity(2, 2)).unwrap(),
    )
    .unwrap();
    let o = dvector![2.5, 1.0];
    let plug = Kalman.infer(&m, &m.prior(), &o).unwrap();
    let mm = ExpectedNoiseKalman.infer(&m, &m.prior(), &o).unwrap();
    assert!(mm.belief.cov().trace() > 10.0 * plug.belief.cov().trace());
    assert!(mm.free_energy.total().is_finite());
}
