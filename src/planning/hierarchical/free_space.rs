//! A short-term free-space memory for the lower level: recent range-scan
//! points in the map frame, and the waypoint one lookahead along the
//! shortest obstacle-free path towards the next location.
//!
//! `G_low` (paper 003 eq. 12) scores policies against the next location's
//! pose over a horizon of about a metre. Where a rack stands between the
//! robot and that pose, every policy either bumps or moves away, and the
//! agent turns on the spot. Handing down a waypoint on the free path instead
//! keeps the preference reachable within the horizon; it is A* planning on a
//! local occupancy grid (as paper 001 plans on its map) feeding the
//! active-inference controller, not a replacement for it.

use crate::generative::pose::Scan;
use crate::geometry::Pose2;
use crate::{Error, Result};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, VecDeque};

/// Recent obstacle points and the local planner's parameters.
#[derive(Debug, Clone)]
pub struct FreeSpace {
    points: VecDeque<[f64; 2]>,
    /// Most points kept (oldest dropped first).
    pub capacity: usize,
    /// Grid resolution (m).
    pub resolution: f64,
    /// Half side (m) of the square grid centred on the robot.
    pub half_size: f64,
    /// Clearance (m): cells closer than this to a point are blocked.
    pub clearance: f64,
}

impl FreeSpace {
    /// An empty memory; errors on non-positive sizes or a grid of fewer than 4 cells a side.
    pub fn new(capacity: usize, resolution: f64, half_size: f64, clearance: f64) -> Result<Self> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        let valid = capacity > 0
            && ok(resolution)
            && ok(half_size)
            && clearance.is_finite()
            && clearance >= 0.0
            && half_size / resolution >= 2.0;
        if !valid {
            return Err(Error::Config(format!(
                "free space: capacity {capacity}, resolution {resolution}, half size {half_size}, clearance {clearance} must be positive (≥ 4 cells a side)"
            )));
        }
        Ok(Self {
            points: VecDeque::with_capacity(capacity),
            capacity,
            resolution,
            half_size,
            clearance,
        })
    }

    /// Adds a scan taken at map-frame pose `pose`.
    pub fn add_scan(&mut self, pose: &Pose2, scan: &Scan) {
        for p in scan.points() {
            let q = pose.compose(&Pose2::new(p[0], p[1], 0.0));
            if self.points.len() == self.capacity {
                self.points.pop_front();
            }
            self.points.push_back([q.x, q.y]);
        }
    }

    /// Forgets every point (e.g. after the pose estimate jumped).
    pub fn clear(&mut self) {
        self.points.clear();
    }

    /// Number of points held.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True without points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The point `ahead` metres along the shortest 8-connected path over
    /// unblocked cells from `from` towards `to` (the end of the path when it
    /// is shorter). Unseen space counts as free. A target inside the grid is
    /// reached at any free cell within half a metre of it (the target itself
    /// may lie in a blocked cell when the map and the estimate disagree); a
    /// target outside is approached through the grid's border, each border
    /// cell starting with its straight-line distance to the target. `None`
    /// when no free cell around `from` connects to the target. Dijkstra over
    /// `(2·half/res)²` cells.
    pub fn waypoint(&self, from: [f64; 2], to: [f64; 2], ahead: f64) -> Option<[f64; 2]> {
        let grid = Grid {
            n: (2.0 * self.half_size / self.resolution).round() as usize,
            res: self.resolution,
            x0: from[0] - self.half_size,
            y0: from[1] - self.half_size,
        };
        let blocked = self.blocked(&grid);
        let inside =
            (to[0] - from[0]).abs() < self.half_size && (to[1] - from[1]).abs() < self.half_size;
        let cost = grid.cost_to_target(&blocked, to, inside);
        let start = grid.start(&cost)?;
        Some(grid.descend(&cost, start, from, to, inside, ahead))
    }

    /// The grid's blocked cells: those whose centre is within the clearance of a point.
    fn blocked(&self, grid: &Grid) -> Vec<bool> {
        let (n, res) = (grid.n, grid.res);
        let mut blocked = vec![false; n * n];
        let r = (self.clearance / res).ceil() as i64;
        let c2 = self.clearance * self.clearance;
        for p in &self.points {
            let (ci, cj) = (
                ((p[0] - grid.x0) / res).floor() as i64,
                ((p[1] - grid.y0) / res).floor() as i64,
            );
            for di in -r..=r {
                for dj in -r..=r {
                    let Some(k) = grid.index(ci + di, cj + dj) else {
                        continue;
                    };
                    let c = grid.centre(k / n, k % n);
                    if (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2) <= c2 {
                        blocked[k] = true;
                    }
                }
            }
        }
        blocked
    }
}

/// The square local grid centred on the robot, cells indexed `i · n + j`.
struct Grid {
    /// Cells a side.
    n: usize,
    /// Resolution (m).
    res: f64,
    /// The grid's lower-left corner (m).
    x0: f64,
    /// See `x0`.
    y0: f64,
}

impl Grid {
    /// The centre of cell `(i, j)` (m).
    #[inline]
    fn centre(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.x0 + (i as f64 + 0.5) * self.res,
            self.y0 + (j as f64 + 0.5) * self.res,
        ]
    }

    /// The index of cell `(i, j)`; `None` outside the grid.
    #[inline]
    fn index(&self, i: i64, j: i64) -> Option<usize> {
        let n = self.n as i64;
        (i >= 0 && j >= 0 && i < n && j < n).then(|| i as usize * self.n + j as usize)
    }

    /// The length of the step `(di, dj)` (m).
    #[inline]
    fn step(&self, di: i64, dj: i64) -> f64 {
        self.res * ((di * di + dj * dj) as f64).sqrt()
    }

    /// Dijkstra's cost to the target over the free cells: a target inside
    /// the grid is reached at any free cell within half a metre of it, one
    /// outside through the border, each source starting with its
    /// straight-line distance to the target.
    fn cost_to_target(&self, blocked: &[bool], to: [f64; 2], inside: bool) -> Vec<f64> {
        let n = self.n;
        let mut cost = vec![f64::INFINITY; n * n];
        let mut heap = BinaryHeap::new();
        for i in 0..n {
            for j in 0..n {
                if blocked[i * n + j] {
                    continue;
                }
                let c = self.centre(i, j);
                let d = (c[0] - to[0]).hypot(c[1] - to[1]);
                let border = i == 0 || j == 0 || i == n - 1 || j == n - 1;
                if (inside && d <= 0.5) || (!inside && border) {
                    cost[i * n + j] = d;
                    heap.push(Entry(d, i * n + j));
                }
            }
        }
        while let Some(Entry(d, k)) = heap.pop() {
            if d > cost[k] {
                continue;
            }
            let (i, j) = ((k / n) as i64, (k % n) as i64);
            for (di, dj) in NEIGHBOURS {
                let Some(m) = self.index(i + di, j + dj) else {
                    continue;
                };
                if blocked[m] {
                    continue;
                }
                let nd = d + self.step(di, dj);
                if nd < cost[m] {
                    cost[m] = nd;
                    heap.push(Entry(nd, m));
                }
            }
        }
        cost
    }

    /// The start cell: the robot's cell, or the cheapest free cell (cost
    /// plus the step to it) within 3 cells of it; `None` when none connects.
    fn start(&self, cost: &[f64]) -> Option<usize> {
        let n = self.n;
        let (si, sj) = (n / 2, n / 2);
        let mut cur = cost[si * n + sj].is_finite().then_some(si * n + sj);
        let mut best = if cur.is_some() { 0.0 } else { f64::INFINITY };
        for di in -3i64..=3 {
            for dj in -3i64..=3 {
                let Some(m) = self.index(si as i64 + di, sj as i64 + dj) else {
                    continue;
                };
                let c = cost[m] + self.step(di, dj);
                if c < best {
                    best = c;
                    cur = Some(m);
                }
            }
        }
        cur
    }

    /// Descends the cost from cell `k` until `ahead` metres from the robot
    /// at `from` (or at a source, a local minimum or the target itself when
    /// it is nearer than `ahead`).
    fn descend(
        &self,
        cost: &[f64],
        mut k: usize,
        from: [f64; 2],
        to: [f64; 2],
        inside: bool,
        ahead: f64,
    ) -> [f64; 2] {
        let (n, res) = (self.n, self.res);
        let s0 = self.centre(k / n, k % n);
        let mut travelled = (s0[0] - from[0]).hypot(s0[1] - from[1]);
        loop {
            let (i, j) = (k / n, k % n);
            let c = self.centre(i, j);
            if travelled >= ahead || cost[k] <= res {
                return if inside && cost[k] <= 0.5 && travelled < ahead {
                    to
                } else {
                    c
                };
            }
            let mut next = None;
            let mut low = cost[k];
            for (di, dj) in NEIGHBOURS {
                let Some(m) = self.index(i as i64 + di, j as i64 + dj) else {
                    continue;
                };
                if cost[m] < low {
                    low = cost[m];
                    next = Some((m, self.step(di, dj)));
                }
            }
            match next {
                Some((m, step)) => {
                    travelled += step;
                    k = m;
                }
                // a source on the border (target outside) or a local minimum
                None => return c,
            }
        }
    }
}

const NEIGHBOURS: [(i64, i64); 8] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

/// A heap entry ordered by least cost first.
#[derive(Debug, PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(x: f64, y0: f64, y1: f64) -> Scan {
        let n = ((y1 - y0) / 0.05) as usize;
        Scan::from_points((0..=n).map(|k| [x, y0 + 0.05 * k as f64]).collect()).unwrap()
    }

    #[test]
    fn open_space_heads_straight_for_the_target() {
        let fs = FreeSpace::new(1000, 0.1, 3.0, 0.25).unwrap();
        let w = fs.waypoint([0.0, 0.0], [2.0, 0.0], 1.0).unwrap();
        assert!((w[0] - 1.0).abs() < 0.15 && w[1].abs() < 0.15, "{w:?}");
        // a target closer than the lookahead is handed down as it is
        assert_eq!(fs.waypoint([0.0, 0.0], [0.5, 0.2], 1.0), Some([0.5, 0.2]));
        // far targets are approached through the border, in their direction
        let far = fs.waypoint([0.0, 0.0], [0.0, 20.0], 1.0).unwrap();
        assert!(
            far[0].abs() < 0.15 && (far[1] - 1.0).abs() < 0.15,
            "{far:?}"
        );
    }

    #[test]
    fn a_wall_with_a_gap_sends_the_robot_to_the_gap() {
        let mut fs = FreeSpace::new(1000, 0.1, 3.0, 0.25).unwrap();
        // a wall 1 m ahead from y = −2.5 to y = 0.5; the gap is at y > 0.5
        fs.add_scan(&Pose2::default(), &wall(1.0, -2.5, 0.5));
        let w = fs.waypoint([0.0, 0.0], [2.0, 0.0], 1.0).unwrap();
        // the first metre of the way goes left, towards the gap
        assert!(w[1] > 0.4, "{w:?}");
        // scans are placed by the pose they were taken at
        let mut rotated = FreeSpace::new(1000, 0.1, 3.0, 0.25).unwrap();
        rotated.add_scan(
            &Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            &wall(1.0, -0.5, 2.5),
        );
        let v = rotated.waypoint([0.0, 0.0], [0.0, 2.0], 1.0).unwrap();
        assert!(v[0] > 0.4, "{v:?}");
    }

    #[test]
    fn an_enclosed_robot_has_no_waypoint_and_old_points_expire() {
        let mut fs = FreeSpace::new(10_000, 0.1, 3.0, 0.2).unwrap();
        for (x, a, b) in [(1.0, -1.0, 1.0), (-1.0, -1.0, 1.0)] {
            fs.add_scan(&Pose2::default(), &wall(x, a, b));
        }
        fs.add_scan(
            &Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            &wall(1.0, -1.0, 1.0),
        );
        fs.add_scan(
            &Pose2::new(0.0, 0.0, -std::f64::consts::FRAC_PI_2),
            &wall(1.0, -1.0, 1.0),
        );
        assert_eq!(fs.waypoint([0.0, 0.0], [2.5, 0.0], 1.0), None);
        let n = fs.len();
        fs.clear();
        assert!(fs.is_empty() && n > 100);
        let mut small = FreeSpace::new(5, 0.1, 3.0, 0.2).unwrap();
        small.add_scan(&Pose2::default(), &wall(1.0, -1.0, 1.0));
        assert_eq!(small.len(), 5);
        assert!(FreeSpace::new(0, 0.1, 3.0, 0.2).is_err());
        assert!(FreeSpace::new(5, 0.1, 0.1, 0.2).is_err());
    }
}
