//! `lscli bench` as the lead runs it on a device: JSON and PNG chart per app in --out, the
//! adapter named, the chart drawn again from the JSON alone (`--chart-from`), and exit 2 for
//! bad flags before anything is measured.

use std::path::Path;
use std::process::Command;

use linesweep::io::read_raster;

fn lscli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_lscli")).arg("bench").args(args).output().unwrap()
}

#[test]
fn every_app_writes_json_and_a_chart_naming_the_device() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench_cli");
    let _ = std::fs::remove_dir_all(&out);
    let run = lscli(&[
        "--out",
        out.to_str().unwrap(),
        "--runs",
        "1",
        "--ao-sizes",
        "48x32",
        "--ao-directions",
        "4",
        "--ao-brute",
        "4",
        "--ao-reference",
        "16",
        "--inpaint-sizes",
        "40x30",
        "--inpaint-directions",
        "4,8",
        "--inside-meshes",
        "box-with-hole",
        "--inside-resolutions",
        "16",
        "--inside-directions",
        "4",
        "--json",
    ]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    if std::env::var("CI").is_ok_and(|v| v == "true") || run.status.success() {
        assert!(run.status.success(), "{stderr}");
    } else {
        eprintln!("skipping: no GPU adapter ({stderr})");
        return;
    }
    let all: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    for app in ["ao", "inpaint", "inside"] {
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join(format!("{app}_bench.json"))).unwrap())
                .unwrap();
        assert_eq!(report, all[app], "{app}: the printed and the written report agree");
        assert!(!report["device"].as_str().unwrap().is_empty(), "{app} names the device");
        assert!(!report["rows"].as_array().unwrap().is_empty(), "{app} has rows");
        let chart = read_raster(out.join(format!("{app}_bench.png"))).unwrap();
        assert_eq!((chart.width, chart.height, chart.channels), (1100, 700, 3));
        assert!(chart.data.iter().any(|&v| v < 0.5), "{app}: something is drawn");
        // The chart drawn again from the saved report is the same picture.
        let again = out.join("again");
        let json = out.join(format!("{app}_bench.json"));
        let redraw = lscli(&[app, "--chart-from", json.to_str().unwrap(), "--out", again.to_str().unwrap()]);
        assert!(redraw.status.success(), "{app}: {}", String::from_utf8_lossy(&redraw.stderr));
        let png = |dir: &Path| std::fs::read(dir.join(format!("{app}_bench.png"))).unwrap();
        assert!(png(&out) == png(&again), "{app}: the redrawn chart differs");
    }
    // A report of another app is refused in one line.
    let ao_json = out.join("ao_bench.json");
    let wrong = lscli(&["inside", "--chart-from", ao_json.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&wrong.stderr);
    assert_eq!(wrong.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("is not a report of `lscli bench inside`") && stderr.lines().count() == 1,
        "{stderr}"
    );
    let inpaint = &all["inpaint"]["rows"];
    assert_eq!(inpaint[0]["method"], "laplace");
    assert_eq!(inpaint.as_array().unwrap().len(), 1 + 2 * 3, "solve + 2 direction counts x 3 weights");
    assert!(all["inside"]["rows"][0]["agreement"].as_f64().unwrap() > 0.99);
}

#[test]
fn bad_flags_exit_2_before_measuring() {
    for (args, message) in [
        (vec!["--ao-sizes", "12"], "--ao-sizes"),
        (vec!["inpaint", "--inpaint-directions", "0"], "--inpaint-directions"),
        (vec!["inside", "--inside-meshes", "teapot"], "teapot"),
        (vec!["--runs", "0"], "--runs"),
        (vec!["--chart-from", "ao_bench.json"], "--chart-from needs the APP"),
    ] {
        let run = lscli(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
}
