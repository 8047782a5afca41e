//! Which pixels are unknown: [`Mask`], from a mask image or an RGBA image's alpha, and the
//! [`Region`] a sweep covers.

use serde::Serialize;

use super::InpaintError;
use crate::io::Raster;

/// The pixels to inpaint: `unknown[y * width + x]` is true for an unknown pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// One flag per pixel, row-major, row 0 at the top.
    pub unknown: Vec<bool>,
}

/// An axis-aligned block of pixels `[x, x + width) x [y, y + height)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Region {
    /// Left column.
    pub x: u32,
    /// Top row.
    pub y: u32,
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
}

impl Region {
    /// Pixels in the region.
    pub fn cells(&self) -> u64 {
        self.width as u64 * self.height as u64
    }
}

impl Mask {
    /// A mask of `width x height` flags.
    pub fn new(width: u32, height: u32, unknown: Vec<bool>) -> Result<Self, InpaintError> {
        if width == 0 || height == 0 || unknown.len() as u64 != width as u64 * height as u64 {
            return Err(InpaintError::Input(format!(
                "a {width}x{height} mask needs {} flags, got {}",
                width as u64 * height as u64,
                unknown.len()
            )));
        }
        Ok(Self { width, height, unknown })
    }

    /// A mask image: a pixel is unknown where any channel is non-zero (NaN counts as non-zero).
    pub fn from_raster(mask: &Raster) -> Self {
        let c = mask.channels as usize;
        let unknown = mask.data.chunks_exact(c).map(|px| px.iter().any(|&v| v != 0.0)).collect();
        Self { width: mask.width, height: mask.height, unknown }
    }

    /// Splits an image with alpha (2 or 4 channels: grey+alpha or RGBA) into its colour
    /// channels and the mask "alpha = 0 is unknown" (how rasterised diffusion-curve
    /// constraints arrive). Fails for images without an alpha channel.
    pub fn split_alpha(image: &Raster) -> Result<(Raster, Mask), InpaintError> {
        let c = image.channels as usize;
        if c != 2 && c != 4 {
            return Err(InpaintError::Input(format!(
                "the image has {c} channels and so no alpha to take the mask from; give --mask or an RGBA / grey+alpha image"
            )));
        }
        let colour: Vec<f32> = image.data.chunks_exact(c).flat_map(|px| px[..c - 1].to_vec()).collect();
        let unknown = image.data.chunks_exact(c).map(|px| px[c - 1] == 0.0).collect();
        let colour = Raster { channels: image.channels - 1, data: colour, ..image.clone() };
        Ok((colour, Mask { width: image.width, height: image.height, unknown }))
    }

    /// Whether pixel `(x, y)` is unknown.
    pub fn is_unknown(&self, x: u32, y: u32) -> bool {
        self.unknown[y as usize * self.width as usize + x as usize]
    }

    /// Number of unknown pixels.
    pub fn unknown_count(&self) -> usize {
        self.unknown.iter().filter(|&&u| u).count()
    }

    /// The bounding box of the unknown pixels grown by one pixel on every side and clipped to
    /// the image: the smallest box that holds every unknown pixel and all its known
    /// neighbours, which is all a diffusion needs. `None` when no pixel is unknown.
    pub fn swept_region(&self) -> Option<Region> {
        let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0u32, 0u32);
        for (i, _) in self.unknown.iter().enumerate().filter(|(_, u)| **u) {
            let (x, y) = ((i % self.width as usize) as u32, (i / self.width as usize) as u32);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        if x0 == u32::MAX {
            return None;
        }
        let (x0, y0) = (x0.saturating_sub(1), y0.saturating_sub(1));
        let (x1, y1) = ((x1 + 1).min(self.width - 1), (y1 + 1).min(self.height - 1));
        Some(Region { x: x0, y: y0, width: x1 - x0 + 1, height: y1 - y0 + 1 })
    }
}
