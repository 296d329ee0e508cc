//! The `F_vo` shipped with the crate (embedded with `include_bytes!`): trained by
//! `actinf train fvo` on expert drives in the procedural training apartments
//! ([`VoConfig::cpu`]). The command that reproduces it and its drift figures are in
//! `models/README.md` and `papers/000-topological-memory-tmft.md`.
//!
//! ```
//! use actinf::generative::neural::odometry::shipped;
//! let f_vo = shipped::apartments()?;
//! assert_eq!(f_vo.config().encoder.channels, 8);
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{VisualOdometry, VoConfig};
use crate::Result;

/// The bytes of `models/fvo_apartments.safetensors`.
pub const APARTMENTS_BYTES: &[u8] = include_bytes!("../../../../models/fvo_apartments.safetensors");

/// The shipped `F_vo` for the procedural apartments.
///
/// # Errors
/// Only if the embedded file were corrupt (a test loads it).
pub fn apartments() -> Result<VisualOdometry> {
    VisualOdometry::from_bytes_named(
        APARTMENTS_BYTES,
        Some(&VoConfig::cpu()),
        "shipped F_vo (models/fvo_apartments.safetensors)",
    )
}
