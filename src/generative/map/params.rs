//! Occupancy sensor model of an OctoMap tree: log-odds updates and clamping (Hornung et al.
//! 2013, eq. 2–4), stored in single precision as OctoMap stores them.

use crate::{Error, Result};

/// `L(p) = ln(p / (1 − p))`, computed in double and rounded to `f32` (OctoMap's `logodds`).
pub fn logodds(p: f64) -> f32 {
    (p / (1.0 - p)).ln() as f32
}

/// `p = 1 − 1 / (1 + e^L)` (OctoMap's `probability`).
pub fn probability(log_odds: f64) -> f64 {
    1.0 - 1.0 / (1.0 + log_odds.exp())
}

/// The parameters of the occupancy update `L(n | z_{1:t}) = max(min(L(n | z_{1:t−1}) + L(n |
/// z_t), l_max), l_min)`, in log-odds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OccupancyParams {
    /// Added to a voxel that holds a measured endpoint (`L(0.7)` by default).
    pub hit: f32,
    /// Added to a voxel a ray passes through (`L(0.4)`).
    pub miss: f32,
    /// Lower clamp (`L(0.1192)`).
    pub clamp_min: f32,
    /// Upper clamp (`L(0.971)`).
    pub clamp_max: f32,
    /// A voxel with `L ≥ occupied` is occupied (`L(0.5) = 0`).
    pub occupied: f32,
}

impl Default for OccupancyParams {
    /// OctoMap's defaults: hit 0.7, miss 0.4, clamping 0.1192 / 0.971, threshold 0.5.
    fn default() -> Self {
        Self::from_probabilities(0.7, 0.4, 0.1192, 0.971, 0.5)
            .expect("the default probabilities are valid")
    }
}

impl OccupancyParams {
    /// Parameters from probabilities, as OctoMap's `setProbHit` and friends take them.
    ///
    /// # Errors
    /// A probability outside (0, 1), a hit ≤ 0.5, a miss ≥ 0.5, or clamps out of order.
    pub fn from_probabilities(
        hit: f64,
        miss: f64,
        clamp_min: f64,
        clamp_max: f64,
        occupied: f64,
    ) -> Result<Self> {
        let all = [hit, miss, clamp_min, clamp_max, occupied];
        let open = |p: f64| p.is_finite() && p > 0.0 && p < 1.0;
        if !all.into_iter().all(open)
            || hit <= 0.5
            || miss >= 0.5
            || clamp_min >= occupied
            || occupied >= clamp_max
        {
            return Err(Error::InvalidValue {
                what: "occupancy probabilities".into(),
                index: "hit, miss, clamp_min, clamp_max, occupied".into(),
                value: format!("{all:?}"),
                reason:
                    "need 0 < miss < 0.5 < hit < 1 and 0 < clamp_min < occupied < clamp_max < 1"
                        .into(),
            });
        }
        Ok(Self {
            hit: logodds(hit),
            miss: logodds(miss),
            clamp_min: logodds(clamp_min),
            clamp_max: logodds(clamp_max),
            occupied: logodds(occupied),
        })
    }

    /// `L + update`, clamped (OctoMap's `updateNodeLogOdds`).
    #[inline]
    pub fn apply(&self, log_odds: f32, update: f32) -> f32 {
        let v = log_odds + update;
        if v < self.clamp_min {
            self.clamp_min
        } else if v > self.clamp_max {
            self.clamp_max
        } else {
            v
        }
    }

    /// Whether an update can change a value (OctoMap skips updates that push a clamped
    /// voxel further against its clamp).
    #[inline]
    pub fn changes(&self, log_odds: f32, update: f32) -> bool {
        !((update >= 0.0 && log_odds >= self.clamp_max)
            || (update <= 0.0 && log_odds <= self.clamp_min))
    }

    /// Whether a voxel of this log-odds counts as occupied.
    #[inline]
    pub fn is_occupied(&self, log_odds: f32) -> bool {
        log_odds >= self.occupied
    }
}
