use crate::{CoreError, Rect, Result};
use serde::{Deserialize, Serialize};

/// A regular raster over the world: the map grid, or the world's own pixel grid.
/// Cell `(row, col)` covers `[col*gsd, (col+1)*gsd) x [row*gsd, (row+1)*gsd)` metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Metres per cell.
    pub gsd: f64,
    /// Number of columns (x).
    pub width: usize,
    /// Number of rows (y).
    pub height: usize,
}

/// Half-open block of cells `rows r0..r1`, `cols c0..c1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct CellRect {
    /// First row.
    pub r0: usize,
    /// First column.
    pub c0: usize,
    /// One past the last row.
    pub r1: usize,
    /// One past the last column.
    pub c1: usize,
}

impl CellRect {
    /// Rows in the block.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.r1 - self.r0
    }

    /// Columns in the block.
    #[must_use]
    pub fn cols(&self) -> usize {
        self.c1 - self.c0
    }

    /// Cells in the block.
    #[must_use]
    pub fn len(&self) -> usize {
        self.rows() * self.cols()
    }

    /// Whether the block holds no cell.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Overlap of two blocks (possibly empty).
    #[must_use]
    pub fn intersect(&self, other: &CellRect) -> CellRect {
        let r0 = self.r0.max(other.r0);
        let c0 = self.c0.max(other.c0);
        let r1 = self.r1.min(other.r1).max(r0);
        let c1 = self.c1.min(other.c1).max(c0);
        CellRect { r0, c0, r1, c1 }
    }
}

impl Grid {
    /// A grid of `width x height` cells of `gsd` metres; both sizes must be positive and
    /// `gsd` positive and finite ([`CoreError::InvalidGrid`](crate::CoreError::InvalidGrid)).
    pub fn new(gsd: f64, width: usize, height: usize) -> Result<Self> {
        if !(gsd > 0.0 && gsd.is_finite()) || width == 0 || height == 0 {
            return Err(CoreError::InvalidGrid(format!(
                "gsd {gsd} m and size {width}x{height} cells must be positive"
            )));
        }
        Ok(Self { gsd, width, height })
    }

    /// The world rectangle this grid covers.
    #[must_use]
    pub fn extent(&self) -> Rect {
        Rect::new(
            0.0,
            0.0,
            self.width as f64 * self.gsd,
            self.height as f64 * self.gsd,
        )
    }

    /// Cell containing the world point, clamped to the grid.
    #[must_use]
    pub fn cell_of(&self, x: f64, y: f64) -> (usize, usize) {
        let clamp = |v: f64, n: usize| ((v / self.gsd).floor().max(0.0) as usize).min(n - 1);
        (clamp(y, self.height), clamp(x, self.width))
    }

    /// World coordinates of a cell centre.
    #[must_use]
    pub fn cell_centre(&self, row: usize, col: usize) -> (f64, f64) {
        ((col as f64 + 0.5) * self.gsd, (row as f64 + 0.5) * self.gsd)
    }

    /// Cells whose centres lie in `rect`, clamped to the grid. Edges are rounded to
    /// the nearest cell boundary so that a 60 m footprint at 0.15 m covers exactly
    /// 400 cells regardless of floating-point noise.
    #[must_use]
    pub fn cells_of(&self, rect: &Rect) -> CellRect {
        let edge = |v: f64, n: usize| ((v / self.gsd).round().max(0.0) as usize).min(n);
        let (r0, r1) = (edge(rect.y0, self.height), edge(rect.y1, self.height));
        let (c0, c1) = (edge(rect.x0, self.width), edge(rect.x1, self.width));
        CellRect {
            r0,
            c0,
            r1: r1.max(r0),
            c1: c1.max(c0),
        }
    }

    /// The whole grid as a block.
    #[must_use]
    pub fn all(&self) -> CellRect {
        CellRect {
            r0: 0,
            c0: 0,
            r1: self.height,
            c1: self.width,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprint_cells_at_paper_scale() {
        let g = Grid::new(0.15, 6000, 6000).unwrap();
        let cells = g.cells_of(&Rect::new(0.0, 0.0, 60.0, 60.0));
        assert_eq!((cells.rows(), cells.cols()), (400, 400));
        let cells = g.cells_of(&Rect::new(840.0, 840.0, 900.0, 900.0));
        assert_eq!((cells.r0, cells.r1), (5600, 6000));
    }

    #[test]
    fn coarse_grid_and_clamping() {
        let g = Grid::new(1.5, 600, 600).unwrap();
        let cells = g.cells_of(&Rect::new(-3.0, 1.0, 60.0, 60.0));
        assert_eq!((cells.c0, cells.c1, cells.r0, cells.r1), (0, 40, 1, 40));
        assert_eq!(g.cell_of(899.99, 0.0), (0, 599));
        assert_eq!(g.cell_of(-5.0, 1000.0), (599, 0));
        let (x, y) = g.cell_centre(0, 1);
        assert!((x - 2.25).abs() < 1e-12 && (y - 0.75).abs() < 1e-12);
    }

    #[test]
    fn intersection() {
        let a = CellRect {
            r0: 0,
            c0: 0,
            r1: 10,
            c1: 10,
        };
        let b = CellRect {
            r0: 5,
            c0: 8,
            r1: 20,
            c1: 20,
        };
        assert_eq!(
            a.intersect(&b),
            CellRect {
                r0: 5,
                c0: 8,
                r1: 10,
                c1: 10
            }
        );
        let far = CellRect {
            r0: 50,
            c0: 50,
            r1: 60,
            c1: 60,
        };
        assert!(a.intersect(&far).is_empty());
    }

    #[test]
    fn invalid_grid() {
        assert!(Grid::new(0.0, 10, 10).is_err());
        assert!(Grid::new(0.1, 0, 10).is_err());
    }
}
