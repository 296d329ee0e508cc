//! Training checkpoints: parameters, AdamW moments and the step in one safetensors file,
//! written atomically (temporary file in the same directory, then rename).
//!
//! Tensor names: `param/<name>`, `adam_m/<name>`, `adam_v/<name>` and the scalar `meta/step`
//! (f64). The parameters alone load with any safetensors reader.

use super::adamw::{AdamW, Moments};
use crate::{Error, Result};
use candle_core::{DType, Device, Tensor};
use std::collections::HashMap;
use std::path::Path;

fn tensor_err(path: &Path, e: candle_core::Error) -> Error {
    Error::Parse {
        source_name: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Writes `opt`'s parameters, moments and step to `path` atomically.
///
/// # Errors
/// I/O failures (named by path) or tensor conversion failures.
pub fn save_checkpoint(opt: &AdamW, path: &Path) -> Result<()> {
    let mut map: HashMap<String, Tensor> = HashMap::new();
    let conv = |e| tensor_err(path, e);
    for ((name, var), mom) in opt.vars.iter().zip(&opt.moments) {
        let shape = var.shape().clone();
        map.insert(format!("param/{name}"), var.as_tensor().detach());
        map.insert(
            format!("adam_m/{name}"),
            Tensor::from_slice(&mom.m, &shape, &Device::Cpu).map_err(conv)?,
        );
        map.insert(
            format!("adam_v/{name}"),
            Tensor::from_slice(&mom.v, &shape, &Device::Cpu).map_err(conv)?,
        );
    }
    map.insert(
        "meta/step".into(),
        Tensor::new(opt.t as f64, &Device::Cpu).map_err(conv)?,
    );
    save_safetensors_atomic(&map, path)
}

/// Writes named tensors as safetensors atomically: to a temporary file beside `path`, then
/// renamed over it, so a crash never leaves a half-written file under the final name.
pub(crate) fn save_safetensors_atomic(map: &HashMap<String, Tensor>, path: &Path) -> Result<()> {
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| "tensors".into());
    let tmp = path.with_file_name(format!(".{file}.tmp{}", std::process::id()));
    candle_core::safetensors::save(map, &tmp).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(&tmp, std::io::Error::other(e.to_string()))
    })?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}

/// Restores parameters, moments and step from `path` into `opt`. Every variable of `opt` must
/// be present with the same shape.
///
/// # Errors
/// A missing file ([`Error::Io`]), a malformed file or a missing/mis-shaped tensor
/// ([`Error::Parse`] naming the tensor).
pub fn load_checkpoint(opt: &mut AdamW, path: &Path) -> Result<()> {
    if !path.exists() {
        return Err(Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::NotFound, "checkpoint not found"),
        ));
    }
    let map =
        candle_core::safetensors::load(path, &Device::Cpu).map_err(|e| tensor_err(path, e))?;
    let get = |k: &str, shape: &candle_core::Shape| -> Result<Tensor> {
        let t = map.get(k).ok_or_else(|| Error::Parse {
            source_name: path.display().to_string(),
            message: format!("missing tensor {k}"),
        })?;
        if t.shape() != shape {
            return Err(Error::Parse {
                source_name: path.display().to_string(),
                message: format!(
                    "tensor {k} has shape {:?}, expected {:?}",
                    t.dims(),
                    shape.dims()
                ),
            });
        }
        Ok(t.clone())
    };
    let scalar = candle_core::Shape::from(());
    let step = get("meta/step", &scalar)?
        .to_scalar::<f64>()
        .map_err(|e| tensor_err(path, e))?;
    let mut moments = Vec::with_capacity(opt.vars.len());
    let mut params = Vec::with_capacity(opt.vars.len());
    for (name, var) in &opt.vars {
        let shape = var.shape().clone();
        let p = get(&format!("param/{name}"), &shape)?
            .to_dtype(var.dtype())
            .map_err(|e| tensor_err(path, e))?;
        let vec = |k: String| -> Result<Vec<f64>> {
            get(&k, &shape)?
                .to_dtype(DType::F64)
                .and_then(|t| t.flatten_all()?.to_vec1::<f64>())
                .map_err(|e| tensor_err(path, e))
        };
        moments.push(Moments {
            m: vec(format!("adam_m/{name}"))?,
            v: vec(format!("adam_v/{name}"))?,
        });
        params.push(p);
    }
    for ((_, var), p) in opt.vars.iter().zip(&params) {
        var.set(p).map_err(|e| tensor_err(path, e))?;
    }
    opt.moments = moments;
    opt.t = step as u64;
    Ok(())
}
