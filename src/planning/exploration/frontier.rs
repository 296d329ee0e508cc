//! Frontiers of an occupancy belief (Yamauchi, CIRA 1997): free cells beside unknown ones,
//! grouped into 8-connected clusters, the places where looking teaches the map most.

use crate::generative::map::{CellState, ProjectedGrid};

/// One 8-connected group of frontier cells.
#[derive(Clone, Debug, PartialEq)]
pub struct FrontierCluster {
    /// Cell indices `row · width + col` of the grid.
    pub cells: Vec<usize>,
    /// Mean of the cell centres (m); it need not be a frontier cell itself.
    pub centroid: [f64; 2],
}

/// Whether cell `i` is a frontier: free, with a 4-neighbour that is unknown or off the grid
/// (the grid's edge borders space nobody has seen).
pub fn is_frontier(grid: &ProjectedGrid, i: usize) -> bool {
    if grid.cells[i] != CellState::Free {
        return false;
    }
    let (w, h) = (grid.width, grid.height);
    let (col, row) = (i % w, i / w);
    let unknown = |c: usize, r: usize| grid.cells[r * w + c] == CellState::Unknown;
    col == 0
        || row == 0
        || col + 1 == w
        || row + 1 == h
        || unknown(col - 1, row)
        || unknown(col + 1, row)
        || unknown(col, row - 1)
        || unknown(col, row + 1)
}

/// Every frontier cell, in index order.
pub fn frontier_cells(grid: &ProjectedGrid) -> Vec<usize> {
    (0..grid.cells.len())
        .filter(|&i| is_frontier(grid, i))
        .collect()
}

/// The frontier cells grouped into 8-connected clusters of at least `min_cells` cells,
/// ordered by their first cell's index (a deterministic order).
pub fn frontier_clusters(grid: &ProjectedGrid, min_cells: usize) -> Vec<FrontierCluster> {
    let (w, h) = (grid.width, grid.height);
    let mut is_f = vec![false; grid.cells.len()];
    for i in frontier_cells(grid) {
        is_f[i] = true;
    }
    let mut seen = vec![false; grid.cells.len()];
    let mut clusters = Vec::new();
    for start in 0..is_f.len() {
        if !is_f[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let mut cells = Vec::new();
        while let Some(i) = stack.pop() {
            cells.push(i);
            let (col, row) = ((i % w) as i64, (i / w) as i64);
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let (c, r) = (col + dc, row + dr);
                    if c < 0 || r < 0 || c as usize >= w || r as usize >= h {
                        continue;
                    }
                    let j = r as usize * w + c as usize;
                    if is_f[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if cells.len() >= min_cells.max(1) {
            cells.sort_unstable();
            let n = cells.len() as f64;
            let sum = cells.iter().fold([0.0, 0.0], |acc, &i| {
                let p = grid.center(i % w, i / w);
                [acc[0] + p[0], acc[1] + p[1]]
            });
            clusters.push(FrontierCluster {
                cells,
                centroid: [sum[0] / n, sum[1] / n],
            });
        }
    }
    clusters
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid from rows of characters: `.` free, `#` occupied, `?` unknown (row 0 first).
    pub(crate) fn grid(rows: &[&str]) -> ProjectedGrid {
        let (w, h) = (rows[0].len(), rows.len());
        let cells = rows
            .iter()
            .flat_map(|r| {
                r.chars().map(|c| match c {
                    '.' => CellState::Free,
                    '#' => CellState::Occupied,
                    _ => CellState::Unknown,
                })
            })
            .collect();
        ProjectedGrid {
            origin: [0.0, 0.0],
            resolution: 1.0,
            width: w,
            height: h,
            cells,
            labels: vec![None; w * h],
        }
    }

    #[test]
    fn frontiers_are_free_cells_beside_unknown_ones_or_the_edge() {
        let g = grid(&["#####", "#...?", "#...?", "#####"]);
        // Cells (3,1) and (3,2) border unknown; the free cells at the left border walls only.
        assert_eq!(frontier_cells(&g), vec![8, 13]);
        let clusters = frontier_clusters(&g, 1);
        assert_eq!(clusters.len(), 1);
        assert_eq!(clusters[0].cells, vec![8, 13]);
        assert_eq!(clusters[0].centroid, [3.5, 2.0]);
        assert!(frontier_clusters(&g, 3).is_empty());
        // A free cell on the grid's edge is a frontier even beside walls.
        let edge = grid(&["#.#", "#.#"]);
        assert_eq!(frontier_cells(&edge), vec![1, 4]);
    }

    #[test]
    fn diagonal_cells_join_one_cluster_and_separate_groups_stay_apart() {
        let g = grid(&["#####", "#.?##", "##.?#", "#####"]);
        let c = frontier_clusters(&g, 1);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].cells, vec![6, 12]);
        let g = grid(&["#######", "#.?#?.#", "#######"]);
        let c = frontier_clusters(&g, 1);
        assert_eq!(c.len(), 2);
        assert_eq!(c[0].cells, vec![8]);
        assert_eq!(c[1].cells, vec![12]);
    }
}
