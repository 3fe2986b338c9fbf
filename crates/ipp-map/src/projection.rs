//! Projection of an image (footprint `Rect`, `H x W` pixels) onto the map cells
//! `Grid::cells_of(footprint)`, at any ratio of image gsd to map resolution.
//!
//! Footprint and grid are axis-aligned, so the projection is separable: per axis,
//! every cell of the block gets a contiguous range of pixels.
//! - Each pixel goes to the cell that contains its centre, clamped into the block
//!   (edge pixels whose centre falls in a cell whose own centre is outside the
//!   footprint join the nearest block cell). No pixel is dropped or counted twice.
//! - A cell that receives no pixel centre (map finer than the image) takes the
//!   pixel nearest to its centre.
//!
//! A cell's measurement is the mean over its `rows x cols` pixel range, so every
//! block cell gets exactly ONE update per image whatever the ratio (the reference
//! writes pixels through fancy indexing, where duplicate cells keep only the last).

use crate::prefetch::prefetch;
use ipp_core::{CellRect, Grid, Rect};
use std::ops::Range;

/// Offsets below this many cells are treated as floating-point noise when a pixel
/// centre lands exactly on a cell boundary (half-cell-offset footprints).
const BOUNDARY_EPS: f64 = 1e-9;

/// Pixel range `[start[i], end[i])` of the `i`-th cell of a block along one axis.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct AxisMap {
    pub start: Vec<u32>,
    pub end: Vec<u32>,
}

impl AxisMap {
    /// `lo..hi` metres imaged by `pixels` pixels onto cells `c0..c1` of size `gsd`.
    pub fn new(lo: f64, hi: f64, pixels: usize, gsd: f64, c0: usize, c1: usize) -> Self {
        let n = c1 - c0;
        let pix = (hi - lo) / pixels as f64;
        let mut start = vec![u32::MAX; n];
        let mut end = vec![0u32; n];
        for j in 0..pixels {
            let centre = (lo + (j as f64 + 0.5) * pix) / gsd + BOUNDARY_EPS;
            let cell = (centre.floor().max(0.0) as usize).clamp(c0, c1 - 1) - c0;
            start[cell] = start[cell].min(j as u32);
            end[cell] = j as u32 + 1;
        }
        for (i, (s, e)) in start.iter_mut().zip(&mut end).enumerate() {
            if *s == u32::MAX {
                let centre = ((c0 + i) as f64 + 0.5) * gsd;
                let j = (((centre - lo) / pix).floor().max(0.0) as usize).min(pixels - 1);
                (*s, *e) = (j as u32, j as u32 + 1);
            }
        }
        Self { start, end }
    }

    /// Every cell has exactly one pixel and consecutive cells have consecutive
    /// pixels: the image row can be used in place.
    pub fn is_identity(&self) -> bool {
        self.start
            .iter()
            .zip(&self.end)
            .enumerate()
            .all(|(i, (&s, &e))| e == s + 1 && s == self.start[0] + i as u32)
    }
}

/// Both axes of one image projection.
#[derive(Debug, Clone)]
pub(crate) struct Projection {
    pub rows: AxisMap,
    pub cols: AxisMap,
    /// `cols.is_identity()`, computed once.
    identity_cols: bool,
}

impl Projection {
    /// `block` must be `grid.cells_of(footprint)` and non-empty.
    pub fn new(
        grid: &Grid,
        footprint: &Rect,
        block: CellRect,
        height: usize,
        width: usize,
    ) -> Self {
        let cols = AxisMap::new(
            footprint.x0,
            footprint.x1,
            width,
            grid.gsd,
            block.c0,
            block.c1,
        );
        Self {
            rows: AxisMap::new(
                footprint.y0,
                footprint.y1,
                height,
                grid.gsd,
                block.r0,
                block.r1,
            ),
            identity_cols: cols.is_identity(),
            cols,
        }
    }
}

/// The `K + 1` measurement channels (K class probabilities, then uncertainty) of a
/// run of `len` cells of one block row: channel `ch` is `data[ch][offset..offset + len]`.
pub(crate) struct RowView<'a> {
    probs: &'a [f32],
    probs_stride: usize,
    mi: &'a [f32],
    offset: usize,
    len: usize,
}

impl RowView<'_> {
    #[inline]
    pub fn prob(&self, k: usize) -> &[f32] {
        &self.probs[k * self.probs_stride + self.offset..][..self.len]
    }

    #[inline]
    pub fn mi(&self) -> &[f32] {
        &self.mi[self.offset..][..self.len]
    }
}

/// Measurements of one image on its block, row by row.
pub(crate) struct Measurements<'a> {
    proj: &'a Projection,
    probs: &'a [f32],
    mi: &'a [f32],
    classes: usize,
    width: usize,
    plane: usize,
}

impl<'a> Measurements<'a> {
    /// `probs` is `K x H x W` and `mi` is `H x W`, both row-major.
    pub fn new(
        proj: &'a Projection,
        probs: &'a [f32],
        mi: &'a [f32],
        classes: usize,
        width: usize,
    ) -> Self {
        Self {
            proj,
            probs,
            mi,
            classes,
            width,
            plane: mi.len(),
        }
    }

    /// Where `row(br, cols)` starts in each image plane when it is borrowed straight
    /// from the image: the column map is the identity and the row has one pixel (1:1).
    fn borrowed_offset(&self, br: usize, first_col: usize) -> Option<usize> {
        let i0 = self.proj.rows.start[br] as usize;
        (self.proj.rows.end[br] as usize == i0 + 1 && self.proj.identity_cols)
            .then(|| i0 * self.width + self.proj.cols.start[first_col] as usize)
    }

    /// Prefetches the pixels of `row(br, cols)` when it is borrowed (averaged rows read
    /// long contiguous pixel runs that the hardware prefetcher follows).
    pub fn prefetch_row(&self, br: usize, cols: Range<usize>) {
        if let Some(offset) = self.borrowed_offset(br, cols.start) {
            for k in 0..self.classes {
                prefetch(self.probs, k * self.plane + offset, cols.len());
            }
            prefetch(self.mi, offset, cols.len());
        }
    }

    /// Block cells `cols` of block row `br`: borrowed straight from the image in the
    /// 1:1 case, otherwise averaged into `buf`.
    pub fn row<'s>(&'s self, br: usize, cols: Range<usize>, buf: &'s mut Vec<f32>) -> RowView<'s> {
        let len = cols.len();
        if let Some(offset) = self.borrowed_offset(br, cols.start) {
            return RowView {
                probs: self.probs,
                probs_stride: self.plane,
                mi: self.mi,
                offset,
                len,
            };
        }
        let (i0, i1) = (
            self.proj.rows.start[br] as usize,
            self.proj.rows.end[br] as usize,
        );
        let (starts, ends) = (
            &self.proj.cols.start[cols.clone()],
            &self.proj.cols.end[cols],
        );
        buf.clear();
        buf.resize((self.classes + 1) * len, 0.0);
        for ch in 0..=self.classes {
            let plane = if ch < self.classes {
                &self.probs[ch * self.plane..(ch + 1) * self.plane]
            } else {
                self.mi
            };
            let out = &mut buf[ch * len..(ch + 1) * len];
            for (o, (&j0, &j1)) in out.iter_mut().zip(starts.iter().zip(ends)) {
                let (j0, j1) = (j0 as usize, j1 as usize);
                let mut s = 0.0f32;
                for i in i0..i1 {
                    s += plane[i * self.width + j0..i * self.width + j1]
                        .iter()
                        .sum::<f32>();
                }
                *o = s / ((i1 - i0) * (j1 - j0)) as f32;
            }
        }
        let (probs, mi) = buf.split_at(self.classes * len);
        RowView {
            probs,
            probs_stride: len,
            mi,
            offset: 0,
            len,
        }
    }
}
