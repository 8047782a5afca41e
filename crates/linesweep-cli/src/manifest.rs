//! The batch manifest: a JSON list of jobs, each
//! `{ "app", "name"?, "inputs"?, "params"?, "out"? }`, parsed into the subcommands' own
//! argument structs.
//!
//! A job's `inputs`, `params` and `out` together are the flags of `lscli APP` (kebab-case
//! names): `inputs` holds the input files (`input`, and `env` and `normals` for `ao`, `mask`
//! for `inpaint`),
//! `out` the output files (a string is the main output `out`; an object names them, e.g.
//! `{ "out": "a.npy", "slices": "dir" }` for `inside`), `params` everything else. Every
//! problem with one job (unknown key, wrong type, unknown app) makes that job fail with a
//! message naming the key; only a file that is not JSON, or not a list of jobs, fails the
//! whole manifest. Nothing in a manifest makes the parser panic (fuzzed in the tests).

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::Failure;
use crate::ao::AoArgs;
use crate::inpaint::InpaintArgs;
use crate::inside::InsideArgs;
use crate::session::{InputKey, Session};

/// The applications a job may name.
pub(crate) const APPS: [&str; 3] = ["ao", "inpaint", "inside"];

/// The keys a job object may have.
const JOB_KEYS: [&str; 5] = ["app", "name", "inputs", "params", "out"];

/// The input and output flags of `app` (the other flags are parameters).
fn files_of(app: &str) -> (&'static [&'static str], &'static [&'static str]) {
    match app {
        "ao" => (&["input", "env", "normals"], &["out"]),
        "inpaint" => (&["input", "mask"], &["out"]),
        _ => (&["input"], &["out", "insideness", "slices"]),
    }
}

/// One job, parsed into its subcommand's arguments.
#[derive(Debug, Clone)]
pub(crate) enum Job {
    /// `lscli ao`.
    Ao(Box<AoArgs>),
    /// `lscli inpaint`.
    Inpaint(Box<InpaintArgs>),
    /// `lscli inside`.
    Inside(Box<InsideArgs>),
}

impl Job {
    /// The decoded inputs the job reads.
    pub(crate) fn input_keys(&self) -> Vec<InputKey> {
        match self {
            Job::Ao(a) => a.input_keys(),
            Job::Inpaint(a) => a.input_keys(),
            Job::Inside(a) => a.input_keys(),
        }
    }

    /// The files the job writes.
    pub(crate) fn output_paths(&self) -> Vec<PathBuf> {
        match self {
            Job::Ao(a) => a.output_paths(),
            Job::Inpaint(a) => a.output_paths(),
            Job::Inside(a) => a.output_paths(),
        }
    }

    /// Every flag of the job, defaults included, as JSON.
    pub(crate) fn parameters(&self) -> Value {
        match self {
            Job::Ao(a) => serde_json::to_value(a),
            Job::Inpaint(a) => serde_json::to_value(a),
            Job::Inside(a) => serde_json::to_value(a),
        }
        .unwrap_or(Value::Null)
    }

    /// Runs the job; its report is the subcommand's `--json` report.
    pub(crate) fn execute(&self, session: &mut Session) -> Result<Value, Failure> {
        match self {
            Job::Ao(a) => crate::ao::execute(a, session),
            Job::Inpaint(a) => crate::inpaint::execute(a, session),
            Job::Inside(a) => crate::inside::execute(a, session),
        }
    }

    fn resolve_paths(&mut self, inputs: &Path, outputs: &Path) {
        match self {
            Job::Ao(a) => a.resolve_paths(inputs, outputs),
            Job::Inpaint(a) => a.resolve_paths(inputs, outputs),
            Job::Inside(a) => a.resolve_paths(inputs, outputs),
        }
    }
}

/// One entry of the manifest: where it stands, what it is called and the job, or why it is
/// not one.
#[derive(Debug)]
pub(crate) struct Entry {
    /// Position in the manifest, from 0 (what `--shard` slices by).
    pub(crate) index: usize,
    /// The job's `name`, else `job-INDEX`.
    pub(crate) name: String,
    /// The job's `app` where it is a string.
    pub(crate) app: Option<String>,
    /// The parsed job, or the one-line reason it is not one.
    pub(crate) job: Result<Job, String>,
}

/// Parses a manifest. Relative input paths are taken relative to `inputs`, relative output
/// paths to `outputs`. Errs (one line) only when `text` is not JSON or not a list of jobs.
pub(crate) fn parse_manifest(text: &str, inputs: &Path, outputs: &Path) -> Result<Vec<Entry>, String> {
    let value: Value = serde_json::from_str(text).map_err(|e| format!("the manifest is not JSON: {e}"))?;
    let jobs = match value {
        Value::Array(jobs) => jobs,
        Value::Object(mut top) => {
            if let Some(key) = top.keys().find(|k| k.as_str() != "jobs") {
                return Err(format!("unknown key {key:?} at the top of the manifest (expected \"jobs\")"));
            }
            match top.remove("jobs") {
                Some(Value::Array(jobs)) => jobs,
                _ => return Err("the manifest's \"jobs\" must be a list of jobs".into()),
            }
        }
        _ => return Err("the manifest must be a list of jobs or an object with a \"jobs\" list".into()),
    };
    Ok(jobs.iter().enumerate().map(|(index, v)| entry(index, v, inputs, outputs)).collect())
}

fn entry(index: usize, value: &Value, inputs: &Path, outputs: &Path) -> Entry {
    let name = match value.get("name") {
        Some(Value::String(s)) => s.clone(),
        _ => format!("job-{index}"),
    };
    let app = value.get("app").and_then(Value::as_str).map(str::to_owned);
    let job = parse_job(value).map(|mut job| {
        job.resolve_paths(inputs, outputs);
        job
    });
    Entry { index, name, app, job }
}

/// Parses one job object (paths as written).
pub(crate) fn parse_job(value: &Value) -> Result<Job, String> {
    let Value::Object(job) = value else {
        return Err(format!("a job must be an object, got {}", kind(value)));
    };
    if let Some(key) = job.keys().find(|k| !JOB_KEYS.contains(&k.as_str())) {
        return Err(format!("unknown key {key:?} (a job has {})", JOB_KEYS.join(", ")));
    }
    if job.get("name").is_some_and(|n| !n.is_string()) {
        return Err("\"name\" must be a string".into());
    }
    let app = match job.get("app") {
        Some(Value::String(app)) if APPS.contains(&app.as_str()) => app.as_str(),
        Some(Value::String(app)) => return Err(format!("unknown app {app:?} (one of {})", APPS.join(", "))),
        Some(other) => return Err(format!("\"app\" must be a string, got {}", kind(other))),
        None => return Err(format!("the job names no \"app\" (one of {})", APPS.join(", "))),
    };
    let (input_keys, output_keys) = files_of(app);
    let mut flags = Map::new();
    for (key, value) in section(job, "inputs")? {
        if !input_keys.contains(&key.as_str()) {
            return Err(format!("inputs.{key}: not an input of {app} (inputs: {})", input_keys.join(", ")));
        }
        flags.insert(key.clone(), value.clone());
    }
    match job.get("out") {
        None | Some(Value::Null) => {}
        Some(Value::String(path)) => {
            flags.insert("out".into(), Value::String(path.clone()));
        }
        Some(Value::Object(outs)) => {
            for (key, value) in outs {
                if !output_keys.contains(&key.as_str()) {
                    return Err(format!(
                        "out.{key}: not an output of {app} (outputs: {})",
                        output_keys.join(", ")
                    ));
                }
                flags.insert(key.clone(), value.clone());
            }
        }
        Some(other) => {
            return Err(format!("\"out\" must be a path or an object of paths, got {}", kind(other)));
        }
    }
    for (key, value) in section(job, "params")? {
        let belongs = match key.as_str() {
            k if input_keys.contains(&k) => Some("inputs"),
            k if output_keys.contains(&k) => Some("out"),
            _ => None,
        };
        if let Some(place) = belongs {
            return Err(format!("params.{key}: a file, put it under \"{place}\""));
        }
        flags.insert(key.clone(), value.clone());
    }
    let place = |path: &str| {
        let key = path.split(['.', '[']).next().unwrap_or_default();
        if input_keys.contains(&key) {
            "inputs"
        } else if output_keys.contains(&key) {
            "out"
        } else {
            "params"
        }
    };
    match app {
        "ao" => flags_into::<AoArgs>(flags, place).map(|a| Job::Ao(Box::new(a))),
        "inpaint" => flags_into::<InpaintArgs>(flags, place).map(|a| Job::Inpaint(Box::new(a))),
        _ => flags_into::<InsideArgs>(flags, place).map(|a| Job::Inside(Box::new(a))),
    }
}

/// The object under `key`, empty when absent or null.
fn section(job: &Map<String, Value>, key: &str) -> Result<Map<String, Value>, String> {
    match job.get(key) {
        None | Some(Value::Null) => Ok(Map::new()),
        Some(Value::Object(m)) => Ok(m.clone()),
        Some(other) => Err(format!("\"{key}\" must be an object, got {}", kind(other))),
    }
}

/// Deserialises the merged flags, naming the offending key (`params.directions: ...`).
fn flags_into<T: DeserializeOwned>(
    flags: Map<String, Value>,
    place: impl Fn(&str) -> &'static str,
) -> Result<T, String> {
    serde_path_to_error::deserialize(Value::Object(flags)).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        match path.as_str() {
            "." | "" => format!("params: {inner}"),
            p => format!("{}.{p}: {inner}", place(p)),
        }
    })
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use clap::Parser;
    use proptest::prelude::*;
    use serde_json::{Value, json};

    use super::{APPS, Job, parse_job, parse_manifest};
    use crate::{Cli, Command};

    /// Every flag name of every app (inputs, outputs and parameters).
    const FLAGS: [&str; 39] = [
        "input",
        "out",
        "camera",
        "directions",
        "estimator",
        "falloff",
        "cutoff",
        "pattern",
        "spacing",
        "invalid-below",
        "depth-scale",
        "accumulation",
        "nearest",
        "segment",
        "stack",
        "env",
        "pre-averaged",
        "normals",
        "derive-normals",
        "method",
        "brute-azimuths",
        "compare-brute",
        "scene",
        "cpu",
        "mask",
        "weight",
        "compare",
        "tolerance",
        "max-binding-bytes",
        "mesh",
        "resolution",
        "padding",
        "denominator",
        "trust-normals",
        "seed",
        "insideness",
        "slices",
        "json",
        "name",
    ];

    fn any_json() -> impl Strategy<Value = Value> {
        let leaf = prop_oneof![
            Just(Value::Null),
            any::<bool>().prop_map(Value::Bool),
            any::<i64>().prop_map(|i| json!(i)),
            any::<f64>().prop_map(|x| serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)),
            "[a-z0-9./x:,-]{0,12}".prop_map(Value::String),
            prop::sample::select(&["ao", "inpaint", "inside", "inf", "128", "8x8", "laplace"][..])
                .prop_map(|s| Value::String(s.into())),
        ];
        leaf.prop_recursive(3, 24, 6, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
                prop::collection::btree_map(
                    prop::sample::select(&FLAGS[..]).prop_map(str::to_owned),
                    inner,
                    0..5
                )
                .prop_map(|m| Value::Object(m.into_iter().collect())),
            ]
        })
    }

    /// Jobs close to valid ones: a real app, sections of real flag names, random values.
    fn near_job() -> impl Strategy<Value = Value> {
        let flags = || {
            prop::collection::btree_map(
                prop::sample::select(&FLAGS[..]).prop_map(str::to_owned),
                any_json(),
                0..6,
            )
        };
        (prop::sample::select(&APPS[..]), flags(), flags(), any_json()).prop_map(
            |(app, inputs, params, out)| {
                json!({ "app": app, "inputs": inputs.into_iter().collect::<serde_json::Map<_, _>>(),
                    "params": params.into_iter().collect::<serde_json::Map<_, _>>(), "out": out })
            },
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        #[test]
        fn any_json_manifest_parses_without_panicking(v in any_json(), wrap in any::<bool>()) {
            let text = if wrap { json!({ "jobs": [v] }).to_string() } else { v.to_string() };
            if let Ok(entries) = parse_manifest(&text, Path::new("in"), Path::new("out")) {
                for e in entries {
                    if let Ok(job) = e.job {
                        let _ = (job.parameters(), job.output_paths(), job.input_keys());
                    }
                }
            }
        }

        #[test]
        fn near_valid_jobs_parse_or_name_their_fault(v in near_job()) {
            match parse_job(&v) {
                Ok(job) => { let _ = (job.parameters(), job.output_paths()); }
                Err(e) => prop_assert!(!e.is_empty() && !e.contains('\n'), "{e}"),
            }
        }

        #[test]
        fn arbitrary_text_never_panics(text in ".{0,64}") {
            let _ = parse_manifest(&text, Path::new(""), Path::new(""));
        }
    }

    /// The subcommand's flags and a manifest job's params fill the same struct the same way.
    #[test]
    fn flags_and_manifest_params_are_one_definition() {
        let cases = [
            (
                vec![
                    "lscli",
                    "ao",
                    "--directions",
                    "8",
                    "--falloff",
                    "inf",
                    "--estimator",
                    "largest",
                    "--cpu",
                    "--normals",
                    "n.exr",
                ],
                json!({ "app": "ao", "inputs": { "normals": "n.exr" },
                        "params": { "directions": 8, "falloff": "inf", "estimator": "largest", "cpu": true } }),
            ),
            (
                vec![
                    "lscli",
                    "inpaint",
                    "img.png",
                    "--mask",
                    "m.png",
                    "--weight",
                    "two-sided",
                    "--max-binding-bytes",
                    "1000",
                    "--out",
                    "o.png",
                ],
                json!({ "app": "inpaint", "inputs": { "input": "img.png", "mask": "m.png" },
                        "params": { "weight": "two-sided", "max-binding-bytes": 1000 }, "out": "o.png" }),
            ),
            (
                vec![
                    "lscli",
                    "inside",
                    "--resolution",
                    "64",
                    "--trust-normals",
                    "--slices",
                    "s",
                    "--out",
                    "o.npy",
                ],
                json!({ "app": "inside", "params": { "resolution": 64, "trust-normals": true },
                        "out": { "slices": "s", "out": "o.npy" } }),
            ),
        ];
        for (argv, job) in cases {
            let from_flags = match Cli::try_parse_from(&argv).unwrap().command {
                Command::Ao(a) => serde_json::to_value(a).unwrap(),
                Command::Inpaint(a) => serde_json::to_value(a).unwrap(),
                Command::Inside(a) => serde_json::to_value(a).unwrap(),
                other => panic!("{other:?}"),
            };
            let from_manifest = parse_job(&job).unwrap().parameters();
            assert_eq!(from_flags, from_manifest, "{argv:?}");
        }
    }

    #[test]
    fn a_job_with_only_its_app_gets_the_subcommands_defaults() {
        let Job::Ao(ao) = parse_job(&json!({ "app": "ao" })).unwrap() else { panic!("not ao") };
        let p = serde_json::to_value(&ao).unwrap();
        assert_eq!(
            (p["directions"].as_u64(), p["falloff"].as_str(), p["scene"].as_str()),
            (Some(16), Some("400"), Some("512x512"))
        );
        let Job::Inside(inside) = parse_job(&json!({ "app": "inside" })).unwrap() else {
            panic!("not inside")
        };
        assert_eq!(serde_json::to_value(&inside).unwrap()["mesh"], "box-with-hole");
    }

    #[test]
    fn the_example_manifest_is_valid() {
        let text = include_str!("../../../examples/batch/manifest.json");
        let entries = parse_manifest(text, Path::new("examples/batch"), Path::new("examples/batch")).unwrap();
        assert!(entries.len() >= 5);
        for e in entries {
            let job = e.job.unwrap_or_else(|err| panic!("{}: {err}", e.name));
            assert!(job.output_paths().iter().all(|p| p.starts_with("examples/batch/out")), "{}", e.name);
        }
    }

    #[test]
    fn faults_name_their_key() {
        let cases = [
            (json!({ "app": "ao", "params": { "directions": "many" } }), "params.directions"),
            (json!({ "app": "ao", "params": { "fallof": 3 } }), "fallof"),
            (json!({ "app": "inpaint", "inputs": { "image": "x.png" } }), "inputs.image"),
            (json!({ "app": "inside", "params": { "slices": "d" } }), "params.slices"),
            (json!({ "app": "inside", "out": { "occupancy": "x.npy" } }), "out.occupancy"),
            (json!({ "app": "ao", "params": { "json": true } }), "json"),
            (json!({ "app": "ao", "params": { "normals": "n.png" } }), "put it under \"inputs\""),
            (json!({ "app": "sdf" }), "unknown app"),
            (json!({ "params": {} }), "no \"app\""),
            (json!({ "app": "ao", "extra": 1 }), "\"extra\""),
            (json!({ "app": "inside", "params": { "resolution": [1] } }), "params.resolution"),
        ];
        for (job, key) in cases {
            let e = parse_job(&job).unwrap_err();
            assert!(e.contains(key), "{job}: {e}");
        }
    }
}
