//! Path integration: odometry kinematics and the pose-cell continuous
//! attractor network that represents the pose posterior `Q(p_t)` (paper 003
//! §4.2, eq. 14–15; RatSLAM / OpenRatSLAM dynamics).
//!
//! * Poses and twists are [`crate::geometry`]'s [`Pose2`](crate::geometry::Pose2) and
//!   [`Twist`](crate::geometry::Twist) (eq. 14 integration).
//! * [`PoseCells`] — the wrapping `(x, y, θ)` attractor network (default
//!   61 × 61 × 36): path integration with sub-cell shifts, view-energy
//!   injection, excitation/inhibition, packet decoding; exposes `Q(p_t)` as a
//!   [`Categorical`](crate::belief::Categorical) and the eq. 10 pose-estimation
//!   term of each step.
//! * [`ViewMemory`] — the episodic (state, pose-cell) memory that injects
//!   energy when the current latent state matches a stored one.
//!
//! ```
//! use actinf::generative::pose::{PoseCells, PoseCellConfig};
//! use actinf::geometry::Twist;
//! let mut pc = PoseCells::new(PoseCellConfig::default())?;   // packet at (30, 30, 18)
//! // θ-layer 18 of 36 heads along π: drive 1 m/s for 2 s at 1 m per cell.
//! for _ in 0..4 {
//!     let step = pc.step(&Twist::new(1.0, 0.0), 0.5, &[])?;
//!     assert!(step.pose_estimation >= 0.0); // eq. 10 pose-estimation term
//! }
//! let [x, y, th] = pc.cell_pose();
//! // about 2 cells along −x (a little less: the packet is spread over a few
//! // headings), and by symmetry exactly no drift in y or θ
//! assert!(x < 28.3 && x > 27.9, "{x}");
//! assert!((y - 30.0).abs() < 1e-9 && (th - 18.0).abs() < 1e-9);
//! // Q(p_t) as a categorical over the 61·61·36 cells
//! assert_eq!(pc.belief().len(), 61 * 61 * 36);
//! # Ok::<(), actinf::Error>(())
//! ```

mod cells;
mod correlative;
mod grid;
mod scan;
mod view;

pub use cells::{Injection, PoseCellConfig, PoseCells, PoseStep};
pub use correlative::{CorrelativeConfig, LikelihoodField, ScanPosterior, scan_posterior};
pub use scan::{Scan, ScanMatch, ScanMatchConfig, match_scans};
pub use view::{
    ViewConfig, ViewMatch, ViewMemory, ViewTemplate, cosine_distance, cosine_distance_with_norms,
    state_norm,
};

#[cfg(test)]
mod tests;
