//! `lscli ao`: line-sweep ambient obscurance of a depth map.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use clap::{Args, ValueEnum};
use linesweep::apps::ao::brute::{
    FixedStepSampler, brute, brute_cpu, fixed_step, fixed_step_cpu, uniform_azimuths,
};
use linesweep::apps::ao::directional::EnvMap;
use linesweep::apps::ao::frame_timing::time_frames;
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{
    AoAccumulation, AoError, AoOutput, AoParams, AoPattern, Camera, DepthMap, Estimator, Falloff, NormalMap,
    StackMemory, directional_occlusion, directional_occlusion_cpu, normals_from_depth, sweep, sweep_cpu,
    sweep_spread, sweep_uploaded, upload_depth,
};
use linesweep::io::{Raster, RasterFormat, WriteOptions, read_exr_channel, read_raster, write_raster};
use linesweep::wgsl::WorkgroupOrder;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::Failure;
use crate::args::{check_count, clap_defaults, scene_size, text_or_number};
use crate::session::{InputCache, InputKey, Session};

/// Line-sweep ambient obscurance from a depth map (height-field mode). The same struct holds
/// a batch job's `inputs`, `params` and `out` (see [`crate::args`]).
#[derive(Debug, Clone, Args, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default, rename_all = "kebab-case")]
pub(crate) struct AoArgs {
    /// Depth map: EXR (channel Z, Y or R, else the first), 16-bit PNG (with --depth-scale),
    /// NPY float32 (H, W) or PFM. Without it, the built-in scene of --scene size is used.
    input: Option<PathBuf>,
    /// Output obscurance: .npy (float32), .exr (float) or .png (16-bit).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Camera: `ortho:S` with S world units per pixel, or `pinhole:F` with focal length F
    /// pixels (depth along the optical axis; each pixel measures distances at its own depth,
    /// z / F world units per pixel).
    #[arg(long, default_value = "ortho:1")]
    #[serde(deserialize_with = "text_or_number")]
    camera: String,
    /// Number of sweep directions (azimuths).
    #[arg(long, default_value_t = 16)]
    directions: usize,
    /// Estimator: the exact obscurance integral, or the largest occluder only.
    #[arg(long, value_enum, default_value_t = EstimatorArg::Integral)]
    estimator: EstimatorArg,
    /// Falloff R of W(d) = R / (R + d^2), world units squared, or `inf` for none.
    #[arg(long, default_value = "400")]
    #[serde(deserialize_with = "text_or_number")]
    falloff: String,
    /// Occluders whose falloff weight is below this are dropped.
    #[arg(long, default_value_t = 0.01)]
    cutoff: f64,
    /// Sweep pattern.
    #[arg(long, value_enum, default_value_t = PatternArg::Snap)]
    pattern: PatternArg,
    /// Ray spacing and step in pixels (an integer for the snap pattern).
    #[arg(long, default_value_t = 1.0)]
    spacing: f64,
    /// Depth below this is "no geometry" (as are non-finite depths).
    #[arg(long)]
    invalid_below: Option<f32>,
    /// World depth per PNG code value (PNG input: depth = value * scale).
    #[arg(long)]
    depth_scale: Option<f32>,
    /// Accumulation: sweep data gathered per pixel (two-pass, any pattern), float atomics
    /// during the sweep (direct; snap pattern with spacing 1 only), or direct where it applies.
    #[arg(long, value_enum, default_value_t = AccumulationArg::Auto)]
    accumulation: AccumulationArg,
    /// Keep each sample at its pixel centre's depth instead of interpolating occluders onto
    /// the exact line through each pixel (faster, less accurate on slopes).
    #[arg(long)]
    nearest: bool,
    /// `largest` with a falloff: keep Timonen's hull at the two ends of the receivers'
    /// offsets, walked to the tangent, instead of the hull that holds at every offset, walked
    /// with slope bounds (about 1.2-1.4x faster on a GPU; RMSE about 0.0003 from it on smooth
    /// scenes, more beside thin spikes).
    #[arg(long)]
    ends_hull: bool,
    /// Samples per ray segment on the GPU (0: one thread per whole ray); default: segments
    /// that fill the GPU, whole rays on CPU devices, and on lavapipe whole rays, swept again in
    /// segments where its loop limit cut them.
    #[arg(long)]
    segment: Option<u32>,
    /// With segments, the most stack entries a segment walks beside a grid-parallel edge: a
    /// direction drifting s pixels across per pixel along gets segments of at most N * s
    /// samples (0: none); default: 6300 (5300 for `largest`) where segments are picked for a
    /// GPU, else none.
    #[arg(long, value_name = "N")]
    drift_visits: Option<u32>,
    /// Occluder stack entries per ray (a power of two, 2..=512); default: enough for the
    /// falloff reach or the longest ray, whichever is shorter.
    #[arg(long)]
    stack: Option<u32>,
    /// Where the GPU kernel keeps each ray's stack: the thread's own memory, workgroup memory
    /// (CPU devices such as lavapipe, which compile it in seconds rather than minutes), storage
    /// buffers of every thread's slots (GPUs, up to 1 GiB: no per-thread zeroing), or by device.
    #[arg(long, value_enum, default_value_t = StackMemoryArg::Auto)]
    stack_memory: StackMemoryArg,
    /// The order the sweep dispatch runs its workgroups in: thread order, longest walk
    /// first, or by device (longest first on GPUs). Results differ only by the rounding of
    /// atomic sums.
    #[arg(long, value_enum, default_value_t = WorkgroupOrderArg::Auto)]
    workgroup_order: WorkgroupOrderArg,
    /// Directional occlusion: a hemisphere environment map (EXR, PNG, ...; columns = azimuth
    /// 0..2pi, rows = elevation from the zenith down to the horizon); the output is RGB.
    #[arg(long)]
    env: Option<PathBuf>,
    /// The --env map is already pre-averaged (each texel the mean of its column above it).
    #[arg(long)]
    pre_averaged: bool,
    /// Normal map of the depth map's size: each pixel's obscurance starts at its tangent
    /// elevation. x right, y down the rows, z towards the camera (-depth); float EXR/NPY/PFM
    /// (H, W, 3) as is, 8/16-bit PNG as n * 0.5 + 0.5. Not with --env or --estimator horizon.
    #[arg(long)]
    normals: Option<PathBuf>,
    /// Use normals of the depth map itself (central differences) as the --normals map.
    #[arg(long)]
    derive_normals: bool,
    /// Method: the line sweep, the brute-force march (with --brute-azimuths azimuths), or the
    /// HBAO-style fixed-step sampler (--fixed-azimuths azimuths of --fixed-samples samples
    /// each over the falloff reach, jittered per pixel).
    #[arg(long, value_enum, default_value_t = MethodArg::Sweep)]
    method: MethodArg,
    /// Azimuths of `--method brute`.
    #[arg(long, default_value_t = 256)]
    brute_azimuths: usize,
    /// Azimuths per pixel of `--method fixed-step`.
    #[arg(long, default_value_t = 8)]
    fixed_azimuths: usize,
    /// Samples per azimuth of `--method fixed-step`.
    #[arg(long, default_value_t = 8)]
    fixed_samples: u32,
    /// `--method fixed-step` without the per-pixel rotation and sample offset (banding
    /// instead of noise).
    #[arg(long)]
    no_jitter: bool,
    /// Also run the brute-force `integral` with N azimuths and report RMSE and max error.
    #[arg(long)]
    compare_brute: Option<usize>,
    /// Also apply the same AO in N frames of one prepared renderer (depth copy, sweep and
    /// finish each), back to back, and report each frame's GPU time and their median after
    /// the first: the steady state of a frame loop, where a single sweep from a fresh process
    /// meets an idle GPU. The GPU sweep without normals only.
    #[arg(long, value_name = "N")]
    time_frames: Option<usize>,
    /// Size of the built-in scene, WIDTHxHEIGHT.
    #[arg(long, default_value = "512x512")]
    scene: String,
    /// Run on the CPU reference executor instead of the GPU.
    #[arg(long)]
    cpu: bool,
    /// Spread the sweep's directions over several devices: `all` (every GPU), a count N
    /// (devices on the GPU adapters in turn, several on one adapter if need be) or
    /// comma-separated adapter name substrings. The sweep method only.
    #[arg(long, value_name = "all|N|NAMES")]
    adapters: Option<String>,
    /// Print a JSON report.
    #[arg(long)]
    #[serde(skip)]
    pub(crate) json: bool,
}

impl Default for AoArgs {
    fn default() -> Self {
        clap_defaults()
    }
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum EstimatorArg {
    Integral,
    Largest,
    Horizon,
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum PatternArg {
    Snap,
    Uniform,
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum AccumulationArg {
    TwoPass,
    Direct,
    Auto,
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum StackMemoryArg {
    Private,
    Workgroup,
    Storage,
    Auto,
}

#[derive(Debug, Clone, Copy, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum WorkgroupOrderArg {
    Auto,
    Thread,
    LongestFirst,
}

#[derive(Debug, Clone, Copy, PartialEq, ValueEnum, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
enum MethodArg {
    Sweep,
    Brute,
    FixedStep,
}

fn usage(message: impl Into<String>) -> Failure {
    Failure { code: 2, message: message.into() }
}

impl From<AoError> for Failure {
    fn from(e: AoError) -> Self {
        match e {
            AoError::Runtime(r) => r.into(),
            AoError::Input(_) | AoError::Sweep(_) | AoError::LoopLimit(_) => usage(e.to_string()),
            AoError::Codegen(_) => Failure { code: 1, message: e.to_string() },
        }
    }
}

fn params(args: &AoArgs) -> Result<AoParams, Failure> {
    check_count("--directions", args.directions)?;
    check_count("--brute-azimuths", args.brute_azimuths)?;
    check_count("--fixed-azimuths", args.fixed_azimuths)?;
    check_count("--fixed-samples", args.fixed_samples as usize)?;
    check_count("--compare-brute", args.compare_brute.unwrap_or(0))?;
    check_count("--time-frames", args.time_frames.unwrap_or(1))?;
    let number = |kind: &str, v: &str| {
        v.parse::<f64>().map_err(|_| usage(format!("--camera {kind}:X needs a number, got {v:?}")))
    };
    let camera = match args.camera.split_once(':') {
        Some(("ortho", s)) => Camera::Ortho { pixel_size: number("ortho", s)? },
        Some(("pinhole", f)) => Camera::Pinhole { focal: number("pinhole", f)? },
        _ => {
            return Err(usage(format!("--camera must be ortho:S or pinhole:F, got {:?}", args.camera)));
        }
    };
    let radius_sq = match args.falloff.as_str() {
        "inf" => None,
        r => Some(
            r.parse::<f64>().map_err(|_| usage(format!("--falloff must be a number or inf, got {r:?}")))?,
        ),
    };
    let pattern = match args.pattern {
        PatternArg::Snap => {
            if args.spacing.fract() != 0.0 || args.spacing < 1.0 || args.spacing > u32::MAX as f64 {
                return Err(usage(format!(
                    "--spacing {} must be a whole number >= 1 for the snap pattern",
                    args.spacing
                )));
            }
            AoPattern::SnapToGrid { spacing: args.spacing as u32 }
        }
        PatternArg::Uniform => AoPattern::Uniform { grid: args.spacing },
    };
    let p = AoParams {
        directions: args.directions,
        estimator: match args.estimator {
            EstimatorArg::Integral => Estimator::Integral,
            EstimatorArg::Largest => Estimator::Largest,
            EstimatorArg::Horizon => Estimator::Horizon,
        },
        camera,
        falloff: Falloff { radius_sq, cutoff: args.cutoff },
        pattern,
        invalid_below: args.invalid_below.unwrap_or(f32::NEG_INFINITY),
        accumulation: match args.accumulation {
            AccumulationArg::TwoPass => AoAccumulation::TwoPass,
            AccumulationArg::Direct => AoAccumulation::Direct,
            AccumulationArg::Auto => AoAccumulation::Auto,
        },
        segment_steps: args.segment,
        drift_edge_visits: args.drift_visits,
        interpolate: !args.nearest,
        ends_hull: args.ends_hull,
        stack_capacity: args.stack,
        stack_memory: match args.stack_memory {
            StackMemoryArg::Private => Some(StackMemory::Private),
            StackMemoryArg::Workgroup => Some(StackMemory::Workgroup),
            StackMemoryArg::Storage => Some(StackMemory::Storage),
            StackMemoryArg::Auto => None,
        },
        workgroup_order: match args.workgroup_order {
            WorkgroupOrderArg::Auto => WorkgroupOrder::Auto,
            WorkgroupOrderArg::Thread => WorkgroupOrder::Thread,
            WorkgroupOrderArg::LongestFirst => WorkgroupOrder::LongestFirst,
        },
        ..Default::default()
    };
    p.validate()?;
    Ok(p)
}

/// Reads a depth map from any supported file.
fn read_depth(path: &Path, depth_scale: Option<f32>) -> Result<DepthMap, Failure> {
    let io = |e: linesweep::io::IoError| usage(e.to_string());
    let format = RasterFormat::from_path(path).map_err(io)?;
    let raster = match format {
        RasterFormat::Exr => read_exr_channel(path, &["Z", "Y", "R"]).map_err(io)?.raster,
        _ => read_raster(path).map_err(io)?,
    };
    let Raster { width, height, channels, data, source_bits } = raster;
    if channels != 1 && format != RasterFormat::Exr {
        return Err(usage(format!(
            "{}: a depth map needs one channel, the file has {channels}",
            path.display()
        )));
    }
    let depth = match (source_bits, depth_scale) {
        (Some(bits), Some(scale)) => {
            let max = ((1u32 << bits) - 1) as f32;
            data.iter().map(|v| v * max * scale).collect()
        }
        (Some(bits), None) => {
            return Err(usage(format!(
                "{}: {bits}-bit integer depth needs --depth-scale (world depth per code value)",
                path.display()
            )));
        }
        (None, _) => data,
    };
    Ok(DepthMap::new(width, height, depth)?)
}

fn write_output(path: &Path, depth: &DepthMap, ao: &[f32]) -> Result<(), Failure> {
    let raster = Raster::new(depth.width, depth.height, 1, ao.to_vec())
        .map_err(|e| Failure { code: 1, message: e.to_string() })?;
    write_raster(path, &raster, &WriteOptions::default())
        .map_err(|e| Failure { code: 1, message: e.to_string() })
}

fn rmse_and_max(a: &[f32], b: &[f32]) -> (f64, f64) {
    let (mut sum, mut n, mut max) = (0.0, 0usize, 0.0f64);
    for (x, y) in a.iter().zip(b) {
        if x.is_finite() && y.is_finite() {
            let d = (*x as f64 - *y as f64).abs();
            sum += d * d;
            n += 1;
            max = max.max(d);
        }
    }
    ((sum / n.max(1) as f64).sqrt(), max)
}

/// Reads a hemisphere map as RGB (grey maps are replicated, a 4th channel is ignored).
fn read_env(path: &Path) -> Result<EnvMap, Failure> {
    let r = read_raster(path).map_err(|e| usage(e.to_string()))?;
    let c = r.channels as usize;
    let rgb: Vec<f32> =
        r.data.chunks_exact(c).flat_map(|t| if c >= 3 { [t[0], t[1], t[2]] } else { [t[0]; 3] }).collect();
    Ok(EnvMap::new(r.width, r.height, rgb)?)
}

fn depth_key(path: &Path, depth_scale: Option<f32>) -> InputKey {
    InputKey::new("ao depth", path, format!("{depth_scale:?}"))
}

/// The key of the depth map's copy on the GPU, kept for later sweeps of the same file.
fn depth_upload_key(path: &Path, depth_scale: Option<f32>) -> InputKey {
    InputKey::derived_from("gpu depth", path, format!("{depth_scale:?}"))
}

/// The depth file of a job whose GPU sweep can read an uploaded copy (one device, a file).
fn uploadable_depth(args: &AoArgs) -> Option<&Path> {
    let gpu_sweep =
        args.method == MethodArg::Sweep && !args.cpu && args.adapters.is_none() && args.env.is_none();
    args.input.as_deref().filter(|_| gpu_sweep)
}

fn env_key(path: &Path) -> InputKey {
    InputKey::new("ao environment", path, "")
}

fn normals_key(path: &Path) -> InputKey {
    InputKey::new("ao normals", path, "")
}

/// Reads a normal map (see `--normals`).
fn read_normals(path: &Path) -> Result<NormalMap, Failure> {
    let raster = read_raster(path).map_err(|e| usage(e.to_string()))?;
    NormalMap::from_raster(&raster).map_err(|e| usage(format!("{}: {e}", path.display())))
}

/// `p` with the normal map `args` asks for over `depth` (read, or derived from the depth).
fn with_normals(
    args: &AoArgs,
    p: AoParams,
    depth: &DepthMap,
    inputs: &mut InputCache,
) -> Result<AoParams, Failure> {
    let normals = match (&args.normals, args.derive_normals) {
        (Some(_), true) => return Err(usage("give --normals or --derive-normals, not both")),
        (Some(path), false) => Some(inputs.get(normals_key(path), || read_normals(path))?),
        (None, true) => Some(Arc::new(normals_from_depth(depth, p.camera, p.no_geometry_below()))),
        (None, false) => None,
    };
    let p = AoParams { normals, ..p };
    p.validate()?;
    Ok(p)
}

/// `lscli ao --env`: directional occlusion, RGB output.
fn run_directional(
    args: &AoArgs,
    p: &AoParams,
    env_path: &Path,
    session: &mut Session,
    start: Instant,
) -> Result<Value, Failure> {
    let env = session.inputs.get(env_key(env_path), || read_env(env_path))?;
    let depth = load_depth(args, &mut session.inputs)?;
    let (rgb, report, device) = match args.cpu {
        true => {
            (directional_occlusion_cpu(&depth, p, &env, args.pre_averaged)?, None, "CPU reference".into())
        }
        false => {
            let ctx = session.gpu()?;
            let (rgb, report) = directional_occlusion(ctx, &depth, p, &env, args.pre_averaged)?;
            (rgb, Some(report), ctx.summary.name.clone())
        }
    };
    if let Some(out) = &args.out {
        let raster = Raster::new(depth.width, depth.height, 3, rgb)
            .map_err(|e| Failure { code: 1, message: e.to_string() })?;
        write_raster(out, &raster, &WriteOptions::default())
            .map_err(|e| Failure { code: 1, message: e.to_string() })?;
    }
    Ok(json!({
        "app": "ao", "mode": "directional occlusion", "size": [depth.width, depth.height],
        "env": env_path.display().to_string(), "pre_averaged": args.pre_averaged, "parameters": p,
        "device": device, "gpu_ms": report.as_ref().and_then(|r| r.gpu_ms), "run": report,
        "wall_ms": start.elapsed().as_secs_f64() * 1e3,
        "output": args.out.as_ref().map(|p| p.display().to_string()),
    }))
}

fn load_depth(args: &AoArgs, inputs: &mut InputCache) -> Result<Arc<DepthMap>, Failure> {
    match &args.input {
        Some(path) => inputs.get(depth_key(path, args.depth_scale), || read_depth(path, args.depth_scale)),
        None => {
            let (w, h) = scene_size(&args.scene)?;
            Ok(Arc::new(builtin_scene(w, h)))
        }
    }
}

impl AoArgs {
    /// The decoded inputs this job reads (for the batch's input cache).
    pub(crate) fn input_keys(&self) -> Vec<InputKey> {
        let depth = self.input.iter().map(|p| depth_key(p, self.depth_scale));
        let upload = uploadable_depth(self).map(|p| depth_upload_key(p, self.depth_scale));
        let normals = self.normals.iter().map(|p| normals_key(p));
        depth.chain(self.env.iter().map(|p| env_key(p))).chain(normals).chain(upload).collect()
    }

    /// The files this job writes.
    pub(crate) fn output_paths(&self) -> Vec<PathBuf> {
        self.out.iter().cloned().collect()
    }

    /// Makes relative input paths relative to `inputs` and output paths to `outputs`.
    pub(crate) fn resolve_paths(&mut self, inputs: &Path, outputs: &Path) {
        for p in [&mut self.input, &mut self.env, &mut self.normals].into_iter().flatten() {
            *p = inputs.join(&*p);
        }
        if let Some(p) = &mut self.out {
            *p = outputs.join(&*p);
        }
    }
}

/// The fixed-step sampler of `--method fixed-step`.
fn fixed_sampler(args: &AoArgs) -> FixedStepSampler {
    FixedStepSampler { azimuths: args.fixed_azimuths, samples: args.fixed_samples, jitter: !args.no_jitter }
}

/// Runs one `ao` job and returns its report.
pub(crate) fn execute(args: &AoArgs, session: &mut Session) -> Result<Value, Failure> {
    let start = Instant::now();
    if let Some(out) = &args.out {
        RasterFormat::for_writing(out).map_err(|e| usage(e.to_string()))?;
    }
    let p = params(args)?;
    if let Some(env) = &args.env {
        if args.normals.is_some() || args.derive_normals {
            return Err(usage(
                "--normals and --derive-normals do not go with --env (directional occlusion takes no normal map)",
            ));
        }
        return run_directional(args, &p, env, session, start);
    }
    let depth = load_depth(args, &mut session.inputs)?;
    let p = with_normals(args, p, &depth, &mut session.inputs)?;
    if args.adapters.is_some() && (args.cpu || args.method != MethodArg::Sweep) {
        return Err(usage("--adapters spreads the GPU sweep; it does not go with --cpu or another --method"));
    }
    let spread = match &args.adapters {
        Some(spec) => Some(sweep_spread(session.devices(spec)?, &depth, &p)?),
        None => None,
    };
    // A depth file that other jobs of the batch sweep too is uploaded once and kept.
    let (upload, reused) = match uploadable_depth(args) {
        Some(path) => {
            let key = depth_upload_key(path, args.depth_scale);
            let (upload, reused) =
                session.kept_on_gpu(key, "gpu-depth", |ctx| Ok(upload_depth(ctx, &depth)))?;
            (Some(upload), reused)
        }
        None => (None, None),
    };
    let ctx = if args.cpu { None } else { Some(session.gpu()?) };
    // Obscurance, the run report and GPU time, and where the sweep kept its stacks.
    let swept = |out: AoOutput| {
        let ms = out.report.gpu_ms;
        (out.ao, Some(serde_json::to_value(&out.report).unwrap_or_default()), ms, Some(out.stack_memory))
    };
    let (ao, run_report, method_ms, stack_memory) = match (args.method, ctx) {
        (MethodArg::Sweep, Some(_)) if spread.is_some() => swept(spread.expect("checked")),
        (MethodArg::Sweep, Some(ctx)) => swept(match &upload {
            Some(u) => sweep_uploaded(ctx, &depth, u, &p)?,
            None => sweep(ctx, &depth, &p)?,
        }),
        (MethodArg::Sweep, None) => (sweep_cpu(&depth, &p)?, None, None, None),
        (MethodArg::Brute, Some(ctx)) => {
            let out = brute(ctx, &depth, &p, &uniform_azimuths(args.brute_azimuths, 1.0))?;
            (out.ao, None, out.gpu_ms, None)
        }
        (MethodArg::Brute, None) => {
            (brute_cpu(&depth, &p, &uniform_azimuths(args.brute_azimuths, 1.0))?, None, None, None)
        }
        (MethodArg::FixedStep, Some(ctx)) => {
            let out = fixed_step(ctx, &depth, &p, &fixed_sampler(args))?;
            (out.ao, None, out.gpu_ms, None)
        }
        (MethodArg::FixedStep, None) => (fixed_step_cpu(&depth, &p, &fixed_sampler(args))?, None, None, None),
    };
    // The occluder stack the sweep ran with: what it keeps, its capacity, and its memory on the
    // GPU, where it ran on one.
    let stack = (args.method == MethodArg::Sweep)
        .then(|| json!({ "kind": p.stack_kind(), "capacity": p.capacity(&depth), "memory": stack_memory }));
    let frames = match (args.time_frames, ctx) {
        (None, _) => None,
        (Some(n), Some(ctx))
            if args.method == MethodArg::Sweep && args.adapters.is_none() && p.normals.is_none() =>
        {
            let times = time_frames(ctx, &depth, &p, n)?;
            let (_, max_diff) = rmse_and_max(&times.ao, &ao);
            Some(json!({
                "frames_ms": times.frames_ms, "median_ms": times.median_ms, "min_ms": times.min_ms,
                "timing": times.timing, "max_diff_vs_run": max_diff,
            }))
        }
        (Some(_), _) => {
            return Err(usage(
                "--time-frames times the GPU sweep on one device without normals; it does not go with --cpu, --adapters, another --method, --normals or --derive-normals",
            ));
        }
    };
    let comparison = match args.compare_brute {
        Some(n) => {
            let reference_params = AoParams { estimator: Estimator::Integral, ..p.clone() };
            let azimuths = uniform_azimuths(n, 1.0);
            let reference = match ctx {
                Some(ctx) => brute(ctx, &depth, &reference_params, &azimuths)?.ao,
                None => brute_cpu(&depth, &reference_params, &azimuths)?,
            };
            let (rmse, max) = rmse_and_max(&ao, &reference);
            Some(
                json!({ "reference": format!("brute-force integral, {n} azimuths"), "rmse": rmse, "max_error": max }),
            )
        }
        None => None,
    };
    if let Some(out) = &args.out {
        write_output(out, &depth, &ao)?;
    }
    let normals_source = match (&args.normals, args.derive_normals) {
        (Some(path), _) => Some(path.display().to_string()),
        (None, true) => Some("derived from the depth".to_string()),
        (None, false) => None,
    };
    let finite = ao.iter().filter(|v| v.is_finite());
    let mean = finite.clone().map(|&v| v as f64).sum::<f64>() / finite.count().max(1) as f64;
    Ok(json!({
        "app": "ao",
        "input": args.input.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| format!("built-in scene {}", args.scene)),
        "size": [depth.width, depth.height],
        "parameters": p,
        "normals": normals_source,
        "falloff": p.falloff.radius_sq,
        "cutoff": p.falloff.cutoff,
        "method": args.method,
        "fixed_step": (args.method == MethodArg::FixedStep).then(|| fixed_sampler(args)),
        "device": ctx.map(|c| c.summary.name.clone()).unwrap_or_else(|| "CPU reference".into()),
        "gpu_ms": method_ms,
        "run": run_report,
        "stack": stack,
        "compare_brute": comparison,
        "frames": frames,
        "mean_obscurance": mean,
        "wall_ms": start.elapsed().as_secs_f64() * 1e3,
        "output": args.out.as_ref().map(|p| p.display().to_string()),
        "reused": Vec::from_iter(reused),
    }))
}

/// The one-line text summary of an `ao` report (two lines with `--compare-brute`).
pub(crate) fn print_summary(report: &Value) {
    let ms = |v: &Value| v.as_f64().map(|m| format!("{m:.3}")).unwrap_or_else(|| "-".into());
    if report["mode"] == "directional occlusion" {
        println!(
            "directional occlusion: {}x{} on {}, {} directions, GPU {} ms",
            report["size"][0],
            report["size"][1],
            report["device"].as_str().unwrap_or("?"),
            report["parameters"]["directions"],
            ms(&report["gpu_ms"])
        );
        return;
    }
    println!(
        "ao: {}x{} on {}, {} directions, {}: GPU {} ms, mean obscurance {:.4}",
        report["size"][0],
        report["size"][1],
        report["device"].as_str().unwrap_or("?"),
        report["parameters"]["directions"],
        report["parameters"]["estimator"].as_str().unwrap_or("?"),
        ms(&report["gpu_ms"]),
        report["mean_obscurance"].as_f64().unwrap_or(f64::NAN),
    );
    if let Some(c) = report["compare_brute"].as_object() {
        println!(
            "vs {}: RMSE {:.5}, max error {:.5}",
            c["reference"].as_str().unwrap_or(""),
            c["rmse"].as_f64().unwrap_or(f64::NAN),
            c["max_error"].as_f64().unwrap_or(f64::NAN)
        );
    }
}
