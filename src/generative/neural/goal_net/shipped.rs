//! The goal policies shipped with the crate (embedded with `include_bytes!`): trained by
//! `actinf train policy` by behaviour cloning in procedural training apartments on the
//! shipped `F_sim` ([`GoalNetConfig::cpu`]). The command that reproduces them and their
//! figures are in `models/README.md` and `papers/000-topological-memory-tmft.md`.
//!
//! ```
//! use actinf::generative::neural::goal_net::{MemoryKind, shipped};
//! let tmft = shipped::apartments(MemoryKind::Tmft)?;
//! assert_eq!(tmft.config().kind, MemoryKind::Tmft);
//! # Ok::<(), actinf::Error>(())
//! ```

use super::{GoalNet, GoalNetConfig, MemoryKind};
use crate::Result;

/// The bytes of `models/goal_reactive_apartments.safetensors`.
pub const REACTIVE_BYTES: &[u8] =
    include_bytes!("../../../../models/goal_reactive_apartments.safetensors");
/// The bytes of `models/goal_lstm_apartments.safetensors`.
pub const LSTM_BYTES: &[u8] = include_bytes!("../../../../models/goal_lstm_apartments.safetensors");
/// The bytes of `models/goal_tmft_apartments.safetensors`.
pub const TMFT_BYTES: &[u8] = include_bytes!("../../../../models/goal_tmft_apartments.safetensors");

/// The shipped policy of `kind` for the procedural apartments (embeddings of the shipped
/// `F_sim`, `D = 128`).
///
/// # Errors
/// Only if an embedded file were corrupt (a test loads each).
pub fn apartments(kind: MemoryKind) -> Result<GoalNet> {
    let (bytes, name) = match kind {
        MemoryKind::Reactive => (REACTIVE_BYTES, "goal_reactive_apartments"),
        MemoryKind::Recurrent => (LSTM_BYTES, "goal_lstm_apartments"),
        MemoryKind::Tmft => (TMFT_BYTES, "goal_tmft_apartments"),
    };
    GoalNet::from_bytes_named(
        bytes,
        Some(&GoalNetConfig::cpu(kind, 128)),
        &format!("shipped goal policy (models/{name}.safetensors)"),
    )
}
