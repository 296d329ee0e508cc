//! Deep state-space model in the warehouse (paper 003, §4.1, eq. 12, 13): record a short
//! sequence, train briefly, filter, imagine the three policies (PNG strips) and plan toward
//! a goal image with G_low; prints held-out free energy and planning latency.
//!
//! `cargo run --release --example ssm_warehouse -- [frames] [steps] [out_dir]`
//! (defaults 200, 300, target/ssm_warehouse). The default model is Table 1's networks at
//! 80×64 with d = 32.

use actinf::generative::neural::ssm::{DeepSsm, SsmConfig};
use actinf::inference::ssm::training::{SsmTrainConfig, evaluate, load_sequence, train};
use actinf::io::image::{ImageData, write_png};
use actinf::planning::PolicyEvaluator;
use actinf::planning::g_low::{GLow, StatePreference};
use actinf::planning::policies::repeated;
use actinf::world::record::{self, DrivePolicy, RecordConfig};
use actinf::world::{CameraConfig, Difficulty};
use std::time::Instant;

fn record(out: &std::path::Path, frames: usize, seed: u64) -> actinf::Result<()> {
    let cfg = RecordConfig {
        frames,
        policy: DrivePolicy::Random,
        difficulty: Difficulty::Easy,
        seed,
        camera: CameraConfig {
            width: 80,
            height: 64,
            ..CameraConfig::default()
        },
        ..RecordConfig::default()
    };
    record::record(&actinf::world::scenes::warehouse(), &cfg, out).map(|_| ())
}

fn main() -> actinf::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(200);
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(300);
    let out = std::path::PathBuf::from(
        args.get(3)
            .cloned()
            .unwrap_or_else(|| "target/ssm_warehouse".into()),
    );
    std::fs::create_dir_all(&out).map_err(|e| actinf::Error::io(&out, e))?;
    let (tr_dir, te_dir) = (out.join("train"), out.join("test"));
    for (d, seed) in [(&tr_dir, 1), (&te_dir, 2)] {
        if !d.exists() {
            record(d, frames, seed)?;
        }
    }
    let cfg = SsmConfig::default();
    let train_seq = load_sequence(&tr_dir, cfg.width, cfg.height, false)?;
    let test_seq = load_sequence(&te_dir, cfg.width, cfg.height, false)?;
    let model = DeepSsm::new(cfg.clone(), 0)?;
    let tc = SsmTrainConfig {
        steps,
        lr: 3e-4,
        progress: true,
        checkpoint: Some(out.join("ssm.safetensors")),
        ..SsmTrainConfig::default()
    };
    let t0 = Instant::now();
    let rep = train(&model, std::slice::from_ref(&train_seq), &tc)?;
    let train_s = t0.elapsed().as_secs_f64();
    let ev = evaluate(&model, std::slice::from_ref(&test_seq), &tc, 7)?;
    println!(
        "trained {} params for {steps} steps in {train_s:.0} s ({:.1} frames/s); loss {:.1} -> {:.1}",
        model.store().num_params(),
        rep.samples_per_sec,
        rep.losses[0],
        rep.final_loss
    );
    println!(
        "held-out ({} frames): KL {:.2}  NLL {:.1}  F {:.1} nats/frame, pixel MSE {:.4}",
        ev.frames,
        ev.free_energy.complexity,
        -ev.free_energy.accuracy,
        ev.free_energy.total(),
        ev.mse
    );
    // Filter the first 10 test frames, then plan toward the frame 20 steps later.
    let mut b = None;
    for k in 0..10 {
        let a = if k == 0 {
            [0.0, 0.0]
        } else {
            let a = test_seq.actions[k - 1];
            [a[0] as f64, a[1] as f64]
        };
        b = Some(model.filter(b.as_ref(), &a, &test_seq.frames[k])?.0);
    }
    let b = b.expect("filtered");
    let goal = &test_seq.frames[(30).min(test_seq.frames.len() - 1)];
    let pref = StatePreference::from_goal(&model, goal)?;
    let twists = [[0.0, 5.236], [2.5, 0.0], [0.0, -5.236]];
    let names = ["turn left", "straight", "turn right"];
    let policies = repeated(&twists, 10)?;
    let ev = GLow {
        samples: 10,
        seed: 0,
        preference: pref,
    };
    let _ = ev.evaluate_all(&model, &b, &policies)?; // warm-up
    let reps = 20;
    let t1 = Instant::now();
    let mut g = Vec::new();
    for _ in 0..reps {
        g = ev.evaluate_all(&model, &b, &policies)?;
    }
    let ms = t1.elapsed().as_secs_f64() * 1e3 / reps as f64;
    for (n, e) in names.iter().zip(&g) {
        println!(
            "G_low({n:10}) = {:10.2}  (risk {:8.2} ± {:.2}, ambiguity {:.1})",
            e.total(),
            e.risk,
            e.std_error.map(|s| s.total).unwrap_or(f64::NAN),
            e.ambiguity
        );
    }
    println!("G_low latency (N=10 × 3 policies × H=10): {ms:.2} ms per evaluation");
    // Imagination strips: prior-mean rollouts decoded, 10 frames side by side.
    for (n, t) in names.iter().zip(&twists) {
        let lat = model.imagine(&b, &[*t; 10])?;
        let imgs = model.decode_states(&lat)?;
        let (w, h) = (cfg.width, cfg.height);
        let mut strip = vec![0u8; imgs.len() * w * h * 3];
        for (i, im) in imgs.iter().enumerate() {
            let rgb = im.to_rgb8();
            for y in 0..h {
                let dst = (y * imgs.len() * w + i * w) * 3;
                strip[dst..dst + w * 3].copy_from_slice(&rgb[y * w * 3..(y + 1) * w * 3]);
            }
        }
        let p = out.join(format!("imagine_{}.png", n.replace(' ', "_")));
        write_png(&p, imgs.len() * w, h, &ImageData::Rgb8(strip))?;
        println!("wrote {}", p.display());
    }
    let p0 = actinf::generative::GenerativeModel::prior(&model);
    println!(
        "prior p(s_0): mean norm {:.3}",
        p0.mean.iter().map(|v| v * v).sum::<f32>().sqrt()
    );
    Ok(())
}
