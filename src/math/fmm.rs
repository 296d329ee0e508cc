//! Fast Marching Method (Sethian 1996) for distances on a 2-D grid, first and second
//! order, following scikit-fmm's `distance` update scheme step by step so that results
//! agree with it to rounding (checked against fixtures in `tests/fixtures/fmm/`).
//!
//! # Algorithm
//!
//! Input: a level-set function `phi` (row-major `rows × cols`), a mask of excluded cells
//! and the grid spacing `dx = [dy, dx]` (row spacing, column spacing).
//!
//! 1. *Initial front.* Cells with `phi = 0` get distance 0. Every other cell with a
//!    4-neighbour of opposite sign gets, per axis, the linear-interpolation distance to
//!    the crossing `d_k = dx_k φ_i/(φ_i − φ_n)` (smallest over the two sides) and
//!    `d = sign(φ_i) (Σ_k d_k⁻²)^(-1/2)`.
//! 2. *Narrow band.* Neighbours of the front are solved from frozen neighbours and put
//!    in a min-heap on `|d|`.
//! 3. *March.* Pop the smallest (and every entry with exactly the same value), freeze
//!    them, and re-solve their non-frozen neighbours (second order: also the Narrow
//!    cell two steps away when the cell between is frozen).
//!
//! Local solve: per axis take the frozen neighbour value `v₁` of smallest magnitude;
//! first order adds `(d − v₁)²/dx²`; second order, when the cell beyond `v₁` is frozen
//! with `v₂` not farther from the front, adds `(9/4)(d − (4v₁ − v₂)/3)²/dx²`. Solve
//! `Σ = 1` for the root matching `sign(φ)` (0 if the discriminant is not positive).
//!
//! Complexity: O(N log N) for N cells.
//!
//! Reference: J. A. Sethian, *Level Set Methods and Fast Marching Methods* (1999), ch. 8;
//! scikit-fmm (`skfmm.distance`), whose update rules this mirrors.

use crate::{Error, Result};

/// Order of the finite-difference stencil.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FmmOrder {
    /// First-order upwind differences.
    First,
    /// Second-order upwind differences where available (falls back to first order).
    Second,
}

const FAR: u8 = 0;
const NARROW: u8 = 1;
const FROZEN: u8 = 2;
const MASK: u8 = 3;

/// Indexed binary min-heap with decrease/increase-key.
struct Heap {
    keys: Vec<f64>,
    items: Vec<usize>,
    pos: Vec<usize>,
}

impl Heap {
    fn new(n: usize) -> Self {
        Self {
            keys: Vec::new(),
            items: Vec::new(),
            pos: vec![usize::MAX; n],
        }
    }
    fn swap(&mut self, a: usize, b: usize) {
        self.keys.swap(a, b);
        self.items.swap(a, b);
        self.pos[self.items[a]] = a;
        self.pos[self.items[b]] = b;
    }
    fn up(&mut self, mut k: usize) {
        while k > 0 {
            let p = (k - 1) / 2;
            if self.keys[k] < self.keys[p] {
                self.swap(k, p);
                k = p;
            } else {
                break;
            }
        }
    }
    fn down(&mut self, mut k: usize) {
        let n = self.keys.len();
        loop {
            let (l, r) = (2 * k + 1, 2 * k + 2);
            let mut m = k;
            if l < n && self.keys[l] < self.keys[m] {
                m = l;
            }
            if r < n && self.keys[r] < self.keys[m] {
                m = r;
            }
            if m == k {
                break;
            }
            self.swap(k, m);
            k = m;
        }
    }
    fn push(&mut self, item: usize, key: f64) {
        self.keys.push(key);
        self.items.push(item);
        let k = self.keys.len() - 1;
        self.pos[item] = k;
        self.up(k);
    }
    fn set(&mut self, item: usize, key: f64) {
        let k = self.pos[item];
        let old = self.keys[k];
        self.keys[k] = key;
        if key < old { self.up(k) } else { self.down(k) }
    }
    fn peek(&self) -> Option<f64> {
        self.keys.first().copied()
    }
    fn pop(&mut self) -> Option<(usize, f64)> {
        if self.keys.is_empty() {
            return None;
        }
        let last = self.keys.len() - 1;
        self.swap(0, last);
        let key = self.keys.pop()?;
        let item = self.items.pop()?;
        self.pos[item] = usize::MAX;
        if !self.keys.is_empty() {
            self.down(0);
        }
        Some((item, key))
    }
}

struct Marcher<'a> {
    phi: &'a [f64],
    flag: Vec<u8>,
    dist: Vec<f64>,
    rows: usize,
    cols: usize,
    dx: [f64; 2],
    idx2: [f64; 2],
    order: FmmOrder,
}

impl Marcher<'_> {
    /// Neighbour of `i` along `dim` (0 rows, 1 cols) at offset `dir`, unless outside
    /// the grid or flagged `exclude`.
    #[inline]
    fn nb(&self, i: usize, dim: usize, dir: isize, exclude: u8) -> Option<usize> {
        let (r, c) = ((i / self.cols) as isize, (i % self.cols) as isize);
        let (nr, nc) = if dim == 0 { (r + dir, c) } else { (r, c + dir) };
        if nr < 0 || nc < 0 || nr >= self.rows as isize || nc >= self.cols as isize {
            return None;
        }
        let j = nr as usize * self.cols + nc as usize;
        if self.flag[j] == exclude {
            None
        } else {
            Some(j)
        }
    }

    /// Root of `a d² + b d + (c − 1) = 0` on the side of `sign(φ_i)`; `None` if the
    /// discriminant is negative.
    fn solve_quadratic(&self, i: usize, a: f64, b: f64, c: f64) -> Option<f64> {
        let c = c - 1.0;
        let det = b * b - 4.0 * a * c;
        if det >= 0.0 {
            Some(if self.phi[i] > f64::EPSILON {
                (-b + det.sqrt()) / 2.0 / a
            } else {
                (-b - det.sqrt()) / 2.0 / a
            })
        } else {
            None
        }
    }

    fn update_first(&self, i: usize) -> f64 {
        let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
        for dim in 0..2 {
            let mut value = f64::MAX;
            for j in [-1isize, 1] {
                if let Some(n) = self.nb(i, dim, j, MASK) {
                    if self.flag[n] == FROZEN && self.dist[n].abs() < value.abs() {
                        value = self.dist[n];
                    }
                }
            }
            if value < f64::MAX {
                a += self.idx2[dim];
                b -= self.idx2[dim] * 2.0 * value;
                c += self.idx2[dim] * (value * value);
            }
        }
        // No real root: the position of the quadratic's minimum.
        self.solve_quadratic(i, a, b, c).unwrap_or(-b / (2.0 * a))
    }

    fn update_second(&self, i: usize) -> f64 {
        const AA: f64 = 9.0 / 4.0;
        const ONE_THIRD: f64 = 1.0 / 3.0;
        let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
        for dim in 0..2 {
            let mut v1 = f64::MAX;
            let mut v2 = f64::MAX;
            for j in [-1isize, 1] {
                if let Some(n) = self.nb(i, dim, j, MASK) {
                    if self.flag[n] == FROZEN && self.dist[n].abs() < v1.abs() {
                        v1 = self.dist[n];
                        if let Some(n2) = self.nb(i, dim, 2 * j, MASK) {
                            let d2 = self.dist[n2];
                            if self.flag[n2] == FROZEN
                                && ((d2 <= v1 && v1 >= 0.0) || (d2 >= v1 && v1 <= 0.0))
                            {
                                v2 = d2;
                            }
                        }
                    }
                }
            }
            if v2 < f64::MAX {
                let tp = ONE_THIRD * (4.0 * v1 - v2);
                a += self.idx2[dim] * AA;
                b -= self.idx2[dim] * 2.0 * AA * tp;
                c += self.idx2[dim] * AA * (tp * tp);
            } else if v1 < f64::MAX {
                a += self.idx2[dim];
                b -= self.idx2[dim] * 2.0 * v1;
                c += self.idx2[dim] * (v1 * v1);
            }
        }
        // No real root with the second-order stencil: fall back to first order.
        self.solve_quadratic(i, a, b, c)
            .unwrap_or_else(|| self.update_first(i))
    }

    fn update(&self, i: usize) -> f64 {
        match self.order {
            FmmOrder::First => self.update_first(i),
            FmmOrder::Second => self.update_second(i),
        }
    }

    fn initialise_frozen(&mut self) {
        let n = self.phi.len();
        for i in 0..n {
            if self.flag[i] != MASK && self.phi[i] == 0.0 {
                self.flag[i] = FROZEN;
                self.dist[i] = 0.0;
            }
        }
        for i in 0..n {
            if self.flag[i] != FAR {
                continue;
            }
            let mut ld = [0.0f64; 2];
            let mut borders = false;
            for (dim, ldd) in ld.iter_mut().enumerate() {
                for j in [-1isize, 1] {
                    if let Some(nb) = self.nb(i, dim, j, MASK) {
                        if self.phi[i] * self.phi[nb] < 0.0 {
                            borders = true;
                            let d = self.dx[dim] * self.phi[i] / (self.phi[i] - self.phi[nb]);
                            if *ldd == 0.0 || *ldd > d {
                                *ldd = d;
                            }
                        }
                    }
                }
            }
            if borders {
                let mut dsum = 0.0;
                for l in ld {
                    if l > 0.0 {
                        dsum += 1.0 / l / l;
                    }
                }
                self.dist[i] = if self.phi[i] < 0.0 {
                    -(1.0 / dsum).sqrt()
                } else {
                    (1.0 / dsum).sqrt()
                };
                self.flag[i] = FROZEN;
            }
        }
    }

    fn march(&mut self) -> Result<()> {
        self.initialise_frozen();
        let n = self.phi.len();
        if !self.flag.contains(&FROZEN) {
            return Err(Error::InvalidValue {
                what: "fmm phi".into(),
                index: "-".into(),
                value: "no zero contour".into(),
                reason: "phi must contain a zero or a sign change between unmasked neighbours"
                    .into(),
            });
        }
        let mut heap = Heap::new(n);
        for i in 0..n {
            if self.flag[i] != FAR {
                continue;
            }
            for dim in 0..2 {
                for j in [-1isize, 1] {
                    if let Some(nb) = self.nb(i, dim, j, MASK) {
                        if self.flag[nb] == FROZEN && self.flag[i] == FAR {
                            self.flag[i] = NARROW;
                            let d = self.update(i);
                            self.dist[i] = d;
                            heap.push(i, d.abs());
                        }
                    }
                }
            }
        }
        let mut to_freeze = Vec::new();
        while let Some((addr, value)) = heap.pop() {
            to_freeze.clear();
            self.flag[addr] = FROZEN;
            to_freeze.push(addr);
            while heap.peek() == Some(value) {
                let (a2, _) = heap.pop().expect("peeked");
                self.flag[a2] = FROZEN;
                to_freeze.push(a2);
            }
            for &addr in &to_freeze {
                for dim in 0..2 {
                    for j in [-1isize, 1] {
                        if let Some(nb) = self.nb(addr, dim, j, FROZEN) {
                            if self.flag[nb] == NARROW {
                                let d = self.update(nb);
                                if d != 0.0 {
                                    heap.set(nb, d.abs());
                                    self.dist[nb] = d;
                                }
                            } else if self.flag[nb] == FAR {
                                let d = self.update(nb);
                                if d != 0.0 {
                                    self.dist[nb] = d;
                                    self.flag[nb] = NARROW;
                                    heap.push(nb, d.abs());
                                }
                            }
                        }
                        if self.order == FmmOrder::Second {
                            if let Some(l) = self.nb(addr, dim, j, MASK) {
                                if self.flag[l] == FROZEN {
                                    if let Some(n2) = self.nb(addr, dim, 2 * j, FROZEN) {
                                        if self.flag[n2] == NARROW {
                                            let d = self.update_second(n2);
                                            if d != 0.0 {
                                                heap.set(n2, d.abs());
                                                self.dist[n2] = d;
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// Signed distance from the zero contour of `phi` (row-major `rows × cols`), with
/// `mask[i] = true` excluding cell `i` and `dx = [row spacing, column spacing]`.
///
/// Returns `None` for masked cells and cells the front never reached.
/// Errors on shape mismatch, non-positive spacing, non-finite `phi` or no zero contour.
pub fn distance(
    phi: &[f64],
    mask: &[bool],
    rows: usize,
    cols: usize,
    dx: [f64; 2],
    order: FmmOrder,
) -> Result<Vec<Option<f64>>> {
    if phi.len() != rows * cols || mask.len() != rows * cols {
        return Err(Error::Shape {
            what: "fmm phi/mask".into(),
            expected: format!("{rows} x {cols} = {}", rows * cols),
            found: format!("phi {}, mask {}", phi.len(), mask.len()),
        });
    }
    for (k, d) in dx.iter().enumerate() {
        if !(d.is_finite() && *d > 0.0) {
            return Err(Error::InvalidValue {
                what: "fmm dx".into(),
                index: format!("[{k}]"),
                value: format!("{d}"),
                reason: "spacing must be finite and > 0".into(),
            });
        }
    }
    if let Some(i) = phi.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidValue {
            what: "fmm phi".into(),
            index: format!("[{}, {}]", i / cols.max(1), i % cols.max(1)),
            value: format!("{}", phi[i]),
            reason: "must be finite".into(),
        });
    }
    let mut m = Marcher {
        phi,
        flag: mask.iter().map(|&b| if b { MASK } else { FAR }).collect(),
        dist: vec![0.0; phi.len()],
        rows,
        cols,
        dx,
        idx2: [1.0 / dx[0] / dx[0], 1.0 / dx[1] / dx[1]],
        order,
    };
    m.march()?;
    Ok(m.flag
        .iter()
        .zip(&m.dist)
        .map(|(&f, &d)| if f == FROZEN { Some(d) } else { None })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_dimensional_line_is_exact() {
        let phi: Vec<f64> = (0..20).map(|i| if i == 0 { 0.0 } else { 1.0 }).collect();
        for order in [FmmOrder::First, FmmOrder::Second] {
            let d = distance(&phi, &[false; 20], 1, 20, [1.0, 0.5], order).unwrap();
            for (i, v) in d.iter().enumerate() {
                assert!((v.unwrap() - 0.5 * i as f64).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn errors_and_masks() {
        assert!(distance(&[1.0; 4], &[false; 4], 2, 2, [1.0, 1.0], FmmOrder::First).is_err());
        assert!(distance(&[0.0; 4], &[false; 3], 2, 2, [1.0, 1.0], FmmOrder::First).is_err());
        assert!(distance(&[0.0; 4], &[false; 4], 2, 2, [0.0, 1.0], FmmOrder::First).is_err());
        // A wall of masked cells separates the right column: unreachable -> None.
        let phi = [0.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        let mask = [false, true, false, false, true, false];
        let d = distance(&phi, &mask, 2, 3, [1.0, 1.0], FmmOrder::Second).unwrap();
        assert_eq!(d[1], None);
        assert_eq!(d[2], None);
        assert!((d[3].unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn second_order_closer_to_euclidean_than_first() {
        let (n, c) = (41usize, 20usize);
        let mut phi = vec![1.0; n * n];
        phi[c * n + c] = 0.0;
        let mask = vec![false; n * n];
        let err = |o| {
            let d = distance(&phi, &mask, n, n, [1.0, 1.0], o).unwrap();
            // Mean relative error away from the point source (where both are first order).
            let (mut e, mut m) = (0.0f64, 0usize);
            for r in 0..n {
                for k in 0..n {
                    let ex = ((r as f64 - c as f64).powi(2) + (k as f64 - c as f64).powi(2)).sqrt();
                    if ex >= 8.0 {
                        e += (d[r * n + k].unwrap() - ex).abs() / ex;
                        m += 1;
                    }
                }
            }
            e / m as f64
        };
        let (e1, e2) = (err(FmmOrder::First), err(FmmOrder::Second));
        assert!(e2 < e1 && e1 < 0.1, "{e1} {e2}");
    }
}
