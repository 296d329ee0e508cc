//! The 2.5-D ray-cast renderer: egocentric RGB, metric depth and semantic labels.
//!
//! # Algorithm
//!
//! The scene's prisms are flattened into wall faces (polygon edges) registered in a
//! uniform spatial grid. For each image column `c` the camera ray
//! `o + t·(f̂ + x_c·r̂)`, `x_c = (c + ½ − W/2)/f`, is traversed through the grid with
//! the Amanatides–Woo DDA; with this unnormalised direction the ray parameter `t` *is*
//! the z-depth of every pixel of that column on a vertical face. Traversal stops once an
//! occluder has been hit in a cell already left: a floor-to-ceiling wall, or any face
//! close enough to span every row of the column (`z1 ≥ h + y_top·t`, `z0 ≤ h − y_bot·t`). The column is then painted back to front (painter's algorithm): floor
//! and ceiling from the ray–plane intersection `t = h/y_r` (`y_r = (r + ½ − H/2)/f`),
//! then for every prism hit, farthest first, its front face over the rows whose height
//! `h − y_r·t` lies in `[z0, z1]`, and its top (bottom) face over the rows whose plane
//! intersection falls between entry and exit distances.
//!
//! Shading: material pattern × Lambert term of a fixed light direction × distance
//! attenuation `1/(1 + 0.012 t²)`. Patterns on faces use face-local coordinates, so
//! identical objects render identically anywhere.
//!
//! Complexity per frame: O(W · cells traversed · faces per cell + W · H).

use super::camera::{CameraConfig, Frame};
use super::material::{Material, SemanticClass};
use super::scene::Scene;
use crate::Result;
use crate::geometry::{Pose2, Vec2};

#[derive(Clone, Copy, Debug)]
struct Face {
    a: Vec2,
    e: Vec2,
    len: f64,
    normal: Vec2,
    obj: u32,
}

#[derive(Clone, Copy, Debug)]
struct ObjInfo {
    z0: f64,
    z1: f64,
    class: u8,
    mat: u16,
    occluder: bool,
}

#[derive(Clone, Copy, Debug)]
struct Hit {
    obj: u32,
    t_in: f64,
    u_in: f64,
    light: f32,
    t_out: f64,
}

const MAX_HITS: usize = 48;
const LIGHT: Vec2 = Vec2::new(0.6, 0.8);

/// A renderer precomputed for one scene and camera.
#[derive(Clone, Debug)]
pub struct Renderer {
    cam: CameraConfig,
    faces: Vec<Face>,
    objs: Vec<ObjInfo>,
    mats: Vec<Material>,
    floor_mat: u16,
    ceil_mat: u16,
    ceiling: f64,
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    cell_start: Vec<u32>,
    cell_faces: Vec<u32>,
    col_x: Vec<f64>,
    row_y: Vec<f64>,
    /// `−y` of the top row and `y` of the bottom row (ray slopes).
    y_top: f64,
    y_bot: f64,
}

impl Renderer {
    /// Precomputes faces, the spatial grid (0.5 m cells) and per-pixel ray slopes.
    ///
    /// Errors if the camera configuration is invalid for this scene.
    pub fn new(scene: &Scene, cam: CameraConfig) -> Result<Self> {
        cam.validate(scene.ceiling_height)?;
        let names: Vec<&String> = scene.materials.keys().collect();
        let mat_index = |n: &str| names.iter().position(|m| *m == n).unwrap_or(0) as u16;
        let mats: Vec<Material> = scene.materials.values().cloned().collect();
        let mut faces = Vec::new();
        let mut objs = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            objs.push(ObjInfo {
                z0: o.z[0],
                z1: o.z[1],
                class: o.class.label(),
                mat: mat_index(&o.material),
                occluder: o.z[0] <= 1e-9 && o.z[1] >= scene.ceiling_height - 1e-9,
            });
            let v = o.vertices();
            for k in 0..v.len() {
                let a = v[k];
                let e = v[(k + 1) % v.len()] - a;
                let len = e.norm();
                if len < 1e-12 {
                    continue;
                }
                faces.push(Face {
                    a,
                    e,
                    len,
                    normal: Vec2::new(e.y / len, -e.x / len),
                    obj: i as u32,
                });
            }
        }
        let [x0, y0, x1, y1] = scene.bounds;
        let cell = 0.5;
        let nx = ((x1 - x0) / cell).ceil().max(1.0) as usize;
        let ny = ((y1 - y0) / cell).ceil().max(1.0) as usize;
        let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        let clampi = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n - 1);
        for (fi, f) in faces.iter().enumerate() {
            let b = f.a + f.e;
            let cx0 = clampi((f.a.x.min(b.x) - x0) / cell - 1e-6, nx);
            let cx1 = clampi((f.a.x.max(b.x) - x0) / cell + 1e-6, nx);
            let cy0 = clampi((f.a.y.min(b.y) - y0) / cell - 1e-6, ny);
            let cy1 = clampi((f.a.y.max(b.y) - y0) / cell + 1e-6, ny);
            for cy in cy0..=cy1 {
                for cx in cx0..=cx1 {
                    buckets[cy * nx + cx].push(fi as u32);
                }
            }
        }
        let mut cell_start = Vec::with_capacity(nx * ny + 1);
        let mut cell_faces = Vec::new();
        for bkt in &buckets {
            cell_start.push(cell_faces.len() as u32);
            cell_faces.extend_from_slice(bkt);
        }
        cell_start.push(cell_faces.len() as u32);
        let f = cam.focal_px();
        let col_x = (0..cam.width)
            .map(|c| (c as f64 + 0.5 - cam.width as f64 / 2.0) / f)
            .collect();
        let row_y: Vec<f64> = (0..cam.height)
            .map(|r| (r as f64 + 0.5 - cam.height as f64 / 2.0) / f)
            .collect();
        let y_top = -row_y[0];
        let y_bot = row_y[cam.height - 1];
        Ok(Self {
            cam,
            faces,
            objs,
            mats,
            floor_mat: mat_index(&scene.floor),
            ceil_mat: mat_index(&scene.ceiling),
            ceiling: scene.ceiling_height,
            origin: Vec2::new(x0, y0),
            cell,
            nx,
            ny,
            cell_start,
            cell_faces,
            col_x,
            row_y,
            y_top,
            y_bot,
        })
    }

    /// The camera configuration.
    pub fn camera(&self) -> &CameraConfig {
        &self.cam
    }

    /// Renders the view from `pose` into a new frame.
    pub fn render(&self, pose: &Pose2) -> Frame {
        let mut f = Frame::new(self.cam.width, self.cam.height);
        self.render_into(pose, &mut f);
        f
    }

    /// Renders the view from `pose` into `frame` (resized if needed), without allocating
    /// when the size already matches.
    pub fn render_into(&self, pose: &Pose2, frame: &mut Frame) {
        let (w, h) = (self.cam.width, self.cam.height);
        if frame.width != w || frame.height != h {
            *frame = Frame::new(w, h);
        }
        let o = pose.position();
        let fwd = pose.forward();
        let right = Vec2::new(fwd.y, -fwd.x);
        let mut hits = [Hit {
            obj: 0,
            t_in: 0.0,
            u_in: 0.0,
            light: 0.0,
            t_out: 0.0,
        }; MAX_HITS];
        for c in 0..w {
            let d = fwd + right.scale(self.col_x[c]);
            let (n, t_limit) = self.cast(o, d, &mut hits);
            self.paint_column(frame, c, o, d, &mut hits[..n], t_limit);
        }
    }

    /// Traverses the grid along `o + t d`; fills `hits`, returns (count, limit distance).
    fn cast(&self, o: Vec2, d: Vec2, hits: &mut [Hit; MAX_HITS]) -> (usize, f64) {
        let gx = (o.x - self.origin.x) / self.cell;
        let gy = (o.y - self.origin.y) / self.cell;
        let mut cx = gx.floor() as isize;
        let mut cy = gy.floor() as isize;
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let step_x: isize = if d.x > 0.0 { 1 } else { -1 };
        let step_y: isize = if d.y > 0.0 { 1 } else { -1 };
        let inv_x = if d.x.abs() > 1e-12 {
            self.cell / d.x.abs()
        } else {
            f64::INFINITY
        };
        let inv_y = if d.y.abs() > 1e-12 {
            self.cell / d.y.abs()
        } else {
            f64::INFINITY
        };
        let frac_x = if d.x > 0.0 {
            cx as f64 + 1.0 - gx
        } else {
            gx - cx as f64
        };
        let frac_y = if d.y > 0.0 {
            cy as f64 + 1.0 - gy
        } else {
            gy - cy as f64
        };
        let mut t_max_x = frac_x * inv_x;
        let mut t_max_y = frac_y * inv_y;
        let mut n = 0usize;
        let mut t_occ = f64::INFINITY;
        while cx >= 0 && cy >= 0 && cx < nx && cy < ny {
            let ci = (cy * nx + cx) as usize;
            let (s, e) = (
                self.cell_start[ci] as usize,
                self.cell_start[ci + 1] as usize,
            );
            self.hit_faces(&self.cell_faces[s..e], o, d, hits, &mut n, &mut t_occ);
            let t_exit = t_max_x.min(t_max_y);
            if t_occ <= t_exit {
                return (n, t_occ);
            }
            if t_max_x < t_max_y {
                t_max_x += inv_x;
                cx += step_x;
            } else {
                t_max_y += inv_y;
                cy += step_y;
            }
        }
        (n, t_occ.min(t_max_x.min(t_max_y)))
    }

    /// Intersects the ray `o + t d` with the faces `faces` of one grid cell (nearer than
    /// the occluding distance `t_occ`): records entry and exit distances per object in
    /// `hits[..n]` (adding objects while there is room) and lowers `t_occ` when an entry
    /// face occludes the whole column.
    fn hit_faces(
        &self,
        faces: &[u32],
        o: Vec2,
        d: Vec2,
        hits: &mut [Hit; MAX_HITS],
        count: &mut usize,
        occ: &mut f64,
    ) {
        let (mut n, mut t_occ) = (*count, *occ);
        for &fi in faces {
            let f = &self.faces[fi as usize];
            let den = d.cross(f.e);
            if den.abs() < 1e-12 {
                continue;
            }
            let wv = f.a - o;
            let t = wv.cross(f.e) / den;
            let sp = wv.cross(d) / den;
            if t <= 1e-6 || !(0.0..=1.0).contains(&sp) || t >= t_occ {
                continue;
            }
            let front = d.dot(f.normal) < 0.0;
            let k = hits[..n].iter().position(|h| h.obj == f.obj);
            let k = match k {
                Some(k) => k,
                None => {
                    if n == MAX_HITS {
                        continue;
                    }
                    hits[n] = Hit {
                        obj: f.obj,
                        t_in: f64::INFINITY,
                        u_in: 0.0,
                        light: 1.0,
                        t_out: f64::INFINITY,
                    };
                    n += 1;
                    n - 1
                }
            };
            let hk = &mut hits[k];
            if front {
                if t < hk.t_in {
                    hk.t_in = t;
                    hk.u_in = sp * f.len;
                    hk.light = (0.7 + 0.3 * f.normal.dot(LIGHT)) as f32;
                    let ob = &self.objs[f.obj as usize];
                    // Occluder: a floor-to-ceiling wall, or any face that at this
                    // distance spans every row of the column.
                    let cam_h = self.cam.height_m;
                    if ob.occluder
                        || (ob.z1 >= cam_h + self.y_top * t && ob.z0 <= cam_h - self.y_bot * t)
                    {
                        t_occ = t_occ.min(t);
                    }
                }
            } else if t < hk.t_out || hk.t_out.is_infinite() {
                hk.t_out = t;
            }
        }
        *count = n;
        *occ = t_occ;
    }

    fn paint_column(
        &self,
        fr: &mut Frame,
        c: usize,
        o: Vec2,
        d: Vec2,
        hits: &mut [Hit],
        t_limit: f64,
    ) {
        let (w, h) = (self.cam.width, self.cam.height);
        let cam_h = self.cam.height_m;
        let f = self.cam.focal_px();
        let half = h as f64 / 2.0 - 0.5;
        let floor = &self.mats[self.floor_mat as usize];
        let ceil = &self.mats[self.ceil_mat as usize];
        // Floor and ceiling.
        for r in 0..h {
            let y = self.row_y[r];
            let (t, mat, class, k) = if y > 0.0 {
                (cam_h / y, floor, SemanticClass::Floor, 0.85f32)
            } else if y < 0.0 {
                (
                    (self.ceiling - cam_h) / -y,
                    ceil,
                    SemanticClass::Ceiling,
                    0.95f32,
                )
            } else {
                (f64::INFINITY, floor, SemanticClass::Void, 0.0)
            };
            let idx = r * w + c;
            if t <= t_limit {
                let p = o + d.scale(t);
                let col = mat.shade(p.x, p.y);
                put(fr, idx, col, k * atten(t), t as f32, class.label());
            } else {
                put(fr, idx, [0.0; 3], 0.0, 0.0, SemanticClass::Void.label());
            }
        }
        // Prisms, far to near.
        hits.sort_unstable_by(|a, b| b.t_in.total_cmp(&a.t_in));
        for hit in hits.iter() {
            if !hit.t_in.is_finite() || hit.t_in > t_limit {
                continue;
            }
            let ob = &self.objs[hit.obj as usize];
            let mat = &self.mats[ob.mat as usize];
            let t_out = if hit.t_out.is_finite() && hit.t_out > hit.t_in {
                hit.t_out
            } else {
                hit.t_in
            };
            // Front face rows: y in [(cam_h - z1)/t, (cam_h - z0)/t].
            let t = hit.t_in;
            let (r0, r1) = rows(
                ((cam_h - ob.z1) / t) * f + half,
                ((cam_h - ob.z0) / t) * f + half,
                h,
            );
            let a = hit.light * atten(t);
            for r in r0..r1 {
                let z = cam_h - self.row_y[r] * t;
                put(fr, r * w + c, mat.shade(hit.u_in, z), a, t as f32, ob.class);
            }
            // Top face (seen from above) or bottom face (seen from below).
            let plane = if cam_h > ob.z1 {
                Some(ob.z1)
            } else if cam_h < ob.z0 {
                Some(ob.z0)
            } else {
                None
            };
            if let Some(zp) = plane {
                let dz = cam_h - zp;
                let (ya, yb) = if dz > 0.0 {
                    (dz / t_out, dz / t)
                } else {
                    (dz / t, dz / t_out)
                };
                let (r0, r1) = rows(ya * f + half, yb * f + half, h);
                for r in r0..r1 {
                    let tp = dz / self.row_y[r];
                    let p = o + d.scale(tp);
                    put(
                        fr,
                        r * w + c,
                        mat.shade(p.x, p.y),
                        1.05 * atten(tp),
                        tp as f32,
                        ob.class,
                    );
                }
            }
        }
    }
}

/// Row range `[ceil(a), floor(b)]` clamped to the image, as a half-open range.
#[inline]
fn rows(a: f64, b: f64, h: usize) -> (usize, usize) {
    let r0 = a.ceil().max(0.0);
    let r1 = (b.floor() + 1.0).min(h as f64);
    if r1 <= r0 {
        (0, 0)
    } else {
        (r0 as usize, r1 as usize)
    }
}

#[inline]
fn atten(t: f64) -> f32 {
    (1.0 / (1.0 + 0.012 * t * t)) as f32
}

#[inline]
fn put(fr: &mut Frame, idx: usize, col: [f32; 3], k: f32, depth: f32, label: u8) {
    let p = &mut fr.rgb[3 * idx..3 * idx + 3];
    p[0] = (col[0] * k).clamp(0.0, 255.0) as u8;
    p[1] = (col[1] * k).clamp(0.0, 255.0) as u8;
    p[2] = (col[2] * k).clamp(0.0, 255.0) as u8;
    fr.depth[idx] = depth;
    fr.semantic[idx] = label;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::scenes;

    #[test]
    fn depth_to_facing_wall_matches_geometry() {
        // Room interior [0.1, 7.1]^2, clear line of sight along y = 3.
        let s = scenes::room();
        let cam = CameraConfig::default();
        let r = Renderer::new(&s, cam).unwrap();
        let pose = Pose2::unwrapped(3.0, 3.0, 0.0); // facing +x towards the east wall at x = 7.1
        let fr = r.render(&pose);
        let (w, h) = (fr.width, fr.height);
        // Centre columns, row just above the horizon: east wall at z-depth 4.1 m.
        for c in [w / 2 - 1, w / 2] {
            let idx = (h / 2 - 1) * w + c;
            assert!((fr.depth[idx] - 4.1).abs() < 1e-4, "{}", fr.depth[idx]);
            assert_eq!(fr.semantic[idx], SemanticClass::Wall.label());
        }
        // Bottom row: floor at z-depth cam_h / y.
        let y = (h as f64 - 0.5 - h as f64 / 2.0) / cam.focal_px();
        let idx = (h - 1) * w + w / 2;
        assert!((fr.depth[idx] as f64 - cam.height_m / y).abs() < 1e-4);
        assert_eq!(fr.semantic[idx], SemanticClass::Floor.label());
        // Top row: ceiling (plane reached at 2.18 m, before the wall at 4.1 m).
        let idx = w / 2;
        assert_eq!(fr.semantic[idx], SemanticClass::Ceiling.label());
    }

    #[test]
    fn obstacle_occludes_and_top_is_visible() {
        let s = scenes::room();
        let r = Renderer::new(&s, CameraConfig::default()).unwrap();
        // The table spans x in [1.5, 2.7], y in [1.5, 2.3], height 0.75 (< camera 0.88).
        let fr = r.render(&Pose2::unwrapped(4.0, 1.9, std::f64::consts::PI));
        let (w, h) = (fr.width, fr.height);
        let c = w / 2;
        let labels: Vec<u8> = (0..h).map(|r| fr.semantic[r * w + c]).collect();
        assert!(labels.contains(&SemanticClass::Table.label()));
        // Front face of the table at z-depth 4.0 - 2.7 = 1.3 m just below the horizon.
        let rbelow = (h / 2..h)
            .find(|&r| fr.semantic[r * w + c] == SemanticClass::Table.label())
            .unwrap();
        let dmin = (h / 2..h)
            .filter(|&r| fr.semantic[r * w + c] == SemanticClass::Table.label())
            .map(|r| fr.depth[r * w + c])
            .fold(f32::INFINITY, f32::min);
        assert!((dmin - 1.3).abs() < 1e-3, "{dmin} at {rbelow}");
        // The wall behind (x = 0.1) is visible above the table.
        let above: Vec<u8> = (0..h / 2).map(|r| fr.semantic[r * w + c]).collect();
        assert!(above.contains(&SemanticClass::Wall.label()));
    }

    #[test]
    fn identical_racks_look_alike_walls_differ() {
        let s = scenes::warehouse();
        let r = Renderer::new(&s, CameraConfig::default()).unwrap();
        // Facing a rack row from the aisle at the same relative offset, two different racks.
        let a = r.render(&Pose2::unwrapped(4.25, 2.3, std::f64::consts::FRAC_PI_2));
        let b = r.render(&Pose2::unwrapped(11.25, 2.3, std::f64::consts::FRAC_PI_2));
        let c = r.render(&Pose2::unwrapped(9.0, 2.3, -std::f64::consts::FRAC_PI_2));
        assert!(a.rgb_mad(&b) < 8.0, "racks differ: {}", a.rgb_mad(&b));
        assert!(a.rgb_mad(&c) > 2.0 * a.rgb_mad(&b).max(1.0));
        let rack = a
            .semantic
            .iter()
            .filter(|&&l| l == SemanticClass::Rack.label())
            .count();
        assert!(rack > a.semantic.len() / 4);
    }

    #[test]
    fn bad_camera_rejected() {
        let s = scenes::room();
        let cam = CameraConfig {
            height_m: 5.0,
            ..CameraConfig::default()
        };
        assert!(Renderer::new(&s, cam).is_err());
        let cam = CameraConfig {
            width: 0,
            ..CameraConfig::default()
        };
        assert!(Renderer::new(&s, cam).is_err());
    }
}
