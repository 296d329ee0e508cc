//! The demo's report: markdown table and top-down figures (SVG and PNG).

use super::mapping::MapRun;
use super::navigate::EpisodeResult;
use actinf::Result;
use actinf::generative::location::LocationModel;
use actinf::io::image::{ImageData, write_png};
use actinf::world::Scene;
use actinf::world::topdown::{self, Overlay};
use std::fmt::Write as _;
use std::path::Path;

/// Something to draw over the floor plan, in world coordinates.
pub struct Layer<'a> {
    /// Polylines.
    pub lines: Vec<Vec<[f64; 2]>>,
    /// Dots.
    pub dots: &'a [[f64; 2]],
    /// RGB colour.
    pub color: [u8; 3],
    /// Line width / dot radius (m).
    pub width: f64,
}

/// Points and polylines in world coordinates (m).
pub type Drawing = (Vec<[f64; 2]>, Vec<Vec<[f64; 2]>>);

/// The aligned node positions and link segments of a built map.
pub fn aligned_map(run: &MapRun) -> Result<Drawing> {
    let m = &run.map;
    let pts: Vec<[f64; 2]> = (0..m.len())
        .map(|i| {
            m.node(i)
                .map(|n| run.align.apply([n.map_pose.x, n.map_pose.y]))
        })
        .collect::<Result<_>>()?;
    let mut links = Vec::new();
    for l in 0..m.len() {
        for mv in m.moves(l)? {
            if mv.to > l {
                links.push(vec![pts[l], pts[mv.to]]);
            }
        }
    }
    Ok((pts, links))
}

fn svg_with(scene: &Scene, layers: &[Layer]) -> String {
    let base = topdown::svg(scene, &Overlay::default());
    let [x0, _, _, y1] = scene.bounds;
    let tx = |p: [f64; 2]| ((p[0] - x0) * 100.0, (y1 - p[1]) * 100.0);
    let mut extra = String::new();
    for l in layers {
        let c = format!("rgb({},{},{})", l.color[0], l.color[1], l.color[2]);
        for line in &l.lines {
            let pts: Vec<String> = line
                .iter()
                .map(|p| {
                    let (x, y) = tx(*p);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = writeln!(
                extra,
                r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="{:.1}" stroke-opacity="0.8"/>"#,
                pts.join(" "),
                l.width * 100.0
            );
        }
        for d in l.dots {
            let (x, y) = tx(*d);
            let _ = writeln!(
                extra,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="{c}"/>"#,
                l.width * 100.0
            );
        }
    }
    match base.rfind("</svg>") {
        Some(i) => format!("{}{}{}", &base[..i], extra, &base[i..]),
        None => base + &extra,
    }
}

fn png_with(scene: &Scene, layers: &[Layer], path: &Path) -> Result<()> {
    let ppm = 40.0;
    let (w, h, mut img) = topdown::raster(scene, &Overlay::default(), ppm);
    let [x0, _, _, y1] = scene.bounds;
    let mut dot = |p: [f64; 2], rad: f64, c: [u8; 3]| {
        let cx = (p[0] - x0) * ppm;
        let cy = (y1 - p[1]) * ppm;
        let r = (rad * ppm).max(0.8);
        let (r0, r1) = (
            (cy - r).floor().max(0.0) as usize,
            ((cy + r).ceil().max(0.0) as usize).min(h),
        );
        let (c0, c1) = (
            (cx - r).floor().max(0.0) as usize,
            ((cx + r).ceil().max(0.0) as usize).min(w),
        );
        for row in r0..r1 {
            for col in c0..c1 {
                let (dx, dy) = (col as f64 + 0.5 - cx, row as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    img[3 * (row * w + col)..3 * (row * w + col) + 3].copy_from_slice(&c);
                }
            }
        }
    };
    for l in layers {
        for line in &l.lines {
            for s in line.windows(2) {
                let len = (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]);
                let n = ((len * ppm * 2.0).ceil() as usize).max(1);
                for k in 0..=n {
                    let t = k as f64 / n as f64;
                    dot(
                        [
                            s[0][0] + t * (s[1][0] - s[0][0]),
                            s[0][1] + t * (s[1][1] - s[0][1]),
                        ],
                        l.width / 2.0,
                        l.color,
                    );
                }
            }
        }
        for d in l.dots {
            dot(*d, l.width, l.color);
        }
    }
    write_png(path, w, h, &ImageData::Rgb8(img))
}

/// Writes `name.svg` and `name.png` under `dir`.
pub fn figure(scene: &Scene, layers: &[Layer], dir: &Path, name: &str) -> Result<()> {
    actinf::io::fsio::atomic_write(
        dir.join(format!("{name}.svg")),
        svg_with(scene, layers).as_bytes(),
    )?;
    png_with(scene, layers, &dir.join(format!("{name}.png")))
}

/// The ground-truth trajectory of the mapping drive as a polyline (subsampled).
pub fn truth_line(poses: &[actinf::geometry::Pose2]) -> Vec<[f64; 2]> {
    poses.iter().step_by(2).map(|p| [p.x, p.y]).collect()
}

/// The planned route of an episode as aligned node positions.
pub fn route_line(pts: &[[f64; 2]], ep: &EpisodeResult) -> Vec<[f64; 2]> {
    ep.first_route.iter().map(|&l| pts[l]).collect()
}
