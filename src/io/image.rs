//! PNG encoding and decoding for RGB (8-bit), depth (16-bit grey) and label (8-bit grey)
//! images. Writes are atomic; decoding errors are typed and name the file.

use crate::io::fsio;
use crate::{Error, Result};
use std::path::Path;

/// Pixel data of a decoded image.
#[derive(Clone, Debug, PartialEq)]
pub enum ImageData {
    /// Interleaved 8-bit RGB.
    Rgb8(Vec<u8>),
    /// 8-bit grey.
    Gray8(Vec<u8>),
    /// 16-bit grey.
    Gray16(Vec<u16>),
}

/// A decoded image.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// Pixels, row-major.
    pub data: ImageData,
}

fn enc_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Parse {
        source_name: what.into(),
        message: format!("PNG encoding failed: {e}"),
    }
}

/// Encodes pixels as PNG bytes.
pub fn encode(width: usize, height: usize, data: &ImageData) -> Result<Vec<u8>> {
    let (ct, bd, bytes): (png::ColorType, png::BitDepth, std::borrow::Cow<[u8]>) = match data {
        ImageData::Rgb8(v) => (
            png::ColorType::Rgb,
            png::BitDepth::Eight,
            v.as_slice().into(),
        ),
        ImageData::Gray8(v) => (
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            v.as_slice().into(),
        ),
        ImageData::Gray16(v) => (
            png::ColorType::Grayscale,
            png::BitDepth::Sixteen,
            v.iter()
                .flat_map(|x| x.to_be_bytes())
                .collect::<Vec<u8>>()
                .into(),
        ),
    };
    let channels = if ct == png::ColorType::Rgb { 3 } else { 1 };
    let bpc = if bd == png::BitDepth::Sixteen { 2 } else { 1 };
    if bytes.len() != width * height * channels * bpc || width == 0 || height == 0 {
        return Err(Error::Shape {
            what: "PNG pixel buffer".into(),
            expected: format!("{width} x {height} x {channels} samples (non-empty)"),
            found: format!("{} bytes", bytes.len()),
        });
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width as u32, height as u32);
        enc.set_color(ct);
        enc.set_depth(bd);
        enc.set_compression(png::Compression::Fast);
        let mut wr = enc.write_header().map_err(|e| enc_err("png", e))?;
        wr.write_image_data(&bytes).map_err(|e| enc_err("png", e))?;
    }
    Ok(out)
}

/// Writes a PNG atomically.
pub fn write_png(
    path: impl AsRef<Path>,
    width: usize,
    height: usize,
    data: &ImageData,
) -> Result<()> {
    let bytes = encode(width, height, data)?;
    fsio::atomic_write(path, &bytes)
}

/// Decodes PNG bytes; `source_name` names the stream in errors. RGBA and grey+alpha
/// lose alpha, palettes and low bit depths are expanded, grey 16-bit stays 16-bit.
pub fn decode(bytes: &[u8], source_name: &str) -> Result<Image> {
    let perr = |m: String| Error::Parse {
        source_name: source_name.into(),
        message: m,
    };
    let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec
        .read_info()
        .map_err(|e| perr(format!("bad PNG header: {e}")))?;
    let mut buf = vec![0u8; reader.output_buffer_size()];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| perr(format!("corrupt or truncated PNG data: {e}")))?;
    buf.truncate(info.buffer_size());
    let (w, h) = (info.width as usize, info.height as usize);
    let sixteen = info.bit_depth == png::BitDepth::Sixteen;
    let sample = |i: usize| -> u16 {
        if sixteen {
            u16::from_be_bytes([buf[2 * i], buf[2 * i + 1]])
        } else {
            buf[i] as u16
        }
    };
    let n = w * h;
    let data = match info.color_type {
        png::ColorType::Grayscale | png::ColorType::GrayscaleAlpha => {
            let ch = if info.color_type == png::ColorType::Grayscale {
                1
            } else {
                2
            };
            if sixteen {
                ImageData::Gray16((0..n).map(|i| sample(i * ch)).collect())
            } else {
                ImageData::Gray8((0..n).map(|i| buf[i * ch]).collect())
            }
        }
        png::ColorType::Rgb | png::ColorType::Rgba => {
            let ch = if info.color_type == png::ColorType::Rgb {
                3
            } else {
                4
            };
            let to8 = |v: u16| if sixteen { (v >> 8) as u8 } else { v as u8 };
            ImageData::Rgb8(
                (0..n)
                    .flat_map(|i| (0..3).map(move |k| (i, k)))
                    .map(|(i, k)| to8(sample(i * ch + k)))
                    .collect(),
            )
        }
        png::ColorType::Indexed => return Err(perr("indexed PNG was not expanded".into())),
    };
    Ok(Image {
        width: w,
        height: h,
        data,
    })
}

/// Reads and decodes a PNG file.
pub fn read_png(path: impl AsRef<Path>) -> Result<Image> {
    let path = path.as_ref();
    decode(&fsio::read(path)?, &path.display().to_string())
}

/// Converts metric depth to 16-bit with `scale` units per metre (TUM: 5000), rounding;
/// 0 (no return), non-finite and out-of-range values become 0.
pub fn depth_to_u16(depth: &[f32], scale: f64) -> Vec<u16> {
    depth
        .iter()
        .map(|&d| {
            let v = (d as f64 * scale).round();
            if v.is_finite() && v > 0.0 && v <= u16::MAX as f64 {
                v as u16
            } else {
                0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_roundtrips_and_rejects_garbage() {
        let rgb: Vec<u8> = (0..2 * 3 * 3).map(|i| (i * 13) as u8).collect();
        let b = encode(3, 2, &ImageData::Rgb8(rgb.clone())).unwrap();
        assert_eq!(decode(&b, "m").unwrap().data, ImageData::Rgb8(rgb));
        let d: Vec<u16> = vec![0, 1, 5000, 65535, 12345, 7];
        let b = encode(3, 2, &ImageData::Gray16(d.clone())).unwrap();
        assert_eq!(decode(&b, "m").unwrap().data, ImageData::Gray16(d));
        let e = decode(&b[..b.len() / 2], "half.png").unwrap_err();
        assert!(e.to_string().contains("half.png"), "{e}");
        assert!(decode(b"not a png", "x").is_err());
        assert!(encode(3, 3, &ImageData::Gray8(vec![0; 4])).is_err());
        assert_eq!(
            depth_to_u16(&[1.0, 0.0, f32::NAN, 20.0], 5000.0),
            vec![5000, 0, 0, 0]
        );
    }
}
