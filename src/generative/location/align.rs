//! Least-squares alignment of two planar point sets (Umeyama's method), used
//! to measure a map against ground truth up to the map's arbitrary frame.

use crate::{Error, Result};

/// A planar similarity transform `q = s R(θ) p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity2 {
    /// Scale `s` (1 for a rigid alignment).
    pub scale: f64,
    /// Rotation angle θ (rad).
    pub rotation: f64,
    /// Translation `t`.
    pub translation: [f64; 2],
    /// Root-mean-square distance between the aligned source and the target.
    pub rms: f64,
}

impl Similarity2 {
    /// Applies the transform to a point.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.rotation.sin_cos();
        [
            self.scale * (c * p[0] - s * p[1]) + self.translation[0],
            self.scale * (s * p[0] + c * p[1]) + self.translation[1],
        ]
    }
}

/// The transform minimising `Σ ‖q_i − (s R p_i + t)‖²` (Umeyama 1991), with
/// the scale fixed to 1 unless `with_scale`.
///
/// Errors when the sets differ in length, hold fewer than two points, or
/// contain non-finite coordinates.
pub fn align_similarity(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    with_scale: bool,
) -> Result<Similarity2> {
    if src.len() != dst.len() || src.len() < 2 {
        return Err(Error::Shape {
            what: "point sets to align".into(),
            expected: "two sets of equal length ≥ 2".into(),
            found: format!("{} and {}", src.len(), dst.len()),
        });
    }
    if src.iter().chain(dst).flatten().any(|v| !v.is_finite()) {
        return Err(Error::InvalidValue {
            what: "point sets to align".into(),
            index: "[..]".into(),
            value: "non-finite".into(),
            reason: "coordinates must be finite".into(),
        });
    }
    let n = src.len() as f64;
    let mean = |v: &[[f64; 2]]| {
        let (x, y) = v.iter().fold((0.0, 0.0), |a, p| (a.0 + p[0], a.1 + p[1]));
        [x / n, y / n]
    };
    let (ms, md) = (mean(src), mean(dst));
    // cross-covariance terms: a = Σ (p·q), b = Σ (p × q), var = Σ ‖p‖²
    let (mut a, mut b, mut var) = (0.0, 0.0, 0.0);
    for (p, q) in src.iter().zip(dst) {
        let (px, py) = (p[0] - ms[0], p[1] - ms[1]);
        let (qx, qy) = (q[0] - md[0], q[1] - md[1]);
        a += px * qx + py * qy;
        b += px * qy - py * qx;
        var += px * px + py * py;
    }
    let rotation = b.atan2(a);
    let scale = if with_scale && var > 0.0 {
        a.hypot(b) / var
    } else {
        1.0
    };
    let (s, c) = rotation.sin_cos();
    let translation = [
        md[0] - scale * (c * ms[0] - s * ms[1]),
        md[1] - scale * (s * ms[0] + c * ms[1]),
    ];
    let mut t = Similarity2 {
        scale,
        rotation,
        translation,
        rms: 0.0,
    };
    let sq: f64 = src
        .iter()
        .zip(dst)
        .map(|(p, q)| {
            let r = t.apply(*p);
            (r[0] - q[0]).powi(2) + (r[1] - q[1]).powi(2)
        })
        .sum();
    t.rms = (sq / n).sqrt();
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_similarity() {
        let src = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [-3.0, 0.5]];
        let truth = Similarity2 {
            scale: 1.7,
            rotation: 2.1,
            translation: [4.0, -1.0],
            rms: 0.0,
        };
        let dst: Vec<[f64; 2]> = src.iter().map(|p| truth.apply(*p)).collect();
        let t = align_similarity(&src, &dst, true).unwrap();
        assert!((t.scale - 1.7).abs() < 1e-12 && (t.rotation - 2.1).abs() < 1e-12);
        assert!(t.rms < 1e-12);
        let r = align_similarity(&src, &dst, false).unwrap();
        assert_eq!(r.scale, 1.0);
        assert!(r.rms > 0.1);
        assert!(align_similarity(&src[..1], &dst[..1], false).is_err());
    }
}
