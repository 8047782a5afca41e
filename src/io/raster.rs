//! [`Raster`]: an image or depth map held as `f32` samples.

use std::path::Path;

use super::error::{IoError, RasterError};

/// An image or depth map of `f32` samples in memory.
///
/// Samples are row-major with row 0 at the top and the channel fastest: the sample of
/// channel `c` at pixel `(x, y)` is `data[(y * width + x) * channels + c]`. Values are in the
/// file's own units: integer sources (8- or 16-bit PNG/JPEG/NPY) are scaled to `[0, 1]` by
/// dividing by 255 or 65535; float sources (EXR, PFM, float NPY) are kept as they are,
/// including NaN and infinities.
///
/// The fields are public for reading; [`Raster::new`] and the readers check the size rules
/// (width, height, channels >= 1 and `data.len() == width * height * channels`), and the
/// writers check them again with [`Raster::validate`] before writing anything.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Width in pixels (>= 1).
    pub width: u32,
    /// Height in pixels (>= 1).
    pub height: u32,
    /// Channels per pixel (>= 1), e.g. 1 for depth or grey, 3 for RGB, 4 for RGBA.
    pub channels: u32,
    /// The samples, `width * height * channels` of them, in the order described on [`Raster`].
    pub data: Vec<f32>,
    /// Bits per sample of the integer file this raster was read from (`Some(8)` or
    /// `Some(16)`), so that an output PNG can keep the input's bit depth; `None` for float
    /// sources and for rasters made in memory.
    pub source_bits: Option<u8>,
}

impl Raster {
    /// Builds a raster from its sizes (pixels, channels per pixel) and row-major samples, with
    /// `source_bits` `None`. Fails when a size is zero or `data` has the wrong length.
    pub fn new(width: u32, height: u32, channels: u32, data: Vec<f32>) -> Result<Self, RasterError> {
        let raster = Self { width, height, channels, data, source_bits: None };
        raster.validate()?;
        Ok(raster)
    }

    /// Builds a raster of the given sizes with every sample equal to `value`.
    pub fn filled(width: u32, height: u32, channels: u32, value: f32) -> Result<Self, RasterError> {
        let len = sample_count(width, height, channels)?;
        Self::new(width, height, channels, vec![value; len])
    }

    /// Checks the size rules: width, height and channels at least 1, `data.len()` equal to
    /// `width * height * channels`, and `source_bits` `None`, `Some(8)` or `Some(16)`.
    pub fn validate(&self) -> Result<(), RasterError> {
        let expected = sample_count(self.width, self.height, self.channels)?;
        if self.data.len() != expected {
            return Err(RasterError::DataLength {
                width: self.width,
                height: self.height,
                channels: self.channels,
                expected,
                actual: self.data.len(),
            });
        }
        match self.source_bits {
            None | Some(8) | Some(16) => Ok(()),
            Some(bits) => Err(RasterError::SourceBits(bits)),
        }
    }

    /// Index into [`Raster::data`] of channel `c` at pixel `(x, y)` (x to the right, y down,
    /// both in pixels from the top-left corner), or `None` outside the raster.
    pub fn index(&self, x: u32, y: u32, c: u32) -> Option<usize> {
        if x >= self.width || y >= self.height || c >= self.channels {
            return None;
        }
        let pixel = y as usize * self.width as usize + x as usize;
        Some(pixel * self.channels as usize + c as usize)
    }

    /// The sample of channel `c` at pixel `(x, y)` (see [`Raster::index`]), or `None` outside
    /// the raster.
    pub fn get(&self, x: u32, y: u32, c: u32) -> Option<f32> {
        self.index(x, y, c).and_then(|i| self.data.get(i).copied())
    }
}

/// `width * height * channels`, checked for zero sizes and overflow.
pub(crate) fn sample_count(width: u32, height: u32, channels: u32) -> Result<usize, RasterError> {
    if width == 0 || height == 0 || channels == 0 {
        return Err(RasterError::ZeroSized { width, height, channels });
    }
    (width as usize)
        .checked_mul(height as usize)
        .and_then(|n| n.checked_mul(channels as usize))
        .ok_or(RasterError::TooLarge { width, height, channels })
}

/// [`Raster::new`] for a reader of `path`: a zero size becomes [`IoError::ZeroSized`], any
/// other broken rule [`IoError::InvalidRaster`].
pub(crate) fn build(
    path: &Path,
    width: u32,
    height: u32,
    channels: u32,
    data: Vec<f32>,
) -> Result<Raster, IoError> {
    Raster::new(width, height, channels, data).map_err(|source| match source {
        RasterError::ZeroSized { width, height, channels } => IoError::ZeroSized {
            path: path.to_path_buf(),
            width: width.into(),
            height: height.into(),
            channels: channels.into(),
        },
        source => IoError::InvalidRaster { path: path.to_path_buf(), source },
    })
}
