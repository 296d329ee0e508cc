//! Line charts as PNG images (training and validation curves): axes with "nice" ticks
//! (1, 2 or 5 × 10ᵏ), optional logarithmic y axis, one coloured polyline per series, a
//! legend and a title in a built-in 3×5 pixel font (letters, digits, `.,-/()=_:%+`). No font files, no plotting crate.

use crate::io::image::{ImageData, write_png};
use crate::{Error, Result};
use std::path::Path;

/// One named polyline.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text (letters, digits and `.,-/()=_:%+`; other characters print as blanks).
    pub name: String,
    /// Line colour.
    pub color: [u8; 3],
    /// `(x, y)` points in drawing order.
    pub points: Vec<(f64, f64)>,
}

/// A chart of several series sharing axes.
#[derive(Clone, Debug, PartialEq)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Whether the y axis is logarithmic (every y must then be > 0).
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
}

/// Colours for up to six series (then they repeat).
pub const PALETTE: [[u8; 3]; 6] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [23, 190, 207],
];

const SCALE: usize = 2;
const MARGIN: [usize; 4] = [70, 24, 34, 44]; // left, right, top, bottom

fn glyph(c: char) -> &'static str {
    match c.to_ascii_uppercase() {
        '0' => "111101101101111",
        '1' => "010110010010111",
        '2' => "111001111100111",
        '3' => "111001111001111",
        '4' => "101101111001001",
        '5' => "111100111001111",
        '6' => "111100111101111",
        '7' => "111001001001001",
        '8' => "111101111101111",
        '9' => "111101111001111",
        'A' => "010101111101101",
        'B' => "110101110101110",
        'C' => "011100100100011",
        'D' => "110101101101110",
        'E' => "111100110100111",
        'F' => "111100110100100",
        'G' => "011100101101011",
        'H' => "101101111101101",
        'I' => "111010010010111",
        'J' => "001001001101010",
        'K' => "101101110101101",
        'L' => "100100100100111",
        'M' => "101111111101101",
        'N' => "110101101101101",
        'O' => "010101101101010",
        'P' => "110101110100100",
        'Q' => "010101101110011",
        'R' => "110101110101101",
        'S' => "011100010001110",
        'T' => "111010010010010",
        'U' => "101101101101111",
        'V' => "101101101101010",
        'W' => "101101111111101",
        'X' => "101101010101101",
        'Y' => "101101010010010",
        'Z' => "111001010100111",
        '.' => "000000000000010",
        '-' => "000000111000000",
        '/' => "001001010100100",
        '(' => "001010010010001",
        ')' => "100010010010100",
        '=' => "000111000111000",
        '_' => "000000000000111",
        ':' => "000010000010000",
        '%' => "101001010100101",
        '+' => "000010111010000",
        ',' => "000000000010100",
        _ => "000000000000000",
    }
}

/// An RGB raster with the drawing primitives the chart needs.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            px: vec![255; 3 * w * h],
        }
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = 3 * (y as usize * self.w + x as usize);
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    /// A line of width `thick` pixels (Bresenham, thickened by a square brush).
    fn line(&mut self, a: (i64, i64), b: (i64, i64), c: [u8; 3], thick: i64) {
        let (mut x, mut y) = a;
        let (dx, dy) = ((b.0 - a.0).abs(), -(b.1 - a.1).abs());
        let (sx, sy) = ((b.0 - a.0).signum(), (b.1 - a.1).signum());
        let mut err = dx + dy;
        loop {
            for ox in 0..thick {
                for oy in 0..thick {
                    self.set(x + ox - thick / 2, y + oy - thick / 2, c);
                }
            }
            if (x, y) == b {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Text with its top-left corner at `(x, y)`; returns the width drawn.
    fn text(&mut self, x: i64, y: i64, s: &str, c: [u8; 3]) -> i64 {
        let step = (4 * SCALE) as i64;
        for (k, ch) in s.chars().enumerate() {
            for (bit, on) in glyph(ch).bytes().enumerate() {
                if on == b'1' {
                    let (gx, gy) = ((bit % 3) * SCALE, (bit / 3) * SCALE);
                    for ox in 0..SCALE {
                        for oy in 0..SCALE {
                            self.set(
                                x + k as i64 * step + (gx + ox) as i64,
                                y + (gy + oy) as i64,
                                c,
                            );
                        }
                    }
                }
            }
        }
        s.chars().count() as i64 * step
    }
}

/// Tick positions covering `[lo, hi]` at a step of 1, 2 or 5 × 10ᵏ (about `n` of them).
pub fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo || n == 0 {
        return vec![lo];
    }
    let raw = (hi - lo) / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label: plain decimals for moderate magnitudes, `1E-3`-style otherwise.
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-2..1e5).contains(&a) {
        format!("{v:.0E}")
    } else {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

impl LineChart {
    /// The bounding box `(x0, x1, y0, y1)` of all points (y in log10 for a log axis).
    fn bounds(&self) -> Result<(f64, f64, f64, f64)> {
        let mut b = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &self.series {
            for &(x, y) in &s.points {
                if !(x.is_finite() && y.is_finite()) || (self.log_y && y <= 0.0) {
                    return Err(Error::InvalidValue {
                        what: "chart point".into(),
                        index: s.name.clone(),
                        value: format!("({x}, {y})"),
                        reason: "points must be finite (and y > 0 on a log axis)".into(),
                    });
                }
                let y = if self.log_y { y.log10() } else { y };
                b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
            }
        }
        if !b.0.is_finite() {
            return Err(Error::Config("a chart needs at least one point".into()));
        }
        let pad = |lo: f64, hi: f64| {
            if hi - lo < 1e-12 {
                (lo - 0.5, hi + 0.5)
            } else {
                (lo, hi)
            }
        };
        let (x0, x1) = pad(b.0, b.1);
        let (y0, y1) = pad(b.2, b.3);
        let m = 0.05 * (y1 - y0);
        Ok((x0, x1, y0 - m, y1 + m))
    }

    /// Renders the chart as interleaved RGB of `width × height` pixels.
    ///
    /// # Errors
    /// [`Error::InvalidValue`] for a non-finite point (or y ≤ 0 on a log axis),
    /// [`Error::Config`] for a chart without points or a canvas under 200 × 150.
    pub fn render(&self, width: usize, height: usize) -> Result<Vec<u8>> {
        if width < 200 || height < 150 {
            return Err(Error::Config(format!(
                "a chart needs at least 200 x 150 pixels, got {width} x {height}"
            )));
        }
        let (x0, x1, y0, y1) = self.bounds()?;
        let mut cv = Canvas::new(width, height);
        let (l, r, t, b) = (MARGIN[0], MARGIN[1], MARGIN[2], MARGIN[3]);
        let (pw, ph) = ((width - l - r) as f64, (height - t - b) as f64);
        let to_px = |x: f64, y: f64| {
            (
                l as i64 + ((x - x0) / (x1 - x0) * pw).round() as i64,
                t as i64 + ((y1 - y) / (y1 - y0) * ph).round() as i64,
            )
        };
        let (grey, black) = ([225, 225, 225], [40, 40, 40]);
        self.draw_y_ticks(&mut cv, &to_px, (y0, y1), (x0, x1), grey, black);
        for xv in nice_ticks(x0, x1, 6) {
            let (px, _) = to_px(xv, y0);
            cv.line((px, t as i64), (px, (height - b) as i64), grey, 1);
            let s = tick_label(xv);
            let half = (s.len() * 4 * SCALE / 2) as i64;
            cv.text(px - half, (height - b + 6) as i64, &s, black);
        }
        let corners = [to_px(x0, y0), to_px(x1, y0), to_px(x1, y1), to_px(x0, y1)];
        for k in 0..4 {
            cv.line(corners[k], corners[(k + 1) % 4], black, 1);
        }
        for s in &self.series {
            let pts: Vec<(i64, i64)> = s
                .points
                .iter()
                .map(|&(x, y)| to_px(x, if self.log_y { y.log10() } else { y }))
                .collect();
            for w in pts.windows(2) {
                cv.line(w[0], w[1], s.color, 2);
            }
            if let [p] = pts.as_slice() {
                cv.line(*p, *p, s.color, 4);
            }
        }
        self.draw_legend(&mut cv, width, black);
        cv.text(l as i64, 8, &self.title, black);
        let xl = (self.x_label.chars().count() * 4 * SCALE / 2) as i64;
        cv.text(
            (l + (width - l - r) / 2) as i64 - xl,
            (height - b + 24) as i64,
            &self.x_label,
            black,
        );
        Ok(cv.px)
    }

    fn draw_y_ticks(
        &self,
        cv: &mut Canvas,
        to_px: &dyn Fn(f64, f64) -> (i64, i64),
        (y0, y1): (f64, f64),
        (x0, x1): (f64, f64),
        grey: [u8; 3],
        black: [u8; 3],
    ) {
        let ticks = if self.log_y {
            let (a, b) = (y0.ceil() as i64, y1.floor() as i64);
            let decades: Vec<f64> = (a..=b).map(|k| k as f64).collect();
            if decades.len() >= 2 {
                decades
            } else {
                nice_ticks(10f64.powf(y0), 10f64.powf(y1), 5)
                    .into_iter()
                    .filter(|v| *v > 0.0)
                    .map(f64::log10)
                    .collect()
            }
        } else {
            nice_ticks(y0, y1, 5)
        };
        for yv in ticks {
            let (pl, py) = to_px(x0, yv);
            let (pr, _) = to_px(x1, yv);
            cv.line((pl, py), (pr, py), grey, 1);
            let v = if self.log_y { 10f64.powf(yv) } else { yv };
            let s = tick_label(v);
            let w = (s.len() * 4 * SCALE) as i64;
            cv.text(pl - w - 6, py - (5 * SCALE / 2) as i64, &s, black);
        }
    }

    fn draw_legend(&self, cv: &mut Canvas, width: usize, black: [u8; 3]) {
        let longest = self
            .series
            .iter()
            .map(|s| s.name.chars().count())
            .max()
            .unwrap_or(0);
        let x = (width - MARGIN[1]) as i64 - (longest * 4 * SCALE) as i64 - 30;
        for (k, s) in self.series.iter().enumerate() {
            let y = (MARGIN[2] + 8 + k * 16) as i64;
            cv.line((x, y + 4), (x + 16, y + 4), s.color, 3);
            cv.text(x + 22, y, &s.name, black);
        }
    }

    /// Renders and writes the chart as a PNG atomically.
    ///
    /// # Errors
    /// As [`Self::render`], and I/O failures.
    pub fn write_png(&self, path: impl AsRef<Path>, width: usize, height: usize) -> Result<()> {
        let px = self.render(width, height)?;
        write_png(path, width, height, &ImageData::Rgb8(px))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        assert_eq!(
            nice_ticks(0.0, 10.0, 5),
            vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
        );
        let t = nice_ticks(0.013, 0.087, 4);
        assert!((t[0] - 0.02).abs() < 1e-12 && t.len() == 4, "{t:?}");
    }

    #[test]
    fn series_are_drawn_in_their_colours() {
        let chart = LineChart {
            title: "MSE".into(),
            x_label: "epoch".into(),
            log_y: true,
            series: vec![Series {
                name: "train".into(),
                color: PALETTE[1],
                points: vec![(0.0, 1.0), (1.0, 0.1), (2.0, 0.01)],
            }],
        };
        let px = chart.render(320, 200).unwrap();
        let red = px.chunks(3).filter(|p| *p == PALETTE[1]).count();
        assert!(red > 100, "{red} red pixels");
        let bad = LineChart {
            series: vec![Series {
                points: vec![(0.0, 0.0)],
                ..chart.series[0].clone()
            }],
            ..chart.clone()
        };
        assert!(bad.render(320, 200).is_err(), "y = 0 on a log axis");
        assert!(chart.render(100, 100).is_err());
    }
}
