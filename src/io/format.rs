//! [`RasterFormat`]: which file format a path names, by its extension.

use std::path::Path;

use super::error::IoError;

/// Extensions [`RasterFormat::from_path`] accepts, for error messages.
const READABLE: &str = ".png, .jpg, .jpeg, .exr, .npy, .pfm";
/// Extensions [`RasterFormat::for_writing`] accepts, for error messages.
const WRITABLE: &str = ".png, .exr, .npy";

/// A raster file format, chosen by file extension (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RasterFormat {
    /// PNG (`.png`): 8- or 16-bit grey, grey+alpha, RGB or RGBA.
    Png,
    /// JPEG (`.jpg`, `.jpeg`): 8-bit grey or RGB; read only.
    Jpeg,
    /// OpenEXR (`.exr`): half, float or uint channels.
    Exr,
    /// NumPy array (`.npy`): float32/float64/uint8/uint16, shape (H, W) or (H, W, C).
    Npy,
    /// Portable float map (`.pfm`): 32-bit float grey or RGB; read only.
    Pfm,
}

impl RasterFormat {
    /// The format that `path`'s extension names, for reading. Fails with
    /// [`IoError::UnknownExtension`] for any other extension or none.
    pub fn from_path(path: &Path) -> Result<Self, IoError> {
        let extension =
            path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
        match extension.as_str() {
            "png" => Ok(Self::Png),
            "jpg" | "jpeg" => Ok(Self::Jpeg),
            "exr" => Ok(Self::Exr),
            "npy" => Ok(Self::Npy),
            "pfm" => Ok(Self::Pfm),
            _ => Err(unknown(path, READABLE)),
        }
    }

    /// The format that `path`'s extension names, for writing: PNG, EXR or NPY. Fails with
    /// [`IoError::UnknownExtension`] for any other extension (JPEG and PFM included). Call it
    /// before a long computation to reject a bad output name early.
    pub fn for_writing(path: &Path) -> Result<Self, IoError> {
        match Self::from_path(path) {
            Ok(format) if format.is_writable() => Ok(format),
            _ => Err(not_writable(path)),
        }
    }

    /// Whether [`write_raster`](super::write_raster) can write this format.
    pub fn is_writable(self) -> bool {
        matches!(self, Self::Png | Self::Exr | Self::Npy)
    }

    /// The format's usual name, e.g. `"PNG"`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Png => "PNG",
            Self::Jpeg => "JPEG",
            Self::Exr => "EXR",
            Self::Npy => "NPY",
            Self::Pfm => "PFM",
        }
    }
}

/// The [`IoError::UnknownExtension`] for `path`, listing `expected`.
fn unknown(path: &Path, expected: &'static str) -> IoError {
    IoError::UnknownExtension {
        path: path.to_path_buf(),
        extension: path.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default(),
        expected,
    }
}

/// The [`IoError::UnknownExtension`] for an output `path`, listing the writable extensions.
pub(crate) fn not_writable(path: &Path) -> IoError {
    unknown(path, WRITABLE)
}
