//! Semantic octrees in OctoMap's `.ot` format as a `ColorOcTree`: each node's colour is its
//! MAP label's palette colour (white when unlabelled), so OctoMap's own tools (octovis)
//! open and show our semantic maps. Reading maps colours back to labels (one vote each; the
//! counts themselves are not part of the format).

use super::ot::{OtLayout, decode_ot, encode_ot};
use super::params::OccupancyParams;
use super::semantic::{LABEL_SLOTS, SemanticOctree, SemanticVoxel};
use crate::io::fsio::{atomic_write, read};
use crate::{Error, Result};
use std::path::Path;

/// OctoMap's colour of an uncoloured `ColorOcTreeNode`.
pub const UNLABELLED: [u8; 3] = [255, 255, 255];

/// One colour per label.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelPalette {
    colors: Vec<[u8; 3]>,
}

impl LabelPalette {
    /// A palette of distinct colours, none of them white.
    ///
    /// # Errors
    /// More than `LABEL_SLOTS` colours, a repeated colour, or white.
    pub fn new(colors: Vec<[u8; 3]>) -> Result<Self> {
        let bad = colors.len() > LABEL_SLOTS
            || colors.contains(&UNLABELLED)
            || (1..colors.len()).any(|i| colors[..i].contains(&colors[i]));
        if bad {
            return Err(Error::Config(format!(
                "a label palette needs at most {LABEL_SLOTS} distinct colours, none white: {colors:?}"
            )));
        }
        Ok(Self { colors })
    }

    /// `LABEL_SLOTS` colours `(37 l, 91 l, 173 l) mod 256`, the reference tool's palette.
    pub fn hashed() -> Self {
        let c = |l: usize| {
            [
                (l * 37 % 256) as u8,
                (l * 91 % 256) as u8,
                (l * 173 % 256) as u8,
            ]
        };
        Self {
            colors: (0..LABEL_SLOTS).map(c).collect(),
        }
    }

    /// The colour of a label (white for none or a label beyond the palette).
    pub fn color(&self, label: Option<u8>) -> [u8; 3] {
        label
            .and_then(|l| self.colors.get(l as usize))
            .copied()
            .unwrap_or(UNLABELLED)
    }

    /// The label of a colour, if it is in the palette.
    pub fn label(&self, color: [u8; 3]) -> Option<u8> {
        self.colors
            .iter()
            .position(|c| *c == color)
            .map(|i| i as u8)
    }
}

impl SemanticOctree {
    /// The `.ot` bytes as a `ColorOcTree` coloured by `palette`.
    pub fn to_color_ot_bytes(&self, palette: &LabelPalette) -> Vec<u8> {
        let encode = |d: &SemanticVoxel, out: &mut Vec<u8>| {
            out.extend_from_slice(&d.log_odds.to_le_bytes());
            out.extend_from_slice(&palette.color(d.label()));
        };
        let decode = |_: &[u8]| SemanticVoxel::default();
        encode_ot(
            self,
            &OtLayout {
                id: "ColorOcTree",
                node_bytes: 7,
                encode: &encode,
                decode: &decode,
            },
        )
    }

    /// Writes the `ColorOcTree` `.ot` file atomically.
    ///
    /// # Errors
    /// I/O failure; nothing is left at `path` then.
    pub fn write_color_ot(&self, path: impl AsRef<Path>, palette: &LabelPalette) -> Result<()> {
        atomic_write(path, &self.to_color_ot_bytes(palette))
    }

    /// Reads a `ColorOcTree` `.ot`, colours mapped to labels through `palette`.
    ///
    /// # Errors
    /// As [`super::OccupancyOctree::from_ot_bytes`], for tree type `ColorOcTree`.
    pub fn from_color_ot_bytes(
        bytes: &[u8],
        params: OccupancyParams,
        palette: &LabelPalette,
        source: &str,
    ) -> Result<Self> {
        let encode = |_: &SemanticVoxel, _: &mut Vec<u8>| {};
        let decode = |b: &[u8]| {
            let mut v = SemanticVoxel {
                log_odds: f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                ..Default::default()
            };
            if let Some(l) = palette.label([b[4], b[5], b[6]]) {
                v.vote(l);
            }
            v
        };
        let layout = OtLayout {
            id: "ColorOcTree",
            node_bytes: 7,
            encode: &encode,
            decode: &decode,
        };
        decode_ot(bytes, params, source, &[&layout])
    }

    /// Reads a `ColorOcTree` `.ot` file (see [`SemanticOctree::from_color_ot_bytes`]).
    ///
    /// # Errors
    /// I/O failure or a malformed file.
    pub fn read_color_ot(
        path: impl AsRef<Path>,
        params: OccupancyParams,
        palette: &LabelPalette,
    ) -> Result<Self> {
        let p = path.as_ref();
        Self::from_color_ot_bytes(&read(p)?, params, palette, &p.display().to_string())
    }
}
