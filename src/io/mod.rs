//! Reading and writing the raster files people use for depth maps and images.
//!
//! [`read_raster`] reads PNG, JPEG, OpenEXR, NumPy `.npy` and portable float map (`.pfm`)
//! files into a [`Raster`] of `f32` samples; [`write_raster`] writes PNG, EXR and NPY. The
//! format is chosen by the file extension, case-insensitively ([`RasterFormat`]).
//! [`read_exr_channel`] picks one channel of an EXR file by name, for depth maps.
//!
//! | format | read | write |
//! | --- | --- | --- |
//! | `.png` | 8/16-bit L, LA, RGB, RGBA, scaled to `[0, 1]` | 16-bit (default) or 8-bit ([`PngDepth`]), clamped to `[0, 1]` |
//! | `.jpg`, `.jpeg` | 8-bit L, RGB, scaled to `[0, 1]` | – |
//! | `.exr` | all channels of the first layer as `f32`: R, G, B, A, then the rest | float32: `Y`; `R,G,B`; `R,G,B,A`; else `C0..Cn` |
//! | `.npy` | little-endian `<f4`, `<f8`, `\|u1`, `<u2` (integers scaled to `[0, 1]`); shape (H, W) or (H, W, C); C order | `<f4`, (H, W) for one channel, else (H, W, C) |
//! | `.pfm` | `Pf` grey, `PF` RGB, either byte order, flipped to top-down | – |
//!
//! Every error is an [`IoError`] naming the file; no input makes these functions panic.
//! Writers create missing parent folders and write to a temporary file in the target's
//! folder that is renamed into place only when complete, so a failed write leaves no partial
//! file and never replaces an existing one.

mod atomic;
mod error;
mod format;
mod npy;
mod openexr;
mod pfm;
mod png_jpeg;
mod raster;

use std::path::Path;

pub use error::{IoError, RasterError};
pub use format::RasterFormat;
pub use npy::NpyData;
pub use openexr::ExrChannel;
pub use png_jpeg::PngDepth;
pub use raster::Raster;

/// Options for [`write_raster`]; the default writes 16-bit PNGs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct WriteOptions {
    /// Bits per sample of PNG output (ignored for EXR and NPY, which are always float32).
    pub png_depth: PngDepth,
}

impl WriteOptions {
    /// Options that keep `raster`'s source bit depth in PNG output: 8-bit for a raster read
    /// from an 8-bit file, else 16-bit (see [`PngDepth::for_source_bits`]).
    pub fn matching(raster: &Raster) -> Self {
        Self { png_depth: PngDepth::for_source_bits(raster.source_bits) }
    }
}

/// Reads the raster file at `path`, choosing the reader by the extension (`.png`, `.jpg`,
/// `.jpeg`, `.exr`, `.npy`, `.pfm`, any case). See the [module docs](self) for what each
/// format yields.
pub fn read_raster(path: impl AsRef<Path>) -> Result<Raster, IoError> {
    let path = path.as_ref();
    match RasterFormat::from_path(path)? {
        RasterFormat::Png => png_jpeg::read(path, image::ImageFormat::Png),
        RasterFormat::Jpeg => png_jpeg::read(path, image::ImageFormat::Jpeg),
        RasterFormat::Exr => openexr::read(path),
        RasterFormat::Npy => npy::read(path),
        RasterFormat::Pfm => pfm::read(path),
    }
}

/// Reads one channel of the OpenEXR file at `path` (whatever its extension): the first
/// channel whose name matches one of `names`, tried in order (e.g. `["Z", "Y", "R"]` for a
/// depth map), else the first channel in [`read_raster`]'s order (R, G, B, A, then the rest).
/// A name matches a channel called exactly that or, when no channel is, one whose name ends
/// in `.` and the name (`ViewLayer.Depth.Z` for `"Z"`).
pub fn read_exr_channel(path: impl AsRef<Path>, names: &[&str]) -> Result<ExrChannel, IoError> {
    openexr::read_channel(path.as_ref(), names)
}

/// Writes `raster` to `path` as PNG, EXR or NPY, chosen by the extension (any case), through
/// a temporary file that is renamed into place. Fails before touching the disk when the
/// extension is not writable, the raster breaks its size rules, or a PNG is asked for with
/// more than 4 channels.
pub fn write_raster(path: impl AsRef<Path>, raster: &Raster, options: &WriteOptions) -> Result<(), IoError> {
    let path = path.as_ref();
    let format = RasterFormat::for_writing(path)?;
    raster.validate().map_err(|source| IoError::InvalidRaster { path: path.to_path_buf(), source })?;
    match format {
        RasterFormat::Png => png_jpeg::write(path, raster, options.png_depth),
        RasterFormat::Exr => openexr::write(path, raster),
        RasterFormat::Npy => npy::write(path, raster),
        // `for_writing` accepts neither.
        RasterFormat::Jpeg | RasterFormat::Pfm => Err(format::not_writable(path)),
    }
}

/// Writes an array of any `shape` (C order: the last axis fastest) of `|u1` or `<f4` elements
/// as a NumPy `.npy` file, atomically like [`write_raster`] (e.g. a voxel volume of shape
/// (NZ, NY, NX)). Fails before touching the disk when the shape does not hold the data.
pub fn write_npy(path: impl AsRef<Path>, shape: &[u64], data: NpyData<'_>) -> Result<(), IoError> {
    npy::write_array(path.as_ref(), shape, data)
}
