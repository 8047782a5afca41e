//! `lscli inpaint` as a user runs it: masks from files and alpha, output formats and bit
//! depths, the JSON report, and exit code 2 with one line for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use linesweep::apps::inpaint::scene::{disc_mask, smooth_image};
use linesweep::io::{PngDepth, Raster, WriteOptions, read_raster, write_raster};

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("inpaint_cli").join(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn lscli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lscli")).arg("inpaint").args(args).output().unwrap()
}

fn write(path: &Path, raster: &Raster, depth: PngDepth) {
    write_raster(path, raster, &WriteOptions { png_depth: depth }).unwrap();
}

/// A 40x30 RGB image and its disc mask as a grey image (1 = unknown).
fn files(d: &Path) -> (PathBuf, PathBuf) {
    let image = smooth_image(40, 30, 3);
    let mask = disc_mask(40, 30, 20.0, 15.0, 8.0);
    let flags = mask.unknown.iter().map(|&u| if u { 1.0 } else { 0.0 }).collect();
    let (ip, mp) = (d.join("image.png"), d.join("mask.png"));
    write(&ip, &image, PngDepth::Eight);
    write(&mp, &Raster::new(40, 30, 1, flags).unwrap(), PngDepth::Eight);
    (ip, mp)
}

fn text(out: &Output) -> (String, String) {
    (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn mask_file_png_out_keeps_the_bit_depth_and_reports_json() {
    let d = dir("mask_file");
    let (image, mask) = files(&d);
    let out_path = d.join("out.png");
    let out = lscli(&[
        image.to_str().unwrap(),
        "--mask",
        mask.to_str().unwrap(),
        "--out",
        out_path.to_str().unwrap(),
        "--cpu",
        "--directions",
        "16",
        "--compare",
        "laplace",
        "--json",
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rmse = report["compare_laplace"]["rmse"].as_f64().unwrap();
    assert!(rmse > 0.0 && rmse < 0.02, "{rmse}");
    assert_eq!(report["sweep"]["swept"]["width"], 18);
    let written = read_raster(&out_path).unwrap();
    assert_eq!((written.width, written.height, written.channels, written.source_bits), (40, 30, 3, Some(8)));
}

#[test]
fn alpha_masks_npy_and_exr_outputs() {
    let d = dir("alpha");
    let rgb = smooth_image(24, 20, 3);
    let hole = disc_mask(24, 20, 12.0, 10.0, 5.0);
    let rgba: Vec<f32> = rgb
        .data
        .chunks_exact(3)
        .zip(&hole.unknown)
        .flat_map(|(p, &u)| [p[0], p[1], p[2], if u { 0.0 } else { 1.0 }])
        .collect();
    let input = d.join("rgba.png");
    write(&input, &Raster::new(24, 20, 4, rgba).unwrap(), PngDepth::Sixteen);
    for name in ["out.npy", "out.exr"] {
        let out_path = d.join(name);
        let out =
            lscli(&[input.to_str().unwrap(), "--out", out_path.to_str().unwrap(), "--method", "laplace"]);
        assert!(out.status.success(), "{}", text(&out).1);
        let r = read_raster(&out_path).unwrap();
        assert_eq!((r.width, r.height, r.channels), (24, 20, 3), "{name}: the alpha became the mask");
        assert!(r.data.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    }
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let d = dir("bad");
    let (image, _) = files(&d);
    let small = d.join("small_mask.png");
    write(&small, &Raster::new(10, 10, 1, vec![1.0; 100]).unwrap(), PngDepth::Eight);
    let all = d.join("all_mask.png");
    write(&all, &Raster::new(40, 30, 1, vec![1.0; 1200]).unwrap(), PngDepth::Eight);
    let image = image.to_str().unwrap();
    let cases: [(Vec<&str>, &str); 5] = [
        (vec![image, "--mask", small.to_str().unwrap(), "--cpu"], "the mask is 10x10 but the image is 40x30"),
        (vec![image, "--mask", all.to_str().unwrap(), "--cpu"], "nothing to diffuse from"),
        (vec![image, "--cpu"], "no alpha"),
        (vec!["--directions", "7", "--cpu"], "must be even"),
        (vec!["--out", "x.jpg", "--cpu"], "x.jpg"),
    ];
    for (args, message) in cases {
        let out = lscli(&args);
        let (_, stderr) = text(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
}
