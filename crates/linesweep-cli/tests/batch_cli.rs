//! `lscli batch` as a user runs it: a manifest with a failing job (reported, the others still
//! run, exit code 2), inputs read once for two jobs, a mesh's BVH built once for jobs at two
//! resolutions (and dropped when a job rewrites the mesh), a depth map uploaded once for three
//! AO jobs, `--skip-existing` resuming,
//! `--shard` slicing, and one-line exit-2 errors for a bad manifest or shard.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use linesweep::apps::inpaint::scene::{disc_mask, smooth_image};
use linesweep::apps::inside::Mesh;
use linesweep::apps::inside::shapes::Builtin;
use linesweep::io::{PngDepth, Raster, WriteOptions, write_raster};
use serde_json::{Value, json};

fn dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("batch_cli").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn lscli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lscli")).args(args).output().unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A 32x24 RGB image and its disc mask (1 = unknown) as PNG files in `d`.
fn image_and_mask(d: &Path) {
    let options = WriteOptions { png_depth: PngDepth::Eight };
    write_raster(d.join("image.png"), &smooth_image(32, 24, 3), &options).unwrap();
    let mask = disc_mask(32, 24, 16.0, 12.0, 6.0);
    let flags = mask.unknown.iter().map(|&u| if u { 1.0 } else { 0.0 }).collect();
    write_raster(d.join("mask.png"), &Raster::new(32, 24, 1, flags).unwrap(), &options).unwrap();
}

/// Four cheap jobs (the CPU reference executor): two inpaintings of one image, one AO of the
/// built-in scene, and one job whose input file is missing.
fn manifest(d: &Path) -> PathBuf {
    image_and_mask(d);
    let files = json!({ "input": "image.png", "mask": "mask.png" });
    let jobs = json!([
        { "name": "two-sided", "app": "inpaint", "inputs": files, "params": { "directions": 8, "cpu": true }, "out": "out/two_sided.png" },
        { "name": "missing", "app": "inpaint", "inputs": { "input": "nowhere.png" }, "params": { "cpu": true }, "out": "out/missing.png" },
        { "name": "uniform", "app": "inpaint", "inputs": files, "params": { "directions": 8, "weight": "uniform", "cpu": true }, "out": "out/uniform.npy" },
        { "name": "ao", "app": "ao", "params": { "scene": "24x16", "directions": 4, "cpu": true, "falloff": 100 }, "out": "out/ao.exr" },
    ]);
    let path = d.join("manifest.json");
    std::fs::write(&path, serde_json::to_string_pretty(&jobs).unwrap()).unwrap();
    path
}

fn report(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn statuses(report: &Value) -> Vec<(u64, String)> {
    report["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| (j["index"].as_u64().unwrap(), j["status"].as_str().unwrap().to_owned()))
        .collect()
}

#[test]
fn a_failing_job_is_reported_and_the_others_still_run() {
    let d = dir("failing");
    let m = manifest(&d);
    let jobs_report = d.join("jobs.json");
    let out = lscli(&["batch", m.to_str().unwrap(), "--jobs-report", jobs_report.to_str().unwrap()]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "a missing input is bad input: {err}");
    assert_eq!(err.trim().lines().filter(|l| l.starts_with("lscli:")).count(), 1, "{err}");
    assert!(err.contains("1 of 4 jobs failed") && err.contains("nowhere.png"), "{err}");
    let r = report(&jobs_report);
    let want = [(0, "ok"), (1, "failed"), (2, "ok"), (3, "ok")];
    assert_eq!(statuses(&r), want.map(|(i, s)| (i, s.to_owned())));
    assert_eq!(r["summary"]["ok"], 3);
    assert_eq!(r["summary"]["failed"], 1);
    let missing = &r["jobs"][1];
    assert_eq!(missing["exit_code"], 2);
    assert!(missing["error"].as_str().unwrap().contains("nowhere.png"), "{missing}");
    for (job, file) in [(0, "two_sided.png"), (2, "uniform.npy"), (3, "ao.exr")] {
        assert!(d.join("out").join(file).is_file(), "job {job} wrote {file}");
        let j = &r["jobs"][job];
        assert!(j["wall_ms"].as_f64().unwrap() > 0.0);
        assert_eq!(j["outputs"][0].as_str().unwrap(), d.join("out").join(file).to_str().unwrap());
        assert_eq!(j["report"]["output"], j["outputs"][0], "the job's own report names its output");
    }
    assert!(!d.join("out/missing.png").exists());
    assert_eq!(r["jobs"][2]["parameters"]["weight"], "uniform");
    assert_eq!(r["jobs"][2]["parameters"]["spacing"], 1, "defaults of the subcommand fill the rest");
    let cached = r["jobs"][2]["cached_inputs"].as_array().unwrap();
    assert_eq!(cached.len(), 2, "the second inpainting reuses the decoded image and mask: {cached:?}");
    assert_eq!(r["jobs"][0]["cached_inputs"].as_array().unwrap().len(), 0);
    let leftovers: Vec<_> = std::fs::read_dir(d.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary files left: {leftovers:?}");
}

#[test]
fn skip_existing_resumes_where_the_batch_stopped() {
    let d = dir("skip");
    let m = manifest(&d);
    let jobs_report = d.join("jobs.json");
    let run = |extra: &[&str]| {
        let mut args =
            vec!["batch", m.to_str().unwrap(), "--jobs-report", jobs_report.to_str().unwrap(), "-q"];
        args.extend(extra);
        let out = lscli(&args);
        assert!(out.stdout.is_empty(), "-q prints nothing");
        (out.status.code(), report(&jobs_report))
    };
    let (code, _) = run(&[]);
    assert_eq!(code, Some(2));
    std::fs::remove_file(d.join("out/uniform.npy")).unwrap();
    let (code, r) = run(&["--skip-existing"]);
    assert_eq!(code, Some(2), "the missing input still fails");
    let want = [(0, "skipped"), (1, "failed"), (2, "ok"), (3, "skipped")];
    assert_eq!(statuses(&r), want.map(|(i, s)| (i, s.to_owned())));
    assert!(d.join("out/uniform.npy").is_file(), "the removed output was written again");
    assert_eq!(r["summary"]["skipped"], 2);
}

#[test]
fn shards_are_disjoint_and_cover_the_manifest() {
    let d = dir("shard");
    let m = manifest(&d);
    let mut seen = Vec::new();
    for shard in ["0/3", "1/3", "2/3"] {
        let out = lscli(&["batch", m.to_str().unwrap(), "--shard", shard, "--json"]);
        let r: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(r["shard"], shard);
        assert_eq!(r["manifest_jobs"], 4);
        let indices: Vec<u64> = statuses(&r).into_iter().map(|(i, _)| i).collect();
        let i: u64 = shard[..1].parse().unwrap();
        assert!(indices.iter().all(|&k| k % 3 == i), "{shard}: {indices:?}");
        // Shard 1/3 holds job 1 (missing input): exit 2; the others succeed.
        assert_eq!(out.status.code(), Some(if i == 1 { 2 } else { 0 }), "{shard}: {}", stderr(&out));
        seen.extend(indices);
    }
    seen.sort();
    assert_eq!(seen, [0, 1, 2, 3]);
}

#[test]
fn a_bad_manifest_or_shard_exits_2_with_one_line() {
    let d = dir("bad");
    let not_json = d.join("not_json.json");
    std::fs::write(&not_json, "{ jobs: ").unwrap();
    let not_list = d.join("not_list.json");
    std::fs::write(&not_list, r#"{ "jobs": 3 }"#).unwrap();
    let good = manifest(&d);
    let cases: [(Vec<&str>, &str); 5] = [
        (vec!["batch", not_json.to_str().unwrap()], "not JSON"),
        (vec!["batch", not_list.to_str().unwrap()], "list of jobs"),
        (vec!["batch", "no/such/manifest.json"], "cannot read the manifest"),
        (vec!["batch", good.to_str().unwrap(), "--shard", "3/3"], "0 <= I < N"),
        (vec!["batch", good.to_str().unwrap(), "--shard", "x"], "I/N"),
    ];
    for (args, message) in cases {
        let out = lscli(&args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
    }
}

#[test]
fn json_is_available_on_every_subcommand() {
    for sub in ["info", "ao", "inpaint", "inside", "bench", "demo", "batch"] {
        let out = lscli(&[sub, "--help"]);
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{sub} --help");
        assert!(help.contains("--json"), "{sub} has --json");
        assert!(help.contains("--quiet") && help.contains("--verbose"), "{sub} has -q/-v");
    }
}

fn example(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples").join(path)
}

/// Runs shards 0..4 with `run(shard)` and checks their jobs reports cover the manifest once.
fn check_four_shards(d: &Path, run: impl Fn(usize) -> Output) {
    let mut seen = Vec::new();
    for shard in 0..4 {
        let out = run(shard);
        assert_eq!(
            out.status.code(),
            Some(if shard == 1 { 2 } else { 0 }),
            "shard {shard}: {}",
            stderr(&out)
        );
        let found: Vec<PathBuf> = std::fs::read_dir(d.join("reports"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().ends_with(&format!("-{shard}.json")))
            .collect();
        assert_eq!(found.len(), 1, "shard {shard} wrote one jobs report: {found:?}");
        let r = report(&found[0]);
        assert_eq!(r["shard"], format!("{shard}/4"));
        seen.extend(statuses(&r).into_iter().map(|(i, _)| i));
    }
    seen.sort();
    assert_eq!(seen, [0, 1, 2, 3]);
}

#[test]
fn the_slurm_array_script_runs_every_shard() {
    let d = dir("slurm");
    let m = manifest(&d);
    check_four_shards(&d, |shard| {
        Command::new("bash")
            .arg(example("slurm/batch_array.sbatch"))
            .arg(&m)
            .env("SLURM_ARRAY_TASK_COUNT", "4")
            .env("SLURM_ARRAY_TASK_ID", shard.to_string())
            .env("SLURM_ARRAY_JOB_ID", "42")
            .env("LSCLI", env!("CARGO_BIN_EXE_lscli"))
            .env("REPORTS", d.join("reports"))
            .output()
            .unwrap()
    });
}

#[test]
fn the_kubernetes_indexed_job_command_runs_every_shard() {
    let yaml = std::fs::read_to_string(example("kubernetes/batch-indexed-job.yaml")).unwrap();
    assert!(yaml.contains("completionMode: Indexed") && yaml.contains("completions: 4"));
    let lines: Vec<&str> = yaml.lines().map(str::trim).collect();
    let start = lines.iter().position(|l| *l == "- >-").unwrap() + 1;
    let end = lines.iter().position(|l| l.starts_with("resources:")).unwrap();
    let command = lines[start..end].join(" ");
    assert!(command.contains("--shard \"$JOB_COMPLETION_INDEX/4\""), "{command}");
    let d = dir("kubernetes");
    let m = manifest(&d);
    let command = command
        .replace("/data/manifest.json", m.to_str().unwrap())
        .replace("/data/reports", d.join("reports").to_str().unwrap())
        .replace("exec lscli", &format!("exec {}", env!("CARGO_BIN_EXE_lscli")));
    check_four_shards(&d, |shard| {
        Command::new("sh")
            .args(["-c", &command])
            .env("JOB_COMPLETION_INDEX", shard.to_string())
            .output()
            .unwrap()
    });
}

#[test]
fn the_example_manifest_runs_as_is() {
    let d = dir("example");
    let jobs_report = d.join("jobs.json");
    let out = lscli(&[
        "batch",
        example("batch/manifest.json").to_str().unwrap(),
        "--out-dir",
        d.to_str().unwrap(),
        "--jobs-report",
        jobs_report.to_str().unwrap(),
    ]);
    let err = stderr(&out);
    if !out.status.success()
        && !std::env::var("CI").is_ok_and(|v| v == "true")
        && err.contains("no GPU adapter")
    {
        eprintln!("skipping: {err}");
        return;
    }
    assert!(out.status.success(), "{err}");
    let r = report(&jobs_report);
    assert_eq!(r["summary"]["ok"], r["manifest_jobs"]);
    for job in r["jobs"].as_array().unwrap() {
        for path in job["outputs"].as_array().unwrap() {
            let path = Path::new(path.as_str().unwrap());
            assert!(path.starts_with(&d) && path.is_file(), "{path:?}");
        }
    }
    let rmse = |job: usize, key: &str| r["jobs"][job]["report"][key]["rmse"].as_f64().unwrap();
    assert!(rmse(0, "compare_brute") < 0.02, "AO against the brute force");
    assert!(rmse(2, "compare_laplace") < 0.02, "built-in inpainting against the Laplace solve");
    assert_eq!(
        r["jobs"][4]["cached_inputs"].as_array().unwrap().len(),
        2,
        "rings.png and its mask read once"
    );
    assert!(r["jobs"][5]["report"]["compare"]["agreement"].as_f64().unwrap() > 0.999);
}

#[test]
fn oversized_parameters_fail_their_job_not_the_process() {
    let d = dir("oversized");
    let jobs = json!([
        { "app": "ao", "params": { "scene": "100000x100000", "cpu": true } },
        { "app": "ao", "params": { "scene": "8x8", "directions": 100_000_000, "cpu": true } },
        { "app": "ao", "params": { "scene": "8x8", "compare-brute": 1_000_000_000u64, "cpu": true } },
        { "app": "inpaint", "params": { "scene": "8x8", "directions": 1_000_000_000u64, "cpu": true } },
        { "app": "inside", "params": { "resolution": 2000, "cpu": true } },
        { "app": "inside", "params": { "resolution": "4096,4096,4096", "cpu": true } },
    ]);
    let m = d.join("manifest.json");
    std::fs::write(&m, jobs.to_string()).unwrap();
    let out = lscli(&["batch", m.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    for job in r["jobs"].as_array().unwrap() {
        assert_eq!(job["status"], "failed", "{job}");
        assert_eq!(job["exit_code"], 2, "{job}");
        assert!(job["error"].as_str().unwrap().contains("more than"), "{job}");
    }
}

/// `mesh` as OBJ text at `path`.
fn write_obj(path: &Path, mesh: &Mesh) {
    let mut text = String::new();
    for p in &mesh.positions {
        text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in &mesh.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, text).unwrap();
}

fn run_manifest(d: &Path, jobs: &Value) -> Output {
    let m = d.join("manifest.json");
    std::fs::write(&m, jobs.to_string()).unwrap();
    lscli(&["batch", m.to_str().unwrap(), "--json"])
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array().unwrap().iter().map(|s| s.as_str().unwrap().to_owned()).collect()
}

#[test]
fn jobs_on_one_mesh_build_its_bvh_once_and_vote_as_separate_runs() {
    let d = dir("reuse");
    let obj = d.join("torus.obj");
    write_obj(&obj, &Builtin::Torus.mesh());
    let cases = [("r24", 24, 16), ("r32", 32, 16), ("r32_d8", 32, 8)];
    let jobs: Vec<Value> = cases
        .iter()
        .map(|(name, n, directions)| {
            json!({ "name": name, "app": "inside", "inputs": { "input": "torus.obj" },
                    "params": { "resolution": n, "directions": directions }, "out": format!("{name}.npy") })
        })
        .collect();
    let out = run_manifest(&d, &Value::Array(jobs));
    let err = stderr(&out);
    if !out.status.success()
        && !std::env::var("CI").is_ok_and(|v| v == "true")
        && err.contains("no GPU adapter")
    {
        eprintln!("skipping: {err}");
        return;
    }
    assert!(out.status.success(), "{err}");
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    let canonical = std::fs::canonicalize(&obj).unwrap().display().to_string();
    let reused = |job: usize| strings(&r["jobs"][job]["reused"]);
    let built = |job: usize| r["jobs"][job]["report"]["bvh_build_ms"].as_f64().unwrap();
    assert!(reused(0).is_empty() && built(0) > 0.0, "{}", r["jobs"][0]);
    assert_eq!(reused(1), [format!("bvh:{canonical}")], "a new grid maps the same BVH");
    assert_eq!(built(1), 0.0);
    assert_eq!(
        reused(2),
        ["bvh", "grid-bvh", "gpu-triangles", "line-kernel"].map(|w| format!("{w}:{canonical}")),
        "the same grid keeps its cell BVH, its triangles on the device and its compiled kernel"
    );
    assert_eq!(built(2), 0.0);
    for job in 0..3 {
        assert!(strings(&r["jobs"][job]["cached_inputs"]).is_empty(), "the OBJ is read only once");
    }
    for (name, n, directions) in cases {
        let alone = d.join(format!("{name}_alone.npy"));
        let (n, directions) = (n.to_string(), directions.to_string());
        let out = lscli(&[
            "inside",
            obj.to_str().unwrap(),
            "--resolution",
            &n,
            "--directions",
            &directions,
            "--out",
            alone.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let batch = std::fs::read(d.join(format!("{name}.npy"))).unwrap();
        assert!(batch == std::fs::read(&alone).unwrap(), "{name}: the batch's votes differ from a run alone");
    }
}

#[test]
fn a_job_that_rewrites_the_mesh_makes_later_jobs_read_it_again() {
    let d = dir("rewrite");
    // tobj reads OBJ text whatever the file is called; the AO job then writes an NPY over it.
    write_obj(&d.join("mesh.npy"), &Builtin::BoxWithHole.mesh());
    let inside = |out: &str| json!({ "app": "inside", "inputs": { "input": "mesh.npy" }, "params": { "resolution": 12, "cpu": true }, "out": out });
    let rewrite =
        json!({ "app": "ao", "params": { "scene": "8x8", "directions": 4, "cpu": true }, "out": "mesh.npy" });
    let kept = run_manifest(&d, &json!([inside("a.npy"), inside("b.npy")]));
    let r: Value = serde_json::from_slice(&kept.stdout).unwrap();
    assert!(kept.status.success(), "{}", stderr(&kept));
    let canonical = std::fs::canonicalize(d.join("mesh.npy")).unwrap().display().to_string();
    assert!(strings(&r["jobs"][1]["reused"]).contains(&format!("bvh:{canonical}")), "{}", r["jobs"][1]);
    let out = run_manifest(&d, &json!([inside("a.npy"), rewrite, inside("c.npy")]));
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(statuses(&r), [(0, "ok"), (1, "ok"), (2, "failed")].map(|(i, s)| (i, s.to_owned())));
    let job = &r["jobs"][2];
    assert!(strings(&job["reused"]).is_empty(), "{job}");
    assert!(job["error"].as_str().unwrap().contains("mesh.npy"), "the rewritten file was read: {job}");
}

/// Runs `jobs` in `d` (skipped without an adapter outside CI) and checks that the first job
/// uploads `file` and every later one reuses it as `what:PATH`; the jobs report.
fn run_reusing(d: &Path, jobs: Vec<Value>, file: &str, what: &str) -> Option<Value> {
    let out = run_manifest(d, &Value::Array(jobs));
    let err = stderr(&out);
    if !out.status.success()
        && !std::env::var("CI").is_ok_and(|v| v == "true")
        && err.contains("no GPU adapter")
    {
        eprintln!("skipping: {err}");
        return None;
    }
    assert!(out.status.success(), "{err}");
    let r: Value = serde_json::from_slice(&out.stdout).unwrap();
    let canonical = std::fs::canonicalize(d.join(file)).unwrap().display().to_string();
    let jobs = r["jobs"].as_array().unwrap();
    assert!(strings(&jobs[0]["reused"]).is_empty(), "{}", jobs[0]);
    for job in &jobs[1..] {
        assert_eq!(strings(&job["reused"]), [format!("{what}:{canonical}")], "{job}");
    }
    Some(r)
}

/// The f32 values of an NPY output.
fn npy_values(path: &Path) -> Vec<f32> {
    linesweep::io::read_raster(path).unwrap().data
}

#[test]
fn jobs_on_one_depth_map_upload_it_once_and_match_separate_runs() {
    let d = dir("depth-reuse");
    let depth = linesweep::apps::ao::scene::builtin_scene(48, 32);
    write_raster(
        d.join("depth.npy"),
        &Raster::new(48, 32, 1, depth.depth).unwrap(),
        &WriteOptions::default(),
    )
    .unwrap();
    let cases = [("integral", "integral", 8), ("largest", "largest", 8), ("d16", "integral", 16)];
    let jobs: Vec<Value> = cases
        .iter()
        .map(|(name, estimator, directions)| {
            json!({ "name": name, "app": "ao", "inputs": { "input": "depth.npy" },
                    "params": { "estimator": estimator, "directions": directions }, "out": format!("{name}.npy") })
        })
        .collect();
    if run_reusing(&d, jobs, "depth.npy", "gpu-depth").is_none() {
        return;
    }
    for (name, estimator, directions) in cases {
        let alone = d.join(format!("{name}_alone.npy"));
        let directions = directions.to_string();
        let depth = d.join("depth.npy");
        let args = ["ao", depth.to_str().unwrap(), "--estimator", estimator, "--directions", &directions];
        let out = lscli(&[&args[..], &["--out", alone.to_str().unwrap()]].concat());
        assert!(out.status.success(), "{}", stderr(&out));
        // Direct accumulation adds with float atomics in no fixed order: equal to rounding.
        let (batch, alone) = (npy_values(&d.join(format!("{name}.npy"))), npy_values(&alone));
        let worst = batch.iter().zip(&alone).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(
            batch.len() == alone.len() && worst < 1e-6,
            "{name}: the batch's AO differs from a run alone by {worst}"
        );
    }
}

#[test]
fn jobs_on_one_image_and_mask_upload_them_once_and_match_separate_runs() {
    let d = dir("inpaint-reuse");
    image_and_mask(&d);
    let files = json!({ "input": "image.png", "mask": "mask.png" });
    let cases = [("two-sided", "two-sided", 8), ("uniform", "uniform", 8), ("d16", "two-sided", 16)];
    let jobs: Vec<Value> = cases
        .iter()
        .map(|(name, weight, directions)| {
            json!({ "name": name, "app": "inpaint", "inputs": files,
                    "params": { "weight": weight, "directions": directions }, "out": format!("{name}.npy") })
        })
        .collect();
    if run_reusing(&d, jobs, "image.png", "gpu-inputs").is_none() {
        return;
    }
    let (image, mask) = (d.join("image.png"), d.join("mask.png"));
    for (name, weight, directions) in cases {
        let alone = d.join(format!("{name}_alone.npy"));
        let directions = directions.to_string();
        let files = ["inpaint", image.to_str().unwrap(), "--mask", mask.to_str().unwrap()];
        let options = ["--weight", weight, "--directions", &directions, "--out", alone.to_str().unwrap()];
        let out = lscli(&[&files[..], &options[..]].concat());
        assert!(out.status.success(), "{}", stderr(&out));
        let (batch, alone) = (npy_values(&d.join(format!("{name}.npy"))), npy_values(&alone));
        assert!(batch == alone, "{name}: the batch's inpainting differs from a run alone");
    }
}
