//! The velocity regressor shipped with the crate (embedded with `include_bytes!`): trained
//! by `actinf train velocity` on expert drives in paper 001's 7×7 m room
//! ([`VelocityConfig::cpu`]). The command that reproduces it and its curves are in
//! `models/README.md` and `papers/001-semantic-slam.md`.
//!
//! ```
//! use actinf::generative::neural::velocity::shipped;
//! let net = shipped::room()?;
//! assert_eq!(net.config().channels, 4);
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{VelocityConfig, VelocityRegressor};
use crate::Result;

/// The bytes of `models/velocity_room.safetensors`.
pub const ROOM_BYTES: &[u8] = include_bytes!("../../../../models/velocity_room.safetensors");

/// The shipped velocity regressor for the room.
///
/// # Errors
/// Only if the embedded file were corrupt (a test loads it).
pub fn room() -> Result<VelocityRegressor> {
    VelocityRegressor::from_bytes_named(
        ROOM_BYTES,
        Some(&VelocityConfig::cpu()),
        "shipped velocity regressor (models/velocity_room.safetensors)",
    )
}
