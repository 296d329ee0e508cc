//! `F_vo` weights and configuration in one safetensors file
//! ([`bundle`](crate::generative::neural::bundle) format, configuration in `meta/vo_config`).

use super::net::{VisualOdometry, VoConfig};
use crate::generative::neural::bundle::{BundleTensors, check_finite_weights, write_bundle};
use crate::{Error, Result};
use std::path::Path;

/// Name of the tensor holding the configuration JSON.
pub const VO_CONFIG_TENSOR: &str = "meta/vo_config";

impl VisualOdometry {
    /// Writes the weights and configuration to `path` atomically.
    ///
    /// # Errors
    /// Serialisation or I/O failures.
    pub fn save_bundle(&self, path: &Path) -> Result<()> {
        write_bundle(self.body().store(), VO_CONFIG_TENSOR, self.config(), path)
    }

    /// Reads a bundle from memory; `expected`, when given, must equal its configuration.
    ///
    /// # Errors
    /// [`Error::Parse`] for bytes that are not an `F_vo` bundle or miss a tensor;
    /// [`Error::Config`] for an invalid or unexpected configuration; [`Error::Numerical`] for
    /// non-finite weights.
    pub fn from_bytes_named(
        bytes: &[u8],
        expected: Option<&VoConfig>,
        source: &str,
    ) -> Result<Self> {
        let tensors = BundleTensors::parse(bytes, source, "F_vo bundle")?;
        let cfg = tensors.expected_config(VO_CONFIG_TENSOR, "an F_vo config", expected)?;
        let vo = Self::new(cfg, 0)?;
        tensors.load_into(vo.body().store())?;
        check_finite_weights(vo.body().store(), "F_vo")?;
        Ok(vo)
    }

    /// Reads a bundle file ([`Self::save_bundle`]).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as [`Self::from_bytes_named`].
    pub fn load_bundle(path: &Path, expected: Option<&VoConfig>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes_named(&bytes, expected, &path.display().to_string())
    }
}
