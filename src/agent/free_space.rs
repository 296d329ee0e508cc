//! Free space ahead from a depth image: for every image column, the horizontal range to the
//! nearest obstacle point (a depth point between 5 cm and 1.5 m above the floor, found by
//! back-projecting through the pinhole camera), at the column's bearing. A robot's local
//! obstacle check, from depth alone.

use crate::world::camera::{CameraConfig, Frame};

/// Range reported for a column that sees no obstacle point (m).
pub const OPEN_RANGE: f64 = 6.0;

/// The free range at one bearing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeRay {
    /// Bearing (rad, counter-clockwise from the optical axis, so left is positive).
    pub bearing: f64,
    /// Horizontal distance to the nearest obstacle point (m), [`OPEN_RANGE`] if none.
    pub range: f64,
}

/// One [`FreeRay`] per column of `frame`, left to right.
///
/// A pixel `(r, c)` with z-depth `z` lies `z·(r + ½ − H/2)/f` below the optical centre and
/// `z·√(1 + x²)` away horizontally, `x = (c + ½ − W/2)/f`; it is an obstacle point when its
/// height above the floor, `h_cam − z·(r + ½ − H/2)/f`, lies in `[0.05, 1.5]` m.
pub fn free_rays(frame: &Frame, camera: &CameraConfig) -> Vec<FreeRay> {
    let f = camera.focal_px();
    let (w, h) = (frame.width, frame.height);
    (0..w)
        .map(|c| {
            let x = (c as f64 + 0.5 - w as f64 / 2.0) / f;
            let mut range = OPEN_RANGE;
            for r in 0..h {
                let z = f64::from(frame.depth[r * w + c]);
                if z <= 0.0 {
                    continue;
                }
                let down = z * (r as f64 + 0.5 - h as f64 / 2.0) / f;
                let height = camera.height_m - down;
                if (0.05..=1.5).contains(&height) {
                    range = range.min(z * (1.0 + x * x).sqrt());
                }
            }
            FreeRay {
                bearing: -x.atan(),
                range,
            }
        })
        .collect()
}

/// The smallest range among rays within `half_width` (rad) of `bearing`
/// ([`OPEN_RANGE`] when none is that close).
pub fn range_towards(rays: &[FreeRay], bearing: f64, half_width: f64) -> f64 {
    rays.iter()
        .filter(|r| (r.bearing - bearing).abs() <= half_width)
        .map(|r| r.range)
        .fold(OPEN_RANGE, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;
    use crate::world::render::Renderer;
    use crate::world::scenes::room;

    #[test]
    fn ranges_match_the_scene_geometry() {
        let scene = room();
        let cam = CameraConfig::default();
        let renderer = Renderer::new(&scene, cam).unwrap();
        // Facing the table (x 1.5–2.7, y 1.5–2.3, 0.75 m high) from 1 m west of it.
        let frame = renderer.render(&Pose2::new(0.5, 1.9, 0.0));
        let rays = free_rays(&frame, &cam);
        assert_eq!(rays.len(), cam.width);
        let ahead = range_towards(&rays, 0.0, 0.05);
        assert!(
            (ahead - 1.0).abs() < 0.08,
            "table edge 1 m ahead, got {ahead}"
        );
        // Bearings span the 90° field of view, left positive.
        assert!(rays[0].bearing > 0.7 && rays[cam.width - 1].bearing < -0.7);
        // Facing the open room from the same spot northwards: farther.
        let frame = renderer.render(&Pose2::new(0.5, 1.9, std::f64::consts::FRAC_PI_2));
        let open = range_towards(&free_rays(&frame, &cam), 0.0, 0.05);
        assert!(open > 2.0, "{open}");
    }
}
