//! Parameters-only model files shared by every trained network: one safetensors file with
//! each parameter as `param/<name>` and the model's configuration as JSON bytes in a `u8`
//! tensor (`meta/<kind>_config`). Written atomically; read back with typed errors for bytes
//! that are not safetensors, a missing or malformed configuration, a missing, extra or
//! mis-shaped parameter and non-finite weights.

use super::params::ParamStore;
use super::train::save_safetensors_atomic;
use crate::{Error, Result};
use candle_core::{DType, Device, Tensor};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::path::Path;

fn perr(source: &str, message: impl Into<String>) -> Error {
    Error::Parse {
        source_name: source.to_string(),
        message: message.into(),
    }
}

/// Writes every parameter of `store` and `config` (as JSON in `config_tensor`) to `path`.
///
/// # Errors
/// Serialisation or I/O failures ([`Error::Io`] naming the path).
pub fn write_bundle<C: Serialize>(
    store: &ParamStore,
    config_tensor: &str,
    config: &C,
    path: &Path,
) -> Result<()> {
    let json = serde_json::to_vec(config)
        .map_err(|e| Error::Config(format!("serialising {config_tensor}: {e}")))?;
    let conv = |e: candle_core::Error| perr(&path.display().to_string(), e.to_string());
    let mut map: HashMap<String, Tensor> = HashMap::new();
    for (name, var) in store.named_vars() {
        map.insert(format!("param/{name}"), var.as_tensor().detach());
    }
    let n = json.len();
    map.insert(
        config_tensor.into(),
        Tensor::from_vec(json, n, &Device::Cpu).map_err(conv)?,
    );
    save_safetensors_atomic(&map, path)
}

/// The tensors of a bundle in memory, named `source` in errors.
#[derive(Debug)]
pub struct BundleTensors {
    map: HashMap<String, Tensor>,
    source: String,
}

impl BundleTensors {
    /// Parses `bytes` as safetensors; `what` names the expected content in the error.
    ///
    /// # Errors
    /// [`Error::Parse`] for bytes that are not a safetensors file.
    pub fn parse(bytes: &[u8], source: &str, what: &str) -> Result<Self> {
        let map = candle_core::safetensors::load_buffer(bytes, &Device::Cpu)
            .map_err(|e| perr(source, format!("not a safetensors {what}: {e}")))?;
        Ok(Self {
            map,
            source: source.to_string(),
        })
    }

    /// True when the bundle holds `name`.
    pub fn contains(&self, name: &str) -> bool {
        self.map.contains_key(name)
    }

    /// The configuration stored as JSON in `config_tensor`; `what` names its type.
    ///
    /// # Errors
    /// [`Error::Parse`] when the tensor is missing or not that configuration.
    pub fn config<C: DeserializeOwned>(&self, config_tensor: &str, what: &str) -> Result<C> {
        let src = &self.source;
        let t = self
            .map
            .get(config_tensor)
            .ok_or_else(|| perr(src, format!("missing tensor {config_tensor}")))?;
        let json = t
            .to_dtype(DType::U8)
            .and_then(|t| t.flatten_all()?.to_vec1::<u8>())
            .map_err(|e| perr(src, format!("{config_tensor}: {e}")))?;
        serde_json::from_slice(&json)
            .map_err(|e| perr(src, format!("{config_tensor} is not {what}: {e}")))
    }

    /// The configuration in `config_tensor` ([`Self::config`]), which must equal `expected`
    /// when given.
    ///
    /// # Errors
    /// As [`Self::config`]; [`Error::Config`] naming both configurations when they differ.
    pub fn expected_config<C>(
        &self,
        config_tensor: &str,
        what: &str,
        expected: Option<&C>,
    ) -> Result<C>
    where
        C: DeserializeOwned + PartialEq + std::fmt::Debug,
    {
        let cfg: C = self.config(config_tensor, what)?;
        match expected {
            Some(exp) if exp != &cfg => Err(Error::Config(format!(
                "{} holds {what} {cfg:?}, expected {exp:?}",
                self.source
            ))),
            _ => Ok(cfg),
        }
    }

    /// Sets every variable of `store` from its `param/<name>` tensor; the bundle must hold
    /// exactly those parameters, with their shapes.
    ///
    /// # Errors
    /// [`Error::Parse`] for a missing, extra or mis-shaped tensor.
    pub fn load_into(&self, store: &ParamStore) -> Result<()> {
        let src = &self.source;
        let vars = store.named_vars();
        let n_params = self.map.keys().filter(|k| k.starts_with("param/")).count();
        if n_params != vars.len() {
            return Err(perr(
                src,
                format!(
                    "{n_params} parameter tensors, the configuration has {}",
                    vars.len()
                ),
            ));
        }
        for (name, var) in &vars {
            let key = format!("param/{name}");
            let t = self
                .map
                .get(&key)
                .ok_or_else(|| perr(src, format!("missing tensor {key}")))?;
            if t.shape() != var.shape() {
                return Err(perr(
                    src,
                    format!(
                        "tensor {key} has shape {:?}, expected {:?}",
                        t.dims(),
                        var.dims()
                    ),
                ));
            }
            let t = t
                .to_dtype(var.dtype())
                .map_err(|e| perr(src, format!("{key}: {e}")))?;
            var.set(&t).map_err(|e| perr(src, format!("{key}: {e}")))?;
        }
        Ok(())
    }
}

/// Errors if any parameter of `store` holds a NaN or infinity, naming `model` and the tensor.
///
/// # Errors
/// [`Error::Numerical`].
pub fn check_finite_weights(store: &ParamStore, model: &str) -> Result<()> {
    for (name, v) in store.named_vars() {
        let bad = v
            .as_tensor()
            .to_dtype(DType::F64)
            .and_then(|t| t.flatten_all()?.to_vec1::<f64>())
            .map_err(|e| Error::Numerical(format!("reading {model} weights: {e}")))?
            .iter()
            .position(|x| !x.is_finite());
        if let Some(i) = bad {
            return Err(Error::Numerical(format!(
                "{model} weight '{name}' is not finite at flat index {i}"
            )));
        }
    }
    Ok(())
}
