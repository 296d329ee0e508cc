//! Configuration of the deep state-space model (paper 003, §4.1, §5.2, Table 1).

use crate::generative::neural::layers::{
    Activation, ConvEncoderConfig, DecoderLayer, UpsampleDecoderConfig,
};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// Sizes of the three networks `q_φ`, `p_θ`, `p_ξ` and of the data they see.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SsmConfig {
    /// Image height (pixels).
    pub height: usize,
    /// Image width (pixels).
    pub width: usize,
    /// Image channels (3 for RGB).
    pub channels: usize,
    /// Encoder filters per layer (Table 1: 32, 32, 64, 64, 128, 128, 256, 256).
    pub filters: Vec<usize>,
    /// Encoder strides per layer (Table 1: 2/1 alternating).
    pub strides: Vec<usize>,
    /// Width of the posterior's fully connected layer (Table 1: 512).
    pub hidden: usize,
    /// LSTM cell size of the prior (Table 1: 512).
    pub lstm: usize,
    /// State dimension `d` (paper: 32).
    pub state_dim: usize,
    /// Action dimension (2: the twist `(v, ω)`).
    pub action_dim: usize,
    /// Standard deviation of the Gaussian pixel likelihood `p_ξ(o|s) = N(dec(s), σ² I)`
    /// (pixels scaled to `[0, 1]`).
    pub obs_sigma: f64,
    /// Bound on the log-variances of the Gaussian heads (`|ln σ²| ≤ bound`).
    pub log_var_bound: f64,
}

impl Default for SsmConfig {
    /// Table 1 networks with `d = 32` on 80×64 images (the world recorder's default camera),
    /// which trains on 2 CPU cores.
    fn default() -> Self {
        Self {
            height: 64,
            width: 80,
            channels: 3,
            filters: vec![32, 32, 64, 64, 128, 128, 256, 256],
            strides: vec![2, 1, 2, 1, 2, 1, 2, 1],
            hidden: 512,
            lstm: 512,
            state_dim: 32,
            action_dim: 2,
            obs_sigma: 0.1,
            log_var_bound: 8.0,
        }
    }
}

impl SsmConfig {
    /// A very small configuration for tests: 4 conv layers of 4/8 filters on 16×20 images,
    /// 32 hidden units, `d = 4`.
    pub fn tiny() -> Self {
        Self {
            height: 16,
            width: 20,
            channels: 3,
            filters: vec![4, 4, 8, 8],
            strides: vec![2, 1, 2, 1],
            hidden: 32,
            lstm: 32,
            state_dim: 4,
            action_dim: 2,
            obs_sigma: 0.1,
            log_var_bound: 8.0,
        }
    }

    /// Product of the encoder strides (the decoder upsamples by the same factor).
    pub fn downsampling(&self) -> usize {
        self.strides.iter().product()
    }

    /// Checks sizes: non-empty encoder with matching strides, image size divisible by the
    /// total stride (the decoder must reproduce it exactly), positive widths and σ.
    ///
    /// # Errors
    /// [`Error::Config`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Config(format!("SSM config: {m}")));
        if self.filters.is_empty() || self.filters.len() != self.strides.len() {
            return bad(format!(
                "{} filters but {} strides (need equal, non-zero)",
                self.filters.len(),
                self.strides.len()
            ));
        }
        if self.filters.contains(&0) || self.strides.contains(&0) {
            return bad("filters and strides must be ≥ 1".into());
        }
        let f = self.downsampling();
        if self.height == 0 || self.width == 0 || self.height % f != 0 || self.width % f != 0 {
            return bad(format!(
                "image {}x{} (w x h) must be non-empty and divisible by the total stride {f}",
                self.width, self.height
            ));
        }
        for (name, v) in [
            ("channels", self.channels),
            ("hidden", self.hidden),
            ("lstm", self.lstm),
            ("state_dim", self.state_dim),
            ("action_dim", self.action_dim),
        ] {
            if v == 0 {
                return bad(format!("{name} must be ≥ 1"));
            }
        }
        if !(self.obs_sigma.is_finite() && self.obs_sigma > 0.0) {
            return bad(format!(
                "obs_sigma = {} must be finite and > 0",
                self.obs_sigma
            ));
        }
        if !(self.log_var_bound.is_finite() && self.log_var_bound > 0.0) {
            return bad(format!(
                "log_var_bound = {} must be finite and > 0",
                self.log_var_bound
            ));
        }
        Ok(())
    }

    /// Pixels per frame, `m = C·H·W`.
    pub fn pixels(&self) -> usize {
        self.channels * self.height * self.width
    }

    /// The posterior's convolutional pipeline (3×3 kernels, LeakyReLU 0.01).
    pub fn encoder(&self) -> ConvEncoderConfig {
        ConvEncoderConfig {
            in_channels: self.channels,
            channels: self.filters.clone(),
            strides: self.strides.clone(),
            kernel: 3,
            activation: Activation::LeakyRelu(0.01),
        }
    }

    /// Flattened encoder output size.
    pub fn encoder_features(&self) -> usize {
        let f = self.downsampling();
        self.filters[self.filters.len() - 1] * (self.height / f) * (self.width / f)
    }

    /// The likelihood decoder mirroring the encoder: linear to the encoder's output map,
    /// then for each encoder layer in reverse an upsampling by its stride (if > 1) and a
    /// shape-preserving convolution with its filters; a final convolution to the image
    /// channels with a sigmoid (pixels in `[0, 1]`). For Table 1's encoder this gives
    /// exactly Table 1's `p_ξ` column.
    pub fn decoder(&self) -> UpsampleDecoderConfig {
        let f = self.downsampling();
        let mut layers = Vec::new();
        for i in (0..self.filters.len()).rev() {
            if self.strides[i] > 1 {
                layers.push(DecoderLayer::Upsample(self.strides[i]));
            }
            layers.push(DecoderLayer::Conv(self.filters[i]));
        }
        UpsampleDecoderConfig {
            latent_dim: self.state_dim,
            base: (
                self.filters[self.filters.len() - 1],
                self.height / f,
                self.width / f,
            ),
            layers,
            out_channels: self.channels,
            kernel: 3,
            activation: Activation::LeakyRelu(0.01),
            output_activation: Activation::Sigmoid,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_decoder_matches_table_1() {
        let c = SsmConfig {
            height: 240,
            width: 320,
            ..SsmConfig::default()
        };
        c.validate().unwrap();
        let d = c.decoder();
        let paper = UpsampleDecoderConfig::paper_003(32, (15, 20), 3);
        assert_eq!(d.layers, paper.layers);
        assert_eq!(d.base, paper.base);
        assert_eq!(d.output_shape(), (3, 240, 320));
        assert_eq!(c.encoder().output_shape(240, 320), (256, 15, 20));
        assert_eq!(c.encoder_features(), 256 * 15 * 20);
    }

    #[test]
    fn invalid_configs_are_rejected() {
        let mut c = SsmConfig::tiny();
        c.width = 18;
        assert!(matches!(c.validate(), Err(Error::Config(_))));
        let mut c = SsmConfig::tiny();
        c.strides.pop();
        assert!(c.validate().is_err());
        let mut c = SsmConfig::tiny();
        c.obs_sigma = f64::NAN;
        assert!(c.validate().is_err());
        SsmConfig::default().validate().unwrap();
        SsmConfig::tiny().validate().unwrap();
    }
}
