//! Place recognition with the deep state-space model's latent states: filter recorded
//! sequences to posterior means `μ_t` of `q(s_t | s_{t−1}, a_{t−1}, o_t)` and check that
//! views of the same place and heading are close in cosine distance while distant places
//! are far apart — the property the hierarchical model's location level relies on when it
//! compares latent states to the states stored at map nodes (paper 003, §4.2).

use super::training::SsmSequence;
use crate::generative::neural::ssm::{DeepSsm, SsmBelief};
use crate::io::tum::{TumSequence, yaw_from_quat};
use crate::{Error, Result};
use std::path::Path;

/// Ground-truth planar poses `(x, y, yaw)` of a TUM sequence's frames, in frame order.
///
/// # Errors
/// Reader errors; [`Error::Parse`] when the sequence has no ground truth for a frame.
pub fn sequence_poses(dir: &Path) -> Result<Vec<[f64; 3]>> {
    let seq = TumSequence::open(dir, 0.02)?;
    (0..seq.len())
        .map(|k| {
            let g = seq.groundtruth_at(k, 0.02).ok_or_else(|| Error::Parse {
                source_name: format!("{}/groundtruth.txt", dir.display()),
                message: format!("no ground-truth pose for frame {k}"),
            })?;
            Ok([g[0], g[1], yaw_from_quat([g[3], g[4], g[5], g[6]])])
        })
        .collect()
}

/// Filters every `skip`-th frame of `seq` from a fresh start, feeding the mean commanded
/// twist over the skipped frames (as in training). Returns `(frame index, belief)`.
///
/// # Errors
/// As [`DeepSsm::filter_posterior`]; [`Error::Config`] for `skip = 0`.
pub fn filter_sequence(
    model: &DeepSsm,
    seq: &SsmSequence,
    skip: usize,
) -> Result<Vec<(usize, SsmBelief)>> {
    if skip == 0 {
        return Err(Error::Config("filter_sequence: skip must be ≥ 1".into()));
    }
    let mut out: Vec<(usize, SsmBelief)> = Vec::with_capacity(seq.frames.len() / skip + 1);
    let mut k = 0;
    while k < seq.frames.len() {
        let a = if k == 0 {
            [0.0, 0.0]
        } else {
            let prev = &seq.actions[k - skip..k];
            let m = |d: usize| prev.iter().map(|a| a[d] as f64).sum::<f64>() / skip as f64;
            [m(0), m(1)]
        };
        let b = model.filter_posterior(out.last().map(|(_, b)| b), &a, &seq.frames[k])?;
        out.push((k, b));
        k += skip;
    }
    Ok(out)
}

/// Cosine distance `1 − a·b / (‖a‖ ‖b‖)` (1 when either vector is zero).
pub fn cosine_distance(a: &[f32], b: &[f32]) -> f64 {
    let (mut ab, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (*x as f64, *y as f64);
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    if aa == 0.0 || bb == 0.0 {
        return 1.0;
    }
    1.0 - ab / (aa.sqrt() * bb.sqrt())
}

/// A latent state with the pose it was observed at.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedState {
    /// Posterior mean `μ_t`.
    pub mean: Vec<f32>,
    /// Ground-truth `(x, y, yaw)`.
    pub pose: [f64; 3],
}

/// What counts as the same place and as a distant place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceCriteria {
    /// "Same place": position within this distance (m) …
    pub near_m: f64,
    /// … and heading within this angle (degrees).
    pub near_deg: f64,
    /// "Different place": positions farther apart than this (m).
    pub far_m: f64,
    /// A retrieval is correct when the nearest database state (cosine) lies within this
    /// distance (m) and `2 · near_deg` of heading.
    pub hit_m: f64,
}

impl Default for PlaceCriteria {
    /// 0.5 m / 15° for the same place, > 3 m for different places, hits within 1 m / 30°.
    fn default() -> Self {
        Self {
            near_m: 0.5,
            near_deg: 15.0,
            far_m: 3.0,
            hit_m: 1.0,
        }
    }
}

/// Cosine-distance statistics between query states and database states.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaceStats {
    /// Query × database pairs at the same place.
    pub near_pairs: usize,
    /// Pairs at different places.
    pub far_pairs: usize,
    /// Mean cosine distance of same-place pairs.
    pub near_mean: f64,
    /// Mean cosine distance of different-place pairs.
    pub far_mean: f64,
    /// Median cosine distance of same-place pairs.
    pub near_median: f64,
    /// Median cosine distance of different-place pairs.
    pub far_median: f64,
    /// Probability that a random same-place pair is closer than a random different-place
    /// pair (ROC AUC; 0.5 = chance).
    pub auc: f64,
    /// Fraction of queries whose nearest database state (cosine) is a hit
    /// ([`PlaceCriteria::hit_m`]).
    pub top1: f64,
    /// Queries scored.
    pub queries: usize,
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// Compares every query with every database state (complexity `O(|Q|·|D|·d)`).
///
/// # Errors
/// [`Error::Config`] when there are no same-place or no different-place pairs.
pub fn place_stats(
    queries: &[PlacedState],
    database: &[PlacedState],
    crit: &PlaceCriteria,
) -> Result<PlaceStats> {
    const BINS: usize = 4000; // cosine distance ∈ [0, 2]
    let bin = |d: f64| ((d / 2.0 * BINS as f64) as usize).min(BINS - 1);
    let (mut hn, mut hf) = (vec![0u64; BINS], vec![0u64; BINS]);
    let (mut sn, mut sf) = (0.0, 0.0);
    let mut hits = 0usize;
    let near_rad = crit.near_deg.to_radians();
    for q in queries {
        let mut best = (f64::INFINITY, false);
        for d in database {
            let c = cosine_distance(&q.mean, &d.mean);
            let dist = (q.pose[0] - d.pose[0]).hypot(q.pose[1] - d.pose[1]);
            let dyaw = angle_diff(q.pose[2], d.pose[2]);
            if c < best.0 {
                best = (c, dist < crit.hit_m && dyaw < 2.0 * near_rad);
            }
            if dist < crit.near_m && dyaw < near_rad {
                hn[bin(c)] += 1;
                sn += c;
            } else if dist > crit.far_m {
                hf[bin(c)] += 1;
                sf += c;
            }
        }
        hits += best.1 as usize;
    }
    let (nn, nf) = (hn.iter().sum::<u64>(), hf.iter().sum::<u64>());
    if nn == 0 || nf == 0 {
        return Err(Error::Config(format!(
            "place statistics need same-place and different-place pairs ({nn} and {nf} found)"
        )));
    }
    let median = |h: &[u64], n: u64| {
        let mut acc = 0;
        for (i, c) in h.iter().enumerate() {
            acc += c;
            if 2 * acc >= n {
                return (i as f64 + 0.5) * 2.0 / BINS as f64;
            }
        }
        2.0
    };
    // AUC = P(near < far) + ½ P(tie), ties = same bin.
    let mut auc = 0.0;
    let mut far_above = nf as f64;
    for i in 0..BINS {
        far_above -= hf[i] as f64;
        auc += hn[i] as f64 * (far_above + 0.5 * hf[i] as f64);
    }
    Ok(PlaceStats {
        near_pairs: nn as usize,
        far_pairs: nf as usize,
        near_mean: sn / nn as f64,
        far_mean: sf / nf as f64,
        near_median: median(&hn, nn),
        far_median: median(&hf, nf),
        auc: auc / (nn as f64 * nf as f64),
        top1: hits as f64 / queries.len().max(1) as f64,
        queries: queries.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_and_stats_on_a_constructed_case() {
        assert!((cosine_distance(&[1.0, 0.0], &[0.0, 2.0]) - 1.0).abs() < 1e-12);
        assert!(cosine_distance(&[1.0, 1.0], &[2.0, 2.0]).abs() < 1e-12);
        assert!((cosine_distance(&[1.0, 0.0], &[-1.0, 0.0]) - 2.0).abs() < 1e-12);
        // States that encode the position perfectly: same place → distance 0, far → large.
        let st = |x: f64, y: f64| PlacedState {
            mean: vec![x.cos() as f32, x.sin() as f32],
            pose: [x, y, 0.0],
        };
        let db: Vec<_> = (0..40).map(|i| st(i as f64 * 0.1, 0.0)).collect();
        let q: Vec<_> = (0..40).map(|i| st(i as f64 * 0.1 + 0.01, 0.0)).collect();
        let s = place_stats(&q, &db, &PlaceCriteria::default()).unwrap();
        // Cosine distance here is 1 − cos Δx: same-place pairs have Δx < 0.5 (+0.01), far
        // pairs Δx ∈ (3, 3.91].
        assert!(
            s.near_mean > 0.0 && s.near_mean < 1.0 - 0.51f64.cos(),
            "{s:?}"
        );
        assert!(s.far_mean > 1.0 - 3.91f64.cos(), "{s:?}");
        assert!(s.top1 > 0.99, "{s:?}");
        assert!(s.auc > 0.95, "{s:?}");
        // No far pairs: a typed error.
        assert!(place_stats(&q[..2], &db[..2], &PlaceCriteria::default()).is_err());
    }
}
