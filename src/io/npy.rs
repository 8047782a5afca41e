//! NumPy `.npy` files: a small reader (little-endian float32, float64, uint8, uint16; shape
//! (H, W) or (H, W, C); C order), a float32 raster writer and a writer of uint8 or float32
//! arrays of any shape ([`write_array`]).

use std::io::Write;
use std::path::Path;

use super::atomic::write_atomically;
use super::error::IoError;
use super::raster::{Raster, build};

/// The six bytes every NPY file starts with.
const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// The format's name in error messages.
const FORMAT: &str = "NPY";

/// The element types the reader accepts.
#[derive(Debug, Clone, Copy)]
enum Dtype {
    /// `<f4`.
    F32,
    /// `<f8`.
    F64,
    /// `|u1` (also `<u1`).
    U8,
    /// `<u2`.
    U16,
}

impl Dtype {
    /// Parses a `descr` string; `None` for anything unsupported.
    fn parse(descr: &str) -> Option<Self> {
        match descr {
            "<f4" => Some(Self::F32),
            "<f8" => Some(Self::F64),
            "|u1" | "<u1" => Some(Self::U8),
            "<u2" => Some(Self::U16),
            _ => None,
        }
    }

    /// Bytes per element.
    fn size(self) -> usize {
        match self {
            Self::F32 => 4,
            Self::F64 => 8,
            Self::U8 => 1,
            Self::U16 => 2,
        }
    }
}

/// Reads an NPY file into a [`Raster`]; uint8 and uint16 arrays are scaled to `[0, 1]` and
/// record their bit depth in `source_bits`.
pub(crate) fn read(path: &Path) -> Result<Raster, IoError> {
    let bytes = std::fs::read(path).map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    let corrupt = |detail: String| IoError::Corrupt { path: path.to_path_buf(), format: FORMAT, detail };
    let truncated = |detail: String| IoError::Truncated { path: path.to_path_buf(), format: FORMAT, detail };

    if !bytes.starts_with(MAGIC) {
        return Err(if MAGIC.starts_with(&bytes) {
            truncated(format!("{} bytes, shorter than the NPY magic", bytes.len()))
        } else {
            corrupt("the file does not start with the NPY magic \\x93NUMPY".into())
        });
    }
    let Some(&major) = bytes.get(6) else {
        return Err(truncated("the format version is cut off".into()));
    };
    let header_start = match major {
        1 => 10,
        2 | 3 => 12,
        _ => return Err(corrupt(format!("unsupported NPY format version {major}"))),
    };
    let Some(length_field) = bytes.get(8..header_start) else {
        return Err(truncated("the header length is cut off".into()));
    };
    // Little-endian u16 (version 1) or u32 (versions 2 and 3).
    let header_len = length_field.iter().rev().fold(0usize, |acc, &b| (acc << 8) | usize::from(b));
    let data_start =
        header_start.checked_add(header_len).ok_or_else(|| corrupt("header length overflows".into()))?;
    let Some(header) = bytes.get(header_start..data_start) else {
        return Err(truncated(format!(
            "the header announces {header_len} bytes but the file has {}",
            bytes.len() - header_start
        )));
    };
    let header = std::str::from_utf8(header).map_err(|_| corrupt("the header is not text".into()))?;
    let header = Header::parse(header).map_err(corrupt)?;

    let dtype = Dtype::parse(&header.descr)
        .ok_or_else(|| IoError::NpyDtype { path: path.to_path_buf(), dtype: header.descr.clone() })?;
    if header.fortran_order {
        return Err(IoError::NpyFortranOrder { path: path.to_path_buf() });
    }
    let shape_error = || IoError::NpyShape { path: path.to_path_buf(), shape: format_shape(&header.shape) };
    let (height, width, channels) = match header.shape[..] {
        [h, w] => (h, w, 1),
        [h, w, c] => (h, w, c),
        _ => return Err(shape_error()),
    };
    if height == 0 || width == 0 || channels == 0 {
        return Err(IoError::ZeroSized { path: path.to_path_buf(), width, height, channels });
    }
    let (Ok(width), Ok(height), Ok(channels)) =
        (u32::try_from(width), u32::try_from(height), u32::try_from(channels))
    else {
        return Err(shape_error());
    };
    let count = super::raster::sample_count(width, height, channels).map_err(|_| shape_error())?;
    let data_len = count.checked_mul(dtype.size()).ok_or_else(shape_error)?;
    let available = bytes.len() - data_start;
    let Some(raw) = bytes.get(data_start..data_start.saturating_add(data_len)) else {
        return Err(truncated(format!(
            "shape {} of {} needs {data_len} data bytes, the file has {available}",
            format_shape(&header.shape),
            header.descr
        )));
    };
    let (data, source_bits) = match dtype {
        Dtype::F32 => {
            (raw.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect(), None)
        }
        Dtype::F64 => (
            raw.chunks_exact(8)
                .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32)
                .collect(),
            None,
        ),
        Dtype::U8 => (raw.iter().map(|&v| f32::from(v) / 255.0).collect(), Some(8)),
        Dtype::U16 => (
            raw.chunks_exact(2).map(|b| f32::from(u16::from_le_bytes([b[0], b[1]])) / 65535.0).collect(),
            Some(16),
        ),
    };
    let mut raster = build(path, width, height, channels, data)?;
    raster.source_bits = source_bits;
    Ok(raster)
}

/// Writes `raster` as a float32 NPY file: shape (H, W) for one channel, else (H, W, C).
pub(crate) fn write(path: &Path, raster: &Raster) -> Result<(), IoError> {
    let mut shape = vec![raster.height as u64, raster.width as u64];
    if raster.channels != 1 {
        shape.push(raster.channels as u64);
    }
    write_array(path, &shape, NpyData::F32(&raster.data))
}

/// The elements of an array for `write_array`, C order.
#[derive(Debug, Clone, Copy)]
pub enum NpyData<'a> {
    /// `|u1`
    U8(&'a [u8]),
    /// `<f4`
    F32(&'a [f32]),
}

impl NpyData<'_> {
    fn len(&self) -> usize {
        match self {
            NpyData::U8(d) => d.len(),
            NpyData::F32(d) => d.len(),
        }
    }
}

/// Writes an array of any shape (C order, last axis fastest) as an NPY file, atomically.
pub(crate) fn write_array(path: &Path, shape: &[u64], data: NpyData<'_>) -> Result<(), IoError> {
    let encode = |detail: String| IoError::Encode { path: path.to_path_buf(), detail };
    if shape.iter().product::<u64>() != data.len() as u64 {
        return Err(encode(format!("shape {} does not hold {} elements", format_shape(shape), data.len())));
    }
    let descr = match data {
        NpyData::U8(_) => "|u1",
        NpyData::F32(_) => "<f4",
    };
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {}, }}", format_shape(shape));
    // Pad with spaces and end with a newline so that the data starts at a multiple of 64 bytes.
    let unpadded = MAGIC.len() + 4 + header.len() + 1;
    header.push_str(&" ".repeat(unpadded.next_multiple_of(64) - unpadded));
    header.push('\n');
    let header_len = u16::try_from(header.len()).map_err(|_| encode("NPY header too long".into()))?;

    let mut bytes = Vec::with_capacity(MAGIC.len() + 4 + header.len() + data.len() * 4);
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&[1, 0]);
    bytes.extend_from_slice(&header_len.to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    match data {
        NpyData::U8(d) => bytes.extend_from_slice(d),
        NpyData::F32(d) => d.iter().for_each(|v| bytes.extend_from_slice(&v.to_le_bytes())),
    }
    write_atomically(path, |file| {
        file.write_all(&bytes).map_err(|source| IoError::Write { path: path.to_path_buf(), source })
    })
}

/// `(2, 3)` / `(5,)` / `()`, as Python prints a shape tuple.
fn format_shape(shape: &[u64]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(u64::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// The three keys of an NPY header dictionary.
#[derive(Debug)]
struct Header {
    /// The dtype string, e.g. `<f4`.
    descr: String,
    /// Whether the array is stored column-major.
    fortran_order: bool,
    /// The array's shape.
    shape: Vec<u64>,
}

/// A value in the header's Python dictionary literal.
#[derive(Debug)]
enum Value {
    /// A quoted string.
    Str(String),
    /// `True` or `False`.
    Bool(bool),
    /// A tuple of non-negative integers.
    Tuple(Vec<u64>),
}

impl Header {
    /// Parses the header text, a Python dict literal such as
    /// `{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }`. The error is a
    /// description for [`IoError::Corrupt`].
    fn parse(text: &str) -> Result<Self, String> {
        let mut parser = Parser { rest: text.trim_end_matches(['\n', ' ', '\0']) };
        let (mut descr, mut fortran_order, mut shape) = (None, None, None);
        parser.expect('{')?;
        while !parser.eat('}') {
            let key = parser.string()?;
            parser.expect(':')?;
            let value = parser.value()?;
            match (key.as_str(), value) {
                ("descr", Value::Str(s)) => descr = Some(s),
                ("fortran_order", Value::Bool(b)) => fortran_order = Some(b),
                ("shape", Value::Tuple(t)) => shape = Some(t),
                ("descr" | "fortran_order" | "shape", other) => {
                    return Err(format!("header key {key:?} has an unexpected value {other:?}"));
                }
                _ => {}
            }
            if !parser.eat(',') {
                parser.expect('}')?;
                break;
            }
        }
        if !parser.rest.trim().is_empty() {
            return Err("unexpected text after the header dictionary".into());
        }
        match (descr, fortran_order, shape) {
            (Some(descr), Some(fortran_order), Some(shape)) => Ok(Self { descr, fortran_order, shape }),
            _ => Err("the header lacks 'descr', 'fortran_order' or 'shape'".into()),
        }
    }
}

/// A cursor over the header text.
struct Parser<'a> {
    /// What is still to be parsed.
    rest: &'a str,
}

impl Parser<'_> {
    /// Skips whitespace, then consumes `c` if it comes next.
    fn eat(&mut self, c: char) -> bool {
        self.rest = self.rest.trim_start();
        match self.rest.strip_prefix(c) {
            Some(rest) => {
                self.rest = rest;
                true
            }
            None => false,
        }
    }

    /// Like [`Parser::eat`], but a missing `c` is an error.
    fn expect(&mut self, c: char) -> Result<(), String> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(format!("expected {c:?} in the header at {:?}", self.excerpt()))
        }
    }

    /// The next few characters, for error messages.
    fn excerpt(&self) -> String {
        self.rest.chars().take(20).collect()
    }

    /// A string in single or double quotes (no escapes: NPY headers never need them).
    fn string(&mut self) -> Result<String, String> {
        self.rest = self.rest.trim_start();
        let quote = match self.rest.chars().next() {
            Some(q @ ('\'' | '"')) => q,
            _ => {
                return Err(format!("expected a quoted string in the header at {:?}", self.excerpt()));
            }
        };
        let body = &self.rest[1..];
        let Some(end) = body.find(quote) else {
            return Err("unterminated string in the header".into());
        };
        self.rest = &body[end + 1..];
        Ok(body[..end].to_string())
    }

    /// A string, `True`/`False` or a tuple of integers.
    fn value(&mut self) -> Result<Value, String> {
        self.rest = self.rest.trim_start();
        if let Some(rest) = self.rest.strip_prefix("True") {
            self.rest = rest;
            return Ok(Value::Bool(true));
        }
        if let Some(rest) = self.rest.strip_prefix("False") {
            self.rest = rest;
            return Ok(Value::Bool(false));
        }
        if self.eat('(') {
            let mut items = Vec::new();
            while !self.eat(')') {
                items.push(self.integer()?);
                if !self.eat(',') {
                    self.expect(')')?;
                    break;
                }
            }
            return Ok(Value::Tuple(items));
        }
        self.string().map(Value::Str)
    }

    /// A non-negative decimal integer (Python 2 `L` suffix allowed).
    fn integer(&mut self) -> Result<u64, String> {
        self.rest = self.rest.trim_start();
        let digits = self.rest.len() - self.rest.trim_start_matches(|c: char| c.is_ascii_digit()).len();
        if digits == 0 {
            return Err(format!("expected an integer in the header shape at {:?}", self.excerpt()));
        }
        let value = self.rest[..digits]
            .parse()
            .map_err(|_| format!("shape entry {} is too large", &self.rest[..digits]))?;
        self.rest = &self.rest[digits..];
        self.rest = self.rest.strip_prefix('L').unwrap_or(self.rest);
        Ok(value)
    }
}
