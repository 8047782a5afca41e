//! AO with a normal map (`AoParams::normals`): tangent elevations against closed forms (a
//! tilted plane with its own normals, a flat plane under tilted normals), the sweep's occluder
//! stack against the unpruned walk over the same samples where tangents point down, GPU vs
//! CPU twin, sweep vs brute force, and bad normal maps.

#[path = "common/ao_errors.rs"]
mod ao_errors;
mod common;

use ao_errors::{max_error, rmse};

use std::sync::Arc;

use linesweep::apps::ao::brute::{brute, brute_along_patterns_cpu, brute_cpu, uniform_azimuths};
use linesweep::apps::ao::directional::EnvMap;
use linesweep::apps::ao::normals::{tangent_sin, unit_azimuth};
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{
    AoAccumulation, AoParams, AoPattern, Camera, DepthMap, Estimator, NormalMap, directional_occlusion_cpu,
    normals_from_depth, pattern_azimuths, patterns, sweep, sweep_cpu,
};
use linesweep::io::Raster;

/// `depth = 100 - gx x - gy y` (pixel centres, one world unit per pixel) and its exact normal
/// `(-gx, -gy, 1)` normalised: the height `H = -depth` rises by `gx` per pixel along x.
fn tilted_plane(width: u32, height: u32, g: [f32; 2]) -> (DepthMap, NormalMap) {
    let depth = (0..height)
        .flat_map(|y| (0..width).map(move |x| 100.0 - g[0] * (x as f32 + 0.5) - g[1] * (y as f32 + 0.5)))
        .collect();
    let normals =
        NormalMap::new(width, height, vec![[-g[0], -g[1], 1.0]; (width * height) as usize]).unwrap();
    (DepthMap::new(width, height, depth).unwrap(), normals)
}

/// The pixels at least `margin` pixels inside the image.
fn interior(depth: &DepthMap, margin: u32) -> Vec<usize> {
    (margin..depth.height - margin)
        .flat_map(|y| (margin..depth.width - margin).map(move |x| (y * depth.width + x) as usize))
        .collect()
}

#[test]
fn a_tilted_plane_with_its_normals_is_unoccluded() {
    // R = 16 reaches 40 pixels; the interior beyond that reach from the border never meets
    // the border's one-sided occluder interpolation. The snap pattern's occluders are
    // interpolated onto the exact line, so they lie on the plane; the Uniform pattern samples
    // the nearest pixel, up to half a pixel off the plane, and is not exact here (nor without
    // normals).
    let (depth, normals) = tilted_plane(100, 90, [0.5, -0.3]);
    let inside = interior(&depth, 42);
    let falloff = linesweep::apps::ao::Falloff { radius_sq: Some(16.0), cutoff: 0.01 };
    let ctx = common::gpu();
    for estimator in [Estimator::Integral, Estimator::Largest] {
        for accumulation in [AoAccumulation::Direct, AoAccumulation::TwoPass] {
            let pattern = AoPattern::SnapToGrid { spacing: 1 };
            let plain = AoParams { estimator, accumulation, falloff, directions: 16, ..Default::default() };
            let with = AoParams { normals: Some(Arc::new(normals.clone())), ..plain.clone() };
            let az = uniform_azimuths(16, 1.0);
            let gpu = |p: &AoParams| ctx.as_ref().map(|c| sweep(c, &depth, p).unwrap().ao);
            let mut runs = vec![("sweep gpu", gpu(&with), gpu(&plain))];
            // The CPU twin and the brute force do not depend on the accumulation: once.
            if accumulation == AoAccumulation::Direct {
                let gpu_brute = |p: &AoParams| ctx.as_ref().map(|c| brute(c, &depth, p, &az).unwrap().ao);
                runs.extend([
                    (
                        "sweep cpu",
                        Some(sweep_cpu(&depth, &with).unwrap()),
                        Some(sweep_cpu(&depth, &plain).unwrap()),
                    ),
                    (
                        "brute cpu",
                        Some(brute_cpu(&depth, &with, &az).unwrap()),
                        Some(brute_cpu(&depth, &plain, &az).unwrap()),
                    ),
                    ("brute gpu", gpu_brute(&with), gpu_brute(&plain)),
                ]);
            }
            for (name, with_normals, without) in runs {
                let (Some(with_normals), Some(without)) = (with_normals, without) else { continue };
                let lowest = inside.iter().map(|&i| with_normals[i]).fold(1.0f32, f32::min);
                let plain_mean = inside.iter().map(|&i| without[i] as f64).sum::<f64>() / inside.len() as f64;
                let what = format!("{estimator:?} {pattern:?} {accumulation:?} {name}");
                println!("{what}: lowest {lowest}, without normals mean {plain_mean:.4}");
                // Every occluder lies on the tangent plane: 1 up to f32 rounding.
                assert!(lowest >= 1.0 - 1e-5, "{what}: {lowest}");
                assert!(plain_mean < 0.97, "{what}: uphill occludes, {plain_mean}");
            }
        }
    }
}

/// Closed form of a flat plane under a constant tilted normal map: every sample is at the
/// receiver's height (elevation 0), so along azimuth u only the first sample, at distance
/// `L` (one step of `pixel` world units per pixel), is a record when the tangent points down:
/// `A_u = max(0, -sin t_u) W(L)` for both estimators.
fn tilted_normals_on_a_plane(steps: &[[f64; 2]], normal: [f32; 3], r: f64, pixel: f64) -> f64 {
    let total: f64 = steps
        .iter()
        .map(|&s| {
            let sin_t = tangent_sin([normal[0], normal[1]], unit_azimuth(s)) as f64;
            let l2 = (s[0] * s[0] + s[1] * s[1]) * pixel * pixel;
            (-sin_t).max(0.0) * r / (r + l2)
        })
        .sum();
    1.0 - total / steps.len() as f64
}

#[test]
fn a_flat_plane_under_tilted_normals_matches_its_closed_form() {
    let (w, h) = (48u32, 40u32);
    let depth = DepthMap::new(w, h, vec![50.0; (w * h) as usize]).unwrap();
    let n = [0.6f32, 0.0, 0.8];
    let normals = Arc::new(NormalMap::new(w, h, vec![n; (w * h) as usize]).unwrap());
    let ctx = common::gpu();
    // Away from the border every direction has a sample behind each pixel.
    let centre = ((h / 2) * w + w / 2) as usize;
    // Pinhole at focal 25 over depth 50: two world units per pixel at every receiver.
    let cameras = [(Camera::Ortho { pixel_size: 1.0 }, 1.0), (Camera::Pinhole { focal: 25.0 }, 2.0)];
    for ((camera, pixel), estimator) in
        cameras.iter().flat_map(|&c| [Estimator::Integral, Estimator::Largest].map(|e| (c, e)))
    {
        let p = AoParams {
            estimator,
            camera,
            directions: 12,
            normals: Some(Arc::clone(&normals)),
            ..Default::default()
        };
        let (_, pats) = patterns(&depth, &p).unwrap();
        let want = tilted_normals_on_a_plane(&pattern_azimuths(&pats), n, 400.0, pixel);
        let mut runs = vec![("sweep cpu", sweep_cpu(&depth, &p).unwrap())];
        if let Some(ctx) = &ctx {
            runs.push(("sweep gpu", sweep(ctx, &depth, &p).unwrap().ao));
        }
        for (name, ao) in runs {
            let got = ao[centre] as f64;
            println!("{camera:?} {estimator:?} {name}: {got:.6} vs closed form {want:.6}");
            assert!((got - want).abs() <= 1e-5, "{camera:?} {estimator:?} {name}: {got} vs {want}");
            assert!(want < 0.9, "the downhill tangents occlude: {want}");
        }
        let az = uniform_azimuths(24, 1.0);
        let brute_want = tilted_normals_on_a_plane(&az, n, 400.0, pixel);
        let got = brute_cpu(&depth, &p, &az).unwrap()[centre] as f64;
        assert!((got - brute_want).abs() <= 1e-5, "{camera:?} {estimator:?} brute: {got} vs {brute_want}");
    }
}

/// The built-in scene with its central-difference normals: steep tangents at every box and
/// sphere rim, pointing down on the outside, where the stack must keep occluders below the
/// receiver.
fn scene_with_normals(width: u32, height: u32) -> (DepthMap, Arc<NormalMap>) {
    let depth = builtin_scene(width, height);
    let normals = normals_from_depth(&depth, Camera::Ortho { pixel_size: 1.0 }, f32::NEG_INFINITY);
    (depth, Arc::new(normals))
}

/// Rough terrain (hashed heights over a 10-unit range) under one tilted normal: the stack's
/// margin is about 0.6 per pixel, so it pops often, while the downhill tangents keep
/// occluders below the receivers in play.
fn rough_terrain_with_tilted_normals(width: u32, height: u32) -> (DepthMap, Arc<NormalMap>) {
    let depth =
        (0..width * height).map(|i| 100.0 + (i.wrapping_mul(2_654_435_761) >> 22) as f32 / 102.3).collect();
    let normals = NormalMap::new(width, height, vec![[0.5, 0.2, 0.84]; (width * height) as usize]).unwrap();
    (DepthMap::new(width, height, depth).unwrap(), Arc::new(normals))
}

#[test]
fn the_stack_with_downhill_tangents_equals_the_unpruned_walk() {
    for (name, (depth, normals)) in
        [("scene", scene_with_normals(90, 70)), ("rough terrain", rough_terrain_with_tilted_normals(80, 60))]
    {
        for estimator in [Estimator::Integral, Estimator::Largest] {
            // The Uniform pattern's receivers sit in their sample's cell, not the pixel the walk
            // starts from, so only the snap pattern compares exactly (as without normals).
            for interpolate in [true, false] {
                let p = AoParams {
                    estimator,
                    interpolate,
                    directions: 12,
                    normals: Some(Arc::clone(&normals)),
                    ..Default::default()
                };
                let (_, pats) = patterns(&depth, &p).unwrap();
                let walk = brute_along_patterns_cpu(&depth, &p, &pats).unwrap();
                let err = max_error(&sweep_cpu(&depth, &p).unwrap(), &walk);
                assert!(
                    err <= 1e-5,
                    "{name} {estimator:?} interpolate {interpolate}: sweep vs unpruned walk {err}"
                );
            }
        }
    }
}

#[test]
fn gpu_sweep_with_normals_matches_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let (depth, normals) = scene_with_normals(96, 64);
    for (estimator, pattern, accumulation) in [
        (Estimator::Integral, AoPattern::SnapToGrid { spacing: 1 }, AoAccumulation::Direct),
        (Estimator::Integral, AoPattern::SnapToGrid { spacing: 1 }, AoAccumulation::TwoPass),
        (Estimator::Largest, AoPattern::SnapToGrid { spacing: 1 }, AoAccumulation::Direct),
        (Estimator::Largest, AoPattern::SnapToGrid { spacing: 1 }, AoAccumulation::TwoPass),
        (Estimator::Integral, AoPattern::Uniform { grid: 1.0 }, AoAccumulation::TwoPass),
        (Estimator::Largest, AoPattern::Uniform { grid: 1.0 }, AoAccumulation::TwoPass),
    ] {
        let p = AoParams {
            estimator,
            pattern,
            accumulation,
            directions: 12,
            normals: Some(Arc::clone(&normals)),
            ..Default::default()
        };
        let gpu = sweep(&ctx, &depth, &p).unwrap().ao;
        let cpu = sweep_cpu(&depth, &p).unwrap();
        // As without normals: Uniform lookups may round to a neighbouring sample at ties.
        let (err, tolerance) = match pattern {
            AoPattern::SnapToGrid { .. } => (max_error(&gpu, &cpu), 1e-5),
            AoPattern::Uniform { .. } => (rmse(&gpu, &cpu), 1e-3),
        };
        assert!(err <= tolerance, "{estimator:?} {pattern:?} {accumulation:?}: |gpu - cpu| = {err}");
    }
    // The brute force's GPU shader and CPU twin agree with normals too.
    let az = uniform_azimuths(8, 1.0);
    for estimator in [Estimator::Integral, Estimator::Largest] {
        let p =
            AoParams { estimator, directions: 8, normals: Some(Arc::clone(&normals)), ..Default::default() };
        let err = max_error(&brute(&ctx, &depth, &p, &az).unwrap().ao, &brute_cpu(&depth, &p, &az).unwrap());
        assert!(err <= 1e-5, "{estimator:?} brute gpu vs cpu: {err}");
    }
}

#[test]
fn sweep_with_normals_matches_its_own_brute_force() {
    let (depth, normals) = scene_with_normals(160, 120);
    for (estimator, bound) in [(Estimator::Integral, 0.002), (Estimator::Largest, 0.005)] {
        let p =
            AoParams { estimator, directions: 16, normals: Some(Arc::clone(&normals)), ..Default::default() };
        let (_, pats) = patterns(&depth, &p).unwrap();
        let swept = sweep_cpu(&depth, &p).unwrap();
        let same_samples = rmse(&swept, &brute_along_patterns_cpu(&depth, &p, &pats).unwrap());
        let straight = rmse(&swept, &brute_cpu(&depth, &p, &pattern_azimuths(&pats)).unwrap());
        let plain = AoParams { normals: None, ..p.clone() };
        let change = rmse(&swept, &sweep_cpu(&depth, &plain).unwrap());
        println!(
            "{estimator:?} with normals: RMSE vs brute force on the same samples {same_samples:.2e}, on straight lines {straight:.2e}; normals change AO by RMSE {change:.4}"
        );
        assert!(same_samples <= bound, "{estimator:?}: RMSE {same_samples} > {bound}");
        assert!(change > 0.01, "{estimator:?}: the normals must matter on the scene's rims ({change})");
    }
}

#[test]
fn normals_from_depth_are_exact_on_planes_under_both_cameras() {
    let (depth, exact) = tilted_plane(20, 16, [0.25, 0.5]);
    let derived = normals_from_depth(&depth, Camera::Ortho { pixel_size: 1.0 }, f32::NEG_INFINITY);
    for (a, b) in derived.normals.iter().zip(&exact.normals) {
        assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-6), "{a:?} vs {b:?}");
    }
    // Pixel size 2: the same depth steps are half as steep.
    let half = normals_from_depth(&depth, Camera::Ortho { pixel_size: 2.0 }, f32::NEG_INFINITY);
    let (_, want) = tilted_plane(20, 16, [0.125, 0.25]);
    assert!((half.normals[0][0] - want.normals[0][0]).abs() <= 1e-6);
    // Pinhole: a receiver at depth z measures z / F world units per pixel.
    let flat = DepthMap::new(3, 1, vec![10.0, 20.0, 30.0]).unwrap();
    let pin = normals_from_depth(&flat, Camera::Pinhole { focal: 20.0 }, f32::NEG_INFINITY);
    // Centre pixel: dH/dx = -10 per pixel, one pixel is 1 world unit: n ~ (10, 0, 1).
    let n = pin.normals[1];
    assert!((n[0] / n[2] - 10.0).abs() <= 1e-4, "{n:?}");
    // No geometry gets the up normal; a neighbour without geometry makes a one-sided difference.
    let holed = DepthMap::new(3, 1, vec![f32::NAN, 5.0, 4.0]).unwrap();
    let h = normals_from_depth(&holed, Camera::Ortho { pixel_size: 1.0 }, f32::NEG_INFINITY);
    assert_eq!(h.normals[0], [0.0, 0.0, 1.0]);
    assert!((h.normals[1][0] / h.normals[1][2] + 1.0).abs() <= 1e-6, "{:?}", h.normals[1]);
}

#[test]
fn normal_rasters_decode_integer_and_float_encodings() {
    // 8-bit PNG convention n * 0.5 + 0.5: (0.5, 0.5, 1.0) is straight up.
    let mut png = Raster::new(2, 1, 4, vec![0.5, 0.5, 1.0, 1.0, 1.0, 0.5, 0.5, 1.0]).unwrap();
    png.source_bits = Some(8);
    let n = NormalMap::from_raster(&png).unwrap();
    assert_eq!(n.normals[0], [0.0, 0.0, 1.0]);
    assert_eq!(n.normals[1], [1.0, 0.0, 0.0]);
    // Float rasters hold the components and are normalised.
    let exr = Raster::new(1, 1, 3, vec![0.0, 3.0, 4.0]).unwrap();
    assert_eq!(NormalMap::from_raster(&exr).unwrap().normals[0], [0.0, 0.6, 0.8]);
    let grey = Raster::new(1, 1, 1, vec![1.0]).unwrap();
    assert!(NormalMap::from_raster(&grey).unwrap_err().to_string().contains("3 channels"));
}

#[test]
fn bad_normal_maps_are_clear_errors() {
    let depth = builtin_scene(20, 16);
    let with = |normals: NormalMap| AoParams { normals: Some(Arc::new(normals)), ..Default::default() };
    let up = |w: u32, h: u32| NormalMap::new(w, h, vec![[0.0, 0.0, 1.0]; (w * h) as usize]).unwrap();
    let message = |p: &AoParams| sweep_cpu(&depth, p).unwrap_err().to_string();
    assert!(message(&with(up(20, 15))).contains("normal map is 20x15 but the depth map is 20x16"));
    assert!(brute_cpu(&depth, &with(up(19, 16)), &uniform_azimuths(4, 1.0)).is_err());
    for bad in [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [f32::NAN, 0.0, 1.0], [0.0, 0.0, 0.0]] {
        let mut n = up(20, 16);
        n.normals[3 * 20 + 7] = bad;
        let m = message(&with(n));
        assert!(m.contains("pixel (7, 3)") && m.contains("z > 0"), "{bad:?}: {m}");
    }
    // Where the depth is no geometry the normal is never read.
    let mut holed = depth.clone();
    holed.depth[3 * 20 + 7] = f32::NAN;
    let mut n = up(20, 16);
    n.normals[3 * 20 + 7] = [f32::NAN; 3];
    let ao = sweep_cpu(&holed, &with(n)).unwrap();
    assert!(ao[3 * 20 + 7].is_nan());
    // Up normals everywhere are the plain run.
    let plain = sweep_cpu(&depth, &AoParams::default()).unwrap();
    assert!(max_error(&sweep_cpu(&depth, &with(up(20, 16))).unwrap(), &plain) <= 1e-6);
    // Neither the horizon estimator nor directional occlusion takes normals.
    let horizon = AoParams { estimator: Estimator::Horizon, ..with(up(20, 16)) };
    assert!(horizon.validate().unwrap_err().to_string().contains("normal map"));
    let env = EnvMap::new(4, 2, vec![1.0; 24]).unwrap();
    let err = directional_occlusion_cpu(&depth, &with(up(20, 16)), &env, false).unwrap_err();
    assert!(err.to_string().contains("normal map"), "{err}");
}

#[test]
fn spread_runs_take_the_normals_and_the_renderer_refuses_them() {
    use linesweep::apps::ao::renderer::AoRenderer;
    use linesweep::apps::ao::sweep_spread;
    // Alone, since it opens devices of its own (see `common`).
    let Some(ctx) = common::alone() else { return };
    let devices = linesweep::GpuContext::open_many("2").expect("a second device on the adapter");
    let (depth, normals) = scene_with_normals(96, 64);
    let p = AoParams { directions: 12, normals: Some(normals), ..Default::default() };
    let one = sweep(&ctx, &depth, &p).unwrap().ao;
    let spread = sweep_spread(&devices, &depth, &p).unwrap();
    assert_eq!(spread.report.devices, 2);
    let err = max_error(&one, &spread.ao);
    assert!(err <= 1e-5, "|spread - one| = {err}");
    let Err(refused) = AoRenderer::new(&ctx, 96, 64, &p, 1.0, 1) else {
        panic!("the renderer takes no normal map")
    };
    assert!(refused.to_string().contains("normal map"), "{refused}");
}

#[test]
fn ray_segments_with_normals_equal_whole_rays() {
    let Some(ctx) = common::gpu() else { return };
    let (depth, normals) = rough_terrain_with_tilted_normals(120, 90);
    // Reach sqrt(100 * 19) ~ 44 px: fits the stack, so segments warm up over all of it.
    let falloff = linesweep::apps::ao::Falloff { radius_sq: Some(100.0), cutoff: 0.05 };
    for estimator in [Estimator::Integral, Estimator::Largest] {
        let whole = AoParams {
            estimator,
            falloff,
            directions: 12,
            segment_steps: Some(0),
            normals: Some(Arc::clone(&normals)),
            ..Default::default()
        };
        let cpu = sweep_cpu(&depth, &whole).unwrap();
        for steps in [0, 16, 37] {
            let p = AoParams { segment_steps: Some(steps), ..whole.clone() };
            let err = max_error(&sweep(&ctx, &depth, &p).unwrap().ao, &cpu);
            assert!(err <= 1e-5, "{estimator:?}, {steps}-sample segments vs CPU: {err}");
        }
    }
}

#[test]
fn long_rays_with_steep_normals_match_the_cpu_twin() {
    // The scene's derived normals are steep at the rims and keep most of the ~199 px reach on
    // the stack, so the walk visits many entries per sample over rays 768 samples long. A
    // thread of whole rays loops more often than lavapipe allows (its loops then end early and
    // the rays' tails lose occluders: with `segment_steps: Some(0)` the error here is 0.127 on
    // lavapipe); the default segments keep within its limit.
    let Some(ctx) = common::gpu() else { return };
    let (depth, normals) = scene_with_normals(768, 64);
    let p = AoParams { directions: 8, normals: Some(normals), ..Default::default() };
    let gpu = sweep(&ctx, &depth, &p).unwrap().ao;
    let err = max_error(&gpu, &sweep_cpu(&depth, &p).unwrap());
    assert!(err <= 1e-5, "|gpu - cpu| = {err}");
}
