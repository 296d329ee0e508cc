//! How much does the deep state-space model's prior use the action (paper 003, §5.3.1,
//! Fig. 6d)? On a held-out recorded sequence, filter the true frames up to frame `k`, roll
//! the prior out for `H` steps (means, [`DeepSsm::imagine`]) under the commanded twists
//! and under two counterfactuals — the turn rate mirrored (`ω → −ω`) and the turn rate
//! zeroed (`ω → 0`) — decode, and compare with the true frames `k+1 … k+H` (pixel MSE).
//! An action-conditioned prior predicts the true frames better with the true twists than
//! with the mirrored ones; an action-blind prior scores all three alike. Windows are split
//! into turning ones (every twist in the window has `|ω| ≥ 0.3` rad/s) and the rest; a
//! "last frame held" baseline is reported alongside.
//!
//! `cargo run --release --example ssm_action_probe -- [model|shipped] [sequence] [H] [stride]`
//! (defaults shipped, `data/wh_test/t3_mixed` recorded with `actinf world record --policy
//! mixed`, see README "Shipped model", H = 5, stride 3). A model path may be a bundle or a
//! training checkpoint with its `.config.json` sidecar.

use actinf::generative::neural::ssm::{DeepSsm, SsmImage, shipped};
use actinf::inference::ssm::training::load_sequence;
use std::path::{Path, PathBuf};

fn mse(a: &SsmImage, b: &SsmImage) -> f64 {
    let (x, y) = (a.data(), b.data());
    x.iter()
        .zip(y)
        .map(|(p, q)| ((p - q) as f64).powi(2))
        .sum::<f64>()
        / x.len() as f64
}

fn main() -> actinf::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let model = match a.first().map(String::as_str) {
        None | Some("shipped") => shipped::warehouse()?,
        Some(p) => {
            let p = Path::new(p);
            if PathBuf::from(format!("{}.config.json", p.display())).exists() {
                DeepSsm::load(p)?
            } else {
                DeepSsm::load_bundle(p, None)?
            }
        }
    };
    let dir = PathBuf::from(a.get(1).map_or("data/wh_test/t3_mixed", String::as_str));
    let h: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(5).max(1);
    let stride: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(3).max(1);
    let c = model.config();
    let seq = load_sequence(&dir, c.width, c.height, false)?;
    let n = seq.frames.len();
    let warm = 4;
    // [turning, other] × [true, mirrored, zero ω, last frame held]; windows; true < mirrored.
    let mut sums = [[0.0f64; 4]; 2];
    let mut count = [0usize; 2];
    let mut wins = [0usize; 2];
    let mut k = warm;
    while k + h < n {
        let mut b = model.filter_posterior(None, &[0.0, 0.0], &seq.frames[k - warm])?;
        for t in k - warm + 1..=k {
            let act = seq.actions[t - 1];
            b = model.filter_posterior(
                Some(&b),
                &[act[0] as f64, act[1] as f64],
                &seq.frames[t],
            )?;
        }
        let acts: Vec<[f64; 2]> = seq.actions[k..k + h]
            .iter()
            .map(|x| [x[0] as f64, x[1] as f64])
            .collect();
        let turning = acts.iter().all(|x| x[1].abs() >= 0.3);
        let g = usize::from(!turning);
        let variants = [
            acts.clone(),
            acts.iter().map(|x| [x[0], -x[1]]).collect::<Vec<_>>(),
            acts.iter().map(|x| [x[0], 0.0]).collect::<Vec<_>>(),
        ];
        let mut e = [0.0; 4];
        for (vi, v) in variants.iter().enumerate() {
            let imgs = model.decode_states(&model.imagine(&b, v)?)?;
            e[vi] = (0..h)
                .map(|j| mse(&imgs[j], &seq.frames[k + 1 + j]))
                .sum::<f64>()
                / h as f64;
        }
        e[3] = (0..h)
            .map(|j| mse(&seq.frames[k], &seq.frames[k + 1 + j]))
            .sum::<f64>()
            / h as f64;
        for i in 0..4 {
            sums[g][i] += e[i];
        }
        count[g] += 1;
        wins[g] += usize::from(e[0] < e[1]);
        k += stride;
    }
    println!(
        "{}: {} frames, prior rollouts of H = {h} steps from every {stride}th frame \
         (filtered over the {warm} frames before)",
        dir.display(),
        n
    );
    println!("windows      n   MSE true ω   mirrored ω   zero ω   last frame   true < mirrored");
    for (g, name) in ["turning", "other"].iter().enumerate() {
        if count[g] == 0 {
            continue;
        }
        let m = |i: usize| sums[g][i] / count[g] as f64;
        println!(
            "{name:<9} {:>5}   {:>10.5}   {:>10.5}   {:>6.5}   {:>10.5}   {:>6.1} %",
            count[g],
            m(0),
            m(1),
            m(2),
            m(3),
            100.0 * wins[g] as f64 / count[g] as f64
        );
    }
    Ok(())
}
