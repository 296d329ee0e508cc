//! Occupancy rasterisation: a 2-D grid over the scene bounds where a cell is
//! occupied if its centre lies inside, or within `inflate` metres of, a blocking
//! object (or within `inflate` of the scene boundary).
//!
//! With `inflate` = robot radius the free cells are exactly the positions the robot's
//! centre may take (configuration space), which is what planning and geodesic
//! distances use.

use super::scene::Scene;
use crate::geometry::{Vec2, convex_distance};
use crate::{Error, Result};

/// A row-major occupancy grid; row `r` covers `y ∈ [y0 + r·res, y0 + (r+1)·res)`.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// World coordinates of the grid's lower-left corner (m).
    pub origin: Vec2,
    /// Cell side (m).
    pub resolution: f64,
    /// Number of rows (y direction).
    pub rows: usize,
    /// Number of columns (x direction).
    pub cols: usize,
    /// `true` = occupied, indexed `r * cols + c`.
    pub occupied: Vec<bool>,
}

impl OccupancyGrid {
    /// Rasterises the blocking objects of `scene` at `resolution`, inflated by `inflate`.
    ///
    /// Complexity: O(Σ_objects cells in the inflated bounding box × vertices).
    pub fn from_scene(scene: &Scene, resolution: f64, inflate: f64) -> Result<Self> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(Error::InvalidValue {
                what: "occupancy resolution".into(),
                index: "-".into(),
                value: format!("{resolution}"),
                reason: "must be finite and > 0".into(),
            });
        }
        if !(inflate.is_finite() && inflate >= 0.0) {
            return Err(Error::InvalidValue {
                what: "occupancy inflate".into(),
                index: "-".into(),
                value: format!("{inflate}"),
                reason: "must be finite and >= 0".into(),
            });
        }
        let [x0, y0, x1, y1] = scene.bounds;
        let cols = ((x1 - x0) / resolution).ceil() as usize;
        let rows = ((y1 - y0) / resolution).ceil() as usize;
        let mut g = OccupancyGrid {
            origin: Vec2::new(x0, y0),
            resolution,
            rows,
            cols,
            occupied: vec![false; rows * cols],
        };
        for r in 0..rows {
            for c in 0..cols {
                let p = g.center(r, c);
                if p.x - x0 < inflate
                    || x1 - p.x < inflate
                    || p.y - y0 < inflate
                    || y1 - p.y < inflate
                {
                    g.occupied[r * cols + c] = true;
                }
            }
        }
        for o in scene.objects.iter().filter(|o| Scene::blocks(o)) {
            let v = o.vertices();
            let (mut bx0, mut by0, mut bx1, mut by1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
            for p in &v {
                bx0 = bx0.min(p.x);
                by0 = by0.min(p.y);
                bx1 = bx1.max(p.x);
                by1 = by1.max(p.y);
            }
            let c0 = (((bx0 - inflate - x0) / resolution).floor().max(0.0)) as usize;
            let r0 = (((by0 - inflate - y0) / resolution).floor().max(0.0)) as usize;
            let c1 = ((((bx1 + inflate - x0) / resolution).ceil()) as usize).min(cols);
            let r1 = ((((by1 + inflate - y0) / resolution).ceil()) as usize).min(rows);
            for r in r0..r1 {
                for c in c0..c1 {
                    if convex_distance(g.center(r, c), &v) <= inflate {
                        g.occupied[r * cols + c] = true;
                    }
                }
            }
        }
        Ok(g)
    }

    /// Centre of cell `(r, c)`.
    pub fn center(&self, r: usize, c: usize) -> Vec2 {
        Vec2::new(
            self.origin.x + (c as f64 + 0.5) * self.resolution,
            self.origin.y + (r as f64 + 0.5) * self.resolution,
        )
    }

    /// The cell containing `p`, if inside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<(usize, usize)> {
        let c = ((p.x - self.origin.x) / self.resolution).floor();
        let r = ((p.y - self.origin.y) / self.resolution).floor();
        if c >= 0.0 && r >= 0.0 && (c as usize) < self.cols && (r as usize) < self.rows {
            Some((r as usize, c as usize))
        } else {
            None
        }
    }

    /// True if `p` is inside the grid and its cell is free.
    pub fn is_free(&self, p: Vec2) -> bool {
        self.cell_of(p)
            .is_some_and(|(r, c)| !self.occupied[r * self.cols + c])
    }

    /// Area of one cell (m²).
    pub fn cell_area(&self) -> f64 {
        self.resolution * self.resolution
    }

    /// Free cells 4-connected to the cell containing `p` (empty if `p` is not free).
    pub fn component(&self, p: Vec2) -> Vec<bool> {
        let mut seen = vec![false; self.occupied.len()];
        let Some((r, c)) = self.cell_of(p) else {
            return seen;
        };
        let start = r * self.cols + c;
        if self.occupied[start] {
            return seen;
        }
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            let (r, c) = (i / self.cols, i % self.cols);
            let mut push = |j: usize| {
                if !self.occupied[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if r > 0 {
                push(i - self.cols);
            }
            if r + 1 < self.rows {
                push(i + self.cols);
            }
            if c > 0 {
                push(i - 1);
            }
            if c + 1 < self.cols {
                push(i + 1);
            }
        }
        seen
    }

    /// Number of 4-connected free components.
    pub fn count_components(&self) -> usize {
        let mut label = vec![false; self.occupied.len()];
        let mut n = 0;
        for i in 0..self.occupied.len() {
            if !self.occupied[i] && !label[i] {
                n += 1;
                let comp = self.component(self.center(i / self.cols, i % self.cols));
                for (l, s) in label.iter_mut().zip(comp) {
                    *l |= s;
                }
            }
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::scenes;

    #[test]
    fn room_rasterises_with_expected_free_area() {
        let s = scenes::room();
        let g = OccupancyGrid::from_scene(&s, 0.05, 0.0).unwrap();
        let free = g.occupied.iter().filter(|o| !**o).count() as f64 * g.cell_area();
        // 7 x 7 m interior minus the five obstacles' footprints.
        let obstacles: f64 = s.objects[4..]
            .iter()
            .map(|o| crate::geometry::signed_area(&o.vertices()))
            .sum();
        assert!((free - (49.0 - obstacles)).abs() < 0.6, "free {free}");
        let inflated = OccupancyGrid::from_scene(&s, 0.05, 0.2).unwrap();
        assert!(
            inflated.occupied.iter().filter(|o| !**o).count()
                < g.occupied.iter().filter(|o| !**o).count()
        );
        assert_eq!(inflated.count_components(), 1);
        assert!(OccupancyGrid::from_scene(&s, 0.0, 0.0).is_err());
    }
}
