//! AO where methods fail: depth discontinuities, thin spikes, NaN holes, invalid depth,
//! degenerate image sizes and an 8192x8192 map that must be batched.

#[path = "common/ao_errors.rs"]
mod ao_errors;
mod common;

use ao_errors::{max_error, rmse};
use linesweep::apps::ao::brute::{brute_along_patterns_at, brute_along_patterns_cpu};
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{AoParams, DepthMap, Estimator, Falloff, patterns, sweep, sweep_cpu};

/// Checks the GPU sweep and its CPU twin on `depth`: finite and in [0, 1] where the depth is
/// geometry, NaN where it is not, the GPU equal to the twin, and the twin equal to the brute
/// force over the same samples; for `largest`, whose sweep takes its maximum over Timonen's
/// hull, within the RMSE bound for it (0.005) instead.
fn check_against_reference(depth: &DepthMap, p: &AoParams) {
    let (_, pats) = patterns(depth, p).unwrap();
    let reference = brute_along_patterns_cpu(depth, p, &pats).unwrap();
    let cpu = sweep_cpu(depth, p).unwrap();
    let gpu = common::gpu().map(|ctx| sweep(&ctx, depth, p).unwrap().ao);
    let exact = p.estimator != Estimator::Largest;
    if let Some(gpu) = &gpu {
        assert!(max_error(gpu, &cpu) <= 1e-5, "gpu vs the CPU twin: {}", max_error(gpu, &cpu));
    }
    for (i, &z) in depth.depth.iter().enumerate() {
        let valid = z.is_finite() && z >= p.invalid_below;
        for (name, v) in [("cpu", Some(cpu[i])), ("gpu", gpu.as_ref().map(|g| g[i]))] {
            let Some(v) = v else { continue };
            if valid {
                assert!(v.is_finite() && (0.0..=1.0).contains(&v), "{name} pixel {i}: {v}");
                assert!(
                    !exact || (v - reference[i]).abs() <= 1e-5,
                    "{name} pixel {i}: {v} vs reference {}",
                    reference[i]
                );
            } else {
                assert!(v.is_nan(), "{name} pixel {i} has no geometry but got {v}");
            }
        }
    }
    let rmse = rmse(&cpu, &reference);
    assert!(rmse <= if exact { 1e-5 } else { 0.005 }, "{:?}: RMSE {rmse} against the reference", p.estimator);
}

#[test]
fn depth_discontinuities_and_thin_spikes() {
    let mut depth = builtin_scene(90, 70);
    for (x, y, h) in [(10u32, 60u32, 500.0f32), (45, 5, 80.0), (89, 69, 1e4)] {
        depth.depth[(y * 90 + x) as usize] -= h;
    }
    for estimator in [Estimator::Integral, Estimator::Largest] {
        check_against_reference(&depth, &AoParams { estimator, directions: 12, ..Default::default() });
    }
}

#[test]
fn nan_holes_and_invalid_depth_occlude_nothing() {
    let mut depth = builtin_scene(80, 60);
    for y in 20..30 {
        for x in 10..25 {
            depth.depth[y * 80 + x] = f32::NAN;
        }
    }
    depth.depth[5 * 80 + 70] = f32::INFINITY;
    depth.depth[6 * 80 + 70] = f32::NEG_INFINITY;
    depth.depth[50 * 80 + 5] = -1e6;
    let p = AoParams { directions: 12, invalid_below: -1e5, ..Default::default() };
    check_against_reference(&depth, &p);
    // A tall wall of invalid depth must not shadow anything: the map equals the flat plane's.
    let mut wall = DepthMap::new(40, 30, vec![10.0; 1200]).unwrap();
    for y in 0..30 {
        wall.depth[y * 40 + 20] = -1e6;
    }
    let ao = sweep_cpu(&wall, &p).unwrap();
    assert!(ao.iter().enumerate().all(|(i, v)| if i % 40 == 20 { v.is_nan() } else { *v == 1.0 }));
}

#[test]
fn degenerate_sizes() {
    for (w, h) in [(1u32, 1u32), (1, 17), (23, 1), (2, 2)] {
        let mut depth = DepthMap::new(w, h, (0..w * h).map(|i| 5.0 - (i % 3) as f32).collect()).unwrap();
        if w * h == 1 {
            depth.depth[0] = 3.0;
        }
        check_against_reference(&depth, &AoParams { directions: 8, ..Default::default() });
    }
    let single = DepthMap::new(1, 1, vec![3.0]).unwrap();
    assert_eq!(sweep_cpu(&single, &AoParams::default()).unwrap(), vec![1.0]);
    assert!(DepthMap::new(0, 4, vec![]).is_err());
    assert!(DepthMap::new(2, 2, vec![1.0; 3]).is_err());
}

#[test]
fn huge_maps_are_batched_not_refused() {
    let Some(ctx) = common::gpu() else { return };
    let n = 8192u32;
    let depth = builtin_scene(n, n);
    // Falloff reach sqrt(100 * 99) ~ 99.5 px fits the automatic 128-entry stack, so the sweep
    // is exact up to the cutoff and must equal the brute force on the same samples.
    let falloff = Falloff { radius_sq: Some(100.0), cutoff: 0.01 };
    let p = AoParams { directions: 2, falloff, ..Default::default() };
    assert_eq!(p.capacity(&depth), 128);
    let out = sweep(&ctx, &depth, &p).unwrap();
    let limit = ctx.plan_limits().max_binding_bytes;
    if (n as u64 * n as u64 * 4) > limit {
        assert!(
            out.report.batches.len() > 1 || out.report.cell_chunks > 1,
            "{} bytes per direction must be split",
            n * n * 4
        );
    }
    assert!(out.ao.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
    let (_, pats) = patterns(&depth, &p).unwrap();
    let pixels: Vec<(u32, u32)> = (0..64).map(|i| ((i * 977) % n, (i * 1663 + 11) % n)).collect();
    let reference = brute_along_patterns_at(&depth, &p, &pats, &pixels).unwrap();
    for (&(x, y), r) in pixels.iter().zip(reference) {
        let v = out.ao[(y * n + x) as usize];
        assert!((v - r).abs() <= 1e-5, "({x}, {y}): {v} vs {r}");
    }
}
