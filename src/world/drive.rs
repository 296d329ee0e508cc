//! An action-diverse driving policy for recording training data of action-conditioned
//! models (the deep state-space model of paper 003, §4.1/§5.2).
//!
//! Teleop-like and shortest-path driving is mostly straight, so a model trained on it sees
//! few frames in which the angular velocity ω changes the view; its prior
//! `p_θ(s_t | s_{t−1}, a_{t−1})` then learns little of ω's effect, and the lower-level
//! planner (eq. 12, which compares the futures of "turn left", "straight" and "turn right")
//! cannot tell them apart. [`MixedDriver`] drives piecewise-constant twist segments:
//!
//! * **turn in place** `(0, ±ω)` for 0.6–3 s,
//! * **arc** `(v, ±ω)` with `v ∈ [0.1, v_max]` for 1–3 s,
//! * **straight** `(v_max, 0)` for 1–4 s,
//!
//! chosen with probabilities `p_turn`, `p_arc`, `1 − p_turn − p_arc`; the turn rate is the
//! planner's `ω_max` with probability ½, else uniform in `[0.3, ω_max]`, with a random sign.
//! After a collision the current segment is replaced by a turn in place (so the robot does
//! not stay pressed against a rack). Every draw comes from the caller's RNG: same seed, same
//! drive.
//!
//! ```
//! use actinf::world::drive::MixedDriver;
//! use rand::SeedableRng;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let mut d = MixedDriver::default();
//! let tw = d.next_twist(false, 0.2, &mut rng);
//! assert!(tw.v >= 0.0 && tw.v <= 0.25 && tw.omega.abs() <= 1.0 && tw.dt == 0.2);
//! ```

use super::robot::Twist;
use rand::Rng;

/// The kind of the current segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentKind {
    /// `(0, ±ω)`.
    TurnInPlace,
    /// `(v, ±ω)`, `v > 0`.
    Arc,
    /// `(v_max, 0)`.
    Straight,
}

/// Piecewise-constant random twist segments (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct MixedDriver {
    /// Maximum linear velocity (m/s); the planner's "straight" speed (0.25).
    pub v_max: f64,
    /// Maximum angular velocity (rad/s); the planner's turn rate (1.0).
    pub omega_max: f64,
    /// Probability of a turn-in-place segment (0.4).
    pub p_turn: f64,
    /// Probability of an arc segment (0.3).
    pub p_arc: f64,
    current: Option<(SegmentKind, f64, f64, f64)>,
}

impl Default for MixedDriver {
    fn default() -> Self {
        Self {
            v_max: 0.25,
            omega_max: 1.0,
            p_turn: 0.4,
            p_arc: 0.3,
            current: None,
        }
    }
}

impl MixedDriver {
    /// The kind of the segment being driven (`None` before the first call).
    pub fn segment(&self) -> Option<SegmentKind> {
        self.current.map(|c| c.0)
    }

    fn omega<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let m = if rng.random_bool(0.5) {
            self.omega_max
        } else {
            rng.random_range(0.3f64.min(self.omega_max)..=self.omega_max)
        };
        if rng.random_bool(0.5) { m } else { -m }
    }

    fn start<R: Rng + ?Sized>(&mut self, kind: SegmentKind, rng: &mut R) {
        let (v, w, dur) = match kind {
            SegmentKind::TurnInPlace => (0.0, self.omega(rng), rng.random_range(0.6..=3.0)),
            SegmentKind::Arc => (
                rng.random_range(0.1f64.min(self.v_max)..=self.v_max),
                self.omega(rng),
                rng.random_range(1.0..=3.0),
            ),
            SegmentKind::Straight => (self.v_max, 0.0, rng.random_range(1.0..=4.0)),
        };
        self.current = Some((kind, v, w, dur));
    }

    /// The twist to hold for the next `dt` seconds. `collided`: the previous command hit an
    /// obstacle (then a turn-in-place segment starts).
    pub fn next_twist<R: Rng + ?Sized>(&mut self, collided: bool, dt: f64, rng: &mut R) -> Twist {
        let expired = self.current.is_none_or(|c| c.3 <= 1e-9);
        if collided && self.segment() != Some(SegmentKind::TurnInPlace) {
            self.start(SegmentKind::TurnInPlace, rng);
        } else if expired {
            let u: f64 = rng.random();
            let kind = if u < self.p_turn {
                SegmentKind::TurnInPlace
            } else if u < self.p_turn + self.p_arc {
                SegmentKind::Arc
            } else {
                SegmentKind::Straight
            };
            self.start(kind, rng);
        }
        let c = self.current.as_mut().expect("segment started above");
        c.3 -= dt;
        Twist {
            v: c.1,
            omega: c.2,
            dt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn segments_cover_all_kinds_with_bounded_twists_and_are_seeded() {
        let run = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut d = MixedDriver::default();
            let mut out = Vec::new();
            for _ in 0..2000 {
                let t = d.next_twist(false, 0.2, &mut rng);
                out.push((d.segment().unwrap(), t.v, t.omega));
            }
            out
        };
        let a = run(5);
        assert_eq!(a, run(5));
        assert_ne!(a, run(6));
        let frac = |k: SegmentKind| a.iter().filter(|x| x.0 == k).count() as f64 / a.len() as f64;
        // Time shares follow probability × mean duration: turn 0.4·1.8, arc 0.3·2, straight
        // 0.3·2.5 (normalised ≈ 0.33, 0.28, 0.35); loose bounds, but each kind is present.
        for k in [
            SegmentKind::TurnInPlace,
            SegmentKind::Arc,
            SegmentKind::Straight,
        ] {
            assert!(frac(k) > 0.15 && frac(k) < 0.55, "{k:?}: {}", frac(k));
        }
        for &(k, v, w) in &a {
            assert!((0.0..=0.25).contains(&v) && w.abs() <= 1.0);
            match k {
                SegmentKind::TurnInPlace => assert!(v == 0.0 && w.abs() >= 0.3),
                SegmentKind::Arc => assert!(v >= 0.1 && w.abs() >= 0.3),
                SegmentKind::Straight => assert!(v == 0.25 && w == 0.0),
            }
        }
        // Both turn directions, and the planner's exact turn rate, occur often.
        assert!(a.iter().any(|x| x.2 > 0.0) && a.iter().any(|x| x.2 < 0.0));
        assert!(a.iter().filter(|x| x.2.abs() == 1.0).count() > a.len() / 5);
        // Segments are piecewise constant: far fewer changes than steps.
        let changes = a.windows(2).filter(|w| w[0] != w[1]).count();
        assert!(changes < a.len() / 4, "{changes}");
    }

    #[test]
    fn collision_starts_a_turn_in_place() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut d = MixedDriver::default();
        for _ in 0..200 {
            d.next_twist(false, 0.2, &mut rng);
            if d.segment() != Some(SegmentKind::TurnInPlace) {
                let t = d.next_twist(true, 0.2, &mut rng);
                assert_eq!(d.segment(), Some(SegmentKind::TurnInPlace));
                assert_eq!(t.v, 0.0);
                assert!(t.omega.abs() >= 0.3);
                return;
            }
        }
        panic!("no non-turn segment in 200 steps");
    }
}
