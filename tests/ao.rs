//! Ambient obscurance: GPU sweep vs its CPU twin, sweep vs brute force, analytic cases and
//! convergence against the 256-azimuth brute-force reference.

#[path = "common/ao_errors.rs"]
mod ao_errors;
mod common;

use ao_errors::{max_error, rmse};

use linesweep::apps::ao::brute::{
    azimuths_per_dispatch, brute, brute_along_patterns_cpu, brute_cpu, uniform_azimuths,
};
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::sweep::StackKind;
use linesweep::apps::ao::{
    AoAccumulation, AoOutput, AoParams, AoPattern, Camera, DRIFT_EDGE_VISITS, DepthMap, Estimator, Falloff,
    HULL_DRIFT_EDGE_VISITS, MIN_SEGMENT, StackMemory, UNBOUNDED_SEGMENT, pattern_azimuths, patterns, sweep,
    sweep_cpu,
};
use linesweep::wgsl::{DriftSegments, WorkgroupOrder};

/// A copyable buffer holding `depth`'s values, as an application hands the renderer its depth.
fn depth_buffer(ctx: &linesweep::GpuContext, depth: &DepthMap) -> linesweep::wgpu::Buffer {
    use linesweep::wgpu::util::DeviceExt;
    ctx.device.create_buffer_init(&linesweep::wgpu::util::BufferInitDescriptor {
        label: None,
        contents: bytemuck::cast_slice(&depth.depth),
        usage: linesweep::wgpu::BufferUsages::COPY_SRC,
    })
}

/// Records and submits one `AoRenderer` frame of `depth`, handed over in a depth buffer.
fn submit_frame(
    ctx: &linesweep::GpuContext,
    renderer: &linesweep::apps::ao::renderer::AoRenderer,
    depth: &DepthMap,
) {
    use linesweep::apps::ao::renderer::DepthInput;
    let input = depth_buffer(ctx, depth);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    renderer.record(&mut encoder, ctx, DepthInput::Buffer(&input)).unwrap();
    ctx.queue.submit([encoder.finish()]);
}

/// The max error of one `AoRenderer` frame of `depth` (one batch of directions) against its
/// CPU twin.
fn renderer_frame_error(ctx: &linesweep::GpuContext, depth: &DepthMap, params: &AoParams) -> f64 {
    use linesweep::apps::ao::renderer::AoRenderer;
    use linesweep::apps::ao::sweep_cpu_progressive;
    let renderer = AoRenderer::new(ctx, depth.width, depth.height, params, 1.0, 1).unwrap();
    submit_frame(ctx, &renderer, depth);
    let cpu = sweep_cpu_progressive(depth, renderer.params(), 1, 0).unwrap();
    max_error(&renderer.read_output(ctx).unwrap(), &cpu)
}

/// An adapter of `device_type` with lavapipe's 32 KiB of workgroup memory.
fn adapter(device_type: &str, loop_iteration_limit: Option<u64>) -> linesweep::AdapterSummary {
    linesweep::AdapterSummary {
        name: "test".into(),
        backend: "Vulkan".into(),
        device_type: device_type.into(),
        driver: String::new(),
        driver_info: String::new(),
        max_storage_buffer_binding_size: 1 << 30,
        max_buffer_size: 1 << 30,
        max_compute_workgroups_per_dimension: 65_535,
        max_compute_invocations_per_workgroup: 256,
        max_compute_workgroup_storage_size: 32768,
        max_storage_buffers_per_shader_stage: 16,
        float32_atomics: true,
        timestamps: true,
        loop_iteration_limit,
    }
}

fn params(estimator: Estimator, directions: usize) -> AoParams {
    AoParams { estimator, directions, ..Default::default() }
}

#[test]
fn flat_plane_is_unoccluded() {
    let depth = DepthMap::new(40, 30, vec![5.0; 1200]).unwrap();
    for estimator in [Estimator::Integral, Estimator::Largest] {
        let p = params(estimator, 16);
        assert!(sweep_cpu(&depth, &p).unwrap().iter().all(|&v| v == 1.0));
        assert!(brute_cpu(&depth, &p, &uniform_azimuths(16, 1.0)).unwrap().iter().all(|&v| v == 1.0));
        if let Some(ctx) = common::gpu() {
            assert!(sweep(&ctx, &depth, &p).unwrap().ao.iter().all(|&v| v == 1.0));
            assert!(
                brute(&ctx, &depth, &p, &uniform_azimuths(16, 1.0)).unwrap().ao.iter().all(|&v| v == 1.0)
            );
        }
    }
}

#[test]
fn gpu_sweep_matches_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let depth = builtin_scene(96, 64);
    for (estimator, pattern) in [
        (Estimator::Integral, AoPattern::SnapToGrid { spacing: 1 }),
        (Estimator::Largest, AoPattern::SnapToGrid { spacing: 1 }),
        (Estimator::Integral, AoPattern::Uniform { grid: 1.0 }),
    ] {
        let p = AoParams { pattern, ..params(estimator, 12) };
        let gpu = sweep(&ctx, &depth, &p).unwrap().ao;
        let cpu = sweep_cpu(&depth, &p).unwrap();
        // Uniform lookups and sample cells may round differently in f32 at ties, which picks a
        // neighbouring sample at a few pixels; SnapToGrid is integer-exact.
        let (err, tolerance) = match pattern {
            AoPattern::SnapToGrid { .. } => (max_error(&gpu, &cpu), 1e-5),
            AoPattern::Uniform { .. } => (rmse(&gpu, &cpu), 1e-3),
        };
        assert!(err <= tolerance, "{estimator:?} {pattern:?}: |gpu - cpu| = {err}");
    }
}

/// A bowl (depth falling off quadratically from the centre) with a box on it: rays climbing
/// out of the bowl keep every sample on the stack.
fn bowl_with_a_box() -> DepthMap {
    let (w, h) = (72u32, 56u32);
    let depth = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32 - 36.0, (i / w) as f32 - 28.0);
            let boxed = (10.0..20.0).contains(&x) && (-5.0..5.0).contains(&y);
            100.0 - 0.01 * (x * x + y * y) - if boxed { 8.0 } else { 0.0 }
        })
        .collect();
    DepthMap::new(w, h, depth).unwrap()
}

/// On [`bowl_with_a_box`] a small stack fills, moves its live entries down and drops its
/// farthest ones, all of which the GPU must do as the CPU twin.
#[test]
fn full_stacks_match_the_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let depth = bowl_with_a_box();
    let with_capacity = |c| AoParams { stack_capacity: Some(c), ..params(Estimator::Integral, 8) };
    let small = sweep_cpu(&depth, &with_capacity(4)).unwrap();
    let large = sweep_cpu(&depth, &with_capacity(256)).unwrap();
    assert!(max_error(&small, &large) > 1e-3, "the scene must overflow a 4-entry stack");
    for (capacity, segment) in [(4, 0), (8, 0), (8, 16), (64, 0)] {
        let p = AoParams {
            stack_capacity: Some(capacity),
            segment_steps: Some(segment),
            ..params(Estimator::Integral, 8)
        };
        let gpu = sweep(&ctx, &depth, &p).unwrap().ao;
        let cpu = sweep_cpu(&depth, &p).unwrap();
        assert!(max_error(&gpu, &cpu) < 1e-5, "capacity {capacity}: {}", max_error(&gpu, &cpu));
    }
}

/// A depth map uploaded once serves sweeps with other parameters, and a copy of another size
/// is refused.
#[test]
fn an_uploaded_depth_map_serves_later_sweeps() {
    let Some(ctx) = common::gpu() else { return };
    let depth = builtin_scene(64, 48);
    let upload = linesweep::apps::ao::upload_depth(&ctx, &depth);
    for p in [params(Estimator::Integral, 8), params(Estimator::Largest, 12)] {
        let fresh = sweep(&ctx, &depth, &p).unwrap().ao;
        let reused = linesweep::apps::ao::sweep_uploaded(&ctx, &depth, &upload, &p).unwrap().ao;
        assert!(max_error(&fresh, &reused) < 1e-6, "{}", max_error(&fresh, &reused));
    }
    let other = builtin_scene(32, 48);
    let err = linesweep::apps::ao::sweep_uploaded(&ctx, &other, &upload, &params(Estimator::Integral, 8));
    assert!(matches!(err, Err(linesweep::apps::ao::AoError::Input(_))));
}

#[test]
fn gpu_brute_matches_cpu_brute() {
    let Some(ctx) = common::gpu() else { return };
    // 73,920 pixels: more than one dispatch on CPU devices (CPU_DISPATCH_THREADS).
    let depth = builtin_scene(336, 220);
    for estimator in [Estimator::Integral, Estimator::Largest] {
        let p = params(estimator, 4);
        let az = uniform_azimuths(4, 1.0);
        let err = max_error(&brute(&ctx, &depth, &p, &az).unwrap().ao, &brute_cpu(&depth, &p, &az).unwrap());
        assert!(err <= 1e-5, "{estimator:?}: {err}");
    }
    // Many azimuths of quarter-pixel steps: marches up to ~220 steps long, so lavapipe's loop
    // limit splits them into dispatches (`azimuths_per_dispatch`), summed on the host.
    let small = builtin_scene(32, 24);
    let az = uniform_azimuths(100, 0.25);
    let p = params(Estimator::Integral, 100);
    if ctx.summary.loop_iteration_limit.is_some() {
        assert!(azimuths_per_dispatch(&ctx.summary, &small, &p, &az) < az.len());
    }
    let err = max_error(&brute(&ctx, &small, &p, &az).unwrap().ao, &brute_cpu(&small, &p, &az).unwrap());
    assert!(err <= 1e-5, "100 azimuths: {err}");
    // 256 azimuths that march their whole reach (50 pixels) from the middle of a 100x100
    // image: the count per dispatch is then at the limit's margin. With the corner loop's exit
    // test left uncounted, 255 of them went in one dispatch and lavapipe cut their marches.
    let square = builtin_scene(100, 100);
    let near = AoParams {
        falloff: Falloff { radius_sq: Some(25.0), cutoff: 0.01 },
        ..params(Estimator::Integral, 256)
    };
    let az = uniform_azimuths(256, 1.0);
    let err =
        max_error(&brute(&ctx, &square, &near, &az).unwrap().ao, &brute_cpu(&square, &near, &az).unwrap());
    assert!(err <= 1e-5, "256 azimuths over the whole reach: {err}");
}

#[test]
fn sweep_matches_its_own_brute_force() {
    let depth = builtin_scene(160, 120);
    let ends_hull = AoParams { ends_hull: true, ..params(Estimator::Largest, 16) };
    assert_eq!(ends_hull.stack_kind(), StackKind::EndsHull);
    for (p, bound) in [
        (params(Estimator::Integral, 16), 0.002),
        (params(Estimator::Largest, 16), 0.005),
        (ends_hull, 0.005),
    ] {
        let estimator = (p.estimator, p.stack_kind());
        let (_, pats) = patterns(&depth, &p).unwrap();
        let swept = sweep_cpu(&depth, &p).unwrap();
        let same_samples = rmse(&swept, &brute_along_patterns_cpu(&depth, &p, &pats).unwrap());
        let straight = rmse(&swept, &brute_cpu(&depth, &p, &pattern_azimuths(&pats)).unwrap());
        println!(
            "{estimator:?}: RMSE vs brute force on the same samples {same_samples:.2e}, on straight lines {straight:.4}"
        );
        assert!(same_samples <= bound, "{estimator:?}: RMSE {same_samples} > {bound}");
    }
}

#[test]
fn without_falloff_both_estimators_are_the_horizon() {
    let depth = builtin_scene(120, 90);
    let no_falloff = Falloff { radius_sq: None, cutoff: 0.0 };
    let integral =
        AoParams { falloff: no_falloff, stack_capacity: Some(512), ..params(Estimator::Integral, 16) };
    let largest = AoParams { estimator: Estimator::Largest, ..integral.clone() };
    let a = sweep_cpu(&depth, &integral).unwrap();
    let b = sweep_cpu(&depth, &largest).unwrap();
    assert!(max_error(&a, &b) <= 1e-6, "integral and largest differ by {}", max_error(&a, &b));
    let (_, pats) = patterns(&depth, &integral).unwrap();
    let horizon = brute_along_patterns_cpu(&depth, &largest, &pats).unwrap();
    assert!(max_error(&a, &horizon) <= 1e-5, "sweep vs exact horizon: {}", max_error(&a, &horizon));
}

#[test]
fn error_falls_as_directions_grow() {
    let depth = builtin_scene(128, 96);
    let reference =
        brute_cpu(&depth, &params(Estimator::Integral, 256), &uniform_azimuths(256, 1.0)).unwrap();
    let errors: Vec<f64> = [8, 16, 32, 64]
        .iter()
        .map(|&k| rmse(&sweep_cpu(&depth, &params(Estimator::Integral, k)).unwrap(), &reference))
        .collect();
    println!("RMSE vs 256-azimuth brute force at 8/16/32/64 directions: {errors:?}");
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
    assert!(errors[2] <= 0.01, "32 directions: {}", errors[2]);
}

/// Closed form of a straight step edge seen from the low side at distance `a` (world units)
/// from a plateau of height `h`, infinite along the edge, falloff R: only the plateau's first
/// sample at `d = a / cos(theta)` is an elevation record, so
/// `AO = 1 - (1 / 2 pi) * integral over |theta| < pi/2 of h / sqrt(h^2 + d^2) * R / (R + d^2)`,
/// evaluated here by a 200,000-point midpoint rule.
fn step_edge_closed_form(a: f64, h: f64, r: f64) -> f64 {
    let n = 200_000;
    let integral: f64 = (0..n)
        .map(|i| {
            let theta = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * (i as f64 + 0.5) / n as f64;
            let d = a / theta.cos();
            h / (h * h + d * d).sqrt() * r / (r + d * d)
        })
        .sum::<f64>()
        * std::f64::consts::PI
        / n as f64;
    1.0 - integral / std::f64::consts::TAU
}

#[test]
fn straight_step_edge_matches_its_closed_form() {
    let ctx = common::gpu();
    for (a, h) in [(20u32, 20.0f32), (40, 40.0)] {
        // Tall enough that rays leaving through the top and bottom carry negligible weight.
        let (w, height, edge) = (240u32, 2000u32, 120u32);
        let d: Vec<f32> = (0..w * height).map(|i| if i % w >= edge { 100.0 - h } else { 100.0 }).collect();
        let depth = DepthMap::new(w, height, d).unwrap();
        let r = (2.0 * a as f64).powi(2);
        let falloff = Falloff { radius_sq: Some(r), cutoff: 0.0 };
        // Without a cutoff the rays are swept whole, 2000 samples long; a receiver needs only
        // the plateau's nearest entry, and with 16 entries lavapipe's whole rays stay within
        // its loop limit (with 32 or more its probe finds them cut).
        let p = AoParams { directions: 64, falloff, stack_capacity: Some(16), ..Default::default() };
        let ao = match &ctx {
            Some(ctx) => sweep(ctx, &depth, &p).unwrap().ao,
            None => sweep_cpu(&depth, &p).unwrap(),
        };
        let got = ao[((height / 2) * w + edge - a) as usize] as f64;
        let want = step_edge_closed_form(a as f64, h as f64, r);
        println!("step edge a = {a}, h = {h}: sweep {got:.5}, closed form {want:.5}");
        assert!((got - want).abs() <= 1e-3, "a = {a}: {got} vs {want}");
    }
}

#[test]
fn direct_accumulation_equals_two_pass() {
    let Some(ctx) = common::gpu() else { return };
    let mut depth = builtin_scene(120, 90);
    depth.depth[10 * 120 + 7] = f32::NAN;
    for estimator in [Estimator::Integral, Estimator::Largest] {
        let two_pass = AoParams { accumulation: AoAccumulation::TwoPass, ..params(estimator, 16) };
        let direct = AoParams { accumulation: AoAccumulation::Direct, ..two_pass.clone() };
        let a = sweep(&ctx, &depth, &two_pass).unwrap();
        let b = sweep(&ctx, &depth, &direct).unwrap();
        assert_eq!(a.report.mode, "two-pass");
        assert_eq!(b.report.mode, "direct");
        let auto = sweep(&ctx, &depth, &AoParams { accumulation: AoAccumulation::Auto, ..two_pass.clone() })
            .unwrap();
        assert_eq!(auto.report.mode, "direct", "auto picks direct for snap spacing 1");
        let err = max_error(&a.ao, &b.ao);
        assert!(err <= 1e-5, "{estimator:?}: direct vs two-pass {err}");
        assert!(b.ao[10 * 120 + 7].is_nan());
    }
    let uniform = AoParams {
        accumulation: AoAccumulation::Direct,
        pattern: AoPattern::Uniform { grid: 1.0 },
        ..Default::default()
    };
    assert!(sweep(&ctx, &depth, &uniform).is_err(), "direct accumulation needs snap spacing 1");
}

#[test]
fn segments_keep_within_a_loop_iteration_limit() {
    use linesweep::LLVMPIPE_LOOP_ITERATIONS;
    use linesweep::apps::ao::segment_within;
    use linesweep::apps::ao::sweep::HULL_BLOCK_STEPS;
    // The default reach (~199 px, 256 entries) on lavapipe; a longer reach walks more per
    // sample and warms up longer, so it gets shorter segments; a full stack that compacts on
    // every push still gets one sample per thread; an unlimited device whole runs.
    let lavapipe = |reach, capacity| segment_within(LLVMPIPE_LOOP_ITERATIONS, reach, capacity, 1);
    assert_eq!(lavapipe(199.0, 256), 279);
    // `largest` warms up from a hull block's first step, up to 63 steps more.
    let aligned = segment_within(LLVMPIPE_LOOP_ITERATIONS, 199.0, 256, HULL_BLOCK_STEPS);
    assert!(aligned < 279 && aligned > 200, "{aligned}");
    assert!(lavapipe(44.0, 64) > lavapipe(100.0, 128) && lavapipe(100.0, 128) > lavapipe(199.0, 256));
    assert!(lavapipe(510.0, 512) >= 1);
    assert_eq!(segment_within(u64::MAX, 199.0, 256, 1), u32::MAX);
    // The automatic choice per device for the default reach.
    let (gpu, cpu) = (adapter("DiscreteGpu", None), adapter("Cpu", None));
    let lavapipe = adapter("Cpu", Some(LLVMPIPE_LOOP_ITERATIONS));
    // The map only sets the stack: rays of 256 samples hold the reach's 201 (256 entries).
    let (p, depth) = (AoParams::default(), builtin_scene(256, 4));
    let frame = 1920 * 1080;
    assert_eq!(p.segments_on(&gpu, &depth, 12 * frame), 380, "2^16 threads at 12 directions");
    assert_eq!(p.segments_on(&gpu, &depth, 16 * frame), 384, "at most MAX_SEGMENT");
    let hull = AoParams { estimator: Estimator::Largest, ..p.clone() };
    assert_eq!(hull.segments_on(&gpu, &depth, 16 * frame), 320, "at most MAX_HULL_SEGMENT");
    assert_eq!(hull.segments_on(&gpu, &depth, 4 * frame), 127, "below the cap, as integral");
    assert_eq!(p.segments_on(&gpu, &depth, 1000), 64, "at least MIN_SEGMENT");
    assert_eq!(p.segments_on(&cpu, &depth, 16 * frame), 0, "whole rays on a CPU without a limit");
    assert_eq!(p.segments_on(&lavapipe, &depth, 16 * frame), 279);
    // Rays shorter than the reach: a stack that holds a whole ray allows segments too.
    assert_eq!(p.segments_on(&gpu, &builtin_scene(64, 64), 16 * frame), 384);
    // A run tries whole rays first where the device ends long-running loops (its loop-limit
    // probe tells when they were cut), unless a length was asked for.
    assert_eq!(p.first_segments_on(&lavapipe, &depth, 16 * frame), 0);
    assert_eq!(p.first_segments_on(&gpu, &depth, 16 * frame), 384);
    let asked = AoParams { segment_steps: Some(100), ..AoParams::default() };
    assert_eq!(asked.first_segments_on(&lavapipe, &depth, 16 * frame), 100);
    // Without a reach segments warm up from the ray's start: only for cut whole rays.
    let no_reach = AoParams { falloff: Falloff { radius_sq: None, cutoff: 0.0 }, ..AoParams::default() };
    assert_eq!(no_reach.first_segments_on(&lavapipe, &depth, 16 * frame), 0);
    assert_eq!(no_reach.segments_on(&lavapipe, &depth, 16 * frame), UNBOUNDED_SEGMENT);
    assert_eq!(no_reach.segments_on(&gpu, &depth, 16 * frame), 0);
    assert_eq!(no_reach.segments_on(&cpu, &depth, 16 * frame), 0);
}

/// Without a reach (no falloff) the state remembers the whole ray, so each ray segment warms
/// up from the ray's start, and the segments equal whole rays and the CPU twin, in one-shot
/// runs and in the renderer's frames.
#[test]
fn segments_without_a_reach_warm_up_from_the_ray_start() {
    let Some(ctx) = common::gpu() else { return };
    let depth = builtin_scene(160, 120);
    let no_reach =
        AoParams { falloff: Falloff { radius_sq: None, cutoff: 0.0 }, ..params(Estimator::Integral, 8) };
    let cpu = sweep_cpu(&depth, &no_reach).unwrap();
    for (estimator, steps) in [(Estimator::Integral, 0), (Estimator::Integral, 16), (Estimator::Largest, 37)]
    {
        let p = AoParams { estimator, segment_steps: Some(steps), ..no_reach.clone() };
        let gpu = sweep(&ctx, &depth, &p).unwrap();
        assert_eq!(gpu.report.segment_steps, steps);
        let err = max_error(&gpu.ao, &cpu);
        assert!(err <= 1e-5, "{estimator:?}, {steps}-sample segments vs the CPU twin: {err}");
    }
    // The renderer's frames too.
    let err = renderer_frame_error(&ctx, &depth, &AoParams { segment_steps: Some(16), ..no_reach });
    assert!(err <= 1e-5, "renderer in 16-sample segments without a reach: {err}");
}

/// A trough whose floor rises ever more steeply along x: the two directions run along it (14
/// degrees off the x axis, opposite ways), and down it every sample's walk visits every entry
/// within the reach, four per loop iteration. Its rays of up to 1,900 samples reach
/// lavapipe's loop limit, which the kernel's probe reports; the run then falls back to
/// segments provably within the limit and matches the CPU twin. Whole rays asked for are an
/// error there, not a result cut short, in a one-shot run and in the renderer's frames.
#[test]
fn rays_cut_by_the_loop_limit_are_swept_again_in_segments() {
    use linesweep::apps::ao::AoError;
    use linesweep::apps::ao::renderer::AoRenderer;
    let Some(ctx) = common::gpu() else { return };
    let (w, h) = (2048u32, 480u32);
    let trough: Vec<f32> = (0..w * h).map(|i| 3000.0 - ((i % w) as f32 + 0.5).powi(2) / 2000.0).collect();
    let depth = DepthMap::new(w, h, trough).unwrap();
    let p = AoParams { directions: 2, ..AoParams::default() };
    let out = sweep(&ctx, &depth, &p).unwrap();
    let err = max_error(&out.ao, &sweep_cpu(&depth, &p).unwrap());
    assert!(err <= 1e-5, "{err}");
    let whole = AoParams { segment_steps: Some(0), ..p.clone() };
    let cut = sweep(&ctx, &depth, &whole);
    // The renderer's frames: its picked segments fit the limit; the probe tells of whole
    // rays cut, and a later frame that fits clears what an earlier one reported.
    let frame = |renderer: &AoRenderer| {
        submit_frame(&ctx, renderer, &depth);
        renderer.read_output(&ctx)
    };
    let picked = AoRenderer::new(&ctx, w, h, &p, 1.0, 1).unwrap();
    let err = max_error(&frame(&picked).unwrap(), &out.ao);
    assert!(err <= 1e-5, "renderer: {err}");
    let whole_frames = AoRenderer::new(&ctx, w, h, &whole, 1.0, 1).unwrap();
    let cut_frame = frame(&whole_frames);
    if ctx.summary.loop_iteration_limit.is_some() {
        assert!(out.report.segment_steps > 0, "the fallback's segments");
        assert!(matches!(cut, Err(AoError::LoopLimit(_))), "{:?}", cut.map(|o| o.report));
        assert!(matches!(cut_frame, Err(AoError::LoopLimit(_))), "renderer: {:?}", cut_frame.map(|_| ()));
        let flat = DepthMap::new(w, h, vec![1.0; (w * h) as usize]).unwrap();
        submit_frame(&ctx, &whole_frames, &flat);
        assert!(whole_frames.check_loop_limit(&ctx).is_ok(), "a flat frame's rays fit the limit");
    } else {
        assert!(max_error(&cut.unwrap().ao, &out.ao) <= 1e-5);
        assert!(max_error(&cut_frame.unwrap(), &out.ao) <= 1e-5, "renderer's whole rays");
    }
}

/// CPU devices keep the stack entries in workgroup memory where 8 lanes' stacks fit (a
/// 256-entry stack just fits lavapipe's 32 KiB), GPUs in storage buffers where the entries of
/// every thread fit one binding and the budget, else in the threads' own memory; a workgroup or
/// storage stack asked for that does not fit is an error, not a failed pipeline.
#[test]
fn stack_memory_follows_the_device() {
    let (gpu, cpu) = (adapter("DiscreteGpu", None), adapter("Cpu", None));
    let auto = AoParams::default();
    // 1920x1080 with 16 directions: 133,802 threads, 685 MB of stacks.
    let threads = 133_802;
    assert_eq!(auto.stack_memory_on(&cpu, 256, threads).unwrap(), StackMemory::Workgroup);
    assert_eq!(auto.stack_memory_on(&cpu, 512, threads).unwrap(), StackMemory::Private);
    assert_eq!(auto.stack_memory_on(&gpu, 256, threads).unwrap(), StackMemory::Storage);
    // Over the 1 GiB budget (64 directions) and over the test adapter's 1 GiB binding.
    assert_eq!(auto.stack_memory_on(&gpu, 256, 4 * threads).unwrap(), StackMemory::Private);
    assert_eq!(StackMemory::storage_bytes(256, threads), 685_066_240);
    let few_buffers = linesweep::AdapterSummary { max_storage_buffers_per_shader_stage: 8, ..gpu.clone() };
    assert_eq!(auto.stack_memory_on(&few_buffers, 256, threads).unwrap(), StackMemory::Private);
    let private = AoParams { stack_memory: Some(StackMemory::Private), ..AoParams::default() };
    assert_eq!(private.stack_memory_on(&cpu, 256, threads).unwrap(), StackMemory::Private);
    let workgroup = AoParams { stack_memory: Some(StackMemory::Workgroup), ..AoParams::default() };
    assert_eq!(workgroup.stack_memory_on(&gpu, 64, threads).unwrap(), StackMemory::Workgroup);
    let err = workgroup.stack_memory_on(&cpu, 512, threads).unwrap_err().to_string();
    assert!(err.contains("65536 bytes") && err.contains("32768"), "{err}");
    let storage = AoParams { stack_memory: Some(StackMemory::Storage), ..AoParams::default() };
    assert_eq!(storage.stack_memory_on(&cpu, 256, threads).unwrap(), StackMemory::Storage);
    // Asked for, storage stacks may pass the budget (1.23 GB here) while their entries fit one
    // binding (983 MB), but not the binding.
    let over_budget = 240_000;
    assert_eq!(storage.stack_memory_on(&gpu, 256, over_budget).unwrap(), StackMemory::Storage);
    let err = storage.stack_memory_on(&gpu, 512, over_budget).unwrap_err().to_string();
    assert!(err.contains("1966080000 bytes") && err.contains("1073741824"), "{err}");
}

/// Where the stack entries live changes no result: with each memory the GPU equals the CPU
/// twin with the default 256-entry stack (both estimators, both accumulations, NaN holes) and
/// with an 8-entry stack that fills and compacts. The storage and private stacks are the GPUs'
/// kernels, which lavapipe runs only here (it compiles the private one for over a minute).
#[test]
fn the_stack_memory_changes_no_result() {
    let Some(ctx) = common::gpu() else { return };
    let mut scene = builtin_scene(90, 70);
    scene.depth[20 * 90 + 33] = f32::NAN;
    let bowl = bowl_with_a_box();
    for memory in [StackMemory::Private, StackMemory::Workgroup, StackMemory::Storage] {
        for (depth, estimator, accumulation, capacity) in [
            (&scene, Estimator::Integral, AoAccumulation::Direct, None),
            (&scene, Estimator::Largest, AoAccumulation::TwoPass, None),
            (&bowl, Estimator::Integral, AoAccumulation::Auto, Some(8)),
        ] {
            let p = AoParams {
                accumulation,
                stack_capacity: capacity,
                stack_memory: Some(memory),
                ..params(estimator, 8)
            };
            let out = sweep(&ctx, depth, &p).unwrap();
            assert_eq!(out.stack_memory, memory, "the output says where the stacks were");
            let err = max_error(&out.ao, &sweep_cpu(depth, &p).unwrap());
            assert!(err <= 1e-5, "{memory:?} {estimator:?} {accumulation:?} {capacity:?}: {err}");
        }
    }
}

#[test]
fn stack_capacity_covers_the_falloff_reach() {
    let p = AoParams::default();
    let depth = builtin_scene(512, 4);
    // Reach sqrt(400 * 99) ~ 199 px: 201 samples -> 256 entries.
    assert_eq!(p.capacity(&depth), 256);
    let explicit = AoParams { stack_capacity: Some(512), ..p.clone() };
    assert_eq!(explicit.capacity(&depth), 512);
    let no_falloff = AoParams { falloff: Falloff { radius_sq: None, cutoff: 0.0 }, ..AoParams::default() };
    assert_eq!(no_falloff.capacity(&depth), 512);
    // Pinhole: the nearest receiver (depth 100 at focal 400: a quarter unit per pixel) sees
    // the 199-unit reach as ~796 px, more than the largest stack.
    let mut near = vec![300.0; 1024];
    near[0] = 100.0;
    let near = DepthMap::new(1024, 1, near).unwrap();
    let pinhole = AoParams { camera: Camera::Pinhole { focal: 400.0 }, ..p.clone() };
    assert_eq!(pinhole.capacity(&near), 512);
    // At focal 50 (two units per pixel at depth 100) the reach is ~99.5 px: 128 entries.
    let wide = AoParams { camera: Camera::Pinhole { focal: 50.0 }, ..AoParams::default() };
    assert_eq!(wide.capacity(&near), 128);
}

#[test]
fn stack_capacity_is_at_most_the_longest_ray() {
    let no_falloff = AoParams { falloff: Falloff { radius_sq: None, cutoff: 0.0 }, ..AoParams::default() };
    // SnapToGrid rays hold at most the longer side's pixels (over the spacing).
    assert_eq!(no_falloff.capacity(&builtin_scene(120, 90)), 128);
    assert_eq!(no_falloff.capacity(&builtin_scene(256, 256)), 256);
    let spaced = AoParams { pattern: AoPattern::SnapToGrid { spacing: 2 }, ..no_falloff.clone() };
    assert_eq!(spaced.capacity(&builtin_scene(256, 256)), 128);
    // Uniform rays run up to the diagonal: 150 px at grid 1, 151 samples.
    let uniform = AoParams { pattern: AoPattern::Uniform { grid: 1.0 }, ..no_falloff.clone() };
    assert_eq!(uniform.capacity(&builtin_scene(120, 90)), 256);
    // The reach bounds it where it is shorter than the rays; the falloff's 199 px does not here.
    assert_eq!(AoParams::default().capacity(&builtin_scene(16, 16)), 16);
    assert_eq!(AoParams::default().capacity(&builtin_scene(1024, 16)), 256);
}

/// Heights `0.005 (width - x)^2`, falling along +x and steeper behind: a ray along +x keeps
/// every sample on its stack (each lower than the last, so none is covered), and looking back
/// each farther sample rises above the last one's elevation, so every entry is an occluder.
fn falling_bowl_side(width: u32, height: u32) -> DepthMap {
    let depth =
        (0..height).flat_map(|_| (0..width).map(move |x| -0.005 * ((width - x) as f32).powi(2))).collect();
    DepthMap::new(width, height, depth).unwrap()
}

#[test]
fn a_stack_that_holds_the_longest_ray_drops_nothing() {
    let depth = falling_bowl_side(128, 128);
    let no_falloff =
        AoParams { falloff: Falloff { radius_sq: None, cutoff: 0.0 }, ..params(Estimator::Integral, 16) };
    assert_eq!(no_falloff.capacity(&depth), 128);
    let full = sweep_cpu(&depth, &AoParams { stack_capacity: Some(512), ..no_falloff.clone() }).unwrap();
    let automatic = sweep_cpu(&depth, &no_falloff).unwrap();
    assert!(max_error(&automatic, &full) == 0.0, "{}", max_error(&automatic, &full));
    // A stack of half the ray drops occluders here, so the bowl's side does fill the stack.
    let half = sweep_cpu(&depth, &AoParams { stack_capacity: Some(64), ..no_falloff.clone() }).unwrap();
    assert!(max_error(&half, &full) > 1e-3, "{}", max_error(&half, &full));
    if let Some(ctx) = common::gpu() {
        let gpu = sweep(&ctx, &depth, &no_falloff).unwrap().ao;
        assert!(max_error(&gpu, &automatic) <= 1e-5, "GPU vs CPU twin: {}", max_error(&gpu, &automatic));
        // The default falloff's 199 px reach is longer than these rays: the 128-entry stack
        // holds a whole ray, so segments warmed up over the reach are exact.
        let falloff = AoParams { segment_steps: Some(16), ..params(Estimator::Integral, 16) };
        assert_eq!(falloff.capacity(&depth), 128);
        let err =
            max_error(&sweep(&ctx, &depth, &falloff).unwrap().ao, &sweep_cpu(&depth, &falloff).unwrap());
        assert!(err <= 1e-5, "16-sample segments, reach beyond the rays: {err}");
    }
}

/// The depth map of the segment tests: the built-in scene at 120x90 with a NaN hole.
fn segment_test_depth() -> DepthMap {
    let mut depth = builtin_scene(120, 90);
    depth.depth[40 * 120 + 33] = f32::NAN;
    depth
}

/// Whole-ray parameters of the segment tests, 12 directions: the falloff's reach, sqrt(100 *
/// 19) ~ 44 world units, is 62 px at 0.7 units per pixel and fits the stack.
fn whole_rays(estimator: Estimator, accumulation: AoAccumulation) -> AoParams {
    AoParams {
        falloff: Falloff { radius_sq: Some(100.0), cutoff: 0.05 },
        camera: Camera::Ortho { pixel_size: 0.7 },
        accumulation,
        segment_steps: Some(0),
        ..params(estimator, 12)
    }
}

#[test]
fn ray_segments_equal_whole_rays() {
    let Some(ctx) = common::gpu() else { return };
    let depth = segment_test_depth();
    for (estimator, accumulation) in [
        (Estimator::Integral, AoAccumulation::Direct),
        (Estimator::Largest, AoAccumulation::TwoPass),
        (Estimator::Horizon, AoAccumulation::Direct),
    ] {
        let whole = whole_rays(estimator, accumulation);
        let cpu = sweep_cpu(&depth, &whole).unwrap();
        let reference = sweep(&ctx, &depth, &whole).unwrap();
        assert!(reference.report.batches.iter().all(|b| b.threads == b.rays));
        for steps in [1, 16, 37] {
            let p = AoParams { segment_steps: Some(steps), ..whole.clone() };
            let out = sweep(&ctx, &depth, &p).unwrap();
            assert!(out.report.batches.iter().all(|b| b.threads > b.rays), "{steps}-sample segments");
            let err = max_error(&out.ao, &cpu);
            assert!(err <= 1e-5, "{estimator:?}, {steps}-sample segments vs CPU: {err}");
            assert!(max_error(&out.ao, &reference.ao) <= 1e-5);
        }
    }
}

/// `largest`'s ends hull (`AoParams::ends_hull`) lets a chord reach back past a
/// segment's warm-up, so a segment can keep an entry the whole ray pops: its result depends on
/// where a device cuts its rays, by little (on lavapipe RMSE 2.2e-4 and at most 0.0037 with
/// 1-sample segments, 9e-6 and 0.0009 with 37). Its pops at near-ties of the chord test also
/// depend on how a device rounds the end heights: a driver may fuse `occluder_height`'s
/// multiply and add (NVIDIA's does, lavapipe's and the CPU twin's do not; WGSL's `fma` may be
/// unfused too, so it cannot pin them), which on the H100 set 32 of this scene's 10,800 pixels
/// apart from the twin's whole rays, RMSE 5.6e-5 and at most 0.0038. The CPU twin with a fused
/// height against lavapipe gives the same 32. The workgroup order still changes nothing.
#[test]
fn ends_hull_segments_stay_near_whole_rays() {
    let Some(ctx) = common::gpu() else { return };
    let depth = segment_test_depth();
    let whole = AoParams { ends_hull: true, ..whole_rays(Estimator::Largest, AoAccumulation::TwoPass) };
    assert_eq!(whole.stack_kind(), StackKind::EndsHull);
    let cpu = sweep_cpu(&depth, &whole).unwrap();
    let reference = sweep(&ctx, &depth, &whole).unwrap();
    let (err, worst) = (rmse(&reference.ao, &cpu), max_error(&reference.ao, &cpu));
    let apart = reference.ao.iter().zip(&cpu).filter(|(a, b)| (**a - **b).abs() > 1e-5).count();
    println!("whole rays vs CPU: RMSE {err:.2e}, at most {worst:.4}, {apart} pixels apart");
    assert!(
        apart * 100 <= cpu.len() && err <= 2e-4 && worst <= 0.01,
        "whole rays vs CPU: {apart} pixels apart, RMSE {err}, at most {worst}"
    );
    for steps in [1, 16, 37] {
        let thread =
            AoParams { segment_steps: Some(steps), workgroup_order: WorkgroupOrder::Thread, ..whole.clone() };
        let out = sweep(&ctx, &depth, &thread).unwrap();
        let (err, worst) = (rmse(&out.ao, &cpu), max_error(&out.ao, &cpu));
        println!("{steps}-sample segments vs whole rays: RMSE {err:.2e}, at most {worst:.4}");
        assert!(err <= 5e-4 && worst <= 0.01, "{steps}-sample segments: RMSE {err}, at most {worst}");
        let ranked = AoParams { workgroup_order: WorkgroupOrder::LongestFirst, ..thread };
        let order_err = max_error(&sweep(&ctx, &depth, &ranked).unwrap().ao, &out.ao);
        assert!(order_err <= 1e-6, "{steps}-sample segments: longest first vs thread order {order_err}");
    }
}

#[test]
fn drift_segments_shorten_slow_directions_and_equal_whole_rays() {
    // Seed 7's 8 directions: four run 1.3 degrees off an axis (drift 0.023), four 43.7 degrees
    // (drift 0.96). With 1000 edge visits the slow ones get MIN_SEGMENT-sample segments, the
    // others the asked-for 200, and the result is still the whole rays'.
    let Some(ctx) = common::gpu() else { return };
    let depth = builtin_scene(150, 100);
    let falloff = Falloff { radius_sq: Some(100.0), cutoff: 0.05 };
    // The bound is picked only where the segments are picked for a GPU, over exact lines.
    let picked = Some(DriftSegments { edge_visits: DRIFT_EDGE_VISITS, shortest: MIN_SEGMENT });
    let gpu = adapter("DiscreteGpu", None);
    let base = params(Estimator::Integral, 8);
    assert_eq!(base.drift_segments_on(&gpu, &depth), picked);
    let hull = params(Estimator::Largest, 8);
    let hull_picked = Some(DriftSegments { edge_visits: HULL_DRIFT_EDGE_VISITS, shortest: MIN_SEGMENT });
    assert_eq!(hull.drift_segments_on(&gpu, &depth), hull_picked);
    // A run's segments fixed for another run (the bench's frames) keep the bound with them.
    assert_eq!(base.settled_on(&gpu, &depth, 254).drift_segments_on(&gpu, &depth), picked);
    let asked = AoParams { segment_steps: Some(254), ..base.clone() };
    assert_eq!(asked.settled_on(&gpu, &depth, 254).drift_segments_on(&gpu, &depth), None);
    for (why, p, on) in [
        ("a CPU device", base.clone(), adapter("Cpu", None)),
        ("a loop limit", base.clone(), adapter("DiscreteGpu", Some(linesweep::LLVMPIPE_LOOP_ITERATIONS))),
        ("a segment length asked for", AoParams { segment_steps: Some(256), ..base.clone() }, gpu.clone()),
        (
            "no reach",
            AoParams { falloff: Falloff { radius_sq: None, cutoff: 0.0 }, ..base.clone() },
            gpu.clone(),
        ),
        ("pixel-centre depths", AoParams { interpolate: false, ..base.clone() }, gpu.clone()),
        ("none asked for", AoParams { drift_edge_visits: Some(0), ..base.clone() }, gpu.clone()),
    ] {
        assert_eq!(p.drift_segments_on(&on, &depth), None, "{why}");
    }
    for estimator in [Estimator::Integral, Estimator::Largest] {
        let whole = AoParams { falloff, segment_steps: Some(0), ..params(estimator, 8) };
        let cpu = sweep_cpu(&depth, &whole).unwrap();
        let plain = AoParams { segment_steps: Some(200), ..whole.clone() };
        let drifting = AoParams { drift_edge_visits: Some(1000), ..plain.clone() };
        let bound = drifting.drift_segments_on(&ctx.summary, &depth);
        assert_eq!(bound, Some(DriftSegments { edge_visits: 1000, shortest: MIN_SEGMENT }));
        let plain_out = sweep(&ctx, &depth, &plain).unwrap();
        let out = sweep(&ctx, &depth, &drifting).unwrap();
        assert_eq!(plain_out.report.shortest_segment_steps, 200);
        assert_eq!((out.report.segment_steps, out.report.shortest_segment_steps), (200, MIN_SEGMENT));
        let threads = |o: &AoOutput| o.report.batches.iter().map(|b| b.threads).sum::<u64>();
        assert!(threads(&out) > threads(&plain_out), "{} against {}", threads(&out), threads(&plain_out));
        let err = max_error(&out.ao, &cpu);
        assert!(err <= 1e-5, "{estimator:?}, drift segments vs CPU: {err}");
        let err = renderer_frame_error(&ctx, &depth, &drifting);
        assert!(err <= 1e-5, "{estimator:?}, renderer with drift segments vs CPU: {err}");
    }
}

#[test]
fn longest_first_workgroups_equal_thread_order() {
    // CPU devices run thread order by default, so this is where CI runs the ranked order end
    // to end: segments of unequal walks (warm-ups cut short at the rays' starts) reorder the
    // workgroups, and a thread still computes what it computes in thread order.
    let Some(ctx) = common::gpu() else { return };
    let depth = builtin_scene(150, 100);
    let falloff = Falloff { radius_sq: Some(100.0), cutoff: 0.05 };
    for (estimator, accumulation) in
        [(Estimator::Integral, AoAccumulation::Direct), (Estimator::Largest, AoAccumulation::TwoPass)]
    {
        let thread = AoParams {
            falloff,
            accumulation,
            segment_steps: Some(29),
            workgroup_order: WorkgroupOrder::Thread,
            ..params(estimator, 16)
        };
        let cpu = sweep_cpu(&depth, &thread).unwrap();
        let in_order = sweep(&ctx, &depth, &thread).unwrap();
        let ranked = AoParams { workgroup_order: WorkgroupOrder::LongestFirst, ..thread.clone() };
        let out = sweep(&ctx, &depth, &ranked).unwrap();
        assert_eq!(
            (in_order.report.workgroup_order, out.report.workgroup_order),
            ("thread", "longest-first")
        );
        // Direct accumulation sums the directions with atomics, in the order they arrive.
        let err = max_error(&out.ao, &in_order.ao);
        assert!(err <= 1e-6, "{estimator:?}: longest first vs thread order {err}");
        assert!(max_error(&out.ao, &cpu) <= 1e-5, "{estimator:?}: longest first vs CPU");
    }
}

#[test]
fn pinhole_camera_measures_distances_at_each_receivers_depth() {
    let mut depth = builtin_scene(96, 64);
    depth.depth[5 * 96 + 70] = -3.0;
    let falloff = Falloff { radius_sq: Some(100.0), cutoff: 0.05 };
    let pinhole =
        AoParams { camera: Camera::Pinhole { focal: 200.0 }, falloff, ..params(Estimator::Integral, 12) };
    let (_, pats) = patterns(&depth, &pinhole).unwrap();
    let swept = sweep_cpu(&depth, &pinhole).unwrap();
    let same_samples = brute_along_patterns_cpu(&depth, &pinhole, &pats).unwrap();
    assert!(max_error(&swept, &same_samples) <= 1e-5, "sweep vs brute force on its samples");
    assert!(swept[5 * 96 + 70].is_nan(), "depth <= 0 is behind the eye: no geometry");
    // On the ground (depth 100) a pixel is 100 / 200 world units, as in ortho:0.5 (where the
    // negative depth must be declared no geometry).
    let ortho = AoParams { camera: Camera::Ortho { pixel_size: 0.5 }, invalid_below: 0.0, ..pinhole.clone() };
    let ortho_ao = sweep_cpu(&depth, &ortho).unwrap();
    let ground: Vec<usize> = (0..depth.depth.len()).filter(|&i| depth.depth[i] == 100.0).collect();
    assert!(ground.len() > 1000);
    let err = ground.iter().map(|&i| (swept[i] - ortho_ao[i]).abs()).fold(0.0, f32::max);
    assert!(err <= 1e-5, "ground pixels: pinhole vs ortho:0.5 differ by {err}");
    let nearer = (0..depth.depth.len()).filter(|&i| depth.depth[i] < 99.0 && swept[i] != ortho_ao[i]).count();
    assert!(nearer > 0, "nearer pixels see other distances");
    let brute_ref = brute_cpu(&depth, &pinhole, &uniform_azimuths(12, 1.0)).unwrap();
    if let Some(ctx) = common::gpu() {
        let gpu = sweep(&ctx, &depth, &pinhole).unwrap().ao;
        assert!(max_error(&gpu, &swept) <= 1e-5, "GPU vs CPU twin: {}", max_error(&gpu, &swept));
        let gpu_brute = brute(&ctx, &depth, &pinhole, &uniform_azimuths(12, 1.0)).unwrap().ao;
        assert!(max_error(&gpu_brute, &brute_ref) <= 1e-5);
    }
}

#[test]
fn v_groove_matches_its_closed_form() {
    // Height a |x - x0| across the image, x0 a pixel centre, no falloff: from the groove's
    // bottom every sample along azimuth u is at elevation atan(a |u_x|), so each azimuth adds
    // exactly sin(atan(a |u_x|)) = a |u_x| / sqrt(1 + a^2 u_x^2).
    let ctx = common::gpu();
    let (w, h, x0) = (129u32, 129u32, 64u32);
    for a in [0.5f32, 1.0, 2.0] {
        let d: Vec<f32> = (0..w * h).map(|i| 100.0 - a * (i % w).abs_diff(x0) as f32).collect();
        let depth = DepthMap::new(w, h, d).unwrap();
        let falloff = Falloff { radius_sq: None, cutoff: 0.0 };
        let p = AoParams { directions: 64, falloff, stack_capacity: Some(64), ..Default::default() };
        let (_, pats) = patterns(&depth, &p).unwrap();
        let a = a as f64;
        let occluded: f64 = pattern_azimuths(&pats)
            .iter()
            .map(|u| {
                let ux = u[0] / u[0].hypot(u[1]);
                a * ux.abs() / (1.0 + a * a * ux * ux).sqrt()
            })
            .sum();
        let want = 1.0 - occluded / pats.len() as f64;
        let bottom = ((h / 2) * w + x0) as usize;
        let cpu = sweep_cpu(&depth, &p).unwrap()[bottom] as f64;
        println!("V-groove slope {a}: sweep {cpu:.5}, closed form {want:.5}");
        assert!((cpu - want).abs() <= 1e-3, "slope {a}: CPU twin {cpu} vs {want}");
        if let Some(ctx) = &ctx {
            let gpu = sweep(ctx, &depth, &p).unwrap().ao[bottom] as f64;
            assert!((gpu - want).abs() <= 1e-3, "slope {a}: GPU {gpu} vs {want}");
        }
    }
}

#[test]
fn renderer_progressive_steps_match_their_cpu_twins() {
    use linesweep::apps::ao::renderer::{AoRenderer, DepthInput};
    use linesweep::apps::ao::sweep_cpu_progressive;
    let Some(ctx) = common::gpu() else { return };
    let depth = builtin_scene(80, 56);
    let p = params(Estimator::Integral, 12);
    let renderer = AoRenderer::new(&ctx, 80, 56, &p, 1.0, 4).unwrap();
    assert_eq!(renderer.steps(), 4);
    let input = depth_buffer(&ctx, &depth);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    renderer.record_depth(&mut encoder, &ctx, DepthInput::Buffer(&input)).unwrap();
    ctx.queue.submit([encoder.finish()]);
    let mut previous = None;
    for step in 0..4 {
        let mut encoder = ctx.device.create_command_encoder(&Default::default());
        renderer.record_step(&mut encoder, step).unwrap();
        ctx.queue.submit([encoder.finish()]);
        let gpu = renderer.read_output(&ctx).unwrap();
        let cpu = sweep_cpu_progressive(&depth, renderer.params(), 4, step).unwrap();
        let err = max_error(&gpu, &cpu);
        assert!(err <= 1e-5, "step {step}: |gpu - cpu| = {err}");
        if let Some(prev) = previous.replace(gpu.clone()) {
            assert!(rmse(&gpu, &prev) > 1e-4, "step {step} adds directions");
        }
    }
    let full = sweep(&ctx, &depth, renderer.params()).unwrap().ao;
    let err = max_error(previous.as_ref().unwrap(), &full);
    assert!(err <= 1e-5, "the last step is the whole sweep: {err}");
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    let small = ctx.device.create_buffer(&linesweep::wgpu::BufferDescriptor {
        label: None,
        size: 64,
        usage: linesweep::wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let err = renderer.record_depth(&mut encoder, &ctx, DepthInput::Buffer(&small)).unwrap_err();
    assert!(err.to_string().contains("needs 17920 bytes"), "{err}");
    assert!(renderer.record_step(&mut encoder, 4).is_err());
}

#[test]
fn renderer_rebuilds_only_what_a_change_needs() {
    use linesweep::apps::ao::renderer::AoRenderer;
    let Some(ctx) = common::gpu() else { return };
    let frame = |renderer: &AoRenderer, depth: &DepthMap| {
        submit_frame(&ctx, renderer, depth);
        let expected = sweep(&ctx, depth, renderer.params()).unwrap().ao;
        let err = max_error(&renderer.read_output(&ctx).unwrap(), &expected);
        assert!(err <= 1e-5, "{:?}: |renderer - sweep| = {err}", renderer.size());
    };
    let depth = builtin_scene(64, 40);
    let mut renderer = AoRenderer::new(&ctx, 64, 40, &params(Estimator::Integral, 8), 1.0, 1).unwrap();
    frame(&renderer, &depth);
    renderer.set_seed(&ctx, 11).unwrap();
    renderer.set_directions(&ctx, 12).unwrap();
    assert_eq!(renderer.compilations(), 1, "seed and direction count leave the kernel as it was");
    assert_eq!((renderer.params().seed, renderer.params().directions), (11, 12));
    frame(&renderer, &depth);
    renderer.resize(&ctx, 48, 72).unwrap();
    frame(&renderer, &builtin_scene(48, 72));
    assert!(renderer.resize(&ctx, 0, 10).is_err(), "an empty frame is refused");
    assert_eq!(renderer.size(), (48, 72), "a failed resize keeps the renderer as it was");
    frame(&renderer, &builtin_scene(48, 72));
}

/// The column-major depth plane (on by default on GPUs, off on CPU devices) changes where the
/// kernel reads and adds, not what it computes: with and without it the GPU equals the CPU
/// twin, for both patterns, both accumulations, ray segments and the renderer's copy.
#[test]
fn the_column_plane_changes_no_result() {
    use linesweep::apps::ao::{sweep_uploaded, upload_depth};
    let Some(ctx) = common::gpu() else { return };
    let mut depth = builtin_scene(90, 70);
    depth.depth[20 * 90 + 33] = f32::NAN;
    for column_plane in [Some(true), Some(false)] {
        for (estimator, pattern, accumulation, segment) in [
            (Estimator::Integral, AoPattern::SnapToGrid { spacing: 1 }, AoAccumulation::Direct, Some(16)),
            (Estimator::Largest, AoPattern::SnapToGrid { spacing: 1 }, AoAccumulation::TwoPass, Some(0)),
            (Estimator::Integral, AoPattern::SnapToGrid { spacing: 2 }, AoAccumulation::TwoPass, None),
        ] {
            let p = AoParams {
                pattern,
                accumulation,
                segment_steps: segment,
                column_plane,
                ..params(estimator, 12)
            };
            let err = max_error(&sweep(&ctx, &depth, &p).unwrap().ao, &sweep_cpu(&depth, &p).unwrap());
            assert!(err <= 1e-5, "{column_plane:?} {estimator:?} {pattern:?} {accumulation:?}: {err}");
        }
        // The Uniform pattern in segments (rays may start at negative steps): its f32 lookups
        // may pick a neighbouring sample at ties (see `gpu_sweep_matches_cpu_twin`).
        let uniform = AoParams {
            pattern: AoPattern::Uniform { grid: 1.0 },
            segment_steps: Some(16),
            column_plane,
            ..params(Estimator::Integral, 12)
        };
        let segmented = sweep(&ctx, &depth, &uniform).unwrap().ao;
        let err = rmse(&segmented, &sweep_cpu(&depth, &uniform).unwrap());
        assert!(err <= 1e-3, "{column_plane:?} Uniform in segments: {err}");
        let whole = sweep(&ctx, &depth, &AoParams { segment_steps: Some(0), ..uniform.clone() }).unwrap().ao;
        let err = max_error(&segmented, &whole);
        assert!(err <= 1e-5, "{column_plane:?} Uniform: segments vs whole rays {err}");
        let err =
            renderer_frame_error(&ctx, &depth, &AoParams { column_plane, ..params(Estimator::Integral, 8) });
        assert!(err <= 1e-5, "renderer {column_plane:?}: {err}");
    }
    // An uploaded depth map has the default layout of its device; asking for the other is an error.
    let upload = upload_depth(&ctx, &depth);
    let default = sweep_uploaded(&ctx, &depth, &upload, &params(Estimator::Integral, 8));
    assert!(default.is_ok());
    let on_gpu = AoParams::default().column_plane_on(&ctx.summary);
    let other = AoParams { column_plane: Some(!on_gpu), ..params(Estimator::Integral, 8) };
    assert!(matches!(
        sweep_uploaded(&ctx, &depth, &upload, &other),
        Err(linesweep::apps::ao::AoError::Input(_))
    ));
}
