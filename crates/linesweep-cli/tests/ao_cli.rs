//! `lscli ao --adapters`: the sweep spread over several devices (two devices of one adapter
//! here) gives the one-device result, and bad specs or combinations fail with one line.
//! `lscli ao --normals`: normal maps from files or derived from the depth, and bad ones.
//! `lscli ao --json`: the report names the occluder stack the sweep ran with.

use std::path::Path;
use std::process::Command;

use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{Camera, normals_from_depth};
use linesweep::io::{Raster, WriteOptions, write_raster};

fn lscli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lscli")).arg("ao").args(args).output().unwrap()
}

fn report(args: &[&str]) -> serde_json::Value {
    let run = lscli(args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    serde_json::from_slice(&run.stdout).unwrap()
}

#[test]
fn adapters_spread_the_sweep_and_match_one_device() {
    let one = report(&["--scene", "80x48", "--directions", "8", "--json"]);
    let two = report(&["--scene", "80x48", "--directions", "8", "--adapters", "2", "--json"]);
    assert_eq!(two["run"]["devices"], 2);
    assert_eq!(one["run"]["devices"], 1);
    let (a, b) = (one["mean_obscurance"].as_f64().unwrap(), two["mean_obscurance"].as_f64().unwrap());
    assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    for (args, code) in [
        (vec!["--scene", "16x16", "--adapters", "0"], 2),
        (vec!["--scene", "16x16", "--adapters", "2", "--cpu"], 2),
        (vec!["--scene", "16x16", "--adapters", "2", "--method", "brute"], 2),
    ] {
        let run = lscli(&args);
        assert_eq!(run.status.code(), Some(code), "{args:?}");
        let stderr = String::from_utf8_lossy(&run.stderr);
        let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("lscli:")).collect();
        assert_eq!(lines.len(), 1, "{args:?}: {stderr}");
    }
}

#[test]
fn the_report_names_the_stack_the_sweep_ran_with() {
    // Without falloff the stack holds the longest ray: 80 samples, so 128 entries.
    let gpu = report(&["--scene", "80x48", "--directions", "4", "--falloff", "inf", "--json"]);
    assert_eq!(gpu["stack"]["capacity"], 128);
    assert!(
        ["private", "workgroup", "storage"].contains(&gpu["stack"]["memory"].as_str().unwrap()),
        "{}",
        gpu["stack"]
    );
    let cpu = report(&["--scene", "80x48", "--directions", "4", "--cpu", "--json"]);
    assert_eq!(cpu["stack"]["capacity"], 128);
    assert!(cpu["stack"]["memory"].is_null());
    let brute = report(&["--scene", "24x16", "--method", "brute", "--brute-azimuths", "4", "--json"]);
    assert!(brute["stack"].is_null());
}

#[test]
fn timed_frames_report_each_frame_and_match_the_run() {
    let r = report(&["--scene", "80x48", "--directions", "8", "--time-frames", "3", "--json"]);
    let frames = &r["frames"];
    let times = frames["frames_ms"].as_array().unwrap();
    assert_eq!(times.len(), 3, "{frames}");
    assert!(times.iter().all(|t| t.as_f64().unwrap() > 0.0), "{frames}");
    let (median, min) = (frames["median_ms"].as_f64().unwrap(), frames["min_ms"].as_f64().unwrap());
    assert!(min > 0.0 && min <= median, "{frames}");
    assert!(["timestamps", "wall"].contains(&frames["timing"].as_str().unwrap()), "{frames}");
    assert!(frames["max_diff_vs_run"].as_f64().unwrap() <= 1e-5, "{frames}");
    assert!(report(&["--scene", "24x16", "--json"])["frames"].is_null());
    for extra in [&["2", "--cpu"][..], &["2", "--derive-normals"], &["2", "--method", "brute"], &["0"]] {
        let args = [&["--scene", "24x16", "--time-frames"][..], extra].concat();
        fails_with_one_line(&args, 2);
    }
}

/// Exactly one `lscli:` line on stderr and exit code `code`.
fn fails_with_one_line(args: &[&str], code: i32) -> String {
    let run = lscli(args);
    assert_eq!(run.status.code(), Some(code), "{args:?}");
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("lscli:")).collect();
    assert_eq!(lines.len(), 1, "{args:?}: {stderr}");
    stderr
}

#[test]
fn normals_from_a_file_equal_the_derived_ones_and_bad_maps_exit_2() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("ao_cli_normals");
    std::fs::create_dir_all(&dir).unwrap();
    let normals =
        normals_from_depth(&builtin_scene(64, 48), Camera::Ortho { pixel_size: 1.0 }, f32::NEG_INFINITY);
    let exr = dir.join("normals.exr");
    write_raster(&exr, &normals.to_raster(), &WriteOptions::default()).unwrap();
    let exr = exr.to_str().unwrap();
    let base = ["--scene", "64x48", "--directions", "8", "--cpu", "--json"];
    let run = |extra: &[&str]| report(&[&base[..], extra].concat());
    let plain = run(&[]);
    let derived = run(&["--derive-normals"]);
    let from_file = run(&["--normals", exr]);
    assert_eq!(from_file["parameters"]["normals"], serde_json::json!([64, 48]));
    assert!(plain["parameters"]["normals"].is_null());
    let mean = |r: &serde_json::Value| r["mean_obscurance"].as_f64().unwrap();
    assert!((mean(&derived) - mean(&from_file)).abs() < 1e-6, "{} vs {}", mean(&derived), mean(&from_file));
    assert!((mean(&plain) - mean(&derived)).abs() > 1e-3, "the normals change the result");
    // A 16-bit PNG holds n * 0.5 + 0.5.
    let mut encoded = normals.to_raster();
    encoded.data.iter_mut().for_each(|v| *v = *v * 0.5 + 0.5);
    let png = dir.join("normals.png");
    write_raster(&png, &encoded, &WriteOptions::default()).unwrap();
    let from_png = run(&["--normals", png.to_str().unwrap()]);
    assert!((mean(&from_png) - mean(&from_file)).abs() < 1e-4, "{} vs {}", mean(&from_png), mean(&from_file));

    let small = dir.join("small.exr");
    write_raster(&small, &Raster::filled(8, 8, 3, 0.5).unwrap(), &WriteOptions::default()).unwrap();
    let grey = dir.join("grey.exr");
    write_raster(&grey, &Raster::filled(64, 48, 1, 1.0).unwrap(), &WriteOptions::default()).unwrap();
    let mut down = normals.to_raster();
    down.data[3 * (10 * 64 + 20) + 2] = -1.0;
    let downward = dir.join("downward.exr");
    write_raster(&downward, &down, &WriteOptions::default()).unwrap();
    for (extra, needle) in [
        (vec!["--normals", "missing.exr"], "missing.exr"),
        (vec!["--normals", small.to_str().unwrap()], "8x8"),
        (vec!["--normals", grey.to_str().unwrap()], "3 channels"),
        (vec!["--normals", downward.to_str().unwrap()], "pixel (20, 10)"),
        (vec!["--normals", exr, "--derive-normals"], "--derive-normals"),
        (vec!["--normals", exr, "--estimator", "horizon"], "normal map"),
        (vec!["--derive-normals", "--env", exr], "--env"),
    ] {
        let stderr = fails_with_one_line(&[&base[..], &extra].concat(), 2);
        assert!(stderr.contains(needle), "{extra:?}: {stderr}");
    }
}
