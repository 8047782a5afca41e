//! Portable float maps (`.pfm`): `Pf` (grey) and `PF` (RGB) 32-bit float images.

use std::path::Path;

use super::error::IoError;
use super::raster::{Raster, build};

/// The format's name in error messages.
const FORMAT: &str = "PFM";

/// Reads a PFM file. The header is `PF` or `Pf`, the width and height, and a scale whose
/// sign gives the byte order (negative: little-endian), separated by whitespace and followed
/// by a single whitespace byte; the rows are stored bottom to top and are flipped here so that
/// row 0 is the top. The scale's magnitude is ignored.
pub(crate) fn read(path: &Path) -> Result<Raster, IoError> {
    let bytes = std::fs::read(path).map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    let corrupt = |detail: String| IoError::Corrupt { path: path.to_path_buf(), format: FORMAT, detail };
    let truncated = |detail: String| IoError::Truncated { path: path.to_path_buf(), format: FORMAT, detail };

    let mut cursor = 0;
    let mut tokens = [""; 4];
    for (i, token) in tokens.iter_mut().enumerate() {
        while bytes.get(cursor).is_some_and(u8::is_ascii_whitespace) {
            cursor += 1;
        }
        let start = cursor;
        while bytes.get(cursor).is_some_and(|b| !b.is_ascii_whitespace()) {
            cursor += 1;
        }
        if cursor == bytes.len() {
            return Err(if bytes.is_empty() || looks_like_pfm(&bytes) {
                truncated("the header is cut off".into())
            } else {
                corrupt("the file does not start with 'PF' or 'Pf'".into())
            });
        }
        let text = &bytes[start..cursor];
        if i == 0 && text != b"PF" && text != b"Pf" {
            return Err(corrupt("the file does not start with 'PF' or 'Pf'".into()));
        }
        *token = std::str::from_utf8(text).map_err(|_| corrupt("the header is not text".into()))?;
    }
    // The single whitespace byte that ends the header.
    cursor += 1;

    let [magic, width, height, scale] = tokens;
    let channels: u32 = if magic == "PF" { 3 } else { 1 };
    let size = |token: &str, what: &str| {
        token.parse::<u32>().map_err(|_| corrupt(format!("{what} {token:?} is not a whole number")))
    };
    let (width, height) = (size(width, "width")?, size(height, "height")?);
    let scale: f32 = scale.parse().map_err(|_| corrupt(format!("scale {scale:?} is not a number")))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(corrupt(format!("scale {scale} gives no byte order (it must be negative or positive)")));
    }
    let little_endian = scale < 0.0;
    if width == 0 || height == 0 {
        return Err(IoError::ZeroSized {
            path: path.to_path_buf(),
            width: width.into(),
            height: height.into(),
            channels: channels.into(),
        });
    }
    let count = super::raster::sample_count(width, height, channels)
        .map_err(|source| IoError::InvalidRaster { path: path.to_path_buf(), source })?;
    let needed = count.saturating_mul(4);
    let available = bytes.len().saturating_sub(cursor);
    let Some(raw) = bytes.get(cursor..cursor.saturating_add(needed)) else {
        return Err(truncated(format!(
            "{width} x {height} pixels with {channels} channels need {needed} data bytes, the file has {available}"
        )));
    };

    let row_len = width as usize * channels as usize;
    let mut data = Vec::with_capacity(count);
    // Stored bottom row first: walk the stored rows backwards to get the top row first.
    for row in raw.chunks_exact(row_len * 4).rev() {
        data.extend(row.chunks_exact(4).map(|b| {
            let b = [b[0], b[1], b[2], b[3]];
            if little_endian { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) }
        }));
    }
    build(path, width, height, channels, data)
}

/// Whether a file too short for a full header starts like a PFM file.
fn looks_like_pfm(bytes: &[u8]) -> bool {
    bytes.starts_with(b"PF") || bytes.starts_with(b"Pf") || bytes == b"P"
}
