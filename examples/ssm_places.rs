//! Place recognition with the deep state-space model's latent states (paper 003 §4.2 relies
//! on it): filter training sequences into a database of posterior means with their true
//! poses, filter held-out sequences as queries, and report cosine distances of same-place
//! pairs (< 0.5 m, < 15°) against different-place pairs (> 3 m), the ROC AUC and top-1
//! retrieval (nearest database state within 1 m / 30°).
//!
//! `cargo run --example ssm_places -- <model.safetensors|shipped> <train_dir> <test_dir> [skip]`

use actinf::generative::neural::ssm::{DeepSsm, shipped};
use actinf::inference::ssm::places::{
    PlaceCriteria, PlacedState, filter_sequence, place_stats, sequence_poses,
};
use actinf::inference::ssm::training::{load_sequence, sequence_dirs};
use std::path::{Path, PathBuf};

fn states(model: &DeepSsm, dir: &Path, skip: usize) -> actinf::Result<Vec<PlacedState>> {
    let c = model.config();
    let mut out = Vec::new();
    for d in sequence_dirs(dir)? {
        let seq = load_sequence(&d, c.width, c.height, false)?;
        let poses = sequence_poses(&d)?;
        for (k, b) in filter_sequence(model, &seq, skip)? {
            out.push(PlacedState {
                mean: b.mean,
                pose: poses[k],
            });
        }
    }
    Ok(out)
}

fn main() -> actinf::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() < 3 {
        return Err(actinf::Error::Config(
            "usage: ssm_places <model.safetensors|shipped> <train_dir> <test_dir> [skip]".into(),
        ));
    }
    let model = if a[0] == "shipped" {
        shipped::warehouse()?
    } else {
        DeepSsm::load_bundle(&PathBuf::from(&a[0]), None)?
    };
    let skip: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let db = states(&model, Path::new(&a[1]), skip)?;
    let q = states(&model, Path::new(&a[2]), skip)?;
    let crit = PlaceCriteria::default();
    let s = place_stats(&q, &db, &crit)?;
    println!(
        "database {} states (training sequences), {} held-out queries, skip {skip}",
        db.len(),
        s.queries
    );
    println!(
        "same place (<{} m, <{}°): {} pairs, cosine distance mean {:.3}, median {:.3}",
        crit.near_m, crit.near_deg, s.near_pairs, s.near_mean, s.near_median
    );
    println!(
        "different place (>{} m): {} pairs, cosine distance mean {:.3}, median {:.3}",
        crit.far_m, s.far_pairs, s.far_mean, s.far_median
    );
    println!(
        "AUC {:.3}; top-1 retrieval within {} m / {}°: {:.1} %",
        s.auc,
        crit.hit_m,
        2.0 * crit.near_deg,
        100.0 * s.top1
    );
    Ok(())
}
