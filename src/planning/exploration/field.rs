//! The grid an exploring robot plans on, and distance fields over it by the Fast Marching
//! Method: ANS's planner (Chaplot et al., ICLR 2020, §3.3) — occupied cells of the belief,
//! inflated by the robot's radius, are blocked; unknown cells are free (optimism in the face
//! of the unknown); the path to a goal descends the goal's geodesic distance field, and the
//! short-term goal lies a fixed path length along it.

use crate::generative::map::{CellState, ProjectedGrid};
use crate::math::fmm::{FmmOrder, distance};
use crate::planning::metric::GridPlanner;
use crate::{Error, Result};

/// A belief grid with its blocked cells.
#[derive(Clone, Debug)]
pub struct PlanningGrid {
    grid: ProjectedGrid,
    blocked: Vec<bool>,
}

impl PlanningGrid {
    /// Blocks the cells within `robot_radius` of an occupied cell of `belief` or of a bump
    /// mark (metric points where the robot's motion was stopped, ANS's collision map).
    ///
    /// # Errors
    /// A negative or non-finite radius.
    pub fn new(belief: &ProjectedGrid, robot_radius: f64, bumps: &[[f64; 2]]) -> Result<Self> {
        let mut grid = belief.clone();
        for b in bumps {
            if let Some((c, r)) = grid.cell_of(b[0], b[1]) {
                grid.cells[r * grid.width + c] = CellState::Occupied;
            }
        }
        let blocked = GridPlanner::new(&grid, robot_radius, true)?
            .blocked_cells()
            .to_vec();
        Ok(Self { grid, blocked })
    }

    /// Unblocks the inflated (not the occupied) cells within `radius` of `p`: the robot's
    /// own neighbourhood is traversable even where it stands within the inflation margin (as
    /// ANS's planner clears the cells around the agent), so a robot beside a wall is never
    /// boxed in by its own safety margin.
    pub fn open_around(&mut self, p: [f64; 2], radius: f64) {
        let g = &self.grid;
        let n = (radius / g.resolution).ceil() as i64;
        let Some((c0, r0)) = g.cell_of(p[0], p[1]) else {
            return;
        };
        for dr in -n..=n {
            for dc in -n..=n {
                let (c, r) = (c0 as i64 + dc, r0 as i64 + dr);
                if c < 0 || r < 0 || c as usize >= g.width || r as usize >= g.height {
                    continue;
                }
                let q = g.center(c as usize, r as usize);
                let i = r as usize * g.width + c as usize;
                if (q[0] - p[0]).hypot(q[1] - p[1]) <= radius && g.cells[i] != CellState::Occupied {
                    self.blocked[i] = false;
                }
            }
        }
    }

    /// The belief with the bump marks as occupied cells.
    pub fn grid(&self) -> &ProjectedGrid {
        &self.grid
    }

    /// Whether cell `i` is blocked.
    pub fn is_blocked(&self, i: usize) -> bool {
        self.blocked[i]
    }

    /// The open (unblocked) cell nearest to `p` (breadth first over 8-neighbours) within
    /// `max_distance` metres (Chebyshev, in cells), as an index.
    pub fn nearest_open(&self, p: [f64; 2], max_distance: f64) -> Option<usize> {
        let g = &self.grid;
        let (c0, r0) = g.cell_of(p[0], p[1])?;
        let reach = (max_distance / g.resolution).ceil() as i64;
        let start = r0 * g.width + c0;
        let mut seen = std::collections::HashSet::from([start]);
        let mut queue = std::collections::VecDeque::from([start]);
        while let Some(i) = queue.pop_front() {
            if !self.blocked[i] {
                return Some(i);
            }
            let (c, r) = ((i % g.width) as i64, (i / g.width) as i64);
            for (dc, dr) in crate::planning::metric::NEIGHBOURS {
                let (nc, nr) = (c + dc, r + dr);
                let inside =
                    nc >= 0 && nr >= 0 && (nc as usize) < g.width && (nr as usize) < g.height;
                let near = (nc - c0 as i64).abs().max((nr - r0 as i64).abs()) <= reach;
                if inside && near {
                    let j = nr as usize * g.width + nc as usize;
                    if seen.insert(j) {
                        queue.push_back(j);
                    }
                }
            }
        }
        None
    }

    /// The geodesic distance (m) from `source` to every open cell: `skfmm.distance` of `φ = 1`
    /// with `φ = 0` at the source's cell and blocked cells masked, first order (cheaper than second order, and the same coverage on the episode we compared). The source is
    /// snapped to the nearest open cell within 0.5 m; `None` when there is none.
    ///
    /// # Errors
    /// Only on an internal inconsistency of the marcher's input.
    pub fn distance_from(&self, source: [f64; 2]) -> Result<Option<DistanceField>> {
        let Some(s) = self.nearest_open(source, 0.5) else {
            return Ok(None);
        };
        let g = &self.grid;
        let mut phi = vec![1.0; g.cells.len()];
        phi[s] = 0.0;
        let r = g.resolution;
        let values = distance(
            &phi,
            &self.blocked,
            g.height,
            g.width,
            [r, r],
            FmmOrder::First,
        )?;
        Ok(Some(DistanceField {
            values,
            width: g.width,
            height: g.height,
            origin: g.origin,
            resolution: r,
            source: s,
        }))
    }
}

/// Geodesic distances from one source over a [`PlanningGrid`].
#[derive(Clone, Debug, PartialEq)]
pub struct DistanceField {
    /// Metres from the source per cell, `None` for blocked or unreachable cells.
    pub values: Vec<Option<f64>>,
    /// Cells along x.
    pub width: usize,
    /// Cells along y.
    pub height: usize,
    /// Lower corner of cell (0, 0) (m).
    pub origin: [f64; 2],
    /// Cell edge (m).
    pub resolution: f64,
    /// The source's cell.
    pub source: usize,
}

impl DistanceField {
    /// The centre of cell `i` (m).
    pub fn center(&self, i: usize) -> [f64; 2] {
        let (c, r) = (i % self.width, i / self.width);
        [
            self.origin[0] + (c as f64 + 0.5) * self.resolution,
            self.origin[1] + (r as f64 + 0.5) * self.resolution,
        ]
    }

    /// The cell of a metric point, if inside.
    pub fn cell_of(&self, p: [f64; 2]) -> Option<usize> {
        let c = ((p[0] - self.origin[0]) / self.resolution).floor();
        let r = ((p[1] - self.origin[1]) / self.resolution).floor();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.width && (r as usize) < self.height)
            .then(|| r as usize * self.width + c as usize)
    }

    /// Follows the field downhill from cell `from` (to the 8-neighbour of least distance,
    /// while it decreases) for at least `length` metres of path or until the source, and
    /// returns the cell reached: the short-term goal of a path `length` long (ANS: 0.25 m).
    ///
    /// # Errors
    /// A `from` cell that is outside the grid or unreachable.
    pub fn descend(&self, from: usize, length: f64) -> Result<usize> {
        let mut here = from;
        let mut v =
            self.values.get(from).copied().flatten().ok_or_else(|| {
                Error::Config(format!("cell {from} is not reachable on the field"))
            })?;
        let mut walked = 0.0;
        while walked < length && here != self.source {
            let (col, row) = ((here % self.width) as i64, (here / self.width) as i64);
            let mut best: Option<(usize, f64, f64)> = None;
            for (dc, dr) in crate::planning::metric::NEIGHBOURS {
                let (c, r) = (col + dc, row + dr);
                if c < 0 || r < 0 || c as usize >= self.width || r as usize >= self.height {
                    continue;
                }
                let j = r as usize * self.width + c as usize;
                if let Some(d) = self.values[j]
                    && d < v
                    && best.is_none_or(|(_, b, _)| d < b)
                {
                    let step = if dc != 0 && dr != 0 {
                        std::f64::consts::SQRT_2
                    } else {
                        1.0
                    };
                    best = Some((j, d, step * self.resolution));
                }
            }
            let Some((j, d, step)) = best else { break };
            here = j;
            v = d;
            walked += step;
        }
        Ok(here)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_grid(w: usize, h: usize) -> ProjectedGrid {
        ProjectedGrid {
            origin: [0.0, 0.0],
            resolution: 0.1,
            width: w,
            height: h,
            cells: vec![CellState::Free; w * h],
            labels: vec![None; w * h],
        }
    }

    #[test]
    fn distances_on_open_ground_are_euclidean_and_descent_walks_the_straight_line() {
        let g = PlanningGrid::new(&open_grid(30, 10), 0.0, &[]).unwrap();
        let f = g.distance_from([0.05, 0.55]).unwrap().unwrap();
        // Along the row of the source the field is the straight distance (FMM is exact on axes).
        let i = 5 * 30 + 20;
        assert!((f.values[i].unwrap() - 2.0).abs() < 1e-9);
        // 0.25 m of path from 2 m out: three 0.1 m cells, towards the source.
        let stg = f.descend(i, 0.25).unwrap();
        assert_eq!(stg, 5 * 30 + 17);
        // From the source nothing moves.
        assert_eq!(f.descend(f.source, 1.0).unwrap(), f.source);
    }

    #[test]
    fn walls_are_inflated_and_unknown_space_is_free() {
        let mut b = open_grid(20, 20);
        for r in 0..15 {
            b.cells[r * 20 + 10] = CellState::Occupied;
        }
        for c in 0..5 {
            b.cells[19 * 20 + c] = CellState::Unknown;
        }
        let g = PlanningGrid::new(&b, 0.1, &[[0.55, 1.05]]).unwrap();
        assert!(g.is_blocked(10 * 20 + 9) && g.is_blocked(10 * 20 + 11));
        assert!(g.is_blocked(10 * 20 + 5), "the bump mark blocks its cell");
        assert!(!g.is_blocked(19 * 20 + 2), "unknown is free");
        let f = g.distance_from([0.25, 0.25]).unwrap().unwrap();
        // Around the wall: longer than the straight line, and reachable.
        let target = 20 + 15;
        let d = f.values[target].unwrap();
        assert!(d > 1.5, "{d}");
        assert!(f.values[5 * 20 + 10].is_none());
        assert!(f.descend(5 * 20 + 10, 0.2).is_err());
    }

    #[test]
    fn a_robot_inside_the_margin_is_opened_but_walls_stay_blocked() {
        // A corridor one cell narrower than twice the margin: blocked end to end.
        let mut b = open_grid(12, 7);
        for c in 0..12 {
            b.cells[c] = CellState::Occupied;
            b.cells[6 * 12 + c] = CellState::Occupied;
        }
        let mut g = PlanningGrid::new(&b, 0.35, &[]).unwrap();
        let here = [0.55, 0.35];
        assert!(g.is_blocked(3 * 12 + 5));
        assert!(
            g.distance_from(here).unwrap().is_none(),
            "boxed in by its own margin"
        );
        g.open_around(here, 0.25);
        assert!(!g.is_blocked(3 * 12 + 5));
        assert!(g.is_blocked(5), "occupied cells are never opened");
        assert!(g.is_blocked(3 * 12 + 10), "only the neighbourhood opens");
        assert!(g.distance_from(here).unwrap().is_some());
    }
}
