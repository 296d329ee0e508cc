//! Latency of the deep state-space model's perception and planning (paper 003: a frame
//! every 200 ms): one posterior filtering step, and one G_low evaluation (eq. 12; N = 10
//! samples × 3 policies × horizon 10), for a configuration given on the command line or
//! the shipped warehouse model.
//!
//! `cargo run --example ssm_latency -- shipped` (or `bundle <file.safetensors>`)
//! `cargo run --example ssm_latency -- W H f1,f2,.. hidden lstm`

use actinf::generative::neural::ssm::{DeepSsm, SsmConfig, SsmImage};
use actinf::planning::PolicyEvaluator;
use actinf::planning::g_low::{GLow, StatePreference};
use actinf::planning::policies::repeated;
use std::time::Instant;

fn main() -> actinf::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let model = if args.first().map(String::as_str) == Some("shipped") {
        actinf::generative::neural::ssm::shipped::warehouse()?
    } else if args.first().map(String::as_str) == Some("bundle") {
        let p = args.get(1).map(std::path::PathBuf::from).ok_or_else(|| {
            actinf::Error::Config("usage: ssm_latency bundle <file.safetensors>".into())
        })?;
        DeepSsm::load_bundle(&p, None)?
    } else {
        let num = |i: usize, d: usize| args.get(i).and_then(|s| s.parse().ok()).unwrap_or(d);
        let filters: Vec<usize> = args
            .get(2)
            .map(|s| s.split(',').filter_map(|x| x.parse().ok()).collect())
            .unwrap_or_else(|| SsmConfig::default().filters);
        let strides = (0..filters.len())
            .map(|i| if i % 2 == 0 { 2 } else { 1 })
            .collect();
        DeepSsm::new(
            SsmConfig {
                width: num(0, 80),
                height: num(1, 64),
                filters,
                strides,
                hidden: num(3, 512),
                lstm: num(4, 512),
                ..SsmConfig::default()
            },
            0,
        )?
    };
    let c = model.config().clone();
    println!(
        "{}x{} filters {:?} hidden {} lstm {} d {}: {} parameters ({:.2} MB f32), {} threads",
        c.width,
        c.height,
        c.filters,
        c.hidden,
        c.lstm,
        c.state_dim,
        model.store().num_params(),
        model.store().num_params() as f64 * 4.0 / 1e6,
        actinf::generative::neural::threads::num_threads()
    );
    let img = SsmImage::new(
        3,
        c.height,
        c.width,
        (0..c.pixels())
            .map(|i| ((i * 37) % 255) as f32 / 255.0)
            .collect(),
    )?;
    let reps = 50;
    let (mut b, _) = model.filter(None, &[0.0, 0.0], &img)?;
    let t = Instant::now();
    for _ in 0..reps {
        b = model.filter(Some(&b), &[0.5, 0.1], &img)?.0;
    }
    let f_ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
    let t = Instant::now();
    for _ in 0..reps {
        b = model.filter_posterior(Some(&b), &[0.5, 0.1], &img)?;
    }
    let fp_ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
    let pref = StatePreference::from_goal(&model, &img)?;
    let g = GLow {
        samples: 10,
        seed: 0,
        preference: pref,
    };
    let policies = repeated(&[[0.0, 0.5], [0.5, 0.0], [0.0, -0.5]], 10)?;
    let _ = g.evaluate_all(&model, &b, &policies)?;
    let t = Instant::now();
    for _ in 0..reps {
        let _ = g.evaluate_all(&model, &b, &policies)?;
    }
    let g_ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
    println!(
        "filter (with F ledger) {f_ms:.2} ms, posterior only {fp_ms:.2} ms, G_low (N=10 x 3 x H=10) {g_ms:.2} ms"
    );
    Ok(())
}
