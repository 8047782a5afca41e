//! The error type of [`crate::io`].

use std::path::PathBuf;

/// Why a [`Raster`](super::Raster) could not be built from sizes and data.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RasterError {
    /// Width, height or channel count is zero.
    #[error("zero-sized raster: {width} x {height} pixels, {channels} channels (each must be at least 1)")]
    ZeroSized {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Channels per pixel.
        channels: u32,
    },
    /// `width * height * channels` does not fit in memory addresses (`usize`).
    #[error("raster of {width} x {height} pixels with {channels} channels is too large to address")]
    TooLarge {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Channels per pixel.
        channels: u32,
    },
    /// The sample vector's length is not `width * height * channels`.
    #[error(
        "raster data has {actual} samples, but {width} x {height} pixels with {channels} channels need {expected}"
    )]
    DataLength {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Channels per pixel.
        channels: u32,
        /// Samples needed: `width * height * channels`.
        expected: usize,
        /// Samples given.
        actual: usize,
    },
    /// `source_bits` is set to something other than 8 or 16.
    #[error("source bit depth {0} is not 8 or 16")]
    SourceBits(u8),
}

/// An error reading or writing a raster file. Every message names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file could not be opened or read (missing, a folder, no permission, ...).
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The output (or its temporary file, or its parent folder) could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The file name's extension names no format this module knows (or none for this direction).
    #[error("{}: unknown file extension {extension:?}; expected one of {expected}", path.display())]
    UnknownExtension {
        /// The file.
        path: PathBuf,
        /// The extension as given (empty when the name has none).
        extension: String,
        /// The extensions that would have worked, for the message.
        expected: &'static str,
    },
    /// The file is of a known format but stores pixels this module does not read or write
    /// (e.g. a channel count PNG cannot hold, a subsampled EXR channel, deep data).
    #[error("{}: unsupported pixel format: {detail}", path.display())]
    UnsupportedPixelFormat {
        /// The file.
        path: PathBuf,
        /// What is stored, or what was asked for.
        detail: String,
    },
    /// An NPY file whose dtype is not little-endian float32, float64, uint8 or uint16.
    #[error("{}: unsupported NPY dtype {dtype:?}; expected '<f4', '<f8', '|u1' or '<u2'", path.display())]
    NpyDtype {
        /// The file.
        path: PathBuf,
        /// The `descr` string of the header.
        dtype: String,
    },
    /// An NPY file whose shape is not (H, W) or (H, W, C), or is too large.
    #[error("{}: unsupported NPY shape {shape}; expected (H, W) or (H, W, C)", path.display())]
    NpyShape {
        /// The file.
        path: PathBuf,
        /// The shape as written in the header, e.g. `(2, 3, 4, 5)`.
        shape: String,
    },
    /// An NPY file stored in Fortran (column-major) order; only C order is read.
    #[error("{}: NPY array is in Fortran order; save it in C order (np.ascontiguousarray)", path.display())]
    NpyFortranOrder {
        /// The file.
        path: PathBuf,
    },
    /// The file ends before all the pixels its header announces.
    #[error("{}: truncated {format} file: {detail}", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// The format's name, e.g. `"NPY"`.
        format: &'static str,
        /// How much was expected and found.
        detail: String,
    },
    /// The file is not a valid file of its format (bad magic, bad header, corrupt data).
    #[error("{}: not a valid {format} file: {detail}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The format's name, e.g. `"PNG"`.
        format: &'static str,
        /// What is wrong.
        detail: String,
    },
    /// An EXR file whose first layer has no channels to choose from.
    #[error("{}: no channel found (wanted one of {wanted:?}; the first layer has none)", path.display())]
    ChannelNotFound {
        /// The file.
        path: PathBuf,
        /// The names asked for.
        wanted: Vec<String>,
    },
    /// The file announces an image with zero width, height or channels.
    #[error("{}: zero-sized image: {width} x {height} pixels, {channels} channels", path.display())]
    ZeroSized {
        /// The file.
        path: PathBuf,
        /// Width in pixels.
        width: u64,
        /// Height in pixels.
        height: u64,
        /// Channels per pixel.
        channels: u64,
    },
    /// The raster handed to a writer (or built by a reader) breaks [`Raster`](super::Raster)'s
    /// size rules.
    #[error("{}: {source}", path.display())]
    InvalidRaster {
        /// The file.
        path: PathBuf,
        /// Which rule is broken.
        source: RasterError,
    },
    /// The encoder refused the image (reported by the `image` or `exr` crate).
    #[error("cannot encode {}: {detail}", path.display())]
    Encode {
        /// The output file.
        path: PathBuf,
        /// What the encoder said.
        detail: String,
    },
}
