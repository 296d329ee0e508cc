//! A self-describing, parameters-only file format for a trained deep state-space model:
//! one safetensors file holding every parameter as `param/<name>` (f32) and the
//! [`SsmConfig`] as JSON bytes in the `u8` tensor `meta/ssm_config`. Unlike a training
//! checkpoint ([`DeepSsm::save`]) it carries no optimiser moments (a third of the size) and
//! needs no sidecar, so it can be embedded in the binary with `include_bytes!`
//! ([`super::shipped`]).

use super::{DeepSsm, SsmConfig};
use crate::generative::neural::bundle::{BundleTensors, write_bundle};
use crate::generative::neural::train::{AdamW, AdamWConfig};
use crate::{Error, Result};
use std::path::Path;

/// Name of the tensor holding the configuration JSON.
pub const CONFIG_TENSOR: &str = "meta/ssm_config";

impl DeepSsm {
    /// Writes the parameters and the configuration to one safetensors file (atomically:
    /// temporary file in the same directory, then rename).
    ///
    /// # Errors
    /// Serialisation or I/O failures ([`Error::Io`] naming the path).
    pub fn save_bundle(&self, path: &Path) -> Result<()> {
        write_bundle(self.store(), CONFIG_TENSOR, self.config(), path)
    }

    /// Reads a bundle written by [`Self::save_bundle`] from memory. `expected`, when given,
    /// must equal the embedded configuration; `source` names the bytes in errors.
    ///
    /// # Errors
    /// [`Error::Parse`] for bytes that are not a safetensors file, a missing or malformed
    /// configuration, a missing, extra or mis-shaped parameter tensor; [`Error::Config`] for
    /// an embedded configuration that is invalid or differs from `expected`;
    /// [`Error::Numerical`] for non-finite weights.
    pub fn from_bytes_named(
        bytes: &[u8],
        expected: Option<&SsmConfig>,
        source: &str,
    ) -> Result<Self> {
        let tensors = BundleTensors::parse(bytes, source, "SSM bundle")?;
        let cfg: SsmConfig = tensors.config(CONFIG_TENSOR, "an SSM config")?;
        if let Some(exp) = expected {
            if exp != &cfg {
                return Err(Error::Config(format!(
                    "{source} was written for another SSM configuration ({cfg:?}), expected \
                     {exp:?}"
                )));
            }
        }
        let model = Self::new(cfg, 0)?;
        tensors.load_into(model.store())?;
        model.check_weights()?;
        Ok(model)
    }

    /// [`Self::from_bytes_named`] with the source named `"SSM bundle"`.
    ///
    /// # Errors
    /// As [`Self::from_bytes_named`].
    pub fn from_bytes(bytes: &[u8], expected: Option<&SsmConfig>) -> Result<Self> {
        Self::from_bytes_named(bytes, expected, "SSM bundle")
    }

    /// Reads a bundle file ([`Self::save_bundle`]).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as [`Self::from_bytes_named`].
    pub fn load_bundle(path: &Path, expected: Option<&SsmConfig>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes_named(&bytes, expected, &path.display().to_string())
    }

    /// Loads the parameters to resume training from: a bundle ([`Self::save_bundle`], the
    /// shipped models' format, recognised by its `meta/ssm_config` tensor) or a training
    /// checkpoint ([`Self::save`]); either way the stored configuration must equal `cfg`.
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, [`Error::Parse`] when it is not a
    /// safetensors file, [`Error::Config`] for another configuration; otherwise as
    /// [`Self::from_bytes_named`] / [`Self::load_with_config`].
    pub fn load_init(cfg: &SsmConfig, path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let src = path.display().to_string();
        let tensors = BundleTensors::parse(&bytes, &src, "file")?;
        if tensors.contains(CONFIG_TENSOR) {
            Self::from_bytes_named(&bytes, Some(cfg), &src)
        } else {
            Self::load_with_config(cfg.clone(), path)
        }
    }

    /// A fresh optimiser over this model's parameters (for fine-tuning a loaded bundle).
    pub fn optimizer(&self, cfg: AdamWConfig) -> AdamW {
        AdamW::new(self.store().named_vars(), cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::neural::ssm::SsmImage;
    use candle_core::Device;

    #[test]
    fn bundle_round_trips_and_rejects_bad_bytes() {
        let m = DeepSsm::new(SsmConfig::tiny(), 3).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("m.safetensors");
        m.save_bundle(&p).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let back = DeepSsm::from_bytes(&bytes, Some(&SsmConfig::tiny())).unwrap();
        // A bundle resumes training through `load_init` too (same parameters).
        let init = DeepSsm::load_init(&SsmConfig::tiny(), &p).unwrap();
        let other_cfg = SsmConfig {
            state_dim: 5,
            ..SsmConfig::tiny()
        };
        assert!(matches!(
            DeepSsm::load_init(&other_cfg, &p),
            Err(Error::Config(_))
        ));
        let img = SsmImage::new(3, 16, 20, vec![0.3; 3 * 16 * 20]).unwrap();
        let (a, _) = m.filter(None, &[0.0, 0.0], &img).unwrap();
        let (b, _) = back.filter(None, &[0.0, 0.0], &img).unwrap();
        assert_eq!(a, b);
        assert_eq!(init.filter(None, &[0.0, 0.0], &img).unwrap().0, a);
        // Another expected configuration: a typed configuration error.
        let other = SsmConfig {
            state_dim: 5,
            ..SsmConfig::tiny()
        };
        assert!(matches!(
            DeepSsm::from_bytes(&bytes, Some(&other)),
            Err(Error::Config(_))
        ));
        // Corrupt and truncated bytes: parse errors, no panic.
        assert!(matches!(
            DeepSsm::from_bytes(&bytes[..bytes.len() / 2], None),
            Err(Error::Parse { .. })
        ));
        assert!(matches!(
            DeepSsm::from_bytes(b"not a model", None),
            Err(Error::Parse { .. })
        ));
        // A training checkpoint (no embedded config) is not a bundle.
        let ck = tmp.path().join("ck.safetensors");
        m.save_params(&ck).unwrap();
        assert!(matches!(
            DeepSsm::load_bundle(&ck, None),
            Err(Error::Parse { .. })
        ));
        assert!(matches!(
            DeepSsm::load_bundle(&tmp.path().join("missing"), None),
            Err(Error::Io { .. })
        ));
        // Non-finite weights: a numerical error naming the tensor.
        let bad = DeepSsm::new(SsmConfig::tiny(), 3).unwrap();
        let (name, var) = bad.store().named_vars().remove(0);
        let nan = (var.as_tensor().ones_like().unwrap() * f64::NAN).unwrap();
        var.set(&nan).unwrap();
        let pb = tmp.path().join("nan.safetensors");
        bad.save_bundle(&pb).unwrap();
        match DeepSsm::load_bundle(&pb, None) {
            Err(Error::Numerical(m)) => assert!(m.contains(&name), "{m}"),
            other => panic!("expected a numerical error, got {other:?}"),
        }
        // A bundle missing one parameter tensor: a parse error.
        let mut map = candle_core::safetensors::load(&p, &Device::Cpu).unwrap();
        map.remove(&format!("param/{name}"));
        let pm = tmp.path().join("missing_param.safetensors");
        candle_core::safetensors::save(&map, &pm).unwrap();
        assert!(matches!(
            DeepSsm::load_bundle(&pm, None),
            Err(Error::Parse { .. })
        ));
    }
}
