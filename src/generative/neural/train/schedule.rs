//! Learning-rate schedules.

use serde::{Deserialize, Serialize};

/// A learning rate as a function of the step `t` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LrSchedule {
    /// `η_t = η`.
    Constant(f64),
    /// Linear warm-up from `peak/warmup` to `peak` over `warmup` steps, then cosine decay
    /// `η_t = η_min + ½(peak − η_min)(1 + cos(π·(t − warmup)/(total − warmup)))` reaching
    /// `min` at `t = total` and staying there (Loshchilov & Hutter 2017, SGDR without restarts).
    WarmupCosine {
        /// Peak rate.
        peak: f64,
        /// Final rate.
        min: f64,
        /// Warm-up steps.
        warmup: usize,
        /// Total steps.
        total: usize,
    },
}

impl LrSchedule {
    /// The rate at step `t`.
    pub fn at(&self, t: usize) -> f64 {
        match *self {
            LrSchedule::Constant(lr) => lr,
            LrSchedule::WarmupCosine {
                peak,
                min,
                warmup,
                total,
            } => {
                if t < warmup {
                    peak * (t + 1) as f64 / warmup as f64
                } else if t >= total || total <= warmup {
                    min
                } else {
                    let p = (t - warmup) as f64 / (total - warmup) as f64;
                    min + 0.5 * (peak - min) * (1.0 + (std::f64::consts::PI * p).cos())
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warmup_cosine_shape() {
        let s = LrSchedule::WarmupCosine {
            peak: 1.0,
            min: 0.1,
            warmup: 4,
            total: 14,
        };
        assert!((s.at(0) - 0.25).abs() < 1e-12);
        assert!((s.at(3) - 1.0).abs() < 1e-12);
        assert!((s.at(4) - 1.0).abs() < 1e-12);
        assert!((s.at(9) - 0.55).abs() < 1e-12);
        assert!((s.at(14) - 0.1).abs() < 1e-12);
        assert!((s.at(100) - 0.1).abs() < 1e-12);
        for t in 4..14 {
            assert!(s.at(t + 1) <= s.at(t));
        }
    }
}
