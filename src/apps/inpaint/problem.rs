//! The inpainting problem as the solvers see it: the swept region cut out of the image, its
//! known flags and colours, and the way results go back into the full image.

use std::collections::VecDeque;

use linesweep_core::CellGrid;

use super::InpaintError;
use super::mask::{Mask, Region};
use crate::io::Raster;

/// The swept region of an image and what is known in it.
#[derive(Debug, Clone)]
pub(super) struct Problem {
    /// Where the region lies in the image.
    pub(super) region: Region,
    /// The region as a raster of cells (`[width, height]`).
    pub(super) grid: CellGrid,
    /// Known flag per region cell, row-major.
    pub(super) known: Vec<bool>,
    /// Colour channels of the image.
    pub(super) channels: usize,
    /// Region colours, `channels` per cell (0 at unknown cells).
    pub(super) colours: Vec<f32>,
}

/// Checks `image` and `mask` against each other. `Ok(None)` when no pixel is unknown (the
/// result is the input); an error when no pixel is known, sizes differ, or a known sample is
/// not finite.
pub(super) fn problem(image: &Raster, mask: &Mask) -> Result<Option<Problem>, InpaintError> {
    image.validate().map_err(|e| InpaintError::Input(e.to_string()))?;
    if (image.width, image.height) != (mask.width, mask.height) {
        return Err(InpaintError::SizeMismatch {
            image: (image.width, image.height),
            mask: (mask.width, mask.height),
        });
    }
    let Some(region) = mask.swept_region() else {
        return Ok(None);
    };
    if mask.unknown.iter().all(|&u| u) {
        return Err(InpaintError::NothingToDiffuseFrom);
    }
    let c = image.channels as usize;
    let (w, h) = (region.width as usize, region.height as usize);
    let mut known = vec![false; w * h];
    let mut colours = vec![0.0f32; w * h * c];
    for y in 0..h {
        for x in 0..w {
            let (ix, iy) = (region.x + x as u32, region.y + y as u32);
            if mask.is_unknown(ix, iy) {
                continue;
            }
            let cell = y * w + x;
            known[cell] = true;
            let at = (iy as usize * image.width as usize + ix as usize) * c;
            let px = &image.data[at..at + c];
            if let Some(bad) = px.iter().find(|v| !v.is_finite()) {
                return Err(InpaintError::Input(format!(
                    "known pixel ({ix}, {iy}) has the non-finite value {bad}; mark it unknown or fix the image"
                )));
            }
            colours[cell * c..(cell + 1) * c].copy_from_slice(px);
        }
    }
    let grid = CellGrid::new(vec![region.width, region.height])?;
    Ok(Some(Problem { region, grid, known, channels: c, colours }))
}

impl Problem {
    /// Region width in cells.
    pub(super) fn width(&self) -> usize {
        self.region.width as usize
    }

    /// Region height in cells.
    pub(super) fn height(&self) -> usize {
        self.region.height as usize
    }

    /// The known flags packed 32 to a word, bit `cell % 32` of word `cell / 32`.
    pub(super) fn known_bits(&self) -> Vec<u32> {
        let mut bits = vec![0u32; self.known.len().div_ceil(32).max(1)];
        for (cell, _) in self.known.iter().enumerate().filter(|(_, k)| **k) {
            bits[cell / 32] |= 1 << (cell % 32);
        }
        bits
    }

    /// Channels `[first, first + count)` (`count` <= 4) of the region's colours, padded
    /// with zeros to 4 per cell.
    pub(super) fn channel_group(&self, first: usize, count: usize) -> Vec<f32> {
        self.colours
            .chunks_exact(self.channels)
            .flat_map(|px| std::array::from_fn::<f32, 4, _>(|k| if k < count { px[first + k] } else { 0.0 }))
            .collect()
    }

    /// Region cells that are 4-neighbours of `cell` inside the image. Since the region holds
    /// every unknown pixel's neighbours, a neighbour missing here is outside the image.
    pub(super) fn image_neighbours(&self, cell: usize) -> impl Iterator<Item = usize> {
        let (w, h) = (self.width(), self.height());
        let (x, y) = (cell % w, cell / w);
        [
            (x > 0).then(|| cell - 1),
            (x + 1 < w).then(|| cell + 1),
            (y > 0).then(|| cell - w),
            (y + 1 < h).then(|| cell + w),
        ]
        .into_iter()
        .flatten()
    }

    /// Fills the unknown region cells that `values` (`channels` per cell) leaves NaN, which
    /// are the cells no sweep direction found a known pixel from: in breadth-first order
    /// from the filled cells, each takes the mean of its already filled 4-neighbours.
    /// Returns how many cells it filled.
    pub(super) fn fill_unreached(&self, values: &mut [f32], channels: usize) -> usize {
        let (w, h) = (self.width(), self.height());
        let mut filled: Vec<bool> = values.chunks_exact(channels).map(|px| !px[0].is_nan()).collect();
        let neighbours = |cell: usize| self.image_neighbours(cell);
        let mut queued = filled.clone();
        let mut queue = VecDeque::new();
        for cell in 0..w * h {
            if !filled[cell] && neighbours(cell).any(|n| filled[n]) {
                queued[cell] = true;
                queue.push_back(cell);
            }
        }
        let mut count = 0;
        while let Some(cell) = queue.pop_front() {
            let mut sum = vec![0.0f64; channels];
            let mut n = 0usize;
            for nb in neighbours(cell).filter(|&nb| filled[nb]) {
                for (s, v) in sum.iter_mut().zip(&values[nb * channels..(nb + 1) * channels]) {
                    *s += *v as f64;
                }
                n += 1;
            }
            for (k, s) in sum.iter().enumerate() {
                values[cell * channels + k] = (s / n as f64) as f32;
            }
            filled[cell] = true;
            count += 1;
            for nb in neighbours(cell) {
                if !queued[nb] {
                    queued[nb] = true;
                    queue.push_back(nb);
                }
            }
        }
        count
    }

    /// `image` with its unknown pixels replaced by the region values `values` (`channels`
    /// per region cell, all channels of the image); known pixels keep their input values
    /// exactly.
    pub(super) fn paste(&self, image: &Raster, values: &[f32]) -> Raster {
        let mut out = image.clone();
        let c = self.channels;
        let w = self.width();
        for (cell, _) in self.known.iter().enumerate().filter(|(_, k)| !**k) {
            let (x, y) = (self.region.x as usize + cell % w, self.region.y as usize + cell / w);
            let at = (y * image.width as usize + x) * c;
            out.data[at..at + c].copy_from_slice(&values[cell * c..(cell + 1) * c]);
        }
        out
    }
}
