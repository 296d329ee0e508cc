//! Held-out report of a trained deep state-space model (paper 003, §5.2, Fig. 4 and 6d):
//! eq. (13) per frame (complexity KL, accuracy −NLL, free energy F, pixel MSE) on held-out
//! sequences, and PNG figures: observations above their reconstructions (decoded posterior
//! means), a heat map of the posterior means over time (the latent trace), and the prior's
//! imagination under the three lower-level policies.
//!
//! `cargo run --example ssm_report -- <model.safetensors|shipped> <test_dir> [out_dir]`
//! (out_dir default target/ssm_report).

use actinf::generative::neural::ssm::{DeepSsm, SsmImage, shipped};
use actinf::inference::ssm::places::filter_sequence;
use actinf::inference::ssm::training::{SsmTrainConfig, evaluate, load_sequence, sequence_dirs};
use actinf::io::image::{ImageData, write_png};
use std::path::{Path, PathBuf};

/// Tiles images (all `w × h`) in a grid of `cols` columns.
fn tile(imgs: &[SsmImage], cols: usize) -> (usize, usize, Vec<u8>) {
    let (w, h) = (imgs[0].width(), imgs[0].height());
    let rows = imgs.len().div_ceil(cols);
    let (tw, th) = (cols * w, rows * h);
    let mut out = vec![255u8; tw * th * 3];
    for (i, im) in imgs.iter().enumerate() {
        let (r, c) = (i / cols, i % cols);
        let rgb = im.to_rgb8();
        for y in 0..h {
            let dst = ((r * h + y) * tw + c * w) * 3;
            out[dst..dst + w * 3].copy_from_slice(&rgb[y * w * 3..(y + 1) * w * 3]);
        }
    }
    (tw, th, out)
}

fn save(p: &Path, (w, h, rgb): (usize, usize, Vec<u8>)) -> actinf::Result<()> {
    write_png(p, w, h, &ImageData::Rgb8(rgb))?;
    println!("wrote {}", p.display());
    Ok(())
}

/// Heat map of `traces[t][k]`: one row band per dimension (4 px), one column per step;
/// blue < 0 < red, scaled by the largest |value|.
fn heat(traces: &[Vec<f32>]) -> (usize, usize, Vec<u8>) {
    let d = traces[0].len();
    let band = 4;
    let (w, h) = (traces.len(), d * band);
    let amax = traces.iter().flatten().fold(1e-6f32, |m, v| m.max(v.abs()));
    let mut out = vec![0u8; w * h * 3];
    for (t, s) in traces.iter().enumerate() {
        for (k, v) in s.iter().enumerate() {
            let x = (v / amax).clamp(-1.0, 1.0);
            let (r, g, b) = if x >= 0.0 {
                (255.0, 255.0 * (1.0 - x), 255.0 * (1.0 - x))
            } else {
                (255.0 * (1.0 + x), 255.0 * (1.0 + x), 255.0)
            };
            for y in k * band..(k + 1) * band {
                let i = (y * w + t) * 3;
                out[i..i + 3].copy_from_slice(&[r as u8, g as u8, b as u8]);
            }
        }
    }
    (w, h, out)
}

fn main() -> actinf::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 2 {
        return Err(actinf::Error::Config(
            "usage: ssm_report <model.safetensors|shipped> <test_dir> [out_dir]".into(),
        ));
    }
    let model = if a[0] == "shipped" {
        shipped::warehouse()?
    } else {
        DeepSsm::load_bundle(&PathBuf::from(&a[0]), None)?
    };
    let out = PathBuf::from(a.get(2).cloned().unwrap_or("target/ssm_report".into()));
    std::fs::create_dir_all(&out).map_err(|e| actinf::Error::io(&out, e))?;
    let c = model.config().clone();
    let seqs = sequence_dirs(Path::new(&a[1]))?
        .iter()
        .map(|d| load_sequence(d, c.width, c.height, false))
        .collect::<actinf::Result<Vec<_>>>()?;
    let tc = SsmTrainConfig {
        skip: 1,
        ..SsmTrainConfig::default()
    };
    let ev = evaluate(&model, &seqs, &tc, 7)?;
    println!(
        "held-out eq. (13), {} frames in subsequences of {} (skip {}): KL {:.2}  NLL {:.1}  \
         F {:.1} nats/frame; pixel MSE {:.5} (RMSE {:.3})",
        ev.frames,
        tc.seq_len,
        tc.skip,
        ev.free_energy.complexity,
        -ev.free_energy.accuracy,
        ev.free_energy.total(),
        ev.mse,
        ev.mse.sqrt()
    );
    for (si, seq) in seqs.iter().enumerate() {
        let beliefs = filter_sequence(&model, seq, 1)?;
        let name = Path::new(&seq.source)
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or(format!("seq{si}"));
        // Filtering MSE of the decoded posterior means over the whole sequence.
        let means: Vec<Vec<f32>> = beliefs.iter().map(|(_, b)| b.mean.clone()).collect();
        let mut se = 0.0;
        for (chunk, frames) in means.chunks(64).zip(seq.frames.chunks(64)) {
            for (r, o) in model.decode_states(chunk)?.iter().zip(frames) {
                se += r
                    .data()
                    .iter()
                    .zip(o.data())
                    .map(|(x, y)| ((x - y) as f64).powi(2))
                    .sum::<f64>()
                    / c.pixels() as f64;
            }
        }
        println!(
            "{name}: filtered {} frames, reconstruction MSE of the posterior means {:.5}",
            means.len(),
            se / means.len() as f64
        );
        let step = (seq.frames.len() / 10).max(1);
        let picks: Vec<usize> = (0..seq.frames.len()).step_by(step).take(10).collect();
        let recs =
            model.decode_states(&picks.iter().map(|&k| means[k].clone()).collect::<Vec<_>>())?;
        let mut grid: Vec<SsmImage> = picks.iter().map(|&k| seq.frames[k].clone()).collect();
        grid.extend(recs);
        save(
            &out.join(format!("recon_{name}.png")),
            tile(&grid, picks.len()),
        )?;
        save(&out.join(format!("latents_{name}.png")), heat(&means))?;
        if si == 0 {
            // Imagination from the belief at the middle frame (Fig. 6d): 10 steps each.
            let b = &beliefs[beliefs.len() / 2].1;
            let mut rows = Vec::new();
            for tw in [[0.0, 1.0], [0.25, 0.0], [0.0, -1.0]] {
                rows.extend(model.decode_states(&model.imagine(b, &[tw; 10])?)?);
            }
            save(
                &out.join("imagine_left_straight_right.png"),
                tile(&rows, 10),
            )?;
        }
    }
    Ok(())
}
