//! Surface materials: a base colour, a procedural pattern and the semantic class table.
//!
//! Patterns are evaluated in *surface-local* coordinates `(u, z)` (metres along the
//! face from its first vertex, height above the floor) for vertical faces and in world
//! `(x, y)` for floors and tops. Two objects with the same material and shape therefore
//! look exactly alike wherever they stand (the identical racks of the warehouse), while
//! materials with different colours, or a `Noise` pattern with a different seed, make
//! places distinguishable.

use serde::{Deserialize, Serialize};

/// Semantic class of a surface; the value written in the semantic label image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum SemanticClass {
    /// No surface (ray left the scene); label 0.
    Void = 0,
    /// Floor; label 1.
    Floor = 1,
    /// Ceiling; label 2.
    Ceiling = 2,
    /// Wall; label 3.
    Wall = 3,
    /// Warehouse rack; label 4.
    Rack = 4,
    /// Shelf or cabinet; label 5.
    Shelf = 5,
    /// Table; label 6.
    Table = 6,
    /// Sofa or chair; label 7.
    Seat = 7,
    /// Bed; label 8.
    Bed = 8,
    /// Door frame or door leaf; label 9.
    Door = 9,
    /// Generic obstacle (box, pillar, crate); label 10.
    Obstacle = 10,
}

impl SemanticClass {
    /// All classes, in label order.
    pub const ALL: [SemanticClass; 11] = [
        SemanticClass::Void,
        SemanticClass::Floor,
        SemanticClass::Ceiling,
        SemanticClass::Wall,
        SemanticClass::Rack,
        SemanticClass::Shelf,
        SemanticClass::Table,
        SemanticClass::Seat,
        SemanticClass::Bed,
        SemanticClass::Door,
        SemanticClass::Obstacle,
    ];
    /// The label value (`0..=10`).
    pub fn label(self) -> u8 {
        self as u8
    }

    /// A distinct display colour per class (maps, segmentation overlays).
    pub fn display_color(self) -> [u8; 3] {
        match self {
            SemanticClass::Void => [0, 0, 0],
            SemanticClass::Floor => [152, 223, 138],
            SemanticClass::Ceiling => [196, 156, 148],
            SemanticClass::Wall => [174, 199, 232],
            SemanticClass::Rack => [255, 127, 14],
            SemanticClass::Shelf => [148, 103, 189],
            SemanticClass::Table => [214, 39, 40],
            SemanticClass::Seat => [31, 119, 180],
            SemanticClass::Bed => [227, 119, 194],
            SemanticClass::Door => [140, 86, 75],
            SemanticClass::Obstacle => [188, 189, 34],
        }
    }
}

/// A procedural pattern modulating a material's base colour.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Pattern {
    /// Uniform colour.
    #[default]
    Solid,
    /// Horizontal bands of `accent` colour of thickness `width` every `period` metres
    /// (shelves of a rack, skirting boards).
    HBands {
        /// Band spacing (m).
        period: f64,
        /// Band thickness (m).
        width: f64,
    },
    /// Vertical bands every `period` metres (rack uprights, panelling).
    VBands {
        /// Band spacing (m).
        period: f64,
        /// Band thickness (m).
        width: f64,
    },
    /// Checkerboard of `accent` and base colour with square side `cell` (tiles).
    Checker {
        /// Square side (m).
        cell: f64,
    },
    /// Value noise: each `cell`-sized square gets a brightness in `[1-amp, 1+amp]`
    /// from a hash of its integer coordinates and `seed`.
    Noise {
        /// Square side (m).
        cell: f64,
        /// Brightness amplitude in `[0, 1]`.
        amp: f64,
        /// Hash seed: same seed, same texture.
        seed: u64,
    },
}

/// A surface material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Base colour (sRGB).
    pub color: [u8; 3],
    /// Second colour used by banded and checker patterns.
    #[serde(default)]
    pub accent: [u8; 3],
    /// Pattern.
    #[serde(default)]
    pub pattern: Pattern,
}

impl Material {
    /// A solid material.
    pub fn solid(color: [u8; 3]) -> Self {
        Self {
            color,
            accent: color,
            pattern: Pattern::Solid,
        }
    }
    /// A material with a pattern.
    pub fn patterned(color: [u8; 3], accent: [u8; 3], pattern: Pattern) -> Self {
        Self {
            color,
            accent,
            pattern,
        }
    }
    /// Linear RGB in `[0, 255]` at surface coordinates `(u, v)`.
    #[inline]
    pub fn shade(&self, u: f64, v: f64) -> [f32; 3] {
        let base = self.color.map(|c| c as f32);
        let acc = self.accent.map(|c| c as f32);
        match self.pattern {
            Pattern::Solid => base,
            Pattern::HBands { period, width } => {
                if fmod_pos(v, period) < width {
                    acc
                } else {
                    base
                }
            }
            Pattern::VBands { period, width } => {
                if fmod_pos(u, period) < width {
                    acc
                } else {
                    base
                }
            }
            Pattern::Checker { cell } => {
                let i = (u / cell).floor() as i64 + (v / cell).floor() as i64;
                if i.rem_euclid(2) == 0 { base } else { acc }
            }
            Pattern::Noise { cell, amp, seed } => {
                let h = hash3((u / cell).floor() as i64, (v / cell).floor() as i64, seed);
                let k = 1.0 + amp as f32 * (2.0 * h - 1.0);
                base.map(|c| c * k)
            }
        }
    }
    /// Checks pattern parameters; `what` names the material in errors.
    pub fn validate(&self, what: &str) -> crate::Result<()> {
        let bad = |v: f64, name: &str| crate::Error::InvalidValue {
            what: format!("{what}.pattern"),
            index: name.into(),
            value: format!("{v}"),
            reason: "must be finite and > 0".into(),
        };
        match self.pattern {
            Pattern::Solid => {}
            Pattern::HBands { period, width } | Pattern::VBands { period, width } => {
                if !(period.is_finite() && period > 0.0) {
                    return Err(bad(period, "period"));
                }
                if !(width.is_finite() && width > 0.0) {
                    return Err(bad(width, "width"));
                }
            }
            Pattern::Checker { cell } => {
                if !(cell.is_finite() && cell > 0.0) {
                    return Err(bad(cell, "cell"));
                }
            }
            Pattern::Noise { cell, amp, .. } => {
                if !(cell.is_finite() && cell > 0.0) {
                    return Err(bad(cell, "cell"));
                }
                if !(0.0..=1.0).contains(&amp) {
                    return Err(bad(amp, "amp"));
                }
            }
        }
        Ok(())
    }
}

/// `v mod p` in `[0, p)` via `floor` (much cheaper than `f64::rem_euclid`'s `fmod`).
#[inline]
fn fmod_pos(v: f64, p: f64) -> f64 {
    v - p * (v / p).floor()
}

/// Hash of two integers and a seed to `[0, 1)` (SplitMix64 finaliser).
pub fn hash3(a: i64, b: i64, seed: u64) -> f32 {
    let mut z = (a as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F))
        .wrapping_add(seed.wrapping_mul(0x1656_67B1_9E37_79F9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_evaluate() {
        let m = Material::patterned(
            [100, 100, 100],
            [200, 0, 0],
            Pattern::HBands {
                period: 0.5,
                width: 0.1,
            },
        );
        assert_eq!(m.shade(0.0, 0.05), [200.0, 0.0, 0.0]);
        assert_eq!(m.shade(0.0, 0.3), [100.0, 100.0, 100.0]);
        let n = Material::patterned(
            [100, 100, 100],
            [0; 3],
            Pattern::Noise {
                cell: 0.5,
                amp: 0.3,
                seed: 7,
            },
        );
        assert_eq!(n.shade(0.1, 0.1), n.shade(0.2, 0.2));
        let h = hash3(3, 4, 9);
        assert!((0.0..1.0).contains(&h));
        assert!(
            Material::patterned([0; 3], [0; 3], Pattern::Checker { cell: -1.0 })
                .validate("m")
                .is_err()
        );
    }
}
