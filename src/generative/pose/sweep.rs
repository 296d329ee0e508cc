//! A sweep: the last few range scans, carried into the current body frame
//! by odometry.
//!
//! A 90° camera sees one wall face at a time; turning on the spot, a single
//! scan may hold one line and constrain nothing. Over a few steps the
//! odometry is accurate to centimetres, so the recent scans stacked in the
//! current frame form a wider scan for [`scan_posterior`](super::scan_posterior).

use super::{Pose2, Scan};
use crate::{Error, Result};
use std::collections::VecDeque;

/// The most recent scans with the odometric pose each was taken at.
#[derive(Debug, Clone)]
pub struct Sweep {
    scans: VecDeque<(Pose2, Scan)>,
    odometry: Pose2,
    capacity: usize,
}

impl Sweep {
    /// An empty sweep of at most `capacity` scans; errors on 0.
    pub fn new(capacity: usize) -> Result<Self> {
        if capacity == 0 {
            return Err(Error::Config("a sweep holds at least one scan".into()));
        }
        Ok(Self {
            scans: VecDeque::with_capacity(capacity),
            odometry: Pose2::default(),
            capacity,
        })
    }

    /// Moves the body frame by the odometry increment `delta` (eq. 14's
    /// `Δp`, in the previous body frame).
    pub fn advance(&mut self, delta: &Pose2) {
        self.odometry = self.odometry.compose(delta);
    }

    /// Adds a scan taken in the current body frame (the oldest is dropped when full).
    pub fn push(&mut self, scan: Scan) {
        if self.scans.len() == self.capacity {
            self.scans.pop_front();
        }
        self.scans.push_back((self.odometry, scan));
    }

    /// All points in the current body frame.
    pub fn points(&self) -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(self.scans.iter().map(|(_, s)| s.len()).sum());
        for (at, scan) in &self.scans {
            let to_now = at.relative_to(&self.odometry);
            for p in scan.points() {
                let q = to_now.compose(&Pose2::new(p[0], p[1], 0.0));
                out.push([q.x, q.y]);
            }
        }
        out
    }

    /// Scans held.
    pub fn len(&self) -> usize {
        self.scans.len()
    }

    /// True without scans.
    pub fn is_empty(&self) -> bool {
        self.scans.is_empty()
    }

    /// Forgets all scans.
    pub fn clear(&mut self) {
        self.scans.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_seen_earlier_is_carried_into_the_current_frame() {
        let mut s = Sweep::new(2).unwrap();
        // a point 2 m ahead
        s.push(Scan::from_points(vec![[2.0, 0.0]]).unwrap());
        // drive 0.5 m forward, then turn left by 90°
        s.advance(&Pose2::new(0.5, 0.0, 0.0));
        s.advance(&Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
        s.push(Scan::from_points(vec![[1.0, 0.0]]).unwrap());
        let p = s.points();
        // the old point is now 1.5 m to the right (−y); the new one 1 m ahead
        assert!(
            (p[0][0]).abs() < 1e-12 && (p[0][1] + 1.5).abs() < 1e-12,
            "{p:?}"
        );
        assert_eq!(p[1], [1.0, 0.0]);
        // capacity 2: a third scan drops the first
        s.push(Scan::from_points(vec![[3.0, 0.0]]).unwrap());
        assert_eq!(s.len(), 2);
        assert_eq!(s.points(), vec![[1.0, 0.0], [3.0, 0.0]]);
        s.clear();
        assert!(s.is_empty() && s.points().is_empty());
        assert!(Sweep::new(0).is_err());
    }
}
