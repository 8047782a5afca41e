//! PNG and JPEG files through the `image` crate.

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::Path;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{DynamicImage, ExtendedColorType, ImageEncoder, ImageError, ImageFormat, ImageReader};

use super::atomic::write_atomically;
use super::error::IoError;
use super::raster::{Raster, build};

/// Bits per sample of a PNG written by [`write_raster`](super::write_raster).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum PngDepth {
    /// 8 bits per sample: values in `[0, 1]` become `round(v * 255)`.
    Eight,
    /// 16 bits per sample: values in `[0, 1]` become `round(v * 65535)`.
    #[default]
    Sixteen,
}

impl PngDepth {
    /// The depth that keeps an input's bit depth: [`PngDepth::Eight`] for
    /// `source_bits == Some(8)` (see [`Raster::source_bits`]), else [`PngDepth::Sixteen`].
    pub fn for_source_bits(source_bits: Option<u8>) -> Self {
        if source_bits == Some(8) { Self::Eight } else { Self::Sixteen }
    }
}

/// Reads a PNG (`format` [`ImageFormat::Png`]) or JPEG file: 8-bit samples become `v / 255`,
/// 16-bit `v / 65535`; grey, grey+alpha, RGB and RGBA keep 1, 2, 3 and 4 channels.
pub(crate) fn read(path: &Path, format: ImageFormat) -> Result<Raster, IoError> {
    let name = if format == ImageFormat::Png { "PNG" } else { "JPEG" };
    let file = File::open(path).map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    let image = ImageReader::with_format(BufReader::new(file), format)
        .decode()
        .map_err(|error| image_error(path, name, error))?;
    let (width, height) = (image.width(), image.height());
    let (channels, bits, data): (u32, u8, Vec<f32>) = match image {
        DynamicImage::ImageLuma8(i) => (1, 8, scale8(i.as_raw())),
        DynamicImage::ImageLumaA8(i) => (2, 8, scale8(i.as_raw())),
        DynamicImage::ImageRgb8(i) => (3, 8, scale8(i.as_raw())),
        DynamicImage::ImageRgba8(i) => (4, 8, scale8(i.as_raw())),
        DynamicImage::ImageLuma16(i) => (1, 16, scale16(i.as_raw())),
        DynamicImage::ImageLumaA16(i) => (2, 16, scale16(i.as_raw())),
        DynamicImage::ImageRgb16(i) => (3, 16, scale16(i.as_raw())),
        DynamicImage::ImageRgba16(i) => (4, 16, scale16(i.as_raw())),
        other => {
            return Err(IoError::UnsupportedPixelFormat {
                path: path.to_path_buf(),
                detail: format!("{name} decoded to {:?} samples", other.color()),
            });
        }
    };
    let mut raster = build(path, width, height, channels, data)?;
    raster.source_bits = Some(bits);
    Ok(raster)
}

/// Writes a PNG of 1, 2, 3 or 4 channels (L, LA, RGB, RGBA) with `depth` bits per sample;
/// values are clamped to `[0, 1]` and non-finite values written as 0.
pub(crate) fn write(path: &Path, raster: &Raster, depth: PngDepth) -> Result<(), IoError> {
    let eight = depth == PngDepth::Eight;
    let color = match (raster.channels, eight) {
        (1, true) => ExtendedColorType::L8,
        (2, true) => ExtendedColorType::La8,
        (3, true) => ExtendedColorType::Rgb8,
        (4, true) => ExtendedColorType::Rgba8,
        (1, false) => ExtendedColorType::L16,
        (2, false) => ExtendedColorType::La16,
        (3, false) => ExtendedColorType::Rgb16,
        (4, false) => ExtendedColorType::Rgba16,
        (n, _) => {
            return Err(IoError::UnsupportedPixelFormat {
                path: path.to_path_buf(),
                detail: format!("PNG holds 1 to 4 channels, the raster has {n}"),
            });
        }
    };
    let bytes: Vec<u8> = if eight {
        raster.data.iter().map(|&v| quantize(v, 255.0) as u8).collect()
    } else {
        // `write_image` takes 16-bit samples in native byte order.
        raster.data.iter().flat_map(|&v| (quantize(v, 65535.0) as u16).to_ne_bytes()).collect()
    };
    write_atomically(path, |file| {
        let mut writer = BufWriter::new(file);
        PngEncoder::new_with_quality(&mut writer, CompressionType::Default, FilterType::Adaptive)
            .write_image(&bytes, raster.width, raster.height, color)
            .map_err(|error| match error {
                ImageError::IoError(source) => IoError::Write { path: path.to_path_buf(), source },
                other => IoError::Encode { path: path.to_path_buf(), detail: other.to_string() },
            })?;
        writer.flush().map_err(|source| IoError::Write { path: path.to_path_buf(), source })
    })
}

/// `round(clamp(v, 0, 1) * max)`, with non-finite `v` as 0.
fn quantize(v: f32, max: f32) -> f32 {
    if v.is_finite() { (v.clamp(0.0, 1.0) * max).round() } else { 0.0 }
}

/// 8-bit samples as `v / 255`.
fn scale8(samples: &[u8]) -> Vec<f32> {
    samples.iter().map(|&v| f32::from(v) / 255.0).collect()
}

/// 16-bit samples as `v / 65535`.
fn scale16(samples: &[u16]) -> Vec<f32> {
    samples.iter().map(|&v| f32::from(v) / 65535.0).collect()
}

/// Maps an `image` decoding error onto [`IoError`]; `format` names the format for messages.
fn image_error(path: &Path, format: &'static str, error: ImageError) -> IoError {
    let path = path.to_path_buf();
    match error {
        ImageError::IoError(source) if source.kind() == std::io::ErrorKind::UnexpectedEof => {
            IoError::Truncated { path, format, detail: source.to_string() }
        }
        ImageError::IoError(source) => IoError::Read { path, source },
        ImageError::Unsupported(e) => IoError::UnsupportedPixelFormat { path, detail: e.to_string() },
        ImageError::Limits(e) => IoError::UnsupportedPixelFormat { path, detail: e.to_string() },
        other => IoError::Corrupt { path, format, detail: other.to_string() },
    }
}
