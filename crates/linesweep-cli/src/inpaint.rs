//! `lscli inpaint`: diffusion inpainting of an image by line sweeping, or its exact Laplace
//! reference.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use clap::{Args, ValueEnum};
use linesweep::GpuContext;
use linesweep::apps::inpaint::laplace::{LaplaceOptions, solve};
use linesweep::apps::inpaint::scene::builtin_scene;
use linesweep::apps::inpaint::{
    InpaintError, InpaintParams, Mask, Weight, compare, inpaint, inpaint_cpu, inpaint_uploaded, upload,
};
use linesweep::io::{Raster, RasterFormat, WriteOptions, read_raster, write_raster};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::Failure;
use crate::args::{check_count, clap_defaults, scene_size};
use crate::session::{InputCache, InputKey, Session};

/// Diffusion inpainting: fill the unknown pixels of an image from the known ones. The same
/// struct holds a batch job's `inputs`, `params` and `out` (see [`crate::args`]).
#[derive(Debug, Clone, Args, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default, rename_all = "kebab-case")]
pub(crate) struct InpaintArgs {
    /// Image: PNG, JPEG, EXR, NPY or PFM, grey or colour. Without --mask its alpha channel
    /// (grey+alpha or RGBA) marks the unknown pixels (alpha = 0) and the output has the colour
    /// channels only. Without an image, the built-in scene of --scene size is used.
    input: Option<PathBuf>,
    /// Mask image of the same size: a pixel is unknown where any channel is non-zero.
    #[arg(long)]
    mask: Option<PathBuf>,
    /// Output image: .png (the input's bit depth; 16-bit for float inputs), .exr or .npy
    /// (float32, (H, W, C)).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Weighting of the hits: the mean (uniform), by 1/distance (inverse), or linear
    /// interpolation along each line (two-sided, Gordon–Wixom).
    #[arg(long, value_enum, default_value_t = WeightArg::TwoSided)]
    weight: WeightArg,
    /// Number of sweep directions (even for two-sided weights).
    #[arg(long, default_value_t = 64)]
    directions: usize,
    /// Ray and step spacing of the sweep in pixels (a whole number).
    #[arg(long, default_value_t = 1)]
    spacing: u32,
    /// Method: the line sweep, or the exact discrete Laplace solution.
    #[arg(long, value_enum, default_value_t = MethodArg::Sweep)]
    method: MethodArg,
    /// Also compute a reference and report RMSE and max error over the unknown pixels.
    #[arg(long, value_enum)]
    compare: Option<CompareArg>,
    /// Relative residual the Laplace solver stops at.
    #[arg(long, default_value_t = 1e-6)]
    tolerance: f64,
    /// Largest buffer binding the sweep plan may use, bytes (default: the device's limit).
    #[arg(long)]
    max_binding_bytes: Option<u64>,
    /// Size of the built-in scene, WIDTHxHEIGHT.
    #[arg(long, default_value = "512x384")]
    scene: String,
    /// Run the sweep on the CPU reference executor instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// Print a JSON report.
    #[arg(long)]
    #[serde(skip)]
    pub(crate) json: bool,
}

impl Default for InpaintArgs {
    fn default() -> Self {
        clap_defaults()
    }
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum WeightArg {
    Uniform,
    Inverse,
    TwoSided,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum MethodArg {
    Sweep,
    Laplace,
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum CompareArg {
    Laplace,
}

fn usage(message: impl Into<String>) -> Failure {
    Failure { code: 2, message: message.into() }
}

fn runtime(message: impl std::fmt::Display) -> Failure {
    Failure { code: 1, message: message.to_string() }
}

impl From<InpaintError> for Failure {
    fn from(e: InpaintError) -> Self {
        match e {
            InpaintError::Runtime(r) => r.into(),
            InpaintError::Input(_)
            | InpaintError::SizeMismatch { .. }
            | InpaintError::NothingToDiffuseFrom
            | InpaintError::Sweep(_) => usage(e.to_string()),
            InpaintError::NotConverged { .. } | InpaintError::Codegen(_) => runtime(e),
        }
    }
}

fn raster_key(path: &Path) -> InputKey {
    InputKey::new("raster", path, "")
}

/// The key of the sweep inputs of a GPU job's image (and mask file) uploaded to the device,
/// kept for later jobs on the same files.
fn upload_key(args: &InpaintArgs) -> Option<InputKey> {
    let gpu_sweep = args.method == MethodArg::Sweep && !args.cpu;
    match (&args.input, &args.mask) {
        (Some(input), Some(mask)) if gpu_sweep => {
            Some(InputKey::derived_from_both("gpu inpaint", input, mask))
        }
        (Some(input), None) if gpu_sweep => Some(InputKey::derived("gpu inpaint", input)),
        _ => None,
    }
}

/// The image, its mask and where the mask came from.
fn load(args: &InpaintArgs, inputs: &mut InputCache) -> Result<(Raster, Mask, String), Failure> {
    let mut read = |p: &Path| {
        inputs
            .get(raster_key(p), || read_raster(p).map_err(|e| usage(e.to_string())))
            .map(Arc::unwrap_or_clone)
    };
    match (&args.input, &args.mask) {
        (None, None) => {
            let (w, h) = scene_size(&args.scene)?;
            let (image, mask) = builtin_scene(w, h);
            Ok((image, mask, "built-in scene".into()))
        }
        (None, Some(_)) => Err(usage("--mask needs an input image")),
        (Some(input), Some(mask_path)) => {
            let image = read(input)?;
            let mask = Mask::from_raster(&read(mask_path)?);
            Ok((image, mask, mask_path.display().to_string()))
        }
        (Some(input), None) => {
            let (colour, mask) = Mask::split_alpha(&read(input)?)?;
            Ok((colour, mask, "alpha = 0".into()))
        }
    }
}

impl InpaintArgs {
    /// The decoded inputs this job reads (for the batch's input cache).
    pub(crate) fn input_keys(&self) -> Vec<InputKey> {
        [&self.input, &self.mask]
            .into_iter()
            .flatten()
            .map(|p| raster_key(p))
            .chain(upload_key(self))
            .collect()
    }

    /// The files this job writes.
    pub(crate) fn output_paths(&self) -> Vec<PathBuf> {
        self.out.iter().cloned().collect()
    }

    /// Makes relative input paths relative to `inputs` and output paths to `outputs`.
    pub(crate) fn resolve_paths(&mut self, inputs: &Path, outputs: &Path) {
        for p in [&mut self.input, &mut self.mask].into_iter().flatten() {
            *p = inputs.join(&*p);
        }
        if let Some(p) = &mut self.out {
            *p = outputs.join(&*p);
        }
    }
}

fn params(args: &InpaintArgs) -> Result<InpaintParams, Failure> {
    check_count("--directions", args.directions)?;
    let p = InpaintParams {
        directions: args.directions,
        weight: match args.weight {
            WeightArg::Uniform => Weight::Uniform,
            WeightArg::Inverse => Weight::Inverse,
            WeightArg::TwoSided => Weight::TwoSided,
        },
        spacing: args.spacing,
        max_binding_bytes: args.max_binding_bytes,
        ..Default::default()
    };
    p.validate()?;
    Ok(p)
}

/// Runs one `inpaint` job and returns its report.
pub(crate) fn execute(args: &InpaintArgs, session: &mut Session) -> Result<Value, Failure> {
    let start = Instant::now();
    if let Some(out) = &args.out {
        RasterFormat::for_writing(out).map_err(|e| usage(e.to_string()))?;
    }
    let p = params(args)?;
    let options = LaplaceOptions { tolerance: args.tolerance, ..Default::default() };
    let (image, mask, mask_source) = load(args, &mut session.inputs)?;
    // Image and mask files that other jobs of the batch inpaint too are uploaded once and kept.
    let (upload, reused) = match upload_key(args) {
        Some(key) => {
            let (upload, reused) =
                session.kept_on_gpu(key, "gpu-inputs", |ctx| Ok(upload(ctx, &image, &mask)?))?;
            (Some(upload), reused)
        }
        None => (None, None),
    };
    let gpu = args.method == MethodArg::Sweep && !args.cpu;
    let ctx: Option<&GpuContext> = if gpu { Some(session.gpu()?) } else { None };
    let (result, sweep_report, laplace_report) = match (args.method, ctx) {
        (MethodArg::Sweep, Some(ctx)) => {
            let out = match &upload {
                Some(u) => inpaint_uploaded(ctx, &image, &mask, u, &p)?,
                None => inpaint(ctx, &image, &mask, &p)?,
            };
            (out.image, Some(out.report), None)
        }
        (MethodArg::Sweep, None) => {
            let out = inpaint_cpu(&image, &mask, &p)?;
            (out.image, Some(out.report), None)
        }
        (MethodArg::Laplace, _) => {
            let out = solve(&image, &mask, &options)?;
            (out.image, None, Some(out.report))
        }
    };
    let comparison = match args.compare {
        Some(CompareArg::Laplace) => {
            let reference = match args.method {
                MethodArg::Laplace => None,
                MethodArg::Sweep => Some(solve(&image, &mask, &options)?),
            };
            let c = compare(&result, reference.as_ref().map_or(&result, |r| &r.image), &mask)?;
            Some(json!({
                "reference": "discrete 5-point Laplace, known pixels fixed, zero gradient at the image border",
                "rmse": c.rmse, "max_error": c.max_error, "pixels": c.pixels,
                "laplace": reference.map(|r| r.report),
            }))
        }
        None => None,
    };
    if let Some(out) = &args.out {
        write_raster(out, &result, &WriteOptions::matching(&image)).map_err(runtime)?;
    }
    let device = match (ctx, args.method) {
        (Some(ctx), _) => ctx.summary.name.clone(),
        (None, MethodArg::Sweep) => "CPU reference executor".into(),
        (None, MethodArg::Laplace) => "CPU (Laplace solver)".into(),
    };
    Ok(json!({
        "app": "inpaint",
        "input": args.input.as_ref().map_or_else(|| format!("built-in scene {}", args.scene), |p| p.display().to_string()),
        "mask": mask_source,
        "size": [image.width, image.height],
        "channels": image.channels,
        "unknown": mask.unknown_count(),
        "method": format!("{:?}", args.method).to_lowercase(),
        "parameters": if args.method == MethodArg::Sweep { serde_json::to_value(&p).unwrap_or_default() } else { json!(options) },
        "device": device,
        "gpu_ms": sweep_report.as_ref().and_then(|r| r.gpu_ms),
        "sweep": sweep_report,
        "laplace": laplace_report,
        "compare_laplace": comparison,
        "wall_ms": start.elapsed().as_secs_f64() * 1e3,
        "output": args.out.as_ref().map(|p| p.display().to_string()),
        "reused": Vec::from_iter(reused),
    }))
}

/// The text summary of an `inpaint` report.
pub(crate) fn print_summary(report: &Value) {
    let size = &report["size"];
    println!(
        "inpaint: {}x{}, {} channels, {} unknown pixels, {} on {}",
        size[0],
        size[1],
        report["channels"],
        report["unknown"],
        report["method"].as_str().unwrap_or(""),
        report["device"].as_str().unwrap_or("")
    );
    if let Some(s) = report["sweep"].as_object() {
        let region = &s["swept"];
        println!(
            "swept {}x{} pixels ({:.1}% of the image), {} directions, GPU {} ms, wall {:.1} ms, {} unreached",
            region["width"],
            region["height"],
            100.0 * s["swept_fraction"].as_f64().unwrap_or(0.0),
            s["directions"],
            s["gpu_ms"].as_f64().map_or_else(|| "-".into(), |v| format!("{v:.3}")),
            s["wall_ms"].as_f64().unwrap_or(0.0),
            s["unreached"]
        );
    }
    if let Some(l) = report["laplace"].as_object() {
        println!(
            "laplace: {} unknowns, iterations {}, {:.1} ms",
            l["unknowns"],
            l["iterations"],
            l["wall_ms"].as_f64().unwrap_or(0.0)
        );
    }
    if let Some(c) = report["compare_laplace"].as_object() {
        println!(
            "vs Laplace: RMSE {:.5}, max error {:.5}",
            c["rmse"].as_f64().unwrap_or(f64::NAN),
            c["max_error"].as_f64().unwrap_or(f64::NAN)
        );
    }
}
