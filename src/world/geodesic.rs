//! Geodesic distance fields on an occupancy grid, by the Fast Marching Method.
//!
//! The field from a goal `g` is `skfmm.distance` of `φ = 1` on free cells with `φ = 0`
//! at the goal's cell and occupied cells masked (the construction used by ANS and the
//! Habitat baselines), with `dx` = grid resolution, so values are metres of shortest
//! collision-free path between cell centres (approximated by the eikonal solution).

use super::fmm::{FmmOrder, distance};
use super::occupancy::OccupancyGrid;
use crate::geometry::Vec2;
use crate::{Error, Result};

/// Distance-to-goal field over the free cells of a grid.
#[derive(Clone, Debug)]
pub struct GeodesicField {
    grid: OccupancyGrid,
    dist: Vec<Option<f64>>,
    goal: Vec2,
}

impl GeodesicField {
    /// Marches from `goal` over the free cells of `grid`.
    ///
    /// Errors if `goal` is outside the grid or in an occupied cell.
    pub fn new(grid: &OccupancyGrid, goal: Vec2, order: FmmOrder) -> Result<Self> {
        let (r, c) = grid.cell_of(goal).ok_or_else(|| Error::InvalidValue {
            what: "geodesic goal".into(),
            index: "-".into(),
            value: format!("({}, {})", goal.x, goal.y),
            reason: "outside the occupancy grid".into(),
        })?;
        let gi = r * grid.cols + c;
        if grid.occupied[gi] {
            return Err(Error::InvalidValue {
                what: "geodesic goal".into(),
                index: format!("cell [{r}, {c}]"),
                value: format!("({}, {})", goal.x, goal.y),
                reason: "goal lies in an occupied (or inflated) cell".into(),
            });
        }
        let mut phi = vec![1.0; grid.occupied.len()];
        phi[gi] = 0.0;
        let dist = distance(
            &phi,
            &grid.occupied,
            grid.rows,
            grid.cols,
            [grid.resolution, grid.resolution],
            order,
        )?;
        Ok(Self {
            grid: grid.clone(),
            dist,
            goal,
        })
    }

    /// The goal.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// The underlying grid.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// Value at cell `(r, c)` (`None` if occupied or unreachable).
    pub fn cell(&self, r: usize, c: usize) -> Option<f64> {
        self.dist[r * self.grid.cols + c]
    }

    /// Geodesic distance at `p`: bilinear interpolation of the four surrounding cell
    /// centres when all are reachable, otherwise the value of `p`'s own cell.
    /// If `p`'s own cell is occupied (the robot can stand where a cell centre is
    /// within its radius of an obstacle), the nearest reachable cell within two cells
    /// is used, plus the straight distance to its centre. `None` if there is none or
    /// `p` is outside the grid.
    pub fn at(&self, p: Vec2) -> Option<f64> {
        let (r, c) = self.grid.cell_of(p)?;
        let Some(own) = self.cell(r, c) else {
            let mut best: Option<f64> = None;
            for rr in r.saturating_sub(2)..(r + 3).min(self.grid.rows) {
                for cc in c.saturating_sub(2)..(c + 3).min(self.grid.cols) {
                    if let Some(d) = self.cell(rr, cc) {
                        let v = d + p.dist(self.grid.center(rr, cc));
                        best = Some(best.map_or(v, |b: f64| b.min(v)));
                    }
                }
            }
            return best;
        };
        let res = self.grid.resolution;
        let fx = (p.x - self.grid.origin.x) / res - 0.5;
        let fy = (p.y - self.grid.origin.y) / res - 0.5;
        let (c0, r0) = (fx.floor(), fy.floor());
        if c0 < 0.0 || r0 < 0.0 {
            return Some(own);
        }
        let (c0, r0) = (c0 as usize, r0 as usize);
        if c0 + 1 >= self.grid.cols || r0 + 1 >= self.grid.rows {
            return Some(own);
        }
        let (tx, ty) = (fx - c0 as f64, fy - r0 as f64);
        match (
            self.cell(r0, c0),
            self.cell(r0, c0 + 1),
            self.cell(r0 + 1, c0),
            self.cell(r0 + 1, c0 + 1),
        ) {
            (Some(a), Some(b), Some(c), Some(d)) => {
                Some((1.0 - ty) * ((1.0 - tx) * a + tx * b) + ty * ((1.0 - tx) * c + tx * d))
            }
            _ => Some(own),
        }
    }

    /// Number of reachable cells (the goal's connected free space).
    pub fn reachable_cells(&self) -> usize {
        self.dist.iter().filter(|d| d.is_some()).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::scenes;

    #[test]
    fn field_is_euclidean_in_open_space_and_longer_around_walls() {
        let s = scenes::warehouse();
        let g = OccupancyGrid::from_scene(&s, 0.05, 0.18).unwrap();
        let f = GeodesicField::new(&g, Vec2::new(1.5, 1.5), FmmOrder::Second).unwrap();
        // Open aisle along y = 1.5: straight line.
        let d = f.at(Vec2::new(6.5, 1.5)).unwrap();
        assert!((d - 5.0).abs() < 0.05, "{d}");
        // Behind the first rack row (y = 3.6): must go around the rack (x in [3, 8]).
        let p = Vec2::new(5.5, 5.1);
        let d = f.at(p).unwrap();
        assert!(d > p.dist(Vec2::new(1.5, 1.5)) + 0.3 && d < 6.3, "{d}");
        assert!(GeodesicField::new(&g, Vec2::new(4.0, 3.6), FmmOrder::Second).is_err());
        assert!(f.at(Vec2::new(4.0, 3.6)).is_none());
        // Just inside the inflation band next to a rack: nearest reachable cell + offset.
        let q = Vec2::new(4.0, 3.1 - 0.17);
        let d = f.at(q).unwrap();
        assert!(d > 2.0 && d < 4.0, "{d}");
    }
}
