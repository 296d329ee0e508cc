//! Training utilities: AdamW against its closed form, clipping, determinism, checkpoint /
//! resume equivalence, NaN early stop.
#![cfg(feature = "neural")]

use actinf::Error;
use actinf::generative::neural::layers::{
    ConvEncoder, ConvEncoderConfig, GaussianHead, GaussianHeadConfig,
};
use actinf::generative::neural::params::ParamStore;
use actinf::generative::neural::train::{
    AdamW, AdamWConfig, LrSchedule, TrainConfig, Trainer, load_checkpoint,
};
use candle_core::{DType, Device, Module, Tensor, Var};

#[test]
fn adamw_matches_closed_form_and_clips() {
    let theta0 = [0.5f64, -1.5];
    let v = Var::new(&theta0, &Device::Cpu).unwrap();
    let cfg = AdamWConfig {
        beta1: 0.9,
        beta2: 0.99,
        eps: 1e-8,
        weight_decay: 0.1,
    };
    let mut opt = AdamW::new(vec![("w".into(), v.clone())], cfg);
    // loss = Σ c_i θ_i²  ⇒ g = 2 c θ.
    let c = Tensor::new(&[3.0f64, 4.0], &Device::Cpu).unwrap();
    let (mut th, mut m, mut s) = (theta0, [0.0; 2], [0.0; 2]);
    let lr = 0.01;
    for t in 1..=3 {
        let loss = (v.as_tensor().sqr().unwrap() * &c)
            .unwrap()
            .sum_all()
            .unwrap();
        let g = loss.backward().unwrap();
        let stats = opt.step(&g, lr, Some(5.0)).unwrap();
        let gr = [6.0 * th[0], 8.0 * th[1]];
        let norm = (gr[0] * gr[0] + gr[1] * gr[1]).sqrt();
        assert!((stats.grad_norm - norm).abs() < 1e-12);
        let scale = if norm > 5.0 { 5.0 / norm } else { 1.0 };
        assert!((stats.clip_scale - scale).abs() < 1e-12);
        for i in 0..2 {
            let gi = gr[i] * scale;
            m[i] = 0.9 * m[i] + 0.1 * gi;
            s[i] = 0.99 * s[i] + 0.01 * gi * gi;
            let mh = m[i] / (1.0 - 0.9f64.powi(t));
            let vh = s[i] / (1.0 - 0.99f64.powi(t));
            th[i] -= lr * (mh / (vh.sqrt() + 1e-8) + 0.1 * th[i]);
        }
        let got = v.as_tensor().to_vec1::<f64>().unwrap();
        for i in 0..2 {
            assert!(
                (got[i] - th[i]).abs() < 1e-14,
                "step {t}: {got:?} vs {th:?}"
            );
        }
    }
}

fn encoder_run(seed: u64, steps: usize, ckpt: Option<(&std::path::Path, bool)>) -> Vec<Vec<f32>> {
    let store = ParamStore::new(seed);
    let cfg = ConvEncoderConfig {
        in_channels: 3,
        channels: vec![4, 4, 8],
        strides: vec![2, 1, 2],
        kernel: 3,
        activation: actinf::generative::neural::layers::Activation::LeakyRelu(0.01),
    };
    let enc = ConvEncoder::new(&cfg, store.var_builder(DType::F32).pp("enc")).unwrap();
    let x = Tensor::from_vec(
        (0..2 * 3 * 15 * 20)
            .map(|i| ((i as f32) * 0.37).sin())
            .collect::<Vec<_>>(),
        (2, 3, 15, 20),
        &Device::Cpu,
    )
    .unwrap();
    let tcfg = TrainConfig {
        steps,
        lr: LrSchedule::WarmupCosine {
            peak: 1e-2,
            min: 1e-4,
            warmup: 2,
            total: 6,
        },
        clip_norm: Some(1.0),
        checkpoint_every: 3,
        checkpoint: ckpt.map(|(p, _)| p.to_path_buf()),
        ..TrainConfig::default()
    };
    let mut tr = Trainer::new(&store, tcfg);
    if let Some((p, true)) = ckpt {
        tr.resume(p).unwrap();
    }
    tr.run(|_| Ok((enc.forward(&x)?.sqr()?.mean_all()?, 2)))
        .unwrap();
    store
        .named_vars()
        .iter()
        .map(|(_, v)| {
            v.as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        })
        .collect()
}

#[test]
fn same_seed_same_weights_and_resume_is_exact() {
    let a = encoder_run(3, 6, None);
    let b = encoder_run(3, 6, None);
    assert_eq!(a, b, "same seed, same thread count: identical weights");
    let c = encoder_run(4, 6, None);
    assert_ne!(a, c);

    let dir = std::env::temp_dir().join(format!("actinf-neural-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("enc.safetensors");
    // 3 steps, checkpoint, then a fresh model (other seed!) resumed to 6 steps.
    let _ = encoder_run(3, 3, Some((&p, false)));
    let resumed = encoder_run(99, 6, Some((&p, true)));
    assert_eq!(
        a, resumed,
        "resume from step 3 reproduces the uninterrupted run"
    );
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "no temporary files left: {leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nan_loss_stops_with_typed_error() {
    let store = ParamStore::new(1);
    let head = GaussianHead::new(
        &GaussianHeadConfig {
            input: 2,
            dim: 1,
            log_var_bound: 5.0,
        },
        store.var_builder(DType::F64).pp("g"),
    )
    .unwrap();
    let x = Tensor::new(&[[1.0f64, 2.0]], &Device::Cpu).unwrap();
    let before: Vec<Vec<f64>> = store
        .named_vars()
        .iter()
        .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
        .collect();
    let mut tr = Trainer::new(
        &store,
        TrainConfig {
            steps: 10,
            ..TrainConfig::default()
        },
    );
    let err = tr
        .run(|t| {
            let y = head.forward(&x)?.sum_all()?;
            let y = if t == 2 { (y * f64::NAN)? } else { y };
            Ok((y, 1))
        })
        .unwrap_err();
    match err {
        Error::Numerical(msg) => assert!(msg.contains("step 2"), "{msg}"),
        other => panic!("unexpected error {other:?}"),
    }
    assert_eq!(tr.optimizer().steps(), 2);
    let after: Vec<Vec<f64>> = store
        .named_vars()
        .iter()
        .map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1().unwrap())
        .collect();
    assert_ne!(before, after);
    assert!(after.iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn missing_or_mismatched_checkpoint_is_an_error() {
    let store = ParamStore::new(1);
    let _ = candle_nn::linear(2, 3, store.var_builder(DType::F32).pp("a")).unwrap();
    let mut opt = AdamW::new(store.named_vars(), AdamWConfig::default());
    let missing = std::env::temp_dir().join("actinf-no-such-checkpoint.safetensors");
    assert!(matches!(
        load_checkpoint(&mut opt, &missing),
        Err(Error::Io { .. })
    ));
    let p = std::env::temp_dir().join(format!(
        "actinf-mismatch-{}.safetensors",
        std::process::id()
    ));
    actinf::generative::neural::train::save_checkpoint(&opt, &p).unwrap();
    let other = ParamStore::new(1);
    let _ = candle_nn::linear(2, 4, other.var_builder(DType::F32).pp("a")).unwrap();
    let mut opt2 = AdamW::new(other.named_vars(), AdamWConfig::default());
    match load_checkpoint(&mut opt2, &p) {
        Err(Error::Parse { message, .. }) => assert!(message.contains("param/a."), "{message}"),
        other => panic!("{other:?}"),
    }
    std::fs::remove_file(&p).unwrap();
}
