//! How well an embedding separates same-place from different-place view pairs: mean
//! similarity of each class, the ROC AUC of the similarity as a same-place score
//! (Mann–Whitney `U / (n₊ n₋)`, ties counted one half), and the precision and recall of the
//! map's decision `s ≥ s_th`.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// `cos(a, b) = a·b / (‖a‖ ‖b‖)`, 0 when either vector is zero.
pub fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let na: f64 = a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    if na == 0.0 || nb == 0.0 {
        0.0
    } else {
        dot / (na * nb)
    }
}

/// ROC AUC of `scores` for the positives `labels[i] == true`: the probability that a random
/// positive scores above a random negative (ties count one half), by ranking in
/// `O(n log n)`.
///
/// # Errors
/// [`Error::Shape`] for lengths that differ; [`Error::Config`] when either class is empty
/// or a score is NaN.
pub fn roc_auc(scores: &[f64], labels: &[bool]) -> Result<f64> {
    if scores.len() != labels.len() {
        return Err(Error::Shape {
            what: "ROC AUC labels".into(),
            expected: format!("{} labels", scores.len()),
            found: labels.len().to_string(),
        });
    }
    if scores.iter().any(|s| s.is_nan()) {
        return Err(Error::Config("ROC AUC of a NaN score".into()));
    }
    let n_pos = labels.iter().filter(|&&l| l).count();
    let n_neg = labels.len() - n_pos;
    if n_pos == 0 || n_neg == 0 {
        return Err(Error::Config(format!(
            "ROC AUC needs both classes, got {n_pos} positives and {n_neg} negatives"
        )));
    }
    let mut idx: Vec<usize> = (0..scores.len()).collect();
    idx.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    // Mid-ranks (1-based) over runs of equal scores.
    let mut rank_sum_pos = 0.0;
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && scores[idx[j + 1]] == scores[idx[i]] {
            j += 1;
        }
        let mid = (i + j) as f64 / 2.0 + 1.0;
        rank_sum_pos += mid * idx[i..=j].iter().filter(|&&k| labels[k]).count() as f64;
        i = j + 1;
    }
    let u = rank_sum_pos - (n_pos * (n_pos + 1)) as f64 / 2.0;
    Ok(u / (n_pos as f64 * n_neg as f64))
}

/// Separation of same-place and different-place pairs by an embedding's similarity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimilarityReport {
    /// Same-place pairs.
    pub n_same: usize,
    /// Different-place pairs.
    pub n_different: usize,
    /// Mean similarity of the same-place pairs.
    pub same_mean: f64,
    /// Mean similarity of the different-place pairs.
    pub different_mean: f64,
    /// ROC AUC of the similarity as a same-place score.
    pub auc: f64,
    /// The threshold `s_th` the next two figures are taken at.
    pub threshold: f64,
    /// Precision of `s ≥ s_th` (NaN when no pair reaches it).
    pub precision: f64,
    /// Recall of `s ≥ s_th`.
    pub recall: f64,
}

impl SimilarityReport {
    /// The report for `similarities` of pairs labelled `same`, decisions at `threshold`.
    ///
    /// # Errors
    /// As [`roc_auc`].
    pub fn new(similarities: &[f64], same: &[bool], threshold: f64) -> Result<Self> {
        let auc = roc_auc(similarities, same)?;
        let mean = |want: bool| {
            let v: Vec<f64> = similarities
                .iter()
                .zip(same)
                .filter(|(_, l)| **l == want)
                .map(|(s, _)| *s)
                .collect();
            (v.len(), v.iter().sum::<f64>() / v.len() as f64)
        };
        let (n_same, same_mean) = mean(true);
        let (n_different, different_mean) = mean(false);
        let predicted = similarities.iter().filter(|&&s| s >= threshold).count();
        let hits = similarities
            .iter()
            .zip(same)
            .filter(|(s, l)| **l && **s >= threshold)
            .count();
        Ok(Self {
            n_same,
            n_different,
            same_mean,
            different_mean,
            auc,
            threshold,
            precision: if predicted == 0 {
                f64::NAN
            } else {
                hits as f64 / predicted as f64
            },
            recall: hits as f64 / n_same as f64,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the fraction of (positive, negative) pairs ordered correctly.
    fn auc_brute(s: &[f64], l: &[bool]) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for i in (0..s.len()).filter(|&i| l[i]) {
            for j in (0..s.len()).filter(|&j| !l[j]) {
                den += 1.0;
                num += if s[i] > s[j] {
                    1.0
                } else if s[i] == s[j] {
                    0.5
                } else {
                    0.0
                };
            }
        }
        num / den
    }

    #[test]
    fn auc_matches_brute_force_with_ties() {
        let s = [0.1, 0.4, 0.4, 0.9, 0.2, 0.4, 0.7, 0.1, 0.0, 0.9];
        let l = [
            false, true, false, true, false, true, false, true, false, false,
        ];
        assert!((roc_auc(&s, &l).unwrap() - auc_brute(&s, &l)).abs() < 1e-15);
        assert_eq!(roc_auc(&[1.0, 0.0], &[true, false]).unwrap(), 1.0);
        assert_eq!(roc_auc(&[0.0, 1.0], &[true, false]).unwrap(), 0.0);
        assert_eq!(roc_auc(&[0.5, 0.5], &[true, false]).unwrap(), 0.5);
        assert!(roc_auc(&[0.5], &[true]).is_err());
        assert!(roc_auc(&[0.5, f64::NAN], &[true, false]).is_err());
        assert!(roc_auc(&[0.5, 0.1], &[true]).is_err());
    }

    #[test]
    fn report_counts_precision_and_recall() {
        let s = [0.9, 0.5, 0.3, 0.6, 0.1];
        let l = [true, true, true, false, false];
        let r = SimilarityReport::new(&s, &l, 0.4).unwrap();
        assert_eq!((r.n_same, r.n_different), (3, 2));
        assert!((r.precision - 2.0 / 3.0).abs() < 1e-15);
        assert!((r.recall - 2.0 / 3.0).abs() < 1e-15);
        assert!((r.same_mean - 1.7 / 3.0).abs() < 1e-15);
        assert!((r.different_mean - 0.35).abs() < 1e-15);
        assert!(
            SimilarityReport::new(&s, &l, 0.95)
                .unwrap()
                .precision
                .is_nan()
        );
        assert_eq!(cosine(&[1.0, 0.0], &[0.0, 0.0]), 0.0);
        assert!((cosine(&[1.0, 1.0], &[2.0, 2.0]) - 1.0).abs() < 1e-15);
    }
}
