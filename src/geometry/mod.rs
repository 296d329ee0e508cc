//! Planar geometry shared by every layer: one [`Pose2`] (SE(2) poses and transforms),
//! [`Twist`] (paper 003 eq. 14 kinematics), [`Vec2`] and the polygon predicates of the
//! ray-cast world. A leaf module: it imports nothing of the crate but [`crate::error`].
//!
//! ```
//! use actinf::geometry::{Pose2, Twist};
//! let start = Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2);
//! let next = start.integrate(&Twist::new(0.5, 0.0), 2.0); // 1 m along the heading
//! assert!((next.y - 1.0).abs() < 1e-12);
//! assert!((next.relative_to(&start).x - 1.0).abs() < 1e-12);
//! ```

mod polygon;
mod pose;
mod vec2;

pub use polygon::{
    convex_distance, in_convex_ccw, point_segment_distance, ray_segment, signed_area,
};
pub use pose::{Pose2, Twist, wrap_angle};
pub use vec2::Vec2;
