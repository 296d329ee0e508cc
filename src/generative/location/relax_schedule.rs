//! The choice between the two relaxation schedules of eq. 16.

use super::relax::relax_links;
use super::relax_jacobi::relax_links_jacobi;
use crate::Result;
use crate::geometry::Pose2;
use serde::{Deserialize, Serialize};

/// Order in which a relaxation pass applies eq. 16's corrections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum RelaxationSchedule {
    /// Link by link, each correction seeing the ones before it in the same
    /// pass (RatSLAM's order): [`relax_links`]. The default.
    #[default]
    GaussSeidel,
    /// All nodes at once from the poses of the previous pass, each node moved
    /// by `correction` times the mean of its links' residuals:
    /// [`relax_links_jacobi`]. Independent of the link order, least-squares
    /// fixed point, cheaper passes (they vectorise) but slower to spread a
    /// correction along a chain.
    Jacobi,
}

/// Relaxes map poses with the given schedule: [`relax_links`] or
/// [`relax_links_jacobi`] (same arguments, returns and errors).
pub fn relax_links_with(
    schedule: RelaxationSchedule,
    poses: &mut [Pose2],
    links: &[(usize, usize, Pose2)],
    correction: f64,
    loops: usize,
    tolerance: f64,
) -> Result<f64> {
    match schedule {
        RelaxationSchedule::GaussSeidel => relax_links(poses, links, correction, loops, tolerance),
        RelaxationSchedule::Jacobi => {
            relax_links_jacobi(poses, links, correction, loops, tolerance)
        }
    }
}
