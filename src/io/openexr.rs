//! OpenEXR files through the `exr` crate: all channels of the first layer, or one channel
//! chosen by name.

use std::cmp::Ordering;
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::Path;

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, ReadChannels, ReadLayers,
    SmallVec, WritableImage,
};

use super::atomic::write_atomically;
use super::error::IoError;
use super::raster::{Raster, build};

/// The format's name in error messages.
const FORMAT: &str = "EXR";

/// One channel of an EXR file, chosen by [`read_exr_channel`](super::read_exr_channel).
#[derive(Debug, Clone, PartialEq)]
pub struct ExrChannel {
    /// The channel's full name in the file, e.g. `"Z"` or `"ViewLayer.Depth.Z"`.
    pub name: String,
    /// The channel's samples as a one-channel raster (`source_bits` `None`).
    pub raster: Raster,
}

/// The channels of the first layer, in [`channel_order`], as (name, samples) pairs, and the
/// layer's width and height in pixels.
type Channels = (Vec<(String, Vec<f32>)>, u32, u32);

/// Reads every channel of the first flat layer as `f32` (half and float as they are, uint
/// converted to the nearest float), in [`channel_order`].
pub(crate) fn read(path: &Path) -> Result<Raster, IoError> {
    let (channels, width, height) = read_channels(path)?;
    let count = channels.len();
    let pixels = channels.first().map_or(0, |(_, samples)| samples.len());
    let mut data = vec![0.0; pixels * count];
    for (k, (_, samples)) in channels.iter().enumerate() {
        for (pixel, &value) in samples.iter().enumerate() {
            data[pixel * count + k] = value;
        }
    }
    let channels = u32::try_from(count).map_err(|_| IoError::UnsupportedPixelFormat {
        path: path.to_path_buf(),
        detail: format!("{count} channels"),
    })?;
    build(path, width, height, channels, data)
}

/// Reads the first channel whose name matches one of `names` (tried in order; a name matches
/// a channel called exactly that, or ending in `.` and that, like `ViewLayer.Depth.Z` for
/// `"Z"`; exact matches of a name win over suffix matches), else the first channel in
/// [`channel_order`].
pub(crate) fn read_channel(path: &Path, names: &[&str]) -> Result<ExrChannel, IoError> {
    let (channels, width, height) = read_channels(path)?;
    let chosen = names
        .iter()
        .find_map(|wanted| {
            let suffix = format!(".{wanted}");
            channels
                .iter()
                .position(|(name, _)| name == wanted)
                .or_else(|| channels.iter().position(|(name, _)| name.ends_with(&suffix)))
        })
        .unwrap_or(0);
    let Some((name, samples)) = channels.into_iter().nth(chosen) else {
        return Err(IoError::ChannelNotFound {
            path: path.to_path_buf(),
            wanted: names.iter().map(|n| n.to_string()).collect(),
        });
    };
    Ok(ExrChannel { name, raster: build(path, width, height, 1, samples)? })
}

/// Writes `raster` as float32 channels named `Y` (1 channel), `R,G,B` (3), `R,G,B,A` (4), or
/// `C0..Cn` (any other count), ZIP-compressed scan lines.
pub(crate) fn write(path: &Path, raster: &Raster) -> Result<(), IoError> {
    let count = raster.channels as usize;
    let names: Vec<String> = match count {
        1 => vec!["Y".into()],
        3 => ["R", "G", "B"].map(String::from).to_vec(),
        4 => ["R", "G", "B", "A"].map(String::from).to_vec(),
        n => (0..n).map(|k| format!("C{k}")).collect(),
    };
    let list: SmallVec<[AnyChannel<FlatSamples>; 4]> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let samples = raster.data.iter().skip(k).step_by(count).copied().collect();
            AnyChannel::new(name.as_str(), FlatSamples::F32(samples))
        })
        .collect();
    let layer = Layer::new(
        (raster.width as usize, raster.height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(list),
    );
    let image = Image::from_layer(layer);
    write_atomically(path, |file| {
        let mut writer = BufWriter::new(file);
        image.write().to_buffered(&mut writer).map_err(|error| match error {
            exr::error::Error::Io(source) => IoError::Write { path: path.to_path_buf(), source },
            other => IoError::Encode { path: path.to_path_buf(), detail: other.to_string() },
        })?;
        writer.flush().map_err(|source| IoError::Write { path: path.to_path_buf(), source })
    })
}

/// Reads the first flat layer's channels, converted to `f32` and sorted by
/// [`channel_order`], with the layer's size.
fn read_channels(path: &Path) -> Result<Channels, IoError> {
    let file = File::open(path).map_err(|source| IoError::Read { path: path.to_path_buf(), source })?;
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .pedantic()
        .from_buffered(BufReader::new(file))
        .map_err(|error| exr_error(path, error))?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    let too_large = || IoError::UnsupportedPixelFormat {
        path: path.to_path_buf(),
        detail: format!("{width} x {height} pixels is too large"),
    };
    let pixels = width.checked_mul(height).ok_or_else(too_large)?;
    let mut channels = Vec::with_capacity(layer.channel_data.list.len());
    for channel in &layer.channel_data.list {
        let name = channel.name.to_string();
        if channel.sample_data.len() != pixels {
            return Err(IoError::UnsupportedPixelFormat {
                path: path.to_path_buf(),
                detail: format!(
                    "channel {name:?} is subsampled ({} x {}); only full-resolution channels are read",
                    channel.sampling.0, channel.sampling.1
                ),
            });
        }
        channels.push((name, channel.sample_data.values_as_f32().collect()));
    }
    channels.sort_by(|(a, _), (b, _)| channel_order(a, b));
    let width = u32::try_from(width).map_err(|_| too_large())?;
    let height = u32::try_from(height).map_err(|_| too_large())?;
    Ok((channels, width, height))
}

/// The order channels are returned in: `R`, `G`, `B`, `A` first, then the others
/// alphabetically, with runs of digits compared as numbers (`C2` before `C10`).
fn channel_order(a: &str, b: &str) -> Ordering {
    let rank = |name: &str| ["R", "G", "B", "A"].iter().position(|c| *c == name).unwrap_or(4);
    rank(a).cmp(&rank(b)).then_with(|| natural_order(a, b))
}

/// Compares names alphabetically (by bytes), except that runs of ASCII digits compare by
/// their numeric value.
fn natural_order(a: &str, b: &str) -> Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let (da, ra) = split_digits(a);
                let (db, rb) = split_digits(b);
                let (ta, tb) = (trim_zeros(da), trim_zeros(db));
                let order =
                    ta.len().cmp(&tb.len()).then_with(|| ta.cmp(tb)).then_with(|| da.len().cmp(&db.len()));
                if order != Ordering::Equal {
                    return order;
                }
                (a, b) = (ra, rb);
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                (a, b) = (&a[1..], &b[1..]);
            }
        }
    }
}

/// Splits `s` into its leading ASCII digits and the rest.
fn split_digits(s: &[u8]) -> (&[u8], &[u8]) {
    let digits = s.iter().take_while(|b| b.is_ascii_digit()).count();
    s.split_at(digits)
}

/// `s` without leading `0` bytes.
fn trim_zeros(s: &[u8]) -> &[u8] {
    let zeros = s.iter().take_while(|&&b| b == b'0').count();
    &s[zeros..]
}

/// Maps an `exr` read error onto [`IoError`].
fn exr_error(path: &Path, error: exr::error::Error) -> IoError {
    let path = path.to_path_buf();
    match error {
        exr::error::Error::Io(source) => IoError::Read { path, source },
        // exr reports an unexpected end of file as this message.
        exr::error::Error::Invalid(message) if message == "reference to missing bytes" => {
            IoError::Truncated { path, format: FORMAT, detail: "the file ends before its pixel data".into() }
        }
        exr::error::Error::Invalid(message) => {
            IoError::Corrupt { path, format: FORMAT, detail: message.into_owned() }
        }
        exr::error::Error::NotSupported(message) => {
            IoError::UnsupportedPixelFormat { path, detail: message.into_owned() }
        }
        exr::error::Error::Aborted => {
            IoError::Corrupt { path, format: FORMAT, detail: "reading was aborted".into() }
        }
    }
}
