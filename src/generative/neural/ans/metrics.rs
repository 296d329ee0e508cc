//! Map scores of the mapper: per channel IoU and F1 of the cells above a threshold, and
//! pixel (cell) accuracy, pooled over frames (the map-quality figures ANS reports as
//! accuracy and coverage; paper 002 §5.3.1 compares predicted maps with the true ones).

use crate::{Error, Result};

/// Confusion counts of one binary map channel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BinaryCounts {
    /// Cells predicted on and true on.
    pub tp: u64,
    /// Predicted on, true off.
    pub fp: u64,
    /// Predicted off, true on.
    pub fn_: u64,
    /// Predicted off, true off.
    pub tn: u64,
}

impl BinaryCounts {
    /// `tp / (tp + fp + fn)` (NaN when neither map has a cell on).
    pub fn iou(&self) -> f64 {
        self.tp as f64 / (self.tp + self.fp + self.fn_) as f64
    }

    /// `2 tp / (2 tp + fp + fn)` (NaN when neither map has a cell on).
    pub fn f1(&self) -> f64 {
        2.0 * self.tp as f64 / (2 * self.tp + self.fp + self.fn_) as f64
    }

    /// `(tp + tn) / all` (NaN for no cells).
    pub fn accuracy(&self) -> f64 {
        (self.tp + self.tn) as f64 / self.total() as f64
    }

    /// Cells counted.
    pub fn total(&self) -> u64 {
        self.tp + self.fp + self.fn_ + self.tn
    }

    /// Share of the true cells that are on.
    pub fn true_share(&self) -> f64 {
        (self.tp + self.fn_) as f64 / self.total() as f64
    }
}

/// [`BinaryCounts`] of the obstacle (channel 0) and explored (channel 1) maps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapScores {
    /// Channel 0 and channel 1.
    pub channels: [BinaryCounts; 2],
    /// A cell is on when its probability is at least this (0.5 by default).
    pub threshold: f32,
}

impl Default for MapScores {
    fn default() -> Self {
        Self::new(0.5)
    }
}

impl MapScores {
    /// Empty counts at `threshold`.
    pub fn new(threshold: f32) -> Self {
        Self {
            channels: [BinaryCounts::default(); 2],
            threshold,
        }
    }

    /// Adds one frame: `truth` (0/1) and `predicted` probabilities, `2·cells²` each
    /// (obstacle plane then explored plane).
    ///
    /// # Errors
    /// [`Error::Shape`] for lengths that differ or are odd.
    pub fn add(&mut self, truth: &[u8], predicted: &[f32]) -> Result<()> {
        if truth.len() != predicted.len() || truth.len() % 2 != 0 {
            return Err(Error::Shape {
                what: "map scores: truth and prediction".into(),
                expected: format!("two equal planes ({} values)", truth.len()),
                found: predicted.len().to_string(),
            });
        }
        let half = truth.len() / 2;
        for (i, (&t, &p)) in truth.iter().zip(predicted).enumerate() {
            let c = &mut self.channels[i / half];
            match (p >= self.threshold, t != 0) {
                (true, true) => c.tp += 1,
                (true, false) => c.fp += 1,
                (false, true) => c.fn_ += 1,
                (false, false) => c.tn += 1,
            }
        }
        Ok(())
    }

    /// The obstacle channel's counts.
    pub fn obstacle(&self) -> &BinaryCounts {
        &self.channels[0]
    }

    /// The explored channel's counts.
    pub fn explored(&self) -> &BinaryCounts {
        &self.channels[1]
    }

    /// Cell accuracy over both channels.
    pub fn pixel_accuracy(&self) -> f64 {
        let [a, b] = self.channels;
        (a.tp + a.tn + b.tp + b.tn) as f64 / (a.total() + b.total()) as f64
    }
}
