//! `lscli batch`: the jobs of a manifest on one device, with a jobs report.

use std::io::IsTerminal;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use clap::Args;
use std::sync::{Arc, Mutex};

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use serde_json::Value;

use crate::Failure;
use crate::args::Verbosity;
use crate::manifest::{Entry, parse_manifest};
use crate::output::write_atomically;
use crate::session::Session;

/// The manifest format, shown after `lscli batch --help`.
pub(crate) const MANIFEST_HELP: &str = r#"Manifest: a JSON list of jobs (or { "jobs": [...] }). Each job names its app and holds the
flags of `lscli APP` under their own names: input files in "inputs", output files in "out"
(a path for the main output, or an object naming them), everything else in "params";
left-out flags get the subcommand's defaults. "name" is optional.

  [ { "name": "wall", "app": "ao", "inputs": { "input": "wall.exr" },
      "params": { "directions": 32, "falloff": 400 }, "out": "wall_ao.exr" },
    { "app": "inpaint", "inputs": { "input": "photo.png", "mask": "hole.png" },
      "params": { "weight": "two-sided" }, "out": "photo_filled.png" },
    { "app": "inside", "inputs": { "input": "part.obj" }, "params": { "resolution": 256 },
      "out": { "out": "part.npy", "slices": "part_slices" } } ]

A job that fails (bad parameter, missing file, runtime error) is reported and the others
still run. Exit code: 0 when every job succeeded or was skipped, 1 when some job failed at
run time, else 2 when some job had bad input."#;

/// Runs the jobs of a manifest (a JSON list of `{ "app", "inputs", "params", "out" }`, the
/// same names as the subcommands' flags) on one device, one after the other.
#[derive(Debug, Args)]
pub(crate) struct BatchArgs {
    /// The manifest: a JSON list of jobs, or an object whose "jobs" is that list. Relative
    /// input paths are relative to the manifest's folder.
    manifest: PathBuf,
    /// Write the jobs report (JSON: per job its status, error, timings, outputs, parameters
    /// and what it reused from earlier jobs) to this file; rewritten atomically after every job.
    #[arg(long)]
    jobs_report: Option<PathBuf>,
    /// Skip every job whose output files all exist already (resume an interrupted batch).
    /// Jobs without outputs always run.
    #[arg(long)]
    skip_existing: bool,
    /// Run only shard I of N (0 <= I < N): the jobs whose position in the manifest, counted
    /// from 0, is I modulo N. For Slurm job arrays and Kubernetes Indexed Jobs.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// Folder that relative output paths are relative to [default: the manifest's folder].
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Print the jobs report as JSON.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Shard `index` of `count`: the jobs whose manifest position is `index` modulo `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Shard {
    /// Which shard, from 0.
    pub(crate) index: usize,
    /// How many shards.
    pub(crate) count: usize,
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let parsed =
            s.split_once('/').and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((index, count)) if index < count => Ok(Self { index, count }),
            _ => Err(format!("want I/N with 0 <= I < N, got {s:?}")),
        }
    }
}

impl Shard {
    /// Whether the job at manifest position `index` belongs to this shard.
    pub(crate) fn holds(self, index: usize) -> bool {
        index % self.count == self.index
    }
}

/// What became of a job.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
enum Status {
    Ok,
    Failed,
    Skipped,
}

/// One job's line in the jobs report.
#[derive(Debug, Serialize)]
struct JobRecord {
    /// Position in the manifest, from 0.
    index: usize,
    name: String,
    app: Option<String>,
    status: Status,
    /// The one-line error of a failed job.
    error: Option<String>,
    /// The exit code `lscli APP` would have given: 0, 1 (runtime failure) or 2 (bad input).
    exit_code: u8,
    /// Wall time of the job, ms.
    wall_ms: f64,
    /// GPU time of the job's kernels, ms (where the adapter has timestamps).
    gpu_ms: Option<f64>,
    /// The files the job writes.
    outputs: Vec<String>,
    /// Inputs served from the batch's cache instead of being read again.
    cached_inputs: Vec<String>,
    /// Work on the inputs reused from earlier jobs instead of being redone, `WHAT:PATH` (the
    /// job report's `reused`; e.g. `bvh:/data/part.obj`, see `lscli inside`).
    reused: Vec<String>,
    /// Every flag of the job, defaults included.
    parameters: Value,
    /// The subcommand's `--json` report.
    report: Option<Value>,
}

/// Counts over the jobs of the shard.
#[derive(Debug, Default, Serialize)]
struct Summary {
    jobs: usize,
    ok: usize,
    failed: usize,
    skipped: usize,
    /// Jobs not run yet (non-zero only in a report written while the batch runs).
    pending: usize,
    wall_ms: f64,
}

/// The jobs report.
#[derive(Debug, Serialize)]
struct JobsReport {
    manifest: String,
    /// `I/N`, or `None` for the whole manifest.
    shard: Option<String>,
    /// Jobs in the whole manifest.
    manifest_jobs: usize,
    /// The adapter, once a job opened it.
    device: Option<String>,
    summary: Summary,
    jobs: Vec<JobRecord>,
}

impl JobsReport {
    fn tally(&mut self, started: Instant) {
        let count = |s: Status| self.jobs.iter().filter(|j| j.status == s).count();
        self.summary = Summary {
            jobs: self.summary.jobs,
            ok: count(Status::Ok),
            failed: count(Status::Failed),
            skipped: count(Status::Skipped),
            pending: self.summary.jobs - self.jobs.len(),
            wall_ms: started.elapsed().as_secs_f64() * 1e3,
        };
    }

    fn write(&self, path: Option<&Path>) -> Result<String, Failure> {
        let text =
            serde_json::to_string_pretty(self).map_err(|e| Failure { code: 1, message: e.to_string() })?;
        if let Some(path) = path {
            write_atomically(path, text.as_bytes())?;
        }
        Ok(text)
    }
}

fn usage(message: String) -> Failure {
    Failure { code: 2, message }
}

fn progress_bar(jobs: usize, verbosity: Verbosity) -> ProgressBar {
    if verbosity.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(jobs as u64);
    if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} jobs [{elapsed_precise}] {msg}") {
        bar.set_style(style);
    }
    // Keeps the elapsed time moving while one long job runs.
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    bar
}

/// Runs one parsed job: skipped, failed or done.
fn run_entry(entry: &Entry, session: &mut Session, skip_existing: bool) -> JobRecord {
    let start = Instant::now();
    let mut record = JobRecord {
        index: entry.index,
        name: entry.name.clone(),
        app: entry.app.clone(),
        status: Status::Failed,
        error: None,
        exit_code: 2,
        wall_ms: 0.0,
        gpu_ms: None,
        outputs: Vec::new(),
        cached_inputs: Vec::new(),
        reused: Vec::new(),
        parameters: Value::Null,
        report: None,
    };
    let job = match &entry.job {
        Ok(job) => job,
        Err(message) => {
            record.error = Some(message.clone());
            return record;
        }
    };
    let outputs = job.output_paths();
    record.outputs = outputs.iter().map(|p| p.display().to_string()).collect();
    record.parameters = job.parameters();
    if skip_existing && !outputs.is_empty() && outputs.iter().all(|p| p.exists()) {
        record.status = Status::Skipped;
        record.exit_code = 0;
        session.inputs.done(&job.input_keys());
        return record;
    }
    let result = catch_unwind(AssertUnwindSafe(|| job.execute(session))).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        Err(Failure {
            code: 1,
            message: format!("internal error (a bug in lscli, please report it): {what}"),
        })
    });
    let keys = job.input_keys();
    session.inputs.done(&keys);
    for path in &outputs {
        session.inputs.invalidate(path);
    }
    record.cached_inputs = session
        .inputs
        .take_served()
        .iter()
        .filter(|k| !k.is_derived())
        .map(|k| k.path().display().to_string())
        .collect();
    record.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    match result {
        Ok(report) => {
            record.status = Status::Ok;
            record.exit_code = 0;
            record.gpu_ms = report["gpu_ms"].as_f64();
            record.reused = report["reused"]
                .as_array()
                .map(|r| r.iter().filter_map(|w| w.as_str().map(str::to_owned)).collect())
                .unwrap_or_default();
            record.report = Some(report);
        }
        Err(f) => {
            record.exit_code = f.code;
            record.error = Some(f.message);
        }
    }
    record
}

fn status_line(r: &JobRecord) -> String {
    let what = match (&r.status, &r.error) {
        (Status::Failed, Some(e)) => format!("error: {e}"),
        _ => r.outputs.join(", "),
    };
    let status = match r.status {
        Status::Ok => "ok",
        Status::Failed => "FAILED",
        Status::Skipped => "skipped",
    };
    format!(
        "{status:<7} #{:<4} {:<8} {:<24} {:>10.1} ms  {what}",
        r.index,
        r.app.as_deref().unwrap_or("?"),
        r.name,
        r.wall_ms
    )
}

/// The subcommand's own text summary of a job's report (for `-v`).
fn job_summary(report: &Value) {
    match report["app"].as_str() {
        Some("ao") => crate::ao::print_summary(report),
        Some("inpaint") => crate::inpaint::print_summary(report),
        Some("inside") => crate::inside::print_summary(report),
        _ => {}
    }
}

/// Runs `lscli batch`.
pub(crate) fn run(args: &BatchArgs, verbosity: Verbosity) -> Result<(), Failure> {
    let started = Instant::now();
    let text = std::fs::read_to_string(&args.manifest)
        .map_err(|e| usage(format!("cannot read the manifest {}: {e}", args.manifest.display())))?;
    let folder = args.manifest.parent().unwrap_or(Path::new(""));
    let out_dir = args.out_dir.as_deref().unwrap_or(folder);
    let entries = parse_manifest(&text, folder, out_dir)
        .map_err(|e| usage(format!("{}: {e}", args.manifest.display())))?;
    let manifest_jobs = entries.len();
    let selected: Vec<Entry> =
        entries.into_iter().filter(|e| args.shard.is_none_or(|s| s.holds(e.index))).collect();
    let mut session = Session::default();
    for job in selected.iter().filter_map(|e| e.job.as_ref().ok()) {
        session.inputs.expect(&job.input_keys());
    }
    let mut report = JobsReport {
        manifest: args.manifest.display().to_string(),
        shard: args.shard.map(|s| format!("{}/{}", s.index, s.count)),
        manifest_jobs,
        device: None,
        summary: Summary { jobs: selected.len(), ..Default::default() },
        jobs: Vec::new(),
    };
    let bar = progress_bar(selected.len(), verbosity);
    let job_label = Arc::new(Mutex::new(String::new()));
    let (batch_bar, label) = (bar.clone(), Arc::clone(&job_label));
    session.observe_batches(Arc::new(move |done, total| {
        let label = label.lock().map(|l| l.clone()).unwrap_or_default();
        batch_bar.set_message(format!("{label}: batch {done}/{total}"));
    }));
    for entry in &selected {
        let label = format!("{} ({})", entry.name, entry.app.as_deref().unwrap_or("?"));
        bar.set_message(label.clone());
        if let Ok(mut l) = job_label.lock() {
            *l = label;
        }
        let record = run_entry(entry, &mut session, args.skip_existing);
        if verbosity.text() && !args.json {
            bar.suspend(|| {
                println!("{}", status_line(&record));
                if let (true, Some(report)) = (verbosity.detail(), &record.report) {
                    job_summary(report);
                }
            });
        }
        report.jobs.push(record);
        report.device = session.device();
        report.tally(started);
        report.write(args.jobs_report.as_deref())?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    report.tally(started);
    let text = report.write(args.jobs_report.as_deref())?;
    let s = &report.summary;
    if args.json {
        println!("{text}");
    } else if verbosity.text() {
        println!(
            "batch: {} jobs{}: {} ok, {} failed, {} skipped in {:.1} s on {}",
            s.jobs,
            report.shard.as_ref().map(|s| format!(" (shard {s} of {manifest_jobs})")).unwrap_or_default(),
            s.ok,
            s.failed,
            s.skipped,
            s.wall_ms / 1e3,
            report.device.as_deref().unwrap_or("no GPU opened")
        );
        if let Some(path) = &args.jobs_report {
            println!("jobs report: {}", path.display());
        }
    }
    let failed: Vec<&JobRecord> = report.jobs.iter().filter(|j| j.status == Status::Failed).collect();
    match failed.first() {
        None => Ok(()),
        Some(first) => Err(Failure {
            code: if failed.iter().any(|j| j.exit_code == 1) { 1 } else { 2 },
            message: format!(
                "{} of {} jobs failed; first #{} {}: {}",
                failed.len(),
                s.jobs,
                first.index,
                first.name,
                first.error.as_deref().unwrap_or("")
            ),
        }),
    }
}
