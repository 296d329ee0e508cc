//! The `F_sim` shipped with the crate (embedded with `include_bytes!`): trained by
//! `actinf train fsim` on view pairs from the procedural training apartments (RGB-D 64×80,
//! 90° HFOV; [`PlaceEncoderConfig::cpu`]). The command that reproduces it and its held-out
//! figures are in `models/README.md` and `papers/000-topological-memory-tmft.md`.
//!
//! ```
//! use actinf::generative::neural::place::shipped;
//! let f_sim = shipped::apartments()?;
//! assert_eq!(f_sim.config().embedding_dim, 128);
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{PlaceEncoder, PlaceEncoderConfig};
use crate::Result;

/// The bytes of `models/fsim_apartments.safetensors`.
pub const APARTMENTS_BYTES: &[u8] =
    include_bytes!("../../../../models/fsim_apartments.safetensors");

/// The shipped `F_sim` for the procedural apartments.
///
/// # Errors
/// Only if the embedded file were corrupt (a test loads it).
pub fn apartments() -> Result<PlaceEncoder> {
    PlaceEncoder::from_bytes_named(
        APARTMENTS_BYTES,
        Some(&PlaceEncoderConfig::cpu()),
        "shipped F_sim (models/fsim_apartments.safetensors)",
    )
}
