//! Mapper weights and configuration in one safetensors file
//! ([`bundle`](crate::generative::neural::bundle) format, configuration in
//! `meta/ans_mapper_config`).

use super::config::AnsMapperConfig;
use super::net::AnsMapper;
use crate::generative::neural::bundle::{BundleTensors, check_finite_weights, write_bundle};
use crate::{Error, Result};
use std::path::Path;

/// Name of the tensor holding the configuration JSON.
pub const ANS_MAPPER_CONFIG_TENSOR: &str = "meta/ans_mapper_config";

impl AnsMapper {
    /// Writes the weights and configuration to `path` atomically.
    ///
    /// # Errors
    /// Serialisation or I/O failures.
    pub fn save_bundle(&self, path: &Path) -> Result<()> {
        write_bundle(self.store(), ANS_MAPPER_CONFIG_TENSOR, self.config(), path)
    }

    /// Reads a bundle from memory (named `source` in errors); `expected`, when given, must
    /// equal its configuration (the attention variant included).
    ///
    /// # Errors
    /// [`Error::Parse`] for bytes that are not a mapper bundle or miss a tensor;
    /// [`Error::Config`] for an invalid or unexpected configuration; [`Error::Numerical`] for
    /// non-finite weights.
    pub fn from_bytes_named(
        bytes: &[u8],
        expected: Option<&AnsMapperConfig>,
        source: &str,
    ) -> Result<Self> {
        let tensors = BundleTensors::parse(bytes, source, "neural mapper bundle")?;
        let cfg =
            tensors.expected_config(ANS_MAPPER_CONFIG_TENSOR, "an AnsMapper config", expected)?;
        let net = Self::new(cfg, 0)?;
        tensors.load_into(net.store())?;
        check_finite_weights(net.store(), "AnsMapper")?;
        Ok(net)
    }

    /// Reads a bundle file ([`Self::save_bundle`]).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as [`Self::from_bytes_named`].
    pub fn load_bundle(path: &Path, expected: Option<&AnsMapperConfig>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes_named(&bytes, expected, &path.display().to_string())
    }
}
