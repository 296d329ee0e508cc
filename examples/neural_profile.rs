//! Timing breakdown of the encoder training step (forward / backward / AdamW) and of the
//! individual convolution passes, for profiling the neural substrate without `perf`.
//!
//! `cargo run --release --example neural_profile`
use actinf::generative::neural::layers::{ConvEncoder, ConvEncoderConfig};
use actinf::generative::neural::ops::{Conv2dParams, conv2d};
use actinf::generative::neural::params::ParamStore;
use actinf::generative::neural::train::{AdamW, AdamWConfig};
use candle_core::{DType, Device, Module, Tensor, Var};
use std::time::Instant;

fn best<F: FnMut()>(n: usize, mut f: F) -> f64 {
    f();
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() -> candle_core::Result<()> {
    actinf::generative::neural::set_num_threads(2).expect("threads");
    let store = ParamStore::new(1);
    let enc = ConvEncoder::new(
        &ConvEncoderConfig::paper_003(3),
        store.var_builder(DType::F32).pp("enc"),
    )?;
    let mut opt = AdamW::new(store.named_vars(), AdamWConfig::default());
    let x = Tensor::rand(-1f32, 1f32, (8, 3, 64, 80), &Device::Cpu)?;
    let fwd = best(5, || {
        enc.forward(&x).unwrap();
    });
    let loss = enc.forward(&x)?.sqr()?.mean_all()?;
    let bwd = best(5, || {
        loss.backward().unwrap();
    });
    let g = loss.backward()?;
    let adam = best(5, || {
        opt.step(&g, 1e-4, None).unwrap();
    });
    println!(
        "encoder-train breakdown: forward {fwd:.2} ms, backward {bwd:.2} ms, adamw {adam:.2} ms"
    );
    // Per layer.
    let cfg = ConvEncoderConfig::paper_003(3);
    let (mut c, mut h, mut w) = (3, 64, 80);
    for (i, (&o, &s)) in cfg.channels.iter().zip(&cfg.strides).enumerate() {
        let xi = Var::from_tensor(&Tensor::rand(-1f32, 1f32, (8, c, h, w), &Device::Cpu)?)?;
        let wi = Var::from_tensor(&Tensor::rand(-1f32, 1f32, (o, c, 3, 3), &Device::Cpu)?)?;
        let p = Conv2dParams {
            stride: (s, s),
            padding: (1, 1),
            groups: 1,
        };
        let f = best(5, || {
            conv2d(&xi, &wi, p).unwrap();
        });
        let y = conv2d(&xi, &wi, p)?;
        let l = y.sum_all()?;
        let b = best(5, || {
            l.backward().unwrap();
        });
        let (ho, wo) = (y.dim(2)?, y.dim(3)?);
        let gflop = 2.0 * 8.0 * (o * ho * wo * c * 9) as f64 / 1e9;
        println!(
            "conv{i} {c:>3}->{o:>3} s{s} {h}x{w}: fwd {f:.2} ms ({:.1} GFLOP/s), bwd {b:.2} ms ({:.1} GFLOP/s)",
            gflop / f * 1e3,
            2.0 * gflop / b * 1e3
        );
        (c, h, w) = (o, ho, wo);
    }
    let a = Tensor::rand(-1f32, 1f32, (512, 512), &Device::Cpu)?;
    let gm = best(5, || {
        a.matmul(&a).unwrap();
    });
    println!(
        "matmul 512^3: {gm:.2} ms ({:.1} GFLOP/s)",
        2.0 * 512f64.powi(3) / gm / 1e6
    );
    Ok(())
}
