//! The text header of OctoMap's `.bt` and `.ot` files (`# Octomap OcTree [binary] file`, then
//! `id`, `size`, `res` and `data` lines; comment lines start with `#`).

use super::leaves::format_g;
use crate::{Error, Result};

/// First line of a `.bt` file.
pub const BINARY_HEADER: &str = "# Octomap OcTree binary file";
/// First line of an `.ot` file.
pub const FULL_HEADER: &str = "# Octomap OcTree file";

/// The fields of a header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// Tree type (`OcTree`, `ColorOcTree`, …); empty in pre-1.4 `.bt` files.
    pub id: String,
    /// Number of nodes the data holds.
    pub size: usize,
    /// Resolution (m).
    pub resolution: f64,
}

/// Writes a header as OctoMap does (resolution at C++'s default six significant digits).
pub fn write_header(first_line: &str, id: &str, size: usize, resolution: f64) -> Vec<u8> {
    format!(
        "{first_line}\n# (feel free to add / change comments, but leave the first line as it is!)\n#\nid {id}\nsize {size}\nres {}\ndata\n",
        format_g(resolution, 6)
    )
    .into_bytes()
}

fn parse_error(source: &str, message: impl Into<String>) -> Error {
    Error::Parse {
        source_name: source.into(),
        message: message.into(),
    }
}

/// Reads a header from the start of `bytes`; returns it and the offset where the node data
/// begins.
///
/// # Errors
/// A wrong first line, a missing `data` line, or a missing or malformed `res` or `size`.
pub fn read_header(bytes: &[u8], first_line: &str, source: &str) -> Result<(Header, usize)> {
    let mut pos = 0;
    let line = |pos: &mut usize| -> Option<String> {
        if *pos >= bytes.len() {
            return None;
        }
        let end = bytes[*pos..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| *pos + i);
        let l = String::from_utf8_lossy(&bytes[*pos..end])
            .trim_end_matches('\r')
            .to_string();
        *pos = end + 1;
        Some(l)
    };
    let first = line(&mut pos).unwrap_or_default();
    if !first.starts_with(first_line) {
        return Err(parse_error(
            source,
            format!(
                "first line is {first:?}, expected {first_line:?} (not an OctoMap file of this kind)"
            ),
        ));
    }
    let (mut id, mut size, mut res) = (String::new(), None, None);
    loop {
        let Some(l) = line(&mut pos) else {
            return Err(parse_error(
                source,
                "header ends before its `data` line (truncated file)",
            ));
        };
        let mut words = l.split_whitespace();
        match words.next() {
            Some("data") => break,
            Some(w) if w.starts_with('#') => {}
            Some("id") => id = words.next().unwrap_or_default().to_string(),
            Some("size") => size = Some(words.next().unwrap_or_default().to_string()),
            Some("res") => res = Some(words.next().unwrap_or_default().to_string()),
            _ => {}
        }
    }
    let size = match size.map(|t| t.parse::<usize>()) {
        Some(Ok(s)) => s,
        Some(Err(_)) => return Err(parse_error(source, "`size` is not a non-negative integer")),
        None => return Err(parse_error(source, "header has no `size` line")),
    };
    // Unreadable numbers report as NaN.
    let resolution = match res.map(|t| t.parse::<f64>().unwrap_or(f64::NAN)) {
        Some(r) if r.is_finite() && r > 0.0 => r,
        Some(r) => {
            return Err(parse_error(
                source,
                format!("resolution {r} must be finite and > 0"),
            ));
        }
        None => return Err(parse_error(source, "header has no `res` line")),
    };
    Ok((
        Header {
            id,
            size,
            resolution,
        },
        pos.min(bytes.len()),
    ))
}
