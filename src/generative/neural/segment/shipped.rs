//! The segmentation network shipped with the crate (embedded with `include_bytes!`): trained
//! by `actinf train seg` on augmented frames of expert drives in training apartments 0–39
//! and the 7×7 m room ([`SegNetConfig::cpu`]). The command that reproduces it and its
//! held-out figures are in `models/README.md` and `papers/001-*.md`.
//!
//! ```
//! use actinf::generative::neural::segment::shipped;
//! let seg = shipped::apartments()?;
//! assert_eq!(seg.config().classes, 11);
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{SegNet, SegNetConfig};
use crate::Result;

/// The bytes of `models/seg_apartments.safetensors`.
pub const APARTMENTS_BYTES: &[u8] = include_bytes!("../../../../models/seg_apartments.safetensors");

/// The shipped segmentation network for the procedural apartments and the room.
///
/// # Errors
/// Only if the embedded file were corrupt (a test loads it).
pub fn apartments() -> Result<SegNet> {
    SegNet::from_bytes_named(
        APARTMENTS_BYTES,
        Some(&SegNetConfig::cpu()),
        "shipped segmentation network (models/seg_apartments.safetensors)",
    )
}
