//! Timing breakdown of the LSTM workload: GEMM alone vs the fused sequence op.
//!
//! `cargo run --release --example neural_profile_lstm`
use actinf::generative::neural::layers::{LstmCell, LstmConfig};
use actinf::generative::neural::params::ParamStore;
use candle_core::{DType, Device, Tensor};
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
    let threads: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    actinf::generative::neural::set_num_threads(threads).expect("threads");
    let x = Tensor::rand(-1f32, 1f32, (30, 512), &Device::Cpu)?;
    let w = Tensor::rand(-1f32, 1f32, (2048, 512), &Device::Cpu)?;
    let wt = w.t()?;
    let wtc = wt.contiguous()?;
    let g1 = best(10, || {
        x.matmul(&wt).unwrap();
    });
    let g2 = best(10, || {
        x.matmul(&wtc).unwrap();
    });
    let fl = 2.0 * 30.0 * 512.0 * 2048.0 / 1e6;
    println!(
        "candle matmul 30x512x2048: transposed rhs {g1:.3} ms ({:.1} GFLOP/s), contiguous rhs {g2:.3} ms ({:.1} GFLOP/s)",
        fl / g1,
        fl / g2
    );
    let store = ParamStore::new(1);
    let cell = LstmCell::new(
        &LstmConfig {
            input: 512,
            hidden: 512,
        },
        store.var_builder(DType::F32).pp("l"),
    )?;
    let xs = Tensor::rand(-1f32, 1f32, (10, 30, 512), &Device::Cpu)?;
    let s = cell.zero_state(30, DType::F32)?;
    let f = best(5, || {
        let _g = actinf::generative::neural::ops::no_grad();
        cell.sequence(&xs, &s).unwrap();
    });
    println!(
        "lstm sequence forward (10 steps): {f:.2} ms ({:.1} GFLOP/s)",
        20.0 * fl / f
    );
    let t = best(5, || {
        let (_, last) = cell.sequence(&xs, &s).unwrap();
        last.h
            .sqr()
            .unwrap()
            .mean_all()
            .unwrap()
            .backward()
            .unwrap();
    });
    println!(
        "lstm sequence forward+backward: {t:.2} ms ({:.1} GFLOP/s)",
        60.0 * fl / t
    );
    Ok(())
}
