//! Top-down maps of a scene with a trajectory, start and goal, as SVG or PNG.

use super::scene::Scene;
use crate::Result;
use crate::geometry::{Vec2, in_convex_ccw};
use crate::io::image::{ImageData, write_png};
use std::fmt::Write as _;
use std::path::Path;

/// What to draw over the floor plan.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// Trajectory (world coordinates, m), drawn as a polyline.
    pub trajectory: Vec<Vec2>,
    /// Start position.
    pub start: Option<Vec2>,
    /// Goal position.
    pub goal: Option<Vec2>,
    /// Success radius drawn around the goal (m).
    pub goal_radius: f64,
    /// A map graph drawn over the plan (the trajectory is then drawn light grey).
    pub graph: Option<GraphOverlay>,
}

/// Nodes and edges of a map (world coordinates, m); wrong edges are drawn red.
#[derive(Clone, Debug, Default)]
pub struct GraphOverlay {
    /// Node positions.
    pub nodes: Vec<Vec2>,
    /// Edges as node index pairs with a flag: true for a wrong edge.
    pub edges: Vec<(usize, usize, bool)>,
}

const TRAJECTORY: [u8; 3] = [208, 16, 16];
const TRAJECTORY_UNDER_GRAPH: [u8; 3] = [190, 190, 190];
const EDGE: [u8; 3] = [40, 90, 200];
const WRONG_EDGE: [u8; 3] = [230, 20, 20];
const NODE: [u8; 3] = [20, 20, 20];

/// SVG of the scene (1 unit = 1 cm, y up) with the overlay.
pub fn svg(scene: &Scene, ov: &Overlay) -> String {
    let [x0, y0, x1, y1] = scene.bounds;
    let s = 100.0;
    let (w, h) = ((x1 - x0) * s, (y1 - y0) * s);
    let tx = |p: Vec2| ((p.x - x0) * s, (y1 - p.y) * s);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}">"##
    );
    let _ = writeln!(
        out,
        r##"<rect width="{w:.0}" height="{h:.0}" fill="#f4f4f0"/>"##
    );
    let mut objs: Vec<_> = scene.objects.iter().collect();
    objs.sort_by(|a, b| a.z[1].total_cmp(&b.z[1]));
    for o in objs {
        let c = scene
            .materials
            .get(&o.material)
            .map(|m| m.color)
            .unwrap_or([0; 3]);
        let pts: Vec<String> = o
            .vertices()
            .iter()
            .map(|&p| {
                let (x, y) = tx(p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            out,
            r##"<polygon points="{}" fill="rgb({},{},{})" stroke="#333" stroke-width="1"><title>{:?}</title></polygon>"##,
            pts.join(" "),
            c[0],
            c[1],
            c[2],
            o.class
        );
    }
    if ov.trajectory.len() > 1 {
        let pts: Vec<String> = ov
            .trajectory
            .iter()
            .map(|&p| {
                let (x, y) = tx(p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let colour = if ov.graph.is_some() {
            "#bebebe"
        } else {
            "#d01010"
        };
        let _ = writeln!(
            out,
            r##"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="4"/>"##,
            pts.join(" ")
        );
    }
    if let Some(g) = &ov.graph {
        for wrong in [false, true] {
            for &(a, b, _) in g.edges.iter().filter(|e| e.2 == wrong) {
                if let (Some(&pa), Some(&pb)) = (g.nodes.get(a), g.nodes.get(b)) {
                    let ((xa, ya), (xb, yb)) = (tx(pa), tx(pb));
                    let c = if wrong { "#e61414" } else { "#285ac8" };
                    let _ = writeln!(
                        out,
                        r##"<line x1="{xa:.1}" y1="{ya:.1}" x2="{xb:.1}" y2="{yb:.1}" stroke="{c}" stroke-width="4"/>"##
                    );
                }
            }
        }
        for &p in &g.nodes {
            let (x, y) = tx(p);
            let _ = writeln!(
                out,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="6" fill="#141414"/>"##
            );
        }
    }
    if let Some(p) = ov.start {
        let (x, y) = tx(p);
        let _ = writeln!(
            out,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="12" fill="#1040d0"/>"##
        );
    }
    if let Some(p) = ov.goal {
        let (x, y) = tx(p);
        let r = (ov.goal_radius * s).max(12.0);
        let _ = writeln!(
            out,
            r##"<circle cx="{x:.1}" cy="{y:.1}" r="{r:.1}" fill="none" stroke="#10a030" stroke-width="3"/><circle cx="{x:.1}" cy="{y:.1}" r="12" fill="#10a030"/>"##
        );
    }
    out.push_str("</svg>\n");
    out
}

/// Rasterises the map at `px_per_m` pixels per metre; returns (width, height, RGB).
pub fn raster(scene: &Scene, ov: &Overlay, px_per_m: f64) -> (usize, usize, Vec<u8>) {
    let [x0, y0, x1, y1] = scene.bounds;
    let w = ((x1 - x0) * px_per_m).ceil().max(1.0) as usize;
    let h = ((y1 - y0) * px_per_m).ceil().max(1.0) as usize;
    let mut img = vec![244u8; 3 * w * h];
    let to_world = |c: usize, r: usize| {
        Vec2::new(
            x0 + (c as f64 + 0.5) / px_per_m,
            y1 - (r as f64 + 0.5) / px_per_m,
        )
    };
    let mut objs: Vec<_> = scene.objects.iter().collect();
    objs.sort_by(|a, b| a.z[1].total_cmp(&b.z[1]));
    for o in objs {
        let v = o.vertices();
        let c = scene
            .materials
            .get(&o.material)
            .map(|m| m.color)
            .unwrap_or([0; 3]);
        for r in 0..h {
            for col in 0..w {
                if in_convex_ccw(to_world(col, r), &v) {
                    img[3 * (r * w + col)..3 * (r * w + col) + 3].copy_from_slice(&c);
                }
            }
        }
    }
    let mut canvas = Canvas {
        img,
        w,
        h,
        x0,
        y1,
        px_per_m,
    };
    let traj = if ov.graph.is_some() {
        TRAJECTORY_UNDER_GRAPH
    } else {
        TRAJECTORY
    };
    for seg in ov.trajectory.windows(2) {
        canvas.line(seg[0], seg[1], 0.03, traj);
    }
    if let Some(g) = &ov.graph {
        // wrong edges last, so that they stay visible
        for wrong in [false, true] {
            for &(a, b, _) in g.edges.iter().filter(|e| e.2 == wrong) {
                if let (Some(&pa), Some(&pb)) = (g.nodes.get(a), g.nodes.get(b)) {
                    let c = if wrong { WRONG_EDGE } else { EDGE };
                    canvas.line(pa, pb, 0.025, c);
                }
            }
        }
        for &p in &g.nodes {
            canvas.dot(p, 0.06, NODE);
        }
    }
    if let Some(p) = ov.start {
        canvas.dot(p, 0.12, [16, 64, 208]);
    }
    if let Some(p) = ov.goal {
        canvas.dot(p, 0.12, [16, 160, 48]);
    }
    let img = canvas.img;
    (w, h, img)
}

/// An RGB raster in world coordinates.
struct Canvas {
    img: Vec<u8>,
    w: usize,
    h: usize,
    x0: f64,
    y1: f64,
    px_per_m: f64,
}

impl Canvas {
    /// A filled disc of radius `rad` (m, at least one pixel).
    fn dot(&mut self, p: Vec2, rad: f64, color: [u8; 3]) {
        let (w, h) = (self.w, self.h);
        let cx = (p.x - self.x0) * self.px_per_m;
        let cy = (self.y1 - p.y) * self.px_per_m;
        let rp = (rad * self.px_per_m).max(1.0);
        let (r0, r1) = (
            (cy - rp).floor().max(0.0) as usize,
            ((cy + rp).ceil().max(0.0) as usize).min(h),
        );
        let (c0, c1) = (
            (cx - rp).floor().max(0.0) as usize,
            ((cx + rp).ceil().max(0.0) as usize).min(w),
        );
        for r in r0..r1 {
            for c in c0..c1 {
                let (dx, dy) = (c as f64 + 0.5 - cx, r as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= rp * rp {
                    self.img[3 * (r * w + c)..3 * (r * w + c) + 3].copy_from_slice(&color);
                }
            }
        }
    }

    /// A segment of half-width `rad` (m) as discs every half pixel.
    fn line(&mut self, a: Vec2, b: Vec2, rad: f64, color: [u8; 3]) {
        let n = ((b.dist(a) * self.px_per_m * 2.0).ceil() as usize).max(1);
        for k in 0..=n {
            self.dot(a + (b - a).scale(k as f64 / n as f64), rad, color);
        }
    }
}

/// Writes the map as SVG or PNG depending on the extension of `path` (atomic).
pub fn save(scene: &Scene, ov: &Overlay, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"))
    {
        crate::io::fsio::atomic_write(path, svg(scene, ov).as_bytes())
    } else {
        let (w, h, rgb) = raster(scene, ov, 40.0);
        write_png(path, w, h, &ImageData::Rgb8(rgb))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::scenes;

    /// The colour at world point `(x, y)` of a raster at 20 px/m.
    fn pixel(s: &Scene, img: &[u8], w: usize, x: f64, y: f64) -> [u8; 3] {
        let c = ((x - s.bounds[0]) * 20.0) as usize;
        let r = ((s.bounds[3] - y) * 20.0) as usize;
        [
            img[3 * (r * w + c)],
            img[3 * (r * w + c) + 1],
            img[3 * (r * w + c) + 2],
        ]
    }

    #[test]
    fn map_draws_objects_and_overlay() {
        let s = scenes::room();
        let ov = Overlay {
            trajectory: vec![Vec2::new(0.5, 0.5), Vec2::new(3.0, 0.5)],
            start: Some(Vec2::new(0.5, 0.5)),
            goal: Some(Vec2::new(3.0, 0.5)),
            goal_radius: 1.0,
            graph: None,
        };
        let text = svg(&s, &ov);
        assert_eq!(text.matches("<polygon").count(), s.objects.len());
        assert!(text.contains("<polyline"));
        let (w, h, img) = raster(&s, &ov, 20.0);
        assert_eq!(img.len(), 3 * w * h);
        // Pixel at the trajectory midpoint is red; pixel inside the table has its colour.
        let px = |x: f64, y: f64| pixel(&s, &img, w, x, y);
        assert_eq!(px(1.75, 0.5), [208, 16, 16]);
        assert_eq!(px(2.0, 2.0), s.materials["table"].color);
        // A graph: the right edge red, the left blue, nodes dark, the trajectory grey.
        let graph = GraphOverlay {
            nodes: vec![
                Vec2::new(0.5, 3.0),
                Vec2::new(1.5, 3.0),
                Vec2::new(2.5, 3.0),
            ],
            edges: vec![(0, 1, false), (1, 2, true), (2, 7, true)],
        };
        let ov = Overlay {
            graph: Some(graph),
            ..ov
        };
        let (w2, _, img) = raster(&s, &ov, 20.0);
        assert_eq!(w2, w);
        let px = |x: f64, y: f64| {
            let c = ((x - s.bounds[0]) * 20.0) as usize;
            let r = ((s.bounds[3] - y) * 20.0) as usize;
            [
                img[3 * (r * w + c)],
                img[3 * (r * w + c) + 1],
                img[3 * (r * w + c) + 2],
            ]
        };
        assert_eq!(px(1.0, 3.0), EDGE);
        assert_eq!(px(2.0, 3.0), WRONG_EDGE);
        assert_eq!(px(1.5, 3.0), NODE);
        assert_eq!(px(1.75, 0.5), TRAJECTORY_UNDER_GRAPH);
    }
}
