//! Tests of `linesweep::io`: round trips for every format, hand-made NPY and PFM files, EXR
//! channel selection, errors on bad files (never a panic) and atomic writing.

use std::path::{Path, PathBuf};

use exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, SmallVec, WritableImage,
    f16,
};
use linesweep::io::{
    IoError, PngDepth, Raster, RasterError, RasterFormat, WriteOptions, read_exr_channel, read_raster,
    write_raster,
};

/// A fresh, empty folder for one test, unique to this process and test, removed when dropped.
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Makes the [`Scratch`] folder for the test `name`.
fn scratch(name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("linesweep-io-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test folder");
    Scratch(dir)
}

/// The names of the files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("list the folder")
        .map(|e| e.expect("folder entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// A raster whose samples are all different, with a few special values in float formats.
fn ramp(width: u32, height: u32, channels: u32, special: bool) -> Raster {
    let n = (width * height * channels) as usize;
    let mut data: Vec<f32> = (0..n).map(|i| i as f32 * 0.37 - 5.0).collect();
    if special && n >= 4 {
        data[0] = f32::NAN;
        data[1] = f32::INFINITY;
        data[2] = -0.0;
        data[3] = 1.0e-40; // subnormal
    }
    Raster::new(width, height, channels, data).expect("valid raster")
}

/// Samples in `[0, 1]` (a ramp over the raster), for PNG.
fn unit_ramp(width: u32, height: u32, channels: u32) -> Raster {
    let n = (width * height * channels) as usize;
    let data = (0..n).map(|i| i as f32 / (n - 1).max(1) as f32).collect();
    Raster::new(width, height, channels, data).expect("valid raster")
}

/// Asserts that two rasters have the same sizes and bit-identical samples.
fn assert_bit_identical(a: &Raster, b: &Raster) {
    assert_eq!((a.width, a.height, a.channels), (b.width, b.height, b.channels));
    let bits = |r: &Raster| r.data.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(a), bits(b));
}

/// An NPY file (format version 1.0) with the given header fields and raw data.
fn npy_file(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let fortran = if fortran { "True" } else { "False" };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    bytes
}

/// Writes `bytes` to `dir/name` and reads it back with `read_raster`.
fn read_bytes(dir: &Path, name: &str, bytes: &[u8]) -> Result<Raster, IoError> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write the test file");
    read_raster(&path)
}

/// Writes a one-layer EXR file with the given channels by means of the `exr` crate.
fn write_exr(path: &Path, width: usize, height: usize, channels: Vec<AnyChannel<FlatSamples>>) {
    let layer = Layer::new(
        (width, height),
        LayerAttributes::default(),
        Encoding::UNCOMPRESSED,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    Image::from_layer(layer).write().to_file(path).expect("write the EXR test file");
}

// ---------------------------------------------------------------------------------------
// Raster

#[test]
fn raster_constructors_validate_sizes() {
    assert!(matches!(Raster::new(0, 2, 1, vec![]), Err(RasterError::ZeroSized { width: 0, .. })));
    assert!(matches!(Raster::new(2, 2, 0, vec![]), Err(RasterError::ZeroSized { channels: 0, .. })));
    assert!(matches!(
        Raster::new(2, 2, 3, vec![0.0; 11]),
        Err(RasterError::DataLength { expected: 12, actual: 11, .. })
    ));
    assert!(matches!(Raster::filled(u32::MAX, u32::MAX, u32::MAX, 0.0), Err(RasterError::TooLarge { .. })));
    let mut raster = Raster::filled(3, 2, 2, 0.5).expect("valid");
    assert_eq!(raster.data.len(), 12);
    assert_eq!(raster.source_bits, None);
    raster.data[(3 + 2) * 2 + 1] = 7.0;
    assert_eq!(raster.index(2, 1, 1), Some(11));
    assert_eq!(raster.get(2, 1, 1), Some(7.0));
    assert_eq!(raster.get(3, 0, 0), None);
    assert_eq!(raster.get(0, 2, 0), None);
    assert_eq!(raster.get(0, 0, 2), None);
    raster.source_bits = Some(12);
    assert_eq!(raster.validate(), Err(RasterError::SourceBits(12)));
}

#[test]
fn formats_are_chosen_by_extension_case_insensitively() {
    let cases = [
        ("a.png", RasterFormat::Png),
        ("a.PNG", RasterFormat::Png),
        ("a.jpg", RasterFormat::Jpeg),
        ("dir.x/a.JPEG", RasterFormat::Jpeg),
        ("a.Exr", RasterFormat::Exr),
        ("a.npy", RasterFormat::Npy),
        ("a.pfm", RasterFormat::Pfm),
    ];
    for (name, format) in cases {
        assert_eq!(RasterFormat::from_path(Path::new(name)).ok(), Some(format), "{name}");
    }
    for name in ["a.bmp", "a", "a.png.bak", ".npy"] {
        assert!(
            matches!(RasterFormat::from_path(Path::new(name)), Err(IoError::UnknownExtension { .. })),
            "{name}"
        );
    }
    assert!(RasterFormat::for_writing(Path::new("a.NPY")).is_ok());
    for name in ["a.jpg", "a.pfm", "a.tiff"] {
        let error = RasterFormat::for_writing(Path::new(name)).expect_err(name);
        assert!(matches!(error, IoError::UnknownExtension { .. }), "{name}");
        assert!(error.to_string().contains(".png, .exr, .npy"), "{error}");
    }
}

// ---------------------------------------------------------------------------------------
// NPY

#[test]
fn npy_round_trip_is_exact() {
    let dir = scratch("npy-round-trip");
    for channels in [1, 2, 3, 4, 7] {
        let raster = ramp(5, 3, channels, true);
        let path = dir.join(format!("r{channels}.npy"));
        write_raster(&path, &raster, &WriteOptions::default()).expect("write");
        let back = read_raster(&path).expect("read");
        assert_bit_identical(&raster, &back);
        assert_eq!(back.source_bits, None);

        let bytes = std::fs::read(&path).expect("read bytes");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0, "data is 64-byte aligned");
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).expect("text");
        let shape = if channels == 1 { "(3, 5)".to_string() } else { format!("(3, 5, {channels})") };
        assert!(header.contains(&format!("'shape': {shape}")), "{header}");
        assert!(header.contains("'descr': '<f4'"), "{header}");
        assert!(header.ends_with('\n'));
    }
}

#[test]
fn npy_hand_made_float32_and_float64() {
    let dir = scratch("npy-floats");
    let values = [1.5f32, -2.0, 0.25, 1.0e30, f32::NEG_INFINITY, 3.0];
    let raw: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    let raster = read_bytes(&dir, "f4.npy", &npy_file("<f4", false, "(2, 3)", &raw)).expect("f4");
    assert_eq!((raster.width, raster.height, raster.channels), (3, 2, 1));
    assert_eq!(raster.data, values);
    assert_eq!(raster.get(0, 1, 0), Some(1.0e30));

    let values64 = [0.1f64, 1.0e300, -7.0, 2.5];
    let raw: Vec<u8> = values64.iter().flat_map(|v| v.to_le_bytes()).collect();
    let raster = read_bytes(&dir, "f8.npy", &npy_file("<f8", false, "(1, 4)", &raw)).expect("f8");
    assert_eq!((raster.width, raster.height, raster.channels), (4, 1, 1));
    assert_eq!(raster.data, vec![0.1f32, f32::INFINITY, -7.0, 2.5]);
    assert_eq!(raster.source_bits, None);
}

#[test]
fn npy_hand_made_integers_and_channels() {
    let dir = scratch("npy-ints");
    // uint8, (H, W, C) = (2, 1, 3): pixel (0, 1) channel 2 is the last byte.
    let raw = [0u8, 51, 255, 102, 153, 204];
    let raster = read_bytes(&dir, "u1.npy", &npy_file("|u1", false, "(2, 1, 3)", &raw)).expect("u1");
    assert_eq!((raster.width, raster.height, raster.channels), (1, 2, 3));
    assert_eq!(raster.source_bits, Some(8));
    let expected: Vec<f32> = raw.iter().map(|&v| f32::from(v) / 255.0).collect();
    assert_eq!(raster.data, expected);
    assert_eq!(raster.get(0, 1, 2), Some(204.0 / 255.0));

    let raw: Vec<u8> = [0u16, 65535, 1000, 40000].iter().flat_map(|v| v.to_le_bytes()).collect();
    let raster = read_bytes(&dir, "u2.npy", &npy_file("<u2", false, "(2, 2)", &raw)).expect("u2");
    assert_eq!(raster.source_bits, Some(16));
    assert_eq!(raster.data, vec![0.0, 1.0, 1000.0 / 65535.0, 40000.0 / 65535.0]);

    // Format version 2.0 (u32 header length), double quotes, trailing 'L' of Python 2.
    let header = "{\"descr\": \"<f4\", \"fortran_order\": False, \"shape\": (1L, 2L)}\n";
    let mut bytes = b"\x93NUMPY\x02\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u32).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(&4.0f32.to_le_bytes());
    bytes.extend_from_slice(&5.0f32.to_le_bytes());
    let raster = read_bytes(&dir, "v2.npy", &bytes).expect("v2");
    assert_eq!(raster.data, vec![4.0, 5.0]);
}

#[test]
fn npy_bad_headers_are_typed_errors() {
    let dir = scratch("npy-bad");
    let four = [0u8; 16];
    let fortran = read_bytes(&dir, "f.npy", &npy_file("<f4", true, "(2, 2)", &four));
    assert!(matches!(fortran, Err(IoError::NpyFortranOrder { .. })), "{fortran:?}");
    for descr in [">f4", "<i4", "<f2", "|b1", "<c8"] {
        let result = read_bytes(&dir, "d.npy", &npy_file(descr, false, "(2, 2)", &four));
        assert!(
            matches!(&result, Err(IoError::NpyDtype { dtype, .. }) if dtype == descr),
            "{descr}: {result:?}"
        );
    }
    for shape in ["(4,)", "()", "(1, 1, 2, 2)"] {
        let result = read_bytes(&dir, "s.npy", &npy_file("<f4", false, shape, &four));
        assert!(matches!(result, Err(IoError::NpyShape { .. })), "{shape}: {result:?}");
    }
    let huge = read_bytes(&dir, "h.npy", &npy_file("<f4", false, "(99999999999, 2)", &four));
    assert!(matches!(huge, Err(IoError::NpyShape { .. })), "{huge:?}");
    for shape in ["(0, 3)", "(3, 0)", "(2, 2, 0)"] {
        let result = read_bytes(&dir, "z.npy", &npy_file("<f4", false, shape, &four));
        assert!(matches!(result, Err(IoError::ZeroSized { .. })), "{shape}: {result:?}");
    }
    let short = read_bytes(&dir, "t.npy", &npy_file("<f4", false, "(2, 3)", &[0u8; 20]));
    assert!(matches!(short, Err(IoError::Truncated { .. })), "{short:?}");
    let error = short.expect_err("truncated").to_string();
    assert!(error.contains("t.npy") && error.contains("24"), "{error}");

    for (name, bytes) in [
        ("garbage.npy", b"this is not an npy file at all".to_vec()),
        ("badversion.npy", b"\x93NUMPY\x07\x00\x10\x00{}".to_vec()),
        (
            "notdict.npy",
            npy_file("<f4", false, "(2, 2)", &four)
                .iter()
                .map(|&b| if b == b'{' { b'[' } else { b })
                .collect(),
        ),
        ("nokeys.npy", {
            let mut b = b"\x93NUMPY\x01\x00\x03\x00{}\n".to_vec();
            b.extend_from_slice(&four);
            b
        }),
    ] {
        let result = read_bytes(&dir, name, &bytes);
        assert!(matches!(result, Err(IoError::Corrupt { .. })), "{name}: {result:?}");
    }
    for bytes in [&b""[..], b"\x93NUM", b"\x93NUMPY\x01\x00\x40"] {
        let result = read_bytes(&dir, "short.npy", bytes);
        assert!(matches!(result, Err(IoError::Truncated { .. })), "{bytes:?}: {result:?}");
    }
}

// ---------------------------------------------------------------------------------------
// PFM

/// A PFM file of `width` x `height` pixels whose stored rows (bottom first) are `rows`.
fn pfm_file(magic: &str, width: u32, height: u32, little_endian: bool, stored: &[f32]) -> Vec<u8> {
    let scale = if little_endian { "-1.0" } else { "1.0" };
    let mut bytes = format!("{magic}\n{width} {height}\n{scale}\n").into_bytes();
    for v in stored {
        if little_endian {
            bytes.extend_from_slice(&v.to_le_bytes());
        } else {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
    }
    bytes
}

#[test]
fn pfm_both_byte_orders_and_bottom_up_rows() {
    let dir = scratch("pfm");
    // 2 x 3 grey: stored rows bottom to top.
    let stored = [1.0f32, 2.0, 3.0, 4.0, 5.5, 6.0];
    for little_endian in [true, false] {
        let bytes = pfm_file("Pf", 2, 3, little_endian, &stored);
        let raster = read_bytes(&dir, "g.pfm", &bytes).expect("read Pf");
        assert_eq!((raster.width, raster.height, raster.channels), (2, 3, 1));
        // The first stored row is the bottom row (y = 2); the last stored row is the top.
        assert_eq!(raster.get(0, 0, 0), Some(5.5));
        assert_eq!(raster.get(1, 2, 0), Some(2.0));
        assert_eq!(raster.data, vec![5.5, 6.0, 3.0, 4.0, 1.0, 2.0]);
        assert_eq!(raster.source_bits, None);
    }
    // RGB, 1 x 2, big-endian, with a header that uses spaces instead of newlines.
    let mut bytes = b"PF 1 2 1.5 ".to_vec();
    for v in [0.1f32, 0.2, 0.3, 0.4, 0.5, f32::NAN] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    let raster = read_bytes(&dir, "c.PFM", &bytes).expect("read PF");
    assert_eq!((raster.width, raster.height, raster.channels), (1, 2, 3));
    assert_eq!(&raster.data[..2], &[0.4, 0.5]);
    assert!(raster.data[2].is_nan());
    assert_eq!(&raster.data[3..], &[0.1, 0.2, 0.3]);
}

#[test]
fn pfm_bad_files_are_typed_errors() {
    let dir = scratch("pfm-bad");
    let full = pfm_file("Pf", 2, 2, true, &[1.0, 2.0, 3.0, 4.0]);
    let cut = read_bytes(&dir, "t.pfm", &full[..full.len() - 1]);
    assert!(matches!(cut, Err(IoError::Truncated { .. })), "{cut:?}");
    let header_only = read_bytes(&dir, "h.pfm", b"PF\n4 4");
    assert!(matches!(header_only, Err(IoError::Truncated { .. })), "{header_only:?}");
    let zero = read_bytes(&dir, "z.pfm", b"Pf\n0 4\n-1\n");
    assert!(matches!(zero, Err(IoError::ZeroSized { width: 0, .. })), "{zero:?}");
    for (name, bytes) in [
        ("magic.pfm", &b"P6\n2 2\n255\n............"[..]),
        ("size.pfm", b"Pf\n2 x\n-1\n................"),
        ("negative.pfm", b"Pf\n-2 2\n-1\n................"),
        ("scale.pfm", b"Pf\n2 2\n0\n................"),
        ("nan.pfm", b"Pf\n2 2\nnan\n................"),
        ("binary.pfm", b"\x00\x01\x02\x03\xff\xfe"),
    ] {
        let result = read_bytes(&dir, name, bytes);
        assert!(matches!(result, Err(IoError::Corrupt { .. })), "{name}: {result:?}");
    }
}

// ---------------------------------------------------------------------------------------
// EXR

#[test]
fn exr_round_trip_is_exact_with_named_channels() {
    let dir = scratch("exr-round-trip");
    let cases: [(u32, &[&str]); 6] = [
        (1, &["Y"]),
        (2, &["C0", "C1"]),
        (3, &["R", "G", "B"]),
        (4, &["R", "G", "B", "A"]),
        (5, &["C0", "C1", "C2", "C3", "C4"]),
        (12, &["C0", "C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8", "C9", "C10", "C11"]),
    ];
    for (channels, names) in cases {
        let raster = ramp(7, 5, channels, true);
        let path = dir.join(format!("r{channels}.exr"));
        write_raster(&path, &raster, &WriteOptions::default()).expect("write");
        let back = read_raster(&path).expect("read");
        assert_bit_identical(&raster, &back);
        assert_eq!(back.source_bits, None);

        let image = exr::prelude::read_first_flat_layer_from_file(&path).expect("exr reads it");
        let mut found: Vec<String> = image
            .layer_data
            .channel_data
            .list
            .iter()
            .map(|c| {
                assert!(matches!(c.sample_data, FlatSamples::F32(_)), "float32 samples");
                c.name.to_string()
            })
            .collect();
        let mut wanted: Vec<String> = names.iter().map(|n| n.to_string()).collect();
        found.sort();
        wanted.sort();
        assert_eq!(found, wanted, "{channels} channels");
    }
}

#[test]
fn exr_channels_are_ordered_and_converted() {
    let dir = scratch("exr-order");
    let path = dir.join("mixed.exr");
    let (w, h) = (3, 2);
    let ramp = |offset: f32| (0..w * h).map(|i| i as f32 + offset).collect::<Vec<f32>>();
    write_exr(
        &path,
        w,
        h,
        vec![
            AnyChannel::new("Z", FlatSamples::F32(ramp(100.0))),
            AnyChannel::new("id", FlatSamples::U32((0..6).map(|i| i * 1000).collect())),
            AnyChannel::new(
                "A",
                FlatSamples::F16(ramp(0.0).into_iter().map(|v| f16::from_f32(v / 8.0)).collect()),
            ),
            AnyChannel::new("B", FlatSamples::F16(ramp(0.5).into_iter().map(f16::from_f32).collect())),
            AnyChannel::new("G", FlatSamples::F32(ramp(10.0))),
            AnyChannel::new("R", FlatSamples::F32(ramp(20.0))),
        ],
    );
    let raster = read_raster(&path).expect("read");
    assert_eq!((raster.width, raster.height, raster.channels), (3, 2, 6));
    // Pixel (2, 1) is sample 5 of each channel; order R, G, B, A, Z, id.
    let pixel: Vec<f32> = (0..6).map(|c| raster.get(2, 1, c).expect("inside")).collect();
    assert_eq!(pixel, vec![25.0, 15.0, 5.5, 5.0 / 8.0, 105.0, 5000.0]);
}

#[test]
fn exr_depth_channel_is_chosen_by_name() {
    let dir = scratch("exr-depth");
    let plain = dir.join("rgbz.exr");
    let values = |v: f32| FlatSamples::F32(vec![v; 4]);
    write_exr(
        &plain,
        2,
        2,
        vec![
            AnyChannel::new("R", values(1.0)),
            AnyChannel::new("G", values(2.0)),
            AnyChannel::new("B", values(3.0)),
            AnyChannel::new("Z", values(42.0)),
        ],
    );
    let z = read_exr_channel(&plain, &["Z", "Y", "R"]).expect("Z");
    assert_eq!(z.name, "Z");
    assert_eq!((z.raster.width, z.raster.height, z.raster.channels), (2, 2, 1));
    assert_eq!(z.raster.data, vec![42.0; 4]);
    let g = read_exr_channel(&plain, &["depth", "G", "Z"]).expect("G");
    assert_eq!((g.name.as_str(), g.raster.data[0]), ("G", 2.0));
    let fallback = read_exr_channel(&plain, &["depth"]).expect("fallback");
    assert_eq!((fallback.name.as_str(), fallback.raster.data[0]), ("R", 1.0));
    let no_names = read_exr_channel(&plain, &[]).expect("fallback");
    assert_eq!(no_names.name, "R");

    // Blender-style layered names: a suffix match, but an exact match wins.
    let layered = dir.join("layered.exr");
    write_exr(
        &layered,
        2,
        2,
        vec![
            AnyChannel::new("ViewLayer.Combined.R", values(1.0)),
            AnyChannel::new("ViewLayer.Depth.Z", values(7.0)),
            AnyChannel::new("NotZ", values(9.0)),
        ],
    );
    let z = read_exr_channel(&layered, &["Z"]).expect("suffix");
    assert_eq!((z.name.as_str(), z.raster.data[0]), ("ViewLayer.Depth.Z", 7.0));
    let exact = read_exr_channel(&layered, &["NotZ", "Z"]).expect("exact");
    assert_eq!(exact.name, "NotZ");

    // Also through a file written by `write_raster` (one channel named Y).
    let y_path = dir.join("depth.exr");
    let depth = ramp(4, 3, 1, false);
    write_raster(&y_path, &depth, &WriteOptions::default()).expect("write");
    let y = read_exr_channel(&y_path, &["Z", "Y", "R"]).expect("Y");
    assert_eq!(y.name, "Y");
    assert_bit_identical(&y.raster, &depth);
}

// ---------------------------------------------------------------------------------------
// PNG and JPEG

#[test]
fn png16_round_trip_within_one_step() {
    let dir = scratch("png16");
    for channels in 1..=4 {
        let raster = unit_ramp(9, 4, channels);
        let path = dir.join(format!("r{channels}.png"));
        write_raster(&path, &raster, &WriteOptions::default()).expect("write");
        let back = read_raster(&path).expect("read");
        assert_eq!((back.width, back.height, back.channels), (9, 4, channels));
        assert_eq!(back.source_bits, Some(16));
        for (a, b) in raster.data.iter().zip(&back.data) {
            assert!((a - b).abs() <= 1.0 / 65535.0, "{a} vs {b}");
        }
        let decoded = image::open(&path).expect("image reads it");
        assert_eq!(decoded.color().bytes_per_pixel(), 2 * channels as u8);
    }
}

#[test]
fn png8_round_trip_within_one_step() {
    let dir = scratch("png8");
    let options = WriteOptions { png_depth: PngDepth::Eight };
    for channels in 1..=4 {
        let raster = unit_ramp(6, 5, channels);
        let path = dir.join(format!("r{channels}.Png"));
        write_raster(&path, &raster, &options).expect("write");
        let back = read_raster(&path).expect("read");
        assert_eq!((back.width, back.height, back.channels), (6, 5, channels));
        assert_eq!(back.source_bits, Some(8));
        assert_eq!(WriteOptions::matching(&back), options);
        for (a, b) in raster.data.iter().zip(&back.data) {
            assert!((a - b).abs() <= 1.0 / 255.0, "{a} vs {b}");
        }
    }
    assert_eq!(PngDepth::for_source_bits(Some(16)), PngDepth::Sixteen);
    assert_eq!(PngDepth::for_source_bits(None), PngDepth::Sixteen);
}

#[test]
fn png_clamps_and_zeroes_non_finite_values() {
    let dir = scratch("png-clamp");
    let data = vec![-0.5, 1.5, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.5];
    let raster = Raster::new(3, 2, 1, data).expect("valid");
    let path = dir.join("c.png");
    write_raster(&path, &raster, &WriteOptions::default()).expect("write");
    let back = read_raster(&path).expect("read");
    assert_eq!(&back.data[..5], &[0.0, 1.0, 0.0, 0.0, 0.0]);
    assert!((back.data[5] - 0.5).abs() <= 1.0 / 65535.0);

    let five = ramp(2, 2, 5, false);
    let result = write_raster(dir.join("five.png"), &five, &WriteOptions::default());
    assert!(matches!(result, Err(IoError::UnsupportedPixelFormat { .. })), "{result:?}");
    assert_eq!(listing(&dir), vec!["c.png"]);
}

#[test]
fn jpeg_is_read_as_8_bit() {
    let dir = scratch("jpeg");
    let grey = image::GrayImage::from_pixel(16, 8, image::Luma([128]));
    let grey_path = dir.join("grey.jpg");
    grey.save(&grey_path).expect("save JPEG");
    let raster = read_raster(&grey_path).expect("read grey JPEG");
    assert_eq!((raster.width, raster.height, raster.channels), (16, 8, 1));
    assert_eq!(raster.source_bits, Some(8));
    assert!(raster.data.iter().all(|v| (v - 128.0 / 255.0).abs() <= 2.0 / 255.0));

    let rgb = image::RgbImage::from_pixel(8, 8, image::Rgb([200, 100, 50]));
    let rgb_path = dir.join("rgb.JPEG");
    image::DynamicImage::ImageRgb8(rgb)
        .write_to(&mut std::fs::File::create(&rgb_path).expect("create"), image::ImageFormat::Jpeg)
        .expect("save JPEG");
    let raster = read_raster(&rgb_path).expect("read RGB JPEG");
    assert_eq!(raster.channels, 3);
    let pixel: Vec<f32> = (0..3).map(|c| raster.get(4, 4, c).expect("inside") * 255.0).collect();
    for (got, want) in pixel.iter().zip([200.0, 100.0, 50.0]) {
        assert!((got - want).abs() <= 4.0, "{pixel:?}");
    }
}

// ---------------------------------------------------------------------------------------
// Errors on bad files

#[test]
fn missing_files_and_folders_are_read_errors() {
    let dir = scratch("missing");
    for name in ["a.png", "a.jpg", "a.exr", "a.npy", "a.pfm"] {
        let result = read_raster(dir.join(name));
        assert!(matches!(result, Err(IoError::Read { .. })), "{name}: {result:?}");
        let message = result.expect_err("missing").to_string();
        assert!(message.contains(name), "{message}");
        let folder = dir.join(format!("folder-{name}"));
        std::fs::create_dir(&folder).expect("mkdir");
        let result = read_raster(&folder);
        assert!(matches!(result, Err(IoError::Read { .. })), "{name} folder: {result:?}");
    }
    let result = read_exr_channel(dir.join("none.exr"), &["Z"]);
    assert!(matches!(result, Err(IoError::Read { .. })), "{result:?}");
    let result = read_raster(dir.join("a.bmp"));
    assert!(matches!(result, Err(IoError::UnknownExtension { .. })), "{result:?}");
    let message = result.expect_err("unknown").to_string();
    assert!(message.contains("a.bmp") && message.contains("\"bmp\""), "{message}");
}

#[test]
fn garbage_files_are_corrupt() {
    let dir = scratch("garbage");
    let garbage: Vec<u8> = (0..2000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
    for name in ["g.png", "g.jpg", "g.exr", "g.npy", "g.pfm"] {
        let result = read_bytes(&dir, name, &garbage);
        assert!(matches!(result, Err(IoError::Corrupt { .. })), "{name}: {result:?}");
        assert!(result.expect_err("garbage").to_string().contains(name));
    }
    // A PNG named .exr is not an EXR file.
    let png = dir.join("real.png");
    write_raster(&png, &unit_ramp(2, 2, 1), &WriteOptions::default()).expect("write");
    let bytes = std::fs::read(&png).expect("read");
    let result = read_bytes(&dir, "fake.exr", &bytes);
    assert!(matches!(result, Err(IoError::Corrupt { .. })), "{result:?}");
    let result = read_exr_channel(dir.join("fake.exr"), &["Z"]);
    assert!(matches!(result, Err(IoError::Corrupt { .. })), "{result:?}");
}

#[test]
fn truncated_files_are_truncated_errors() {
    let dir = scratch("truncated");
    let options = WriteOptions::default();
    for name in ["t.png", "t.exr", "t.npy"] {
        let path = dir.join(name);
        write_raster(&path, &unit_ramp(8, 8, 3), &options).expect("write");
        let bytes = std::fs::read(&path).expect("read");
        let result = read_bytes(&dir, name, &bytes[..bytes.len() * 2 / 3]);
        assert!(matches!(result, Err(IoError::Truncated { .. })), "{name}: {result:?}");
    }
}

#[test]
fn every_prefix_and_corruption_fails_cleanly() {
    // Every proper prefix of a valid file is an error (never a panic, never a silent
    // success), and flipped bytes never panic. The one exception: a PNG cut inside its final
    // 12-byte IEND chunk still holds every pixel, and decodes to the same raster.
    let dir = scratch("prefixes");
    let raster = unit_ramp(5, 4, 2);
    let mut files: Vec<(&str, Vec<u8>)> = Vec::new();
    for name in ["p.png", "p.exr", "p.npy"] {
        let path = dir.join(name);
        write_raster(&path, &raster, &WriteOptions::default()).expect("write");
        files.push((name, std::fs::read(&path).expect("read")));
    }
    files.push(("p.pfm", pfm_file("PF", 3, 2, true, &[0.5; 18])));
    for (name, bytes) in &files {
        let whole = read_bytes(&dir, name, bytes).expect("whole file");
        for len in 0..bytes.len() {
            match read_bytes(&dir, name, &bytes[..len]) {
                Ok(raster) if name.ends_with(".png") && len >= bytes.len() - 12 => {
                    assert_eq!(raster, whole, "{name} cut to {len} bytes");
                }
                result => assert!(result.is_err(), "{name} cut to {len} bytes read as {result:?}"),
            }
        }
        let mut state = 0x2545_f491_u32;
        for _ in 0..200 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let mut corrupt = bytes.clone();
            let at = (state >> 8) as usize % corrupt.len();
            corrupt[at] ^= (state >> 24) as u8 | 1;
            let _ = read_bytes(&dir, name, &corrupt);
            let _ = read_exr_channel(dir.join(name), &["Z"]);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Atomic writing

#[test]
fn failed_writes_leave_nothing_behind() {
    let dir = scratch("atomic-fail");
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, b"a file, not a folder").expect("write");
    let raster = ramp(3, 3, 1, false);
    for name in ["out.npy", "out.exr", "out.png"] {
        let target = blocker.join(name);
        let result = write_raster(&target, &raster, &WriteOptions::default());
        assert!(matches!(result, Err(IoError::Write { .. })), "{name}: {result:?}");
        assert!(result.expect_err("fails").to_string().contains(name));
        assert!(!target.exists());
    }
    // A folder in the way of the target: the rename fails, the temporary file is removed.
    std::fs::create_dir(dir.join("taken.npy")).expect("mkdir");
    let result = write_raster(dir.join("taken.npy"), &raster, &WriteOptions::default());
    assert!(matches!(result, Err(IoError::Write { .. })), "{result:?}");
    // Not writable formats and invalid rasters fail before touching the disk.
    for name in ["out.jpg", "out.pfm", "out.txt"] {
        let result = write_raster(dir.join(name), &raster, &WriteOptions::default());
        assert!(matches!(result, Err(IoError::UnknownExtension { .. })), "{name}: {result:?}");
    }
    let mut broken = raster.clone();
    broken.data.pop();
    let result = write_raster(dir.join("broken.npy"), &broken, &WriteOptions::default());
    assert!(
        matches!(result, Err(IoError::InvalidRaster { source: RasterError::DataLength { .. }, .. })),
        "{result:?}"
    );
    assert_eq!(listing(&dir), vec!["blocker", "taken.npy"]);
    assert!(listing(&dir.join("taken.npy")).is_empty());
}

#[test]
fn a_failed_write_keeps_the_old_file() {
    let dir = scratch("atomic-keep");
    let target = dir.join("keep.png");
    let original = unit_ramp(4, 4, 3);
    write_raster(&target, &original, &WriteOptions::default()).expect("write");
    let before = std::fs::read(&target).expect("read");
    let six = ramp(4, 4, 6, false);
    let result = write_raster(&target, &six, &WriteOptions::default());
    assert!(matches!(result, Err(IoError::UnsupportedPixelFormat { .. })), "{result:?}");
    assert_eq!(std::fs::read(&target).expect("read"), before);
    assert_eq!(listing(&dir), vec!["keep.png"]);
}

#[test]
fn writes_create_folders_and_replace_files() {
    let dir = scratch("atomic-ok");
    let target = dir.join("a").join("b").join("deep.npy");
    write_raster(&target, &ramp(2, 2, 1, false), &WriteOptions::default()).expect("write");
    let replacement = ramp(3, 1, 2, true);
    write_raster(&target, &replacement, &WriteOptions::default()).expect("replace");
    assert_bit_identical(&read_raster(&target).expect("read"), &replacement);
    assert_eq!(listing(&dir.join("a").join("b")), vec!["deep.npy"]);
    #[cfg(unix)]
    {
        // The output gets the permissions of a plainly created file, not a private temporary's.
        use std::os::unix::fs::PermissionsExt;
        let plain = dir.join("plain");
        std::fs::write(&plain, b"x").expect("write");
        let mode = |p: &Path| std::fs::metadata(p).expect("stat").permissions().mode() & 0o777;
        assert_eq!(mode(&target), mode(&plain));
    }
}
