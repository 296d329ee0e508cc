//! `actinf pomdp replay FILE`: reads a replay file and runs
//! [`actinf::pymdp::replay_value`] on it.

use actinf::{Error, Result};
use serde_json::Value;
use std::path::Path;

/// Reads a replay file and runs [`actinf::pymdp::replay_value`].
///
/// # Errors
/// [`Error::Io`] when the file cannot be read, [`Error::Parse`] for malformed JSON, then
/// the errors of the replay.
pub fn run_replay(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let doc: Value = serde_json::from_str(&text).map_err(|e| Error::Parse {
        source_name: path.display().to_string(),
        message: format!("malformed JSON: {e}"),
    })?;
    actinf::pymdp::replay_value(&doc)
}
