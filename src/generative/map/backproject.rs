//! Depth images to point clouds in the world frame (paper `001`, eq. 1–3).
//!
//! A pixel `(u, v)` (column, row, integer at the pixel centre) with depth `d` lies on the ray
//! `m_c = ((u − c_x) / f_x, (v − c_y) / f_y, 1)` of the optical frame (x right, y down,
//! z forward). Two depth conventions exist:
//!
//! * [`DepthKind::ZDepth`] — `d` is the distance along the optical axis, so `M = d · m_c`.
//!   Our renderer, TUM RGB-D and most RGB-D cameras give this.
//! * [`DepthKind::Range`] — `d` is the distance along the ray, so `M = d · m_c / ‖m_c‖₂`
//!   (paper `001`, eq. 3; lidar-style and some simulators).
//!
//! The point is then carried to the world by the camera pose, `M_w = R M + t` (the inverse
//! of eq. 1's world-to-camera `[R | T]`).

use crate::{Error, Result};

/// Pinhole intrinsics (pixels) and the image size they belong to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x (pixels).
    pub fx: f64,
    /// Focal length along y (pixels).
    pub fy: f64,
    /// Principal point, column (pixel centres at integers).
    pub cx: f64,
    /// Principal point, row.
    pub cy: f64,
    /// Image width (pixels).
    pub width: usize,
    /// Image height (pixels).
    pub height: usize,
}

impl Intrinsics {
    /// The Kinect intrinsics TUM RGB-D recommends for its `freiburg` sequences when no
    /// calibration is given (`f = 525`, `c = (319.5, 239.5)`, 640 × 480).
    pub const TUM_DEFAULT: Intrinsics = Intrinsics {
        fx: 525.0,
        fy: 525.0,
        cx: 319.5,
        cy: 239.5,
        width: 640,
        height: 480,
    };

    /// A centred pinhole of square pixels with focal length `f` (pixels), as our renderer
    /// uses (`c = (W/2 − ½, H/2 − ½)`).
    pub fn centred(width: usize, height: usize, f: f64) -> Self {
        Self {
            fx: f,
            fy: f,
            cx: width as f64 / 2.0 - 0.5,
            cy: height as f64 / 2.0 - 0.5,
            width,
            height,
        }
    }

    /// Checks that the focal lengths are finite and positive and the size is not empty.
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<()> {
        let ok = [self.fx, self.fy].iter().all(|f| f.is_finite() && *f > 0.0)
            && self.cx.is_finite()
            && self.cy.is_finite()
            && self.width > 0
            && self.height > 0;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidValue {
                what: "camera intrinsics".into(),
                index: "fx, fy, cx, cy, width, height".into(),
                value: format!("{self:?}"),
                reason: "focal lengths must be finite and > 0, the image non-empty".into(),
            })
        }
    }
}

/// What a depth value measures (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthKind {
    /// Distance along the optical axis.
    ZDepth,
    /// Distance along the pixel's ray.
    Range,
}

/// A rigid transform `p ↦ R p + t` (here: optical frame to world).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidTransform {
    /// Rotation matrix, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Translation (m).
    pub translation: [f64; 3],
}

impl RigidTransform {
    /// From a translation and a unit quaternion `[qx, qy, qz, qw]` (TUM's order); the
    /// quaternion is normalised.
    ///
    /// # Errors
    /// Non-finite values or a zero quaternion.
    pub fn from_quaternion(translation: [f64; 3], q: [f64; 4]) -> Result<Self> {
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 1e-9) || translation.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidValue {
                what: "pose".into(),
                index: "translation, quaternion".into(),
                value: format!("{translation:?}, {q:?}"),
                reason: "must be finite with a non-zero quaternion".into(),
            });
        }
        let [x, y, z, w] = q.map(|v| v / n);
        let rotation = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        Ok(Self {
            rotation,
            translation,
        })
    }

    /// The optical frame of a level camera `height` metres above a ground robot at
    /// `(x, y, θ)` (body frame x forward, y left, z up): optical z is body x, optical x is
    /// body −y, optical y is body −z.
    pub fn level_camera(x: f64, y: f64, theta: f64, height: f64) -> Self {
        let (s, c) = theta.sin_cos();
        // Columns: images of the optical axes x_c, y_c, z_c in the world.
        let xc = [s, -c, 0.0];
        let yc = [0.0, 0.0, -1.0];
        let zc = [c, s, 0.0];
        Self {
            rotation: [
                [xc[0], yc[0], zc[0]],
                [xc[1], yc[1], zc[1]],
                [xc[2], yc[2], zc[2]],
            ],
            translation: [x, y, height],
        }
    }

    /// A body pose `(translation, quaternion)` in the body convention (x forward, z up)
    /// turned into the pose of its optical frame.
    ///
    /// # Errors
    /// As [`RigidTransform::from_quaternion`].
    pub fn body_to_optical(translation: [f64; 3], q: [f64; 4]) -> Result<Self> {
        let body = Self::from_quaternion(translation, q)?;
        let opt = Self::level_camera(0.0, 0.0, 0.0, 0.0).rotation;
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| body.rotation[i][k] * opt[k][j]).sum();
            }
        }
        Ok(Self {
            rotation: r,
            translation,
        })
    }

    /// `R p + t`.
    #[inline]
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        std::array::from_fn(|i| {
            r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i]
        })
    }
}

/// A point cloud in the world frame with its sensor origin and optional per-point labels.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct PointCloud {
    /// Where the rays start (the optical centre).
    pub origin: [f32; 3],
    /// Points (m).
    pub points: Vec<[f32; 3]>,
    /// One label per point, when the image had labels.
    pub labels: Option<Vec<u8>>,
}

/// Back-projects a depth image (row-major, `W · H`, metres) with optional labels of the same
/// size. Pixels with depth 0, non-finite depth or depth beyond `max_depth` are dropped;
/// `stride` keeps every `stride`-th pixel in both directions.
///
/// # Errors
/// Invalid intrinsics, images of the wrong size, a zero stride.
pub fn back_project(
    depth: &[f32],
    labels: Option<&[u8]>,
    intrinsics: &Intrinsics,
    kind: DepthKind,
    camera_to_world: &RigidTransform,
    max_depth: f64,
    stride: usize,
) -> Result<PointCloud> {
    intrinsics.validate()?;
    let n = intrinsics.width * intrinsics.height;
    let wrong = |what: &str, len: usize| Error::Shape {
        what: what.into(),
        expected: format!("{} x {} = {n} pixels", intrinsics.height, intrinsics.width),
        found: format!("{len}"),
    };
    if depth.len() != n {
        return Err(wrong("depth image", depth.len()));
    }
    if let Some(l) = labels
        && l.len() != n
    {
        return Err(wrong("label image", l.len()));
    }
    if stride == 0 {
        return Err(Error::Config("back-projection stride must be ≥ 1".into()));
    }
    let t = camera_to_world.translation;
    let mut cloud = PointCloud {
        origin: t.map(|v| v as f32),
        points: Vec::with_capacity(n / (stride * stride)),
        labels: labels.map(|_| Vec::with_capacity(n / (stride * stride))),
    };
    for v in (0..intrinsics.height).step_by(stride) {
        let yc = (v as f64 - intrinsics.cy) / intrinsics.fy;
        for u in (0..intrinsics.width).step_by(stride) {
            let d = depth[v * intrinsics.width + u] as f64;
            if !(d.is_finite() && d > 0.0 && d <= max_depth) {
                continue;
            }
            let xc = (u as f64 - intrinsics.cx) / intrinsics.fx;
            let scale = match kind {
                DepthKind::ZDepth => d,
                DepthKind::Range => d / (xc * xc + yc * yc + 1.0).sqrt(),
            };
            let p = camera_to_world.apply([xc * scale, yc * scale, scale]);
            cloud.points.push(p.map(|c| c as f32));
            if let (Some(out), Some(l)) = (&mut cloud.labels, labels) {
                out.push(l[v * intrinsics.width + u]);
            }
        }
    }
    Ok(cloud)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_camera_looks_along_the_heading() {
        let t = RigidTransform::level_camera(1.0, 2.0, std::f64::consts::FRAC_PI_2, 0.5);
        // 2 m straight ahead of a robot facing +y.
        let p = t.apply([0.0, 0.0, 2.0]);
        assert!(
            (p[0] - 1.0).abs() < 1e-12 && (p[1] - 4.0).abs() < 1e-12 && (p[2] - 0.5).abs() < 1e-12
        );
        // Image right (+x_c) is the robot's right (−x world when facing +y); down is −z.
        let r = t.apply([1.0, 1.0, 0.0]);
        assert!((r[0] - 2.0).abs() < 1e-12 && (r[2] + 0.5).abs() < 1e-12);
        let q = [0.0, 0.0, (0.25f64).sin(), (0.25f64).cos()];
        let b = RigidTransform::body_to_optical([1.0, 2.0, 0.5], q).unwrap();
        let l = RigidTransform::level_camera(1.0, 2.0, 0.5, 0.5);
        for (a, c) in b.rotation.iter().flatten().zip(l.rotation.iter().flatten()) {
            assert!((a - c).abs() < 1e-12);
        }
    }

    #[test]
    fn z_depth_and_range_agree_on_the_axis_and_differ_off_it() {
        let k = Intrinsics::centred(4, 2, 2.0);
        let id = RigidTransform::from_quaternion([0.0; 3], [0.0, 0.0, 0.0, 1.0]).unwrap();
        let depth = vec![2.0f32; 8];
        let z = back_project(&depth, None, &k, DepthKind::ZDepth, &id, 10.0, 1).unwrap();
        let r = back_project(&depth, None, &k, DepthKind::Range, &id, 10.0, 1).unwrap();
        for (a, b) in z.points.iter().zip(&r.points) {
            assert!((a[2] - 2.0).abs() < 1e-6);
            let norm = (b.iter().map(|v| (*v as f64).powi(2)).sum::<f64>()).sqrt();
            assert!((norm - 2.0).abs() < 1e-5);
        }
        assert!(back_project(&depth[..7], None, &k, DepthKind::ZDepth, &id, 10.0, 1).is_err());
        let holes = vec![0.0f32, f32::NAN, 11.0, 2.0, 2.0, 2.0, 2.0, 2.0];
        let c = back_project(&holes, Some(&[1; 8]), &k, DepthKind::ZDepth, &id, 10.0, 1).unwrap();
        assert_eq!(c.points.len(), 5);
        assert_eq!(c.labels.unwrap().len(), 5);
    }
}
