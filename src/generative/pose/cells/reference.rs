//! The direct full-grid pose-cell update (paper 003 §4.2, eq. 14–15), the reference the
//! boxed fast path of [`PoseCells::step`] is tested and benchmarked against.

use super::{Injection, PoseCells, PoseStep, covering_of, finish, split};
use crate::Result;
use crate::generative::pose::grid::Arc;
use crate::geometry::Twist;
use std::f64::consts::TAU;

impl PoseCells {
    /// The same update as [`PoseCells::step`], computed directly on the full
    /// grid with 3-D (non-separable) kernel cubes, visiting every cell: the
    /// straightforward RatSLAM implementation, `O(N · (7³ + 5³))`. Kept as the
    /// reference the fast path is tested and benchmarked against.
    pub fn step_reference(
        &mut self,
        twist: &Twist,
        dt: f64,
        injections: &[Injection],
    ) -> Result<PoseStep> {
        self.check_inputs(twist, dt, injections)?;
        let dims = self.cfg.dims;
        let [nx, ny, nt] = dims;
        let n = self.cfg.len();
        let at = |x: isize, y: isize, z: isize| -> usize {
            let x = x.rem_euclid(nx as isize) as usize;
            let y = y.rem_euclid(ny as isize) as usize;
            let z = z.rem_euclid(nt as isize) as usize;
            x + nx * (y + ny * z)
        };
        // 1. path integration
        let (tc, rc) = self.shifts(twist, dt);
        let mut next = vec![0.0; n];
        let (ik, fk) = split(rc);
        for idx in 0..n {
            let v = self.cells[idx];
            if v == 0.0 {
                continue;
            }
            let [x, y, z] = self.cell_of(idx).map(|c| c as isize);
            let dir = (z as f64 + rc) * TAU / nt as f64;
            let (ix, fx) = split(tc * dir.cos());
            let (iy, fy) = split(tc * dir.sin());
            for (oz, wz) in [(0, 1.0 - fk), (1, fk)] {
                for (oy, wy) in [(0, 1.0 - fy), (1, fy)] {
                    for (ox, wx) in [(0, 1.0 - fx), (1, fx)] {
                        next[at(x + ix + ox, y + iy + oy, z + ik + oz)] += v * wx * wy * wz;
                    }
                }
            }
        }
        let prior = next.clone();
        // 2. injection
        for inj in injections {
            let c = self.injection_cell(inj);
            next[self.index(c)] += inj.energy;
        }
        // 3. excitation and inhibition with full cubes
        let cube = |w: &[f64]| -> Vec<f64> {
            let k = w.len();
            let mut out = Vec::with_capacity(k * k * k);
            for z in 0..k {
                for y in 0..k {
                    for x in 0..k {
                        out.push(w[x] * w[y] * w[z]);
                    }
                }
            }
            out
        };
        let spread = |src: &[f64], w: &[f64]| -> Vec<f64> {
            let k = w.len();
            let r = (k / 2) as isize;
            let w3 = cube(w);
            let mut out = vec![0.0; n];
            for (idx, &v) in src.iter().enumerate() {
                if v == 0.0 {
                    continue;
                }
                let [x, y, z] = [idx % nx, (idx / nx) % ny, idx / (nx * ny)].map(|c| c as isize);
                for dz in 0..k {
                    for dy in 0..k {
                        for dx in 0..k {
                            out[at(
                                x + dx as isize - r,
                                y + dy as isize - r,
                                z + dz as isize - r,
                            )] += v * w3[dx + k * (dy + k * dz)];
                        }
                    }
                }
            }
            out
        };
        let p1 = spread(&next, &self.excite);
        let ip1 = spread(&p1, &self.inhibit);
        let g = self.cfg.global_inhibition;
        let mut sum = 0.0;
        for i in 0..n {
            let v = p1[i] - ip1[i];
            next[i] = if v >= g { v - g } else { 0.0 };
            sum += next[i];
        }
        let kl = finish(&mut next, &prior, sum, self.cfg.prior_floor, n)?;
        self.cells = next;
        let all = self.cfg.dims.map(|d| Arc { start: 0, len: d });
        self.active = covering_of(&self.cells, all, dims);
        self.pose = self.decode();
        Ok(PoseStep {
            cell_pose: self.pose,
            pose_estimation: kl,
            box_cells: n,
        })
    }
}
