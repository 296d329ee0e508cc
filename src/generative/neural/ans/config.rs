//! Sizes of the neural mapper and the geometry of its egocentric map (paper 002 §3.1,
//! §4.3 and Fig. 7; Active Neural SLAM's mapper, Chaplot et al. 2020 §3.1).

use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Where the mapper's trunk applies CBAM (paper 002 §4.3: after the first and after the
/// last convolution of ResNet-18; §5.2 names the four models).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Attention {
    /// No attention: Active Neural SLAM's mapper (ANS).
    None,
    /// Channel attention only, `F ↦ M_c(F) ⊙ F` (NAVSca).
    Channel,
    /// Spatial attention only, `F ↦ M_s(F) ⊙ F` (NAVSsa).
    Spatial,
    /// Channel then spatial attention, the full CBAM (NAVS).
    Both,
}

impl Attention {
    /// The four variants in the paper's order: ANS, NAVSca, NAVSsa, NAVS.
    pub const ALL: [Attention; 4] = [
        Attention::None,
        Attention::Channel,
        Attention::Spatial,
        Attention::Both,
    ];

    /// Whether channel attention is applied.
    pub fn channel(self) -> bool {
        matches!(self, Attention::Channel | Attention::Both)
    }

    /// Whether spatial attention is applied.
    pub fn spatial(self) -> bool {
        matches!(self, Attention::Spatial | Attention::Both)
    }

    /// The paper's name of the model with this attention (ANS, NAVSca, NAVSsa, NAVS).
    pub fn paper_name(self) -> &'static str {
        match self {
            Attention::None => "ANS",
            Attention::Channel => "NAVSca",
            Attention::Spatial => "NAVSsa",
            Attention::Both => "NAVS",
        }
    }

    /// Parses `none`, `channel`, `spatial` or `both` (case-insensitive).
    ///
    /// # Errors
    /// [`Error::Config`] for another word.
    pub fn parse(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "none" => Ok(Attention::None),
            "channel" => Ok(Attention::Channel),
            "spatial" => Ok(Attention::Spatial),
            "both" => Ok(Attention::Both),
            _ => Err(Error::Config(format!(
                "attention must be none, channel, spatial or both, got {s:?}"
            ))),
        }
    }
}

/// The egocentric map the mapper predicts: `cells × cells` square cells of `cell_m` metres,
/// the robot at the middle of the bottom edge looking up. Row `r` covers forward distances
/// `[(cells − 1 − r)·cell_m, (cells − r)·cell_m)`, column `c` lateral offsets
/// `[c·cell_m − extent/2, (c + 1)·cell_m − extent/2)` (left to right, `extent = cells·cell_m`).
/// Channel 0 is the obstacle map, channel 1 the explored map (ANS's two projection channels).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EgoGrid {
    /// Cells per side.
    pub cells: usize,
    /// Side of a cell (m).
    pub cell_m: f64,
}

impl EgoGrid {
    /// The side of the map (m): ANS's vision range when it is 3.2 m.
    pub fn extent(&self) -> f64 {
        self.cells as f64 * self.cell_m
    }

    /// Cells per channel, `cells²`.
    pub fn len(&self) -> usize {
        self.cells * self.cells
    }

    /// Whether the grid has no cells.
    pub fn is_empty(&self) -> bool {
        self.cells == 0
    }

    /// The cell `(row, col)` of a point `forward` metres ahead and `right` metres to the
    /// right of the robot, or `None` outside the map (behind the robot included).
    pub fn cell(&self, forward: f64, right: f64) -> Option<(usize, usize)> {
        let e = self.extent();
        if !(forward.is_finite() && right.is_finite()) || forward < 0.0 || forward >= e {
            return None;
        }
        let lat = right + e / 2.0;
        if !(0.0..e).contains(&lat) {
            return None;
        }
        let k = ((forward / self.cell_m) as usize).min(self.cells - 1);
        let c = ((lat / self.cell_m) as usize).min(self.cells - 1);
        Some((self.cells - 1 - k, c))
    }

    /// The row of the cells whose forward distances contain `forward` (m).
    pub fn row_of_forward(&self, forward: f64) -> Option<usize> {
        self.cell(forward, 0.0).map(|(r, _)| r)
    }
}

/// Sizes of an [`AnsMapper`](super::AnsMapper).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnsMapperConfig {
    /// Input height (pixels); the input is RGB.
    pub height: usize,
    /// Input width (pixels).
    pub width: usize,
    /// Channels of the four ResNet stages (ResNet-18: 64–512; the stem has `widths[0]`).
    pub widths: [usize; 4],
    /// Basic blocks per stage (ResNet-18: 2, 2, 2, 2).
    pub blocks: [usize; 4],
    /// Groups of the group normalisations (clamped to divide each width).
    pub norm_groups: usize,
    /// Which attention the two CBAM places apply.
    pub attention: Attention,
    /// CBAM's channel-MLP reduction ratio `r` (hidden width `max(C/r, 1)`).
    pub cbam_reduction: usize,
    /// CBAM's spatial-attention kernel (7 in CBAM).
    pub spatial_kernel: usize,
    /// Width of the first fully connected layer.
    pub fc: usize,
    /// Channels of the code reshaped from the second fully connected layer and after the
    /// first two transposed convolutions (the third gives the 2 map channels).
    pub deconv: [usize; 3],
    /// Dropout probability after each fully connected layer (0.5 in paper 002 §4.3).
    pub dropout: f64,
    /// The predicted map.
    pub grid: EgoGrid,
}

impl AnsMapperConfig {
    /// The CPU mapper: RGB 64×80 (the worlds' camera), ResNet-18 blocks `[2, 2, 2, 2]` at
    /// widths 16–128 (a quarter of ResNet-18's), 8 norm groups, CBAM reduction 4 and 7×7
    /// spatial kernel, FC 768 → 256 → 1024 with dropout 0.5, reshaped to 64×4×4, three 4×4
    /// stride-2 transposed convolutions 64 → 32 → 16 → 2 to a 32×32 map of 0.1 m cells
    /// (3.2 m ahead × 3.2 m across).
    pub fn cpu(attention: Attention) -> Self {
        Self {
            height: 64,
            width: 80,
            widths: [16, 32, 64, 128],
            blocks: [2, 2, 2, 2],
            norm_groups: 8,
            attention,
            cbam_reduction: 4,
            spatial_kernel: 7,
            fc: 256,
            deconv: [64, 32, 16],
            dropout: 0.5,
            grid: EgoGrid {
                cells: 32,
                cell_m: 0.1,
            },
        }
    }

    /// A small mapper for tests and CI: RGB 16×20, one block per stage at widths 4–16,
    /// FC 32, code 8×2×2, a 16×16 map of 0.2 m cells (the same 3.2 m).
    pub fn tiny(attention: Attention) -> Self {
        Self {
            height: 16,
            width: 20,
            widths: [4, 8, 8, 16],
            blocks: [1, 1, 1, 1],
            norm_groups: 2,
            attention,
            cbam_reduction: 2,
            spatial_kernel: 3,
            fc: 32,
            deconv: [8, 8, 4],
            dropout: 0.5,
            grid: EgoGrid {
                cells: 16,
                cell_m: 0.2,
            },
        }
    }

    /// Values per input image, `3·H·W`.
    pub fn values(&self) -> usize {
        3 * self.height * self.width
    }

    /// Values per target or prediction, `2·cells²`.
    pub fn map_values(&self) -> usize {
        2 * self.grid.len()
    }

    /// The side of the code the transposed convolutions start from, `cells / 8`.
    pub fn code_side(&self) -> usize {
        self.grid.cells / 8
    }

    /// Errors on a configuration no mapper can be built for.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Config(format!("neural mapper: {m}")));
        if self.height < 16 || self.width < 16 || self.height > 1024 || self.width > 1024 {
            return bad(format!(
                "input {}x{} outside 16..=1024 pixels per side",
                self.height, self.width
            ));
        }
        if self.widths.contains(&0) || self.blocks.contains(&0) || self.fc == 0 {
            return bad(format!("zero width, block count or fc in {self:?}"));
        }
        if self.deconv.contains(&0) || self.norm_groups == 0 || self.cbam_reduction == 0 {
            return bad("zero deconv channels, norm groups or CBAM reduction".into());
        }
        if self.spatial_kernel == 0 || self.spatial_kernel % 2 == 0 {
            return bad(format!(
                "spatial_kernel must be odd, got {}",
                self.spatial_kernel
            ));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad(format!("dropout must be in [0, 1), got {}", self.dropout));
        }
        let g = self.grid;
        if g.cells < 8 || g.cells > 512 || g.cells % 8 != 0 {
            return bad(format!(
                "map cells must be a multiple of 8 in 8..=512, got {}",
                g.cells
            ));
        }
        if !(g.cell_m.is_finite() && g.cell_m > 0.0) {
            return bad(format!("cell size must be > 0, got {}", g.cell_m));
        }
        Ok(())
    }
}
