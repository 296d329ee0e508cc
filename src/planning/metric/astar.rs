//! 8-connected grid A* (Hart, Nilsson & Raphael 1968) through the `pathfinding` crate, on a
//! projected octree grid whose obstacles are inflated by the robot's radius.

use crate::generative::map::{CellState, ProjectedGrid};
use crate::{Error, Result};

/// Straight and diagonal step costs (millimetres per metre of resolution, integer so that
/// the search is exact): `1000` and `round(1000 √2)`.
const STRAIGHT: u64 = 1000;
const DIAGONAL: u64 = 1414;
/// The 8-neighbourhood `(Δcol, Δrow)` of a grid cell, straight steps first.
pub const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

/// A planner over one projected grid.
#[derive(Clone, Debug)]
pub struct GridPlanner {
    origin: [f64; 2],
    resolution: f64,
    width: usize,
    height: usize,
    blocked: Vec<bool>,
}

/// A planned path.
#[derive(Clone, Debug, PartialEq)]
pub struct GridPath {
    /// Cells `(col, row)` from start to goal.
    pub cells: Vec<(usize, usize)>,
    /// Their centres (m).
    pub points: Vec<[f64; 2]>,
    /// Length (m).
    pub length: f64,
}

impl GridPlanner {
    /// Blocks every cell within `robot_radius` of an occupied cell (and unknown cells unless
    /// `unknown_is_free`, the optimistic choice for exploring).
    ///
    /// # Errors
    /// A negative or non-finite radius.
    pub fn new(grid: &ProjectedGrid, robot_radius: f64, unknown_is_free: bool) -> Result<Self> {
        if !(robot_radius.is_finite() && robot_radius >= 0.0) {
            return Err(Error::Config(format!(
                "robot radius {robot_radius} must be finite and ≥ 0"
            )));
        }
        let (w, h) = (grid.width, grid.height);
        let r = (robot_radius / grid.resolution).ceil() as i64;
        let offsets: Vec<(i64, i64)> = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| {
                ((dx * dx + dy * dy) as f64).sqrt() * grid.resolution <= robot_radius
            })
            .collect();
        let mut blocked = vec![false; w * h];
        for row in 0..h {
            for col in 0..w {
                match grid.at(col, row) {
                    CellState::Occupied => {
                        for &(dx, dy) in &offsets {
                            let (c, rr) = (col as i64 + dx, row as i64 + dy);
                            if c >= 0 && rr >= 0 && (c as usize) < w && (rr as usize) < h {
                                blocked[rr as usize * w + c as usize] = true;
                            }
                        }
                    }
                    CellState::Unknown if !unknown_is_free => blocked[row * w + col] = true,
                    _ => {}
                }
            }
        }
        Ok(Self {
            origin: grid.origin,
            resolution: grid.resolution,
            width: w,
            height: h,
            blocked,
        })
    }

    /// The blocked mask, `blocked[row · width + col]`, in the projected grid's layout.
    pub fn blocked_cells(&self) -> &[bool] {
        &self.blocked
    }

    /// Whether a cell is blocked (outside the grid counts as blocked).
    pub fn is_blocked(&self, col: i64, row: i64) -> bool {
        col < 0
            || row < 0
            || col as usize >= self.width
            || row as usize >= self.height
            || self.blocked[row as usize * self.width + col as usize]
    }

    fn cell(&self, p: [f64; 2]) -> (i64, i64) {
        (
            ((p[0] - self.origin[0]) / self.resolution).floor() as i64,
            ((p[1] - self.origin[1]) / self.resolution).floor() as i64,
        )
    }

    /// The unblocked cell nearest to `p` (breadth first over 8-neighbours), at most
    /// `max_distance` metres away.
    pub fn nearest_free(&self, p: [f64; 2], max_distance: f64) -> Option<(i64, i64)> {
        let start = self.cell(p);
        let inside = |(c, r): (i64, i64)| {
            c >= 0 && r >= 0 && (c as usize) < self.width && (r as usize) < self.height
        };
        if !inside(start) {
            return None;
        }
        let reach = (max_distance / self.resolution).ceil() as i64;
        let mut seen = std::collections::HashSet::from([start]);
        let mut queue = std::collections::VecDeque::from([start]);
        while let Some((c, r)) = queue.pop_front() {
            if !self.is_blocked(c, r) {
                return Some((c, r));
            }
            for (dc, dr) in NEIGHBOURS {
                let n = (c + dc, r + dr);
                if inside(n)
                    && (n.0 - start.0).abs().max((n.1 - start.1).abs()) <= reach
                    && seen.insert(n)
                {
                    queue.push_back(n);
                }
            }
        }
        None
    }

    /// [`GridPlanner::plan`] from and to the free cells nearest to `start` and `goal` (within
    /// `snap` metres) when those are blocked: a robot pushed into an obstacle's inflated
    /// margin plans its way out. `None` when no free cell is near or no path exists.
    ///
    /// # Errors
    /// A start or goal outside the grid.
    pub fn plan_from_nearest_free(
        &self,
        start: [f64; 2],
        goal: [f64; 2],
        snap: f64,
    ) -> Result<Option<GridPath>> {
        let center = |(c, r): (i64, i64)| {
            [
                self.origin[0] + (c as f64 + 0.5) * self.resolution,
                self.origin[1] + (r as f64 + 0.5) * self.resolution,
            ]
        };
        let (Some(s), Some(g)) = (
            self.nearest_free(start, snap),
            self.nearest_free(goal, snap),
        ) else {
            let outside = |p: [f64; 2]| {
                let (c, r) = self.cell(p);
                c < 0 || r < 0 || c as usize >= self.width || r as usize >= self.height
            };
            if outside(start) || outside(goal) {
                return Err(Error::Config(
                    "start or goal outside the planner's grid".into(),
                ));
            }
            return Ok(None);
        };
        self.plan(center(s), center(g))
    }

    /// The free 8-neighbours of a cell with their step costs; a diagonal step needs both
    /// cells beside it free (no corner cutting).
    fn steps(&self, (c, r): (i64, i64)) -> Vec<((i64, i64), u64)> {
        NEIGHBOURS
            .iter()
            .filter(|&&(dc, dr)| {
                let diagonal = dc != 0 && dr != 0;
                !(self.is_blocked(c + dc, r + dr)
                    || (diagonal && (self.is_blocked(c + dc, r) || self.is_blocked(c, r + dr))))
            })
            .map(|&(dc, dr)| {
                (
                    (c + dc, r + dr),
                    if dc != 0 && dr != 0 {
                        DIAGONAL
                    } else {
                        STRAIGHT
                    },
                )
            })
            .collect()
    }

    /// The shortest 8-connected path between two points (no diagonal step past a blocked
    /// corner), `None` when the goal is unreachable.
    ///
    /// # Errors
    /// A start or goal outside the grid or in a blocked cell.
    pub fn plan(&self, start: [f64; 2], goal: [f64; 2]) -> Result<Option<GridPath>> {
        let (s, g) = (self.cell(start), self.cell(goal));
        for (what, c, p) in [("start", s, start), ("goal", g, goal)] {
            if self.is_blocked(c.0, c.1) {
                return Err(Error::Config(format!(
                    "{what} ({:.2}, {:.2}) is outside the grid or within the robot radius of an obstacle",
                    p[0], p[1]
                )));
            }
        }
        let successors = |&cell: &(i64, i64)| self.steps(cell);
        let octile = |&(c, r): &(i64, i64)| {
            let (dx, dy) = ((c - g.0).unsigned_abs(), (r - g.1).unsigned_abs());
            let (lo, hi) = (dx.min(dy), dx.max(dy));
            lo * DIAGONAL + (hi - lo) * STRAIGHT
        };
        let Some((cells, cost)) = pathfinding::prelude::astar(&s, successors, octile, |c| *c == g)
        else {
            return Ok(None);
        };
        let cells: Vec<(usize, usize)> = cells
            .into_iter()
            .map(|(c, r)| (c as usize, r as usize))
            .collect();
        let points = cells
            .iter()
            .map(|&(c, r)| {
                [
                    self.origin[0] + (c as f64 + 0.5) * self.resolution,
                    self.origin[1] + (r as f64 + 0.5) * self.resolution,
                ]
            })
            .collect();
        Ok(Some(GridPath {
            cells,
            points,
            length: cost as f64 / STRAIGHT as f64 * self.resolution,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(width: usize, height: usize, occupied: &[(usize, usize)]) -> ProjectedGrid {
        let mut cells = vec![CellState::Free; width * height];
        for &(c, r) in occupied {
            cells[r * width + c] = CellState::Occupied;
        }
        ProjectedGrid {
            origin: [0.0, 0.0],
            resolution: 0.1,
            width,
            height,
            labels: vec![None; width * height],
            cells,
        }
    }

    #[test]
    fn plans_the_octile_shortest_path_around_an_inflated_wall() {
        // A wall across x = 1.0 m with a gap at the top.
        let wall: Vec<(usize, usize)> = (0..15).map(|r| (10, r)).collect();
        let g = grid(21, 21, &wall);
        let open = GridPlanner::new(&g, 0.0, false).unwrap();
        let p = open.plan([0.55, 0.55], [1.55, 0.55]).unwrap().unwrap();
        // Around the wall's end (row 15): up 10 rows, over, and down, diagonals where free.
        assert!(p.cells.iter().all(|&(c, r)| !(c == 10 && r < 15)));
        assert_eq!(p.cells.first(), Some(&(5, 5)));
        assert_eq!(p.cells.last(), Some(&(15, 5)));
        // Dijkstra (no heuristic) on the same graph gives the same cost: the octile heuristic
        // is admissible.
        let dijkstra = pathfinding::prelude::dijkstra(
            &(5i64, 5i64),
            |&cell| open.steps(cell),
            |&c| c == (15, 5),
        )
        .unwrap();
        assert!((p.length - dijkstra.1 as f64 / 1000.0 * 0.1).abs() < 1e-12);
        // Inflating by 0.25 m widens the wall and lengthens the way round it.
        let fat = GridPlanner::new(&g, 0.25, false).unwrap();
        let q = fat.plan([0.55, 0.55], [1.55, 0.55]).unwrap().unwrap();
        assert!(q.length > p.length);
        // The inflated wall: a disc of 2.5 cells round each wall cell (10, 0..=14).
        assert!(fat.is_blocked(10, 16) && fat.is_blocked(9, 16) && !fat.is_blocked(8, 16));
        assert!(fat.is_blocked(12, 0) && !fat.is_blocked(7, 0) && !fat.is_blocked(10, 17));
        assert!(
            q.cells
                .iter()
                .all(|&(c, r)| !fat.is_blocked(c as i64, r as i64))
        );
        assert!(q.cells.iter().any(|&(c, r)| c == 10 && r >= 17));
        // A start inside the inflated wall is an error; a sealed goal is unreachable.
        assert!(fat.plan([0.85, 0.55], [1.55, 0.55]).is_err());
        let sealed: Vec<(usize, usize)> = (0..21).map(|r| (10, r)).collect();
        let closed = GridPlanner::new(&grid(21, 21, &sealed), 0.0, false).unwrap();
        assert_eq!(closed.plan([0.55, 0.55], [1.55, 0.55]).unwrap(), None);
    }
}
