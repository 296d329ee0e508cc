//! The pose-cell continuous attractor network (paper 003 §4.2, eq. 15), with
//! RatSLAM's dynamics as in OpenRatSLAM.

use super::grid::{Arc, convolve_axis, gaussian_kernel};
use crate::geometry::{Pose2, Twist, wrap_angle};

use crate::belief::Categorical;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

mod config;
mod reference;

pub use config::PoseCellConfig;
use config::bad;

/// Energy injected at a pose cell by a matched episodic memory (a view).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Injection {
    /// Pose-cell coordinates `(x, y, θ)` in cells; rounded to the nearest cell and wrapped.
    pub cell: [f64; 3],
    /// Activity added to that cell (the packet's total mass is 1).
    pub energy: f64,
}

/// What one pose-cell update produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseStep {
    /// Decoded packet centre in cell coordinates `(x, y, θ)`, each in `[0, dim)`.
    pub cell_pose: [f64; 3],
    /// The pose-estimation term of paper 003 eq. 10 for this step,
    /// `E_Q[ln Q(p_t) − ln P(p_t | p_{t−1}, a_{t−1})] = KL[Q(p_t) ‖ P_ε]`, in
    /// nats, where `P` is the odometry prediction (path integration of
    /// `Q(p_{t−1})`) and `Q(p_t)` the network state after view injection and the
    /// attractor dynamics. It enters the complexity side of a
    /// [`FreeEnergy`](crate::inference::FreeEnergy) ledger.
    pub pose_estimation: f64,
    /// Number of cells in the box that was updated (a measure of the work done).
    pub box_cells: usize,
}

/// The pose-cell continuous attractor network: the posterior `Q(p_t)` over a
/// wrapping `(x, y, θ)` grid (paper 003 §4.2; RatSLAM).
///
/// One [`step`](PoseCells::step) does, in order:
/// 1. **path integration** (eq. 14 in cell units): each θ-layer `k` shifts its
///    x–y plane by `v_l Δt / cell_size` cells along its own heading
///    `(k + Δk) · 2π/n_θ`, and all layers shift by `Δk = v_a Δt / (2π/n_θ)`
///    cells in θ; fractional shifts spread each cell over its 8 neighbours with
///    trilinear weights, so mass and the activity centroid move exactly;
/// 2. **view injection**: energy is added at the cells of matched memories;
/// 3. **attractor dynamics**: local excitation `P₁ = E ⋆ P`, local inhibition
///    `P₂ = P₁ − I ⋆ P₁`, global inhibition `max(P₂ − g, 0)`, normalisation.
///    `E`, `I` are normalised 3-D Gaussian cubes (eq. 15 is the combined kernel
///    `E − I ⋆ E`), applied as separable 1-D passes, wrapping on every axis.
///
/// This is OpenRatSLAM's per-frame cycle (inject → excite/inhibit → path
/// integrate) started at a different point, so that the output of a step is
/// the posterior after the evidence, with the odometry prediction as its prior.
///
/// All work is confined to a box around the active cells (with a margin as
/// wide as the kernels reach), so an update costs `O(box · (|E| + |I|))`
/// instead of `O(N · 7³)`; [`PoseCells::step_reference`] is the direct
/// full-grid implementation used to check it.
#[derive(Debug, Clone)]
pub struct PoseCells {
    cfg: PoseCellConfig,
    excite: Vec<f64>,
    inhibit: Vec<f64>,
    cells: Vec<f64>,
    active: [Arc; 3],
    buf: [Vec<f64>; 3],
    prior: Vec<f64>,
    pose: [f64; 3],
}

impl PoseCells {
    /// A network with all activity in the centre cell `(⌊n_x/2⌋, ⌊n_y/2⌋, ⌊n_θ/2⌋)`,
    /// RatSLAM's initial state.
    pub fn new(cfg: PoseCellConfig) -> Result<Self> {
        cfg.validate()?;
        let centre = cfg.dims.map(|d| d / 2);
        let mut pc = Self {
            excite: gaussian_kernel(cfg.excite_size, cfg.excite_sigma),
            inhibit: gaussian_kernel(cfg.inhibit_size, cfg.inhibit_sigma),
            cells: vec![0.0; cfg.len()],
            active: [Arc::EMPTY; 3],
            buf: Default::default(),
            prior: Vec::new(),
            pose: [0.0; 3],
            cfg,
        };
        pc.reset_at(centre)?;
        Ok(pc)
    }

    /// Puts all activity in one cell.
    pub fn reset_at(&mut self, cell: [usize; 3]) -> Result<()> {
        for (a, (&c, &d)) in cell.iter().zip(&self.cfg.dims).enumerate() {
            if c >= d {
                return Err(Error::OutOfRange {
                    what: format!("pose cell axis {a}"),
                    index: c,
                    bound: d,
                });
            }
        }
        self.cells.fill(0.0);
        let i = self.index(cell);
        self.cells[i] = 1.0;
        self.active = [0, 1, 2].map(|a| Arc {
            start: cell[a],
            len: 1,
        });
        self.pose = cell.map(|c| c as f64);
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &PoseCellConfig {
        &self.cfg
    }

    /// Flat index of cell `(x, y, θ)`: `x + n_x (y + n_y θ)`.
    pub fn index(&self, cell: [usize; 3]) -> usize {
        let [nx, ny, _] = self.cfg.dims;
        cell[0] + nx * (cell[1] + ny * cell[2])
    }

    /// Cell `(x, y, θ)` of a flat index.
    pub fn cell_of(&self, index: usize) -> [usize; 3] {
        let [nx, ny, _] = self.cfg.dims;
        [index % nx, (index / nx) % ny, index / (nx * ny)]
    }

    /// The activity of every cell (sums to 1), flat in [`PoseCells::index`] order.
    pub fn activity(&self) -> &[f64] {
        &self.cells
    }

    /// The posterior `Q(p_t)` as a categorical over all cells (flat index order).
    pub fn belief(&self) -> Categorical {
        Categorical::from_normalised_unchecked(self.cells.clone())
    }

    /// The last decoded packet centre, in cell coordinates.
    pub fn cell_pose(&self) -> [f64; 3] {
        self.pose
    }

    /// A cell-coordinate pose as a metric pose within the (wrapping) cube:
    /// `x = c_x · cell_size`, `y = c_y · cell_size`, `θ = c_θ · 2π / n_θ`.
    pub fn to_metric(&self, cell: [f64; 3]) -> Pose2 {
        let s = self.cfg.cell_size;
        Pose2::new(
            cell[0] * s,
            cell[1] * s,
            cell[2] * TAU / self.cfg.dims[2] as f64,
        )
    }

    /// The cell coordinates of a metric pose (wrapped into the cube).
    pub fn to_cells(&self, pose: &Pose2) -> [f64; 3] {
        let [nx, ny, nt] = self.cfg.dims.map(|d| d as f64);
        let s = self.cfg.cell_size;
        [
            (pose.x / s).rem_euclid(nx),
            (pose.y / s).rem_euclid(ny),
            (wrap_angle(pose.theta) / TAU * nt).rem_euclid(nt),
        ]
    }

    /// Number of cells in the current bounding box of the active cells.
    pub fn active_box_cells(&self) -> usize {
        self.active.iter().map(|a| a.len).product()
    }

    fn check_inputs(&self, twist: &Twist, dt: f64, injections: &[Injection]) -> Result<()> {
        twist.validate("pose-cell odometry")?;
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(bad(
                "pose-cell time step",
                "dt",
                dt,
                "must be finite and ≥ 0",
            ));
        }
        for (i, inj) in injections.iter().enumerate() {
            if !(inj.energy.is_finite() && inj.energy >= 0.0) {
                return Err(bad(
                    "pose-cell injection energy",
                    &format!("[{i}]"),
                    inj.energy,
                    "must be finite and ≥ 0",
                ));
            }
            if inj.cell.iter().any(|c| !c.is_finite()) {
                return Err(bad(
                    "pose-cell injection cell",
                    &format!("[{i}]"),
                    format!("{:?}", inj.cell),
                    "must be finite",
                ));
            }
        }
        Ok(())
    }

    fn injection_cell(&self, inj: &Injection) -> [usize; 3] {
        [0, 1, 2].map(|a| {
            let d = self.cfg.dims[a] as f64;
            (inj.cell[a].round().rem_euclid(d) as usize).min(self.cfg.dims[a] - 1)
        })
    }

    /// Shifts in cells for one step: x–y translation length and θ rotation.
    fn shifts(&self, twist: &Twist, dt: f64) -> (f64, f64) {
        (
            twist.linear * dt / self.cfg.cell_size,
            twist.angular * dt * self.cfg.dims[2] as f64 / TAU,
        )
    }

    /// One update: path integration by `twist` over `dt`, injection of
    /// `injections`, attractor dynamics, decoding. See the type's docs.
    ///
    /// Errors on non-finite inputs, and with [`Error::Numerical`] if the
    /// activity dies out or stops being finite (checked every step).
    pub fn step(&mut self, twist: &Twist, dt: f64, injections: &[Injection]) -> Result<PoseStep> {
        self.check_inputs(twist, dt, injections)?;
        let (tc, rc) = self.shifts(twist, dt);
        self.path_integrate(tc, rc);
        let (pose_estimation, box_cells) = self.attract(injections)?;
        self.pose = self.decode();
        Ok(PoseStep {
            cell_pose: self.pose,
            pose_estimation,
            box_cells,
        })
    }

    fn path_integrate(&mut self, tc: f64, rc: f64) {
        if tc == 0.0 && rc == 0.0 {
            return;
        }
        let dims = self.cfg.dims;
        let nt = dims[2] as f64;
        let mxy = tc.abs().ceil() as usize + 1;
        let mt = rc.abs().ceil() as usize + 1;
        let src = self.active;
        let dst = [
            src[0].dilate(mxy, dims[0]),
            src[1].dilate(mxy, dims[1]),
            src[2].dilate(mt, dims[2]),
        ];
        let ld = dst.map(|a| a.len);
        let buf = &mut self.buf[0];
        buf.clear();
        buf.resize(ld[0] * ld[1] * ld[2], 0.0);
        let (ik, fk) = split(rc);
        for lz in 0..src[2].len {
            let gz = src[2].global(lz, dims[2]);
            let dir = (gz as f64 + rc) * TAU / nt;
            let (ix, fx) = split(tc * dir.cos());
            let (iy, fy) = split(tc * dir.sin());
            for ly in 0..src[1].len {
                let gy = src[1].global(ly, dims[1]);
                for lx in 0..src[0].len {
                    let gx = src[0].global(lx, dims[0]);
                    let v = self.cells[gx + dims[0] * (gy + dims[1] * gz)];
                    if v == 0.0 {
                        continue;
                    }
                    for (oz, wz) in [(0, 1.0 - fk), (1, fk)] {
                        if wz == 0.0 {
                            continue;
                        }
                        let tz = dst[2].local(gz as isize + ik + oz, dims[2]).unwrap();
                        for (oy, wy) in [(0, 1.0 - fy), (1, fy)] {
                            if wy == 0.0 {
                                continue;
                            }
                            let ty = dst[1].local(gy as isize + iy + oy, dims[1]).unwrap();
                            for (ox, wx) in [(0, 1.0 - fx), (1, fx)] {
                                if wx == 0.0 {
                                    continue;
                                }
                                let tx = dst[0].local(gx as isize + ix + ox, dims[0]).unwrap();
                                buf[tx + ld[0] * (ty + ld[1] * tz)] += v * wx * wy * wz;
                            }
                        }
                    }
                }
            }
        }
        // dst ⊇ src, so overwriting the dst box replaces all old activity.
        let buf = std::mem::take(&mut self.buf[0]);
        self.write_box(dst, &buf);
        self.active = covering_of(&buf, dst, dims);
        self.buf[0] = buf;
    }

    fn write_box(&mut self, bx: [Arc; 3], buf: &[f64]) {
        let dims = self.cfg.dims;
        let ld = bx.map(|a| a.len);
        for lz in 0..ld[2] {
            let gz = bx[2].global(lz, dims[2]);
            for ly in 0..ld[1] {
                let gy = bx[1].global(ly, dims[1]);
                let row = (gy + dims[1] * gz) * dims[0];
                let lrow = (ly + ld[1] * lz) * ld[0];
                for lx in 0..ld[0] {
                    let gx = bx[0].global(lx, dims[0]);
                    self.cells[row + gx] = buf[lrow + lx];
                }
            }
        }
    }

    fn read_box(&self, bx: [Arc; 3], buf: &mut Vec<f64>) {
        let dims = self.cfg.dims;
        let ld = bx.map(|a| a.len);
        buf.clear();
        buf.reserve(ld[0] * ld[1] * ld[2]);
        for lz in 0..ld[2] {
            let gz = bx[2].global(lz, dims[2]);
            for ly in 0..ld[1] {
                let gy = bx[1].global(ly, dims[1]);
                let row = (gy + dims[1] * gz) * dims[0];
                for lx in 0..ld[0] {
                    buf.push(self.cells[row + bx[0].global(lx, dims[0])]);
                }
            }
        }
    }

    /// Injection, excitation, inhibition, global inhibition, normalisation on
    /// the active box; returns the pose-estimation KL and the box size.
    fn attract(&mut self, injections: &[Injection]) -> Result<(f64, usize)> {
        let dims = self.cfg.dims;
        // Active box including the injected cells.
        let cells: Vec<[usize; 3]> = injections.iter().map(|i| self.injection_cell(i)).collect();
        let mut active = self.active;
        if !cells.is_empty() {
            for (a, arc) in active.iter_mut().enumerate() {
                let mut occ = vec![false; dims[a]];
                arc.mark(&mut occ);
                cells.iter().for_each(|c| occ[c[a]] = true);
                *arc = Arc::covering(&occ);
            }
        }
        let reach = self.excite.len() / 2 + self.inhibit.len() / 2;
        let bx = [0, 1, 2].map(|a| active[a].dilate(reach, dims[a]));
        let ld = bx.map(|a| a.len);
        let circ = [0, 1, 2].map(|a| ld[a] == dims[a]);
        let n = ld[0] * ld[1] * ld[2];
        let mut prior = std::mem::take(&mut self.prior);
        self.read_box(bx, &mut prior);
        let [mut a, mut b, mut c] = std::mem::take(&mut self.buf);
        a.clear();
        a.extend_from_slice(&prior);
        for (cell, inj) in cells.iter().zip(injections) {
            let l = [0, 1, 2].map(|ax| bx[ax].local(cell[ax] as isize, dims[ax]).unwrap());
            a[l[0] + ld[0] * (l[1] + ld[1] * l[2])] += inj.energy;
        }
        b.resize(n, 0.0);
        c.resize(n, 0.0);
        // P1 = E ⋆ P  (a → b → c → a)
        convolve_axis(&a, &mut b, ld, 0, &self.excite, circ[0]);
        convolve_axis(&b, &mut c, ld, 1, &self.excite, circ[1]);
        convolve_axis(&c, &mut a, ld, 2, &self.excite, circ[2]);
        // I ⋆ P1  (a → b → c → b)
        convolve_axis(&a, &mut b, ld, 0, &self.inhibit, circ[0]);
        convolve_axis(&b, &mut c, ld, 1, &self.inhibit, circ[1]);
        convolve_axis(&c, &mut b, ld, 2, &self.inhibit, circ[2]);
        let g = self.cfg.global_inhibition;
        let mut sum = 0.0;
        for (p, i) in a.iter_mut().zip(&b) {
            let v = *p - i;
            *p = if v >= g { v - g } else { 0.0 };
            sum += *p;
        }
        let result = finish(&mut a, &prior, sum, self.cfg.prior_floor, self.cfg.len());
        if result.is_ok() {
            self.write_box(bx, &a);
            self.active = covering_of(&a, bx, dims);
        }
        self.buf = [a, b, c];
        self.prior = prior;
        result.map(|kl| (kl, n))
    }

    /// Packet centre: the circular mean, per axis, of the activity in a window
    /// of ±`decode_radius` cells around the most active cell (RatSLAM's
    /// `find_best`).
    fn decode(&self) -> [f64; 3] {
        let dims = self.cfg.dims;
        let (mut best, mut best_v) = ([0usize; 3], f64::NEG_INFINITY);
        for lz in 0..self.active[2].len {
            let gz = self.active[2].global(lz, dims[2]);
            for ly in 0..self.active[1].len {
                let gy = self.active[1].global(ly, dims[1]);
                for lx in 0..self.active[0].len {
                    let gx = self.active[0].global(lx, dims[0]);
                    let v = self.cells[gx + dims[0] * (gy + dims[1] * gz)];
                    if v > best_v {
                        best_v = v;
                        best = [gx, gy, gz];
                    }
                }
            }
        }
        self.circular_mean_around(best)
    }

    /// Circular mean per axis of the activity in the window of ±`decode_radius`
    /// cells around `centre`, in cell coordinates within `[0, dim)`.
    pub fn circular_mean_around(&self, centre: [usize; 3]) -> [f64; 3] {
        let dims = self.cfg.dims;
        let win = [0, 1, 2].map(|a| {
            Arc {
                start: centre[a],
                len: 1,
            }
            .dilate(self.cfg.decode_radius, dims[a])
        });
        let mut marg = [0, 1, 2].map(|a| vec![0.0; win[a].len]);
        for lz in 0..win[2].len {
            let gz = win[2].global(lz, dims[2]);
            for ly in 0..win[1].len {
                let gy = win[1].global(ly, dims[1]);
                for lx in 0..win[0].len {
                    let gx = win[0].global(lx, dims[0]);
                    let v = self.cells[gx + dims[0] * (gy + dims[1] * gz)];
                    marg[0][lx] += v;
                    marg[1][ly] += v;
                    marg[2][lz] += v;
                }
            }
        }
        [0, 1, 2].map(|a| {
            let d = dims[a] as f64;
            let (mut s, mut c) = (0.0, 0.0);
            for (l, m) in marg[a].iter().enumerate() {
                let ang = win[a].global(l, dims[a]) as f64 * TAU / d;
                s += m * ang.sin();
                c += m * ang.cos();
            }
            if s == 0.0 && c == 0.0 {
                return centre[a] as f64;
            }
            (s.atan2(c) * d / TAU).rem_euclid(d) % d
        })
    }
}

/// Integer and fractional parts, `v = i + f` with `f ∈ [0, 1)`.
fn split(v: f64) -> (isize, f64) {
    let i = v.floor();
    (i as isize, v - i)
}

/// Normalises `q` by `sum` and returns `KL[q ‖ (1−ε) prior + ε/N]` over the
/// buffer (cells outside it have `q = 0` and contribute nothing).
fn finish(q: &mut [f64], prior: &[f64], sum: f64, eps: f64, total: usize) -> Result<f64> {
    if !(sum.is_finite() && sum > 0.0) {
        return Err(Error::Numerical(format!(
            "pose-cell activity died out or diverged (total activity {sum})"
        )));
    }
    let floor = eps / total as f64;
    let mut kl = 0.0;
    for (v, p) in q.iter_mut().zip(prior) {
        *v /= sum;
        if *v > 0.0 {
            kl += *v * (*v / ((1.0 - eps) * p + floor)).ln();
        }
    }
    if !kl.is_finite() {
        return Err(Error::Numerical(format!(
            "pose-estimation term is not finite ({kl})"
        )));
    }
    Ok(kl)
}

/// The tight box of the nonzero entries of a local buffer laid out over `bx`.
fn covering_of(buf: &[f64], bx: [Arc; 3], dims: [usize; 3]) -> [Arc; 3] {
    let ld = bx.map(|a| a.len);
    let mut occ = [0, 1, 2].map(|a| vec![false; dims[a]]);
    for lz in 0..ld[2] {
        for ly in 0..ld[1] {
            let row = (ly + ld[1] * lz) * ld[0];
            let mut any = false;
            for lx in 0..ld[0] {
                if buf[row + lx] != 0.0 {
                    occ[0][bx[0].global(lx, dims[0])] = true;
                    any = true;
                }
            }
            if any {
                occ[1][bx[1].global(ly, dims[1])] = true;
                occ[2][bx[2].global(lz, dims[2])] = true;
            }
        }
    }
    occ.map(|o| Arc::covering(&o))
}

#[cfg(test)]
impl PoseCells {
    /// Path integration alone, by `(tc, rc)` cells (tests).
    pub(crate) fn path_integrate_for_test(&mut self, tc: f64, rc: f64) {
        self.path_integrate(tc, rc);
    }
}
