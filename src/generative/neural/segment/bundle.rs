//! Segmentation weights and configuration in one safetensors file
//! ([`bundle`](crate::generative::neural::bundle) format, configuration in `meta/seg_config`).

use super::net::{SegNet, SegNetConfig};
use crate::generative::neural::bundle::{BundleTensors, check_finite_weights, write_bundle};
use crate::{Error, Result};
use std::path::Path;

/// Name of the tensor holding the configuration JSON.
pub const SEG_CONFIG_TENSOR: &str = "meta/seg_config";

impl SegNet {
    /// Writes the weights and configuration to `path` atomically.
    ///
    /// # Errors
    /// Serialisation or I/O failures.
    pub fn save_bundle(&self, path: &Path) -> Result<()> {
        write_bundle(self.store(), SEG_CONFIG_TENSOR, self.config(), path)
    }

    /// Reads a bundle from memory (named `source` in errors); `expected`, when given, must
    /// equal its configuration.
    ///
    /// # Errors
    /// [`Error::Parse`] for bytes that are not a segmentation bundle or miss a tensor;
    /// [`Error::Config`] for an invalid or unexpected configuration; [`Error::Numerical`] for
    /// non-finite weights.
    pub fn from_bytes_named(
        bytes: &[u8],
        expected: Option<&SegNetConfig>,
        source: &str,
    ) -> Result<Self> {
        let tensors = BundleTensors::parse(bytes, source, "segmentation bundle")?;
        let cfg = tensors.expected_config(SEG_CONFIG_TENSOR, "a SegNet config", expected)?;
        let net = Self::new(cfg, 0)?;
        tensors.load_into(net.store())?;
        check_finite_weights(net.store(), "SegNet")?;
        Ok(net)
    }

    /// Reads a bundle file ([`Self::save_bundle`]).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as [`Self::from_bytes_named`].
    pub fn load_bundle(path: &Path, expected: Option<&SegNetConfig>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes_named(&bytes, expected, &path.display().to_string())
    }
}
