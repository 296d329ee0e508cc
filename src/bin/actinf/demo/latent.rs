//! The lower level's perception for the demo: the deep state-space model's
//! posterior `q_φ(s_t | s_{t−1}, a_{t−1}, o_t)` and prior memory, computed
//! without the decoder (the map and the planner need states, not images), and
//! with the convolutional encoder batched over frames during mapping.

use actinf::generative::neural::ssm::dynamics::SsmBelief;
use actinf::generative::neural::ssm::{DeepSsm, SsmImage};
use actinf::world::Frame;
use actinf::{Error, Result};
use candle_core::{DType, Device, Tensor};

fn terr(what: &'static str) -> impl Fn(candle_core::Error) -> Error {
    move |e| Error::Numerical(format!("{what}: {e}"))
}

fn rows(t: &Tensor) -> Result<Vec<Vec<f32>>> {
    t.to_dtype(DType::F32)
        .and_then(|t| t.to_vec2::<f32>())
        .map_err(terr("tensor rows"))
}

/// A frame as the model's input image (resized when the camera differs).
pub fn frame_image(model: &DeepSsm, frame: &Frame) -> Result<SsmImage> {
    let img = SsmImage::from_rgb8(frame.width, frame.height, &frame.rgb)?;
    let c = model.config();
    if (img.height(), img.width()) == (c.height, c.width) {
        Ok(img)
    } else {
        Ok(img.resized(c.height, c.width))
    }
}

/// Encoder features `(N, F)` of a batch of images.
pub fn encode(model: &DeepSsm, imgs: &[&SsmImage]) -> Result<Tensor> {
    let _g = actinf::generative::neural::ops::no_grad();
    let x = model.images_tensor(imgs)?;
    model.encode(&x).map_err(terr("SSM encoder"))
}

/// One filtering step from precomputed features (row `row` of `features`):
/// the posterior mean and log-variance, and the prior LSTM memory after
/// predicting `s_t` from `(s_{t−1}, a_{t−1})`. `prev = None` starts a sequence
/// (`s_{−1} = 0`, `a_{−1} = 0`, zero memory), as [`DeepSsm::filter`] does.
pub fn filter_features(
    model: &DeepSsm,
    prev: Option<&SsmBelief>,
    action: [f64; 2],
    features: &Tensor,
    row: usize,
) -> Result<SsmBelief> {
    let _g = actinf::generative::neural::ops::no_grad();
    let e = terr("SSM filter step");
    let d = model.config().state_dim;
    let f = features.narrow(0, row, 1).map_err(&e)?;
    let (s, mem, a) = match prev {
        Some(b) => (
            Tensor::from_slice(&b.mean, (1, d), &Device::Cpu).map_err(&e)?,
            actinf::generative::neural::layers::LstmState {
                h: Tensor::from_slice(&b.h, (1, b.h.len()), &Device::Cpu).map_err(&e)?,
                c: Tensor::from_slice(&b.c, (1, b.c.len()), &Device::Cpu).map_err(&e)?,
            },
            [action[0] as f32, action[1] as f32],
        ),
        None => (
            Tensor::zeros((1, d), DType::F32, &Device::Cpu).map_err(&e)?,
            model.zero_memory(1).map_err(&e)?,
            [0.0, 0.0],
        ),
    };
    let at = Tensor::from_slice(&a, (1, 2), &Device::Cpu).map_err(&e)?;
    let (_, m) = model.transition(&s, &at, &mem).map_err(&e)?;
    let q = model.posterior(&f, &s, &at).map_err(&e)?;
    let mean = rows(&q.mean)?.remove(0);
    if mean.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical("non-finite latent state".into()));
    }
    Ok(SsmBelief {
        mean,
        log_var: rows(&q.log_var)?.remove(0),
        h: rows(&m.h)?.remove(0),
        c: rows(&m.c)?.remove(0),
    })
}

/// The latent of a goal image: the posterior after looking at it, standing
/// still, for `frames` frames from a fresh start (the goal comes without a
/// history, so the recurrent posterior is iterated to settle on it).
pub fn goal_latent(model: &DeepSsm, goal: &SsmImage, frames: usize) -> Result<SsmBelief> {
    let f = encode(model, &[goal])?;
    let mut b = filter_features(model, None, [0.0, 0.0], &f, 0)?;
    for _ in 1..frames.max(1) {
        b = filter_features(model, Some(&b), [0.0, 0.0], &f, 0)?;
    }
    Ok(b)
}

/// A latent as `f64` (the experience map's state type).
pub fn to_f64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}
