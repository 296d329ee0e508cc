//! The few planar predicates the ray-cast world needs: segment–ray intersection,
//! point-in-convex-polygon, point–segment and point–polygon distance.

use super::Vec2;

/// Intersects the ray `o + t d` (t > 0) with segment `a → b`.
/// Returns `(t, s)` with `s ∈ [0, 1]` the position along the segment, or `None`.
pub fn ray_segment(o: Vec2, d: Vec2, a: Vec2, b: Vec2) -> Option<(f64, f64)> {
    let e = b - a;
    let den = d.cross(e);
    if den.abs() < 1e-12 {
        return None;
    }
    let w = a - o;
    let t = w.cross(e) / den;
    let s = w.cross(d) / den;
    if t > 1e-9 && (0.0..=1.0).contains(&s) {
        Some((t, s))
    } else {
        None
    }
}

/// Distance from `p` to the segment `a → b`.
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let e = b - a;
    let l2 = e.dot(e);
    let t = if l2 > 0.0 {
        ((p - a).dot(e) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.dist(a + e.scale(t))
}

/// Signed area of a polygon (positive when counter-clockwise).
pub fn signed_area(poly: &[Vec2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| poly[i].cross(poly[(i + 1) % n]))
        .sum::<f64>()
        * 0.5
}

/// True if `p` lies inside (or on) the counter-clockwise convex polygon `poly`.
pub fn in_convex_ccw(p: Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    (0..n).all(|i| {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        (b - a).cross(p - a) >= -1e-12
    })
}

/// Distance from `p` to a counter-clockwise convex polygon (0 inside).
pub fn convex_distance(p: Vec2, poly: &[Vec2]) -> f64 {
    if in_convex_ccw(p, poly) {
        return 0.0;
    }
    let n = poly.len();
    (0..n)
        .map(|i| point_segment_distance(p, poly[i], poly[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_segment() {
        let (t, s) = ray_segment(
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(2.0, -1.0),
            Vec2::new(2.0, 1.0),
        )
        .unwrap();
        assert!((t - 2.0).abs() < 1e-12 && (s - 0.5).abs() < 1e-12);
        assert!(
            ray_segment(
                Vec2::new(0.0, 0.0),
                Vec2::new(-1.0, 0.0),
                Vec2::new(2.0, -1.0),
                Vec2::new(2.0, 1.0)
            )
            .is_none()
        );
    }

    #[test]
    fn polygon_predicates() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!((signed_area(&sq) - 1.0).abs() < 1e-12);
        assert!(in_convex_ccw(Vec2::new(0.5, 0.5), &sq));
        assert!(!in_convex_ccw(Vec2::new(1.5, 0.5), &sq));
        assert!((convex_distance(Vec2::new(2.0, 0.5), &sq) - 1.0).abs() < 1e-12);
    }
}
