//! Segmentation figures from a confusion matrix: pixel accuracy, per-class IoU and mIoU
//! (the figures paper 001 §4.1.1 reports on SUN RGB-D).

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Pixel counts `m[t][p]` of true class `t` predicted as `p`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConfusionMatrix {
    classes: usize,
    counts: Vec<u64>,
}

impl ConfusionMatrix {
    /// An empty matrix over `classes` classes.
    pub fn new(classes: usize) -> Self {
        Self {
            classes,
            counts: vec![0; classes * classes],
        }
    }

    /// The number of classes.
    pub fn classes(&self) -> usize {
        self.classes
    }

    /// Adds one image: `truth[i]` against `predicted[i]` for every pixel.
    ///
    /// # Errors
    /// [`Error::Shape`] when the two differ in length; [`Error::OutOfRange`] for a label
    /// `≥ classes` (nothing is added).
    pub fn add(&mut self, truth: &[u8], predicted: &[u8]) -> Result<()> {
        if truth.len() != predicted.len() {
            return Err(Error::Shape {
                what: "predicted labels".into(),
                expected: format!("{} pixels (the truth's)", truth.len()),
                found: predicted.len().to_string(),
            });
        }
        let k = self.classes;
        if let Some(&l) = truth.iter().chain(predicted).find(|&&l| l as usize >= k) {
            return Err(Error::OutOfRange {
                what: "segmentation label".into(),
                index: l as usize,
                bound: k,
            });
        }
        for (&t, &p) in truth.iter().zip(predicted) {
            self.counts[t as usize * k + p as usize] += 1;
        }
        Ok(())
    }

    /// Pixels of true class `t` predicted as `p` (0 outside the matrix).
    pub fn count(&self, t: usize, p: usize) -> u64 {
        if t < self.classes && p < self.classes {
            self.counts[t * self.classes + p]
        } else {
            0
        }
    }

    /// All pixels counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Pixels whose true class is `c`.
    pub fn support(&self, c: usize) -> u64 {
        (0..self.classes).map(|p| self.count(c, p)).sum()
    }

    /// The share of pixels labelled correctly, `Σ_c m[c][c] / Σ m` (NaN when empty).
    pub fn pixel_accuracy(&self) -> f64 {
        let right: u64 = (0..self.classes).map(|c| self.count(c, c)).sum();
        right as f64 / self.total() as f64
    }

    /// Intersection over union of class `c`, `m[c][c] / (Σ_p m[c][p] + Σ_t m[t][c] − m[c][c])`;
    /// `None` for a class that is neither in the truth nor predicted.
    pub fn iou(&self, c: usize) -> Option<f64> {
        let tp = self.count(c, c);
        let predicted: u64 = (0..self.classes).map(|t| self.count(t, c)).sum();
        let union = self.support(c) + predicted - tp;
        (union > 0).then(|| tp as f64 / union as f64)
    }

    /// Mean IoU over the classes present in the ground truth (a class only ever predicted,
    /// never true, lowers the IoU of the classes it was confused with but is not averaged
    /// itself); NaN when nothing was counted.
    pub fn mean_iou(&self) -> f64 {
        let ious: Vec<f64> = (0..self.classes)
            .filter(|&c| self.support(c) > 0)
            .filter_map(|c| self.iou(c))
            .collect();
        ious.iter().sum::<f64>() / ious.len() as f64
    }

    /// The most frequent true class (lowest on ties), `None` when empty.
    pub fn majority_class(&self) -> Option<usize> {
        (self.total() > 0).then(|| {
            (0..self.classes)
                .rev()
                .max_by_key(|&c| self.support(c))
                .unwrap_or(0)
        })
    }

    /// The matrix a constant prediction of class `c` would have given on the same pixels
    /// (the majority-class baseline is `self.constant(self.majority_class())`).
    pub fn constant(&self, c: usize) -> Self {
        let mut m = Self::new(self.classes);
        if c < self.classes {
            for t in 0..self.classes {
                m.counts[t * self.classes + c] = self.support(t);
            }
        }
        m
    }

    /// Adds the counts of `other` (same class count).
    ///
    /// # Errors
    /// [`Error::Shape`] for matrices of different sizes.
    pub fn merge(&mut self, other: &Self) -> Result<()> {
        if other.classes != self.classes {
            return Err(Error::Shape {
                what: "confusion matrix".into(),
                expected: format!("{} classes", self.classes),
                found: format!("{} classes", other.classes),
            });
        }
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        Ok(())
    }
}
