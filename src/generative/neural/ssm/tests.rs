//! Tests of the deep state-space model on a tiny configuration and a short warehouse
//! sequence recorded with the world's recorder.

use super::{DeepSsm, SsmBelief, SsmConfig, SsmImage};
use crate::Error;
use crate::generative::{GenerativeModel, SampleModel};
use crate::inference::ssm::training::{
    SsmTrainConfig, evaluate, load_sequence, train, train_prior,
};
use crate::planning::PolicyEvaluator;
use crate::planning::g_low::{GLow, ImagePreference, StatePreference};
use crate::planning::monte_carlo::{MonteCarloConfig, SampleBased};
use crate::planning::policies::repeated;
use crate::world::record::{self, DrivePolicy, RecordConfig};
use crate::world::{CameraConfig, Difficulty};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{E, PI};
use std::path::Path;

/// `KL[N(m, diag e^lv) ‖ N(pm, diag e^plv)]` of two beliefs, in f64 from their f32 moments.
fn kl_beliefs(q: &SsmBelief, p: &SsmBelief) -> f64 {
    (0..q.mean.len())
        .map(|k| {
            let (m, lv) = (q.mean[k] as f64, q.log_var[k] as f64);
            let (pm, plv) = (p.mean[k] as f64, p.log_var[k] as f64);
            0.5 * (plv - lv + (lv.exp() + (m - pm).powi(2)) / plv.exp() - 1.0)
        })
        .sum()
}

/// The entropy of the fixed-σ image likelihood: `½ ln(2πe σ²)` per pixel value.
fn pixel_entropy(m: &DeepSsm) -> f64 {
    let c = m.config();
    let values = (c.channels * c.height * c.width) as f64;
    0.5 * values * (2.0 * PI * E * c.obs_sigma * c.obs_sigma).ln()
}

/// Records `frames` warehouse frames at 20×16 with a random-walk policy.
pub(crate) fn record(dir: &Path, frames: usize, seed: u64) {
    let cfg = RecordConfig {
        frames,
        policy: DrivePolicy::Random,
        difficulty: Difficulty::Easy,
        seed,
        camera: CameraConfig {
            width: 20,
            height: 16,
            ..CameraConfig::default()
        },
        ..RecordConfig::default()
    };
    record::record(&crate::world::scenes::warehouse(), &cfg, dir).unwrap();
}

fn short_cfg(steps: usize) -> SsmTrainConfig {
    SsmTrainConfig {
        seq_len: 4,
        batch: 4,
        skip: 2,
        lr: 3e-3,
        steps,
        seed: 1,
        ..SsmTrainConfig::default()
    }
}

#[test]
fn training_decreases_eq13_and_the_ledger_is_consistent() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    record(&dir, 30, 3);
    let seq = load_sequence(&dir, 20, 16, false).unwrap();
    assert_eq!(seq.frames.len(), 30);
    let m = DeepSsm::new(SsmConfig::tiny(), 0).unwrap();
    let cfg = short_cfg(40);
    let before = evaluate(&m, std::slice::from_ref(&seq), &cfg, 9).unwrap();
    let rep = train(&m, std::slice::from_ref(&seq), &cfg).unwrap();
    let after = evaluate(&m, std::slice::from_ref(&seq), &cfg, 9).unwrap();
    let head: f64 = rep.losses[..5].iter().sum::<f64>() / 5.0;
    let tail: f64 = rep.losses[35..].iter().sum::<f64>() / 5.0;
    assert!(tail < 0.8 * head, "loss {head} -> {tail}");
    assert!(after.free_energy.total() < before.free_energy.total());
    assert!(after.frames > 0 && after.mse > 0.0);
    // The differentiable loss equals KL + NLL of the same evaluation.
    let (o, a) = {
        let obs: Vec<&SsmImage> = (0..4).map(|j| &seq.frames[j * 2]).collect();
        let t = m.images_tensor(&obs).unwrap().unsqueeze(0).unwrap();
        let a = candle_core::Tensor::zeros(
            (1, 4, 2),
            candle_core::DType::F32,
            &candle_core::Device::Cpu,
        )
        .unwrap();
        (t, a)
    };
    let l = m
        .sequence_loss(&o, &a, &mut ChaCha8Rng::seed_from_u64(0))
        .unwrap();
    let lv = l.loss.to_scalar::<f32>().unwrap() as f64;
    assert!((lv - (l.kl + l.nll)).abs() < 1e-3 * lv.abs().max(1.0));
    // Filtering: each step's complexity is KL[q ‖ p] of the returned posterior to the
    // prior it was filtered from (the model's p(s_0) at the start, then the prediction
    // from the last belief and action), by the diagonal-Gaussian formula here; the
    // model computes it in f32.
    let (b, fe) = m.filter(None, &[0.0, 0.0], &seq.frames[0]).unwrap();
    let k0 = kl_beliefs(&b, &m.prior());
    assert!(
        k0 > 1e-3 && (fe.complexity - k0).abs() < 1e-4 * k0.max(1.0),
        "step 0: complexity {} KL {k0}",
        fe.complexity
    );
    assert!(fe.total().is_finite());
    let (b2, fe2) = m.filter(Some(&b), &[0.5, 0.0], &seq.frames[1]).unwrap();
    let k1 = kl_beliefs(&b2, &m.predict(&b, &[0.5, 0.0]).unwrap());
    assert!(
        k1 > 1e-3 && (fe2.complexity - k1).abs() < 1e-4 * k1.max(1.0),
        "step 1: complexity {} KL {k1}",
        fe2.complexity
    );
}

#[test]
fn prior_only_training_lowers_the_kl_and_leaves_the_posterior_and_likelihood_untouched() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    record(&dir, 30, 4);
    let seq = load_sequence(&dir, 20, 16, false).unwrap();
    let m = DeepSsm::new(SsmConfig::tiny(), 0).unwrap();
    let seqs = std::slice::from_ref(&seq);
    // A briefly trained posterior first, then the prior alone.
    train(&m, seqs, &short_cfg(10)).unwrap();
    let snapshot = |m: &DeepSsm| -> Vec<(String, Vec<f32>)> {
        m.store()
            .named_vars()
            .into_iter()
            .map(|(n, v)| (n, v.as_tensor().flatten_all().unwrap().to_vec1().unwrap()))
            .collect()
    };
    let w0 = snapshot(&m);
    let cfg = short_cfg(60);
    let before = evaluate(&m, seqs, &cfg, 9).unwrap();
    let rep = train_prior(&m, seqs, &cfg).unwrap();
    let after = evaluate(&m, seqs, &cfg, 9).unwrap();
    let head: f64 = rep.losses[..5].iter().sum::<f64>() / 5.0;
    let tail: f64 = rep.losses[55..].iter().sum::<f64>() / 5.0;
    assert!(tail < 0.8 * head, "prior KL {head} -> {tail}");
    assert!(after.free_energy.complexity < before.free_energy.complexity);
    // Only the prior's parameters (LSTM `p.*`) moved; encoder, posterior (`q.*`) and
    // likelihood (`lik.*`) are bit-for-bit unchanged, so the latent space is the same.
    let w1 = snapshot(&m);
    let mut moved = 0;
    for ((n, a), (_, b)) in w0.iter().zip(&w1) {
        if n.starts_with("p.") {
            moved += usize::from(a != b);
        } else {
            assert_eq!(a, b, "{n} changed");
        }
    }
    assert!(moved > 0);
    // Seeded: the same run from the same start gives the same prior.
    let m2 = DeepSsm::new(SsmConfig::tiny(), 0).unwrap();
    train(&m2, seqs, &short_cfg(10)).unwrap();
    train_prior(&m2, seqs, &cfg).unwrap();
    assert_eq!(snapshot(&m2), w1);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let m = DeepSsm::new(SsmConfig::tiny(), 0).unwrap();
    let wrong = SsmImage::new(1, 16, 20, vec![0.5; 320]).unwrap();
    assert!(matches!(
        m.filter(None, &[0.0, 0.0], &wrong),
        Err(Error::Shape { .. })
    ));
    assert!(matches!(
        SsmImage::new(3, 16, 20, vec![f32::NAN; 960]),
        Err(Error::InvalidValue { .. })
    ));
    let ok = SsmImage::new(3, 16, 20, vec![0.5; 960]).unwrap();
    assert!(matches!(
        m.filter(None, &[f64::NAN, 0.0], &ok),
        Err(Error::InvalidValue { .. })
    ));
    assert!(m.check_action(&[0.0, f64::INFINITY]).is_err());
    // Checkpoints: round trip, another configuration, NaN weights.
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("ssm.safetensors");
    m.save_params(&p).unwrap();
    let back = DeepSsm::load(&p).unwrap();
    let (b1, _) = m.filter(None, &[0.0, 0.0], &ok).unwrap();
    let (b2, _) = back.filter(None, &[0.0, 0.0], &ok).unwrap();
    assert_eq!(b1, b2);
    let mut other = SsmConfig::tiny();
    other.state_dim = 5;
    assert!(matches!(
        DeepSsm::load_with_config(other.clone(), &p),
        Err(Error::Config(_))
    ));
    std::fs::remove_file(tmp.path().join("ssm.safetensors.config.json")).unwrap();
    assert!(matches!(
        DeepSsm::load_with_config(other, &p),
        Err(Error::Parse { .. })
    ));
    let (name, var) = m.store().named_vars().remove(0);
    let bad = (var.as_tensor() * f64::NAN).unwrap();
    var.set(&bad).unwrap();
    let err = m.check_weights().unwrap_err().to_string();
    assert!(err.contains(&name), "{err}");
    let seqdir = tmp.path().join("seq");
    record(&seqdir, 5, 0);
    assert!(matches!(
        load_sequence(&seqdir, 40, 32, false),
        Err(Error::Shape { .. })
    ));
}

#[test]
fn g_low_scores_three_policies_with_standard_errors() {
    let m = DeepSsm::new(SsmConfig::tiny(), 2).unwrap();
    let goal = SsmImage::new(3, 16, 20, (0..960).map(|i| (i % 7) as f32 / 7.0).collect()).unwrap();
    let start = SsmImage::new(3, 16, 20, vec![0.3; 960]).unwrap();
    let (b, _) = m.filter(None, &[0.0, 0.0], &start).unwrap();
    let pref = StatePreference::from_goal(&m, &goal).unwrap();
    let policies = repeated(&[[0.0, 1.0], [0.5, 0.0], [0.0, -1.0]], 10).unwrap();
    let ev = GLow {
        samples: 10,
        seed: 4,
        preference: pref.clone(),
    };
    let g = ev.evaluate_all(&m, &b, &policies).unwrap();
    assert_eq!(g, ev.evaluate_all(&m, &b, &policies).unwrap());
    // The batched evaluation equals the policy-by-policy one (same noise streams).
    for (i, (p, e)) in policies.iter().zip(&g).enumerate() {
        let one = ev.evaluate(&m, &b, p, i as u64).unwrap();
        assert!(
            (one.total() - e.total()).abs() <= 1e-4 * one.total().abs().max(1.0),
            "policy {i}: {} vs {}",
            one.total(),
            e.total()
        );
    }
    // Ambiguity: the likelihood's closed-form entropy over the ten steps.
    let h = pixel_entropy(&m);
    for e in &g {
        assert!((e.ambiguity - 10.0 * h).abs() < 1e-9 * h.abs(), "{e:?}");
        assert!(e.risk > 0.0 && e.std_error.unwrap().total > 0.0);
    }
    // Risk: Σ_τ KL[N(m̂_τ, diag v̂_τ) ‖ p̃] of the sampled states' moments, estimated
    // again here from trajectories drawn one by one through the model's `SampleModel`
    // (`predict` per sample instead of the batched transition, other noise): the two
    // estimates of the same quantity at the same N agree within their Monte-Carlo error.
    // (The goal preference shifted by 1 per dimension, so that the risk is large
    // against that error.)
    let shifted = StatePreference {
        mean: pref.mean.iter().map(|v| v + 1.0).collect(),
        var: pref.var.clone(),
    };
    let three = repeated(&[[0.5, 0.0]], 3).unwrap();
    let n = 2000;
    let batched = GLow {
        samples: n,
        seed: 5,
        preference: shifted.clone(),
    }
    .evaluate(&m, &b, &three[0], 0)
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut per_step: Vec<Vec<Vec<f64>>> = (0..3).map(|_| Vec::with_capacity(n)).collect();
    for _ in 0..n {
        let mut x = m.sample_state(&b, &mut rng);
        for rows in per_step.iter_mut() {
            x = m.sample_transition(&x, &[0.5, 0.0], &mut rng);
            rows.push(x.s.iter().map(|&v| v as f64).collect());
        }
    }
    let nf = n as f64;
    let direct: f64 = per_step
        .iter()
        .map(|rows| {
            (0..rows[0].len())
                .map(|k| {
                    let mean = rows.iter().map(|r| r[k]).sum::<f64>() / nf;
                    let var = rows.iter().map(|r| (r[k] - mean).powi(2)).sum::<f64>() / (nf - 1.0);
                    let (pm, pv) = (shifted.mean[k], shifted.var[k]);
                    0.5 * ((pv / var).ln() + (var + (mean - pm).powi(2)) / pv - 1.0)
                })
                .sum::<f64>()
        })
        .sum();
    // both estimates have the jackknife's standard error; their difference √2 of it
    let tol = 4.0 * std::f64::consts::SQRT_2 * batched.std_error.unwrap().risk;
    assert!(
        (batched.risk - direct).abs() < tol,
        "G_low risk {} vs direct {direct} (tolerance {tol})",
        batched.risk
    );
    assert!(
        tol < 0.1 * direct,
        "uninformative: tolerance {tol}, risk {direct}"
    );
    // Risk at the preference itself vanishes as N grows: a preference equal to the
    // one-step predictive is scored lower than a shifted one.
    let p1 = m.predict(&b, &[0.5, 0.0]).unwrap();
    let at = StatePreference {
        mean: p1.mean.iter().map(|&v| v as f64).collect(),
        var: p1.log_var.iter().map(|&v| (v as f64).exp()).collect(),
    };
    let mut far = at.clone();
    far.mean.iter_mut().for_each(|v| *v += 3.0);
    let one = repeated(&[[0.5, 0.0]], 1).unwrap();
    let big = |p: StatePreference| {
        GLow {
            samples: 400,
            seed: 1,
            preference: p,
        }
        .evaluate(&m, &b, &one[0], 0)
        .unwrap()
    };
    let (near, away) = (big(at), big(far));
    assert!(
        near.risk < 0.1 * m.config().state_dim as f64,
        "{}",
        near.risk
    );
    assert!(away.risk > near.risk + 1.0);
    assert!(
        GLow {
            samples: 1,
            seed: 0,
            preference: pref.clone()
        }
        .evaluate(&m, &b, &policies[0], 0)
        .is_err()
    );
    // The generic sample-based evaluator runs on the SSM unchanged.
    let sb = SampleBased::new(
        MonteCarloConfig::new(5, 3),
        ImagePreference { goal, sigma: 0.2 },
    );
    let short = repeated(&[[0.0, 1.0], [0.0, -1.0]], 2).unwrap();
    for e in sb.evaluate_all(&m, &b, &short).unwrap() {
        // its ambiguity is the sample mean of the same closed-form entropy, two steps
        assert!((e.ambiguity - 2.0 * h).abs() < 1e-9 * h.abs(), "{e:?}");
        assert!(e.total().is_finite() && e.std_error.is_some());
    }
}
