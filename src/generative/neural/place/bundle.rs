//! `F_sim` weights and configuration in one safetensors file
//! ([`bundle`](crate::generative::neural::bundle) format, configuration in
//! `meta/place_config`).

use super::encoder::{PlaceEncoder, PlaceEncoderConfig};
use crate::generative::neural::bundle::{BundleTensors, check_finite_weights, write_bundle};
use crate::{Error, Result};
use std::path::Path;

/// Name of the tensor holding the configuration JSON.
pub const PLACE_CONFIG_TENSOR: &str = "meta/place_config";

impl PlaceEncoder {
    /// Writes the weights and configuration to `path` atomically.
    ///
    /// # Errors
    /// Serialisation or I/O failures.
    pub fn save_bundle(&self, path: &Path) -> Result<()> {
        write_bundle(self.store(), PLACE_CONFIG_TENSOR, self.config(), path)
    }

    /// Reads a bundle from memory; `expected`, when given, must equal its configuration.
    ///
    /// # Errors
    /// [`Error::Parse`] for bytes that are not a place-encoder bundle or miss a tensor;
    /// [`Error::Config`] for an invalid or unexpected configuration; [`Error::Numerical`] for
    /// non-finite weights (naming the tensor).
    pub fn from_bytes_named(
        bytes: &[u8],
        expected: Option<&PlaceEncoderConfig>,
        source: &str,
    ) -> Result<Self> {
        let tensors = BundleTensors::parse(bytes, source, "place-encoder bundle")?;
        let cfg =
            tensors.expected_config(PLACE_CONFIG_TENSOR, "a place-encoder config", expected)?;
        let enc = Self::new(cfg, 0)?;
        tensors.load_into(enc.store())?;
        check_finite_weights(enc.store(), "place encoder")?;
        Ok(enc)
    }

    /// Reads a bundle file ([`Self::save_bundle`]).
    ///
    /// # Errors
    /// [`Error::Io`] when the file cannot be read, otherwise as [`Self::from_bytes_named`].
    pub fn load_bundle(path: &Path, expected: Option<&PlaceEncoderConfig>) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::from_bytes_named(&bytes, expected, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generative::neural::ssm::SsmImage;

    fn view(cfg: &PlaceEncoderConfig, k: usize) -> SsmImage {
        let data = (0..cfg.pixels())
            .map(|i| (((i * 7 + k * 13) % 17) as f32) / 17.0)
            .collect();
        SsmImage::new(cfg.channels, cfg.height, cfg.width, data).unwrap()
    }

    #[test]
    fn bundle_round_trips_and_refuses_bad_files() {
        let cfg = PlaceEncoderConfig::tiny();
        let enc = PlaceEncoder::new(cfg.clone(), 4).unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("fsim.safetensors");
        enc.save_bundle(&p).unwrap();
        let back = PlaceEncoder::load_bundle(&p, Some(&cfg)).unwrap();
        let v = [view(&cfg, 1), view(&cfg, 2)];
        assert_eq!(enc.embed(&v).unwrap(), back.embed(&v).unwrap());

        let other = PlaceEncoderConfig {
            embedding_dim: 8,
            ..cfg.clone()
        };
        assert!(matches!(
            PlaceEncoder::load_bundle(&p, Some(&other)),
            Err(Error::Config(_))
        ));
        let bytes = std::fs::read(&p).unwrap();
        assert!(matches!(
            PlaceEncoder::from_bytes_named(&bytes[..bytes.len() / 2], None, "half"),
            Err(Error::Parse { .. })
        ));
        assert!(matches!(
            PlaceEncoder::load_bundle(&tmp.path().join("missing"), None),
            Err(Error::Io { .. })
        ));
        // An SSM bundle is not a place encoder.
        let ssm = crate::generative::neural::ssm::DeepSsm::new(
            crate::generative::neural::ssm::SsmConfig::tiny(),
            1,
        )
        .unwrap();
        let ps = tmp.path().join("ssm.safetensors");
        ssm.save_bundle(&ps).unwrap();
        match PlaceEncoder::load_bundle(&ps, None) {
            Err(Error::Parse { message, .. }) => assert!(message.contains(PLACE_CONFIG_TENSOR)),
            other => panic!("expected a parse error, got {other:?}"),
        }
        // NaN weights are refused, naming the tensor.
        let (name, var) = enc.store().named_vars().remove(0);
        var.set(&(var.as_tensor().ones_like().unwrap() * f64::NAN).unwrap())
            .unwrap();
        let pn = tmp.path().join("nan.safetensors");
        enc.save_bundle(&pn).unwrap();
        match PlaceEncoder::load_bundle(&pn, None) {
            Err(Error::Numerical(m)) => assert!(m.contains(&name), "{m}"),
            other => panic!("expected a numerical error, got {other:?}"),
        }
        // A view of the wrong shape is a shape error, not a panic.
        let wrong = SsmImage::new(
            3,
            cfg.height,
            cfg.width,
            vec![0.1; 3 * cfg.height * cfg.width],
        );
        assert!(matches!(
            back.embed(&[wrong.unwrap()]),
            Err(Error::Shape { .. })
        ));
    }
}
