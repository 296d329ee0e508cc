//! Observations of the deep state-space model: images as `C×H×W` floats in `[0, 1]`.

use crate::{Error, Result};

/// A validated image (channel-major, values finite). Built from 8-bit RGB with
/// [`SsmImage::from_rgb8`] or from floats with [`SsmImage::new`].
#[derive(Clone, Debug, PartialEq)]
pub struct SsmImage {
    channels: usize,
    height: usize,
    width: usize,
    data: Vec<f32>,
}

impl SsmImage {
    /// An image from channel-major floats.
    ///
    /// # Errors
    /// [`Error::Shape`] if `data.len() != c·h·w` (or a size is zero);
    /// [`Error::InvalidValue`] naming the first non-finite value.
    pub fn new(channels: usize, height: usize, width: usize, data: Vec<f32>) -> Result<Self> {
        if channels * height * width == 0 || data.len() != channels * height * width {
            return Err(Error::Shape {
                what: "SSM image data".into(),
                expected: format!("{channels} x {height} x {width} values (non-empty)"),
                found: data.len().to_string(),
            });
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(Error::InvalidValue {
                what: "SSM image".into(),
                index: format!("[{i}]"),
                value: data[i].to_string(),
                reason: "pixels must be finite".into(),
            });
        }
        Ok(Self {
            channels,
            height,
            width,
            data,
        })
    }

    /// From interleaved 8-bit RGB (`w·h·3` bytes), scaled to `[0, 1]`.
    ///
    /// # Errors
    /// [`Error::Shape`] for a buffer of the wrong length.
    pub fn from_rgb8(width: usize, height: usize, rgb: &[u8]) -> Result<Self> {
        if width * height == 0 || rgb.len() != width * height * 3 {
            return Err(Error::Shape {
                what: "RGB8 buffer".into(),
                expected: format!("{width} x {height} x 3 bytes (non-empty)"),
                found: rgb.len().to_string(),
            });
        }
        let n = width * height;
        let mut data = vec![0f32; 3 * n];
        for (p, px) in rgb.chunks_exact(3).enumerate() {
            for c in 0..3 {
                data[c * n + p] = px[c] as f32 / 255.0;
            }
        }
        Ok(Self {
            channels: 3,
            height,
            width,
            data,
        })
    }

    /// Interleaved 8-bit RGB (values clamped to `[0, 1]`); grey images are replicated.
    pub fn to_rgb8(&self) -> Vec<u8> {
        let n = self.width * self.height;
        let mut out = Vec::with_capacity(3 * n);
        for p in 0..n {
            for c in 0..3 {
                let ch = if self.channels == 1 {
                    0
                } else {
                    c.min(self.channels - 1)
                };
                out.push((self.data[ch * n + p].clamp(0.0, 1.0) * 255.0).round() as u8);
            }
        }
        out
    }

    /// Channels.
    pub fn channels(&self) -> usize {
        self.channels
    }
    /// Height.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Width.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Channel-major values.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// Stacks `views` into one `(N, C, H, W)` f32 tensor after checking that each is
    /// `shape = (C, H, W)`; `what` names the network in errors.
    ///
    /// # Errors
    /// [`Error::Shape`] naming the first view of another shape.
    pub fn stack(
        views: &[&SsmImage],
        shape: (usize, usize, usize),
        what: &str,
    ) -> Result<candle_core::Tensor> {
        let (c, h, w) = shape;
        let mut data = Vec::with_capacity(views.len() * c * h * w);
        for (i, v) in views.iter().enumerate() {
            if (v.channels, v.height, v.width) != shape {
                return Err(Error::Shape {
                    what: format!("{what} input view {i}"),
                    expected: format!("{c} x {h} x {w}"),
                    found: format!("{} x {} x {}", v.channels, v.height, v.width),
                });
            }
            data.extend_from_slice(&v.data);
        }
        candle_core::Tensor::from_vec(data, (views.len(), c, h, w), &candle_core::Device::Cpu)
            .map_err(|e| Error::Numerical(format!("{what} batching: {e}")))
    }

    /// Nearest-neighbour resize to `h×w` (for datasets recorded at another resolution;
    /// never applied silently — callers ask for it).
    pub fn resized(&self, height: usize, width: usize) -> Self {
        let mut data = Vec::with_capacity(self.channels * height * width);
        for c in 0..self.channels {
            for y in 0..height {
                let sy = y * self.height / height;
                for x in 0..width {
                    let sx = x * self.width / width;
                    data.push(self.data[(c * self.height + sy) * self.width + sx]);
                }
            }
        }
        Self {
            channels: self.channels,
            height,
            width,
            data,
        }
    }
}
