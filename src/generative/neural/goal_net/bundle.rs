//! Goal-policy weights and configuration in one safetensors file
//! ([`bundle`](crate::generative::neural::bundle) format, configuration in
//! `meta/goal_net_config`).

use super::config::GoalNetConfig;
use super::net::GoalNet;
use crate::generative::neural::bundle::{BundleTensors, check_finite_weights, write_bundle};
use crate::{Error, Result};
use std::path::Path;

/// Name of the tensor holding the configuration JSON.
pub const GOAL_NET_CONFIG_TENSOR: &str = "meta/goal_net_config";

impl GoalNet {
    /// Writes the weights and configuration to `path` atomically.
    ///
    /// # Errors
    /// Serialisation or I/O failures.
    pub fn save_bundle(&self, path: &Path) -> Result<()> {
        write_bundle(self.store(), GOAL_NET_CONFIG_TENSOR, self.config(), path)
    }

    /// Reads a bundle from memory; `expected`, when given, must equal its configuration.
    ///
    /// # Errors
    /// [`Error::Parse`] for bytes that are not a goal-policy bundle or miss a tensor;
    /// [`Error::Config`] for an invalid or unexpected configuration; [`Error::Numerical`] for
    /// non-finite weights.
    pub fn from_bytes_named(
        bytes: &[u8],
        expected: Option<&GoalNetConfig>,
        source: &str,
    ) -> Result<Self> {
        let tensors = BundleTensors::parse(bytes, source, "goal-policy bundle")?;
        let cfg =
            tensors.expected_config(GOAL_NET_CONFIG_TENSOR, "a goal-policy config", expected)?;
        let net = Self::new(cfg, 0)?;
        tensors.load_into(net.store())?;
        check_finite_weights(net.store(), "goal policy")?;
        Ok(net)
    }

    /// Reads a bundle file ([`Self::save_bundle`]).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as [`Self::from_bytes_named`].
    pub fn load_bundle(path: &Path, expected: Option<&GoalNetConfig>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes_named(&bytes, expected, &path.display().to_string())
    }
}
