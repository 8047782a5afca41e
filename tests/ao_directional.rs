//! Directional occlusion: constant and azimuth-varying skies on a flat plane, consistency
//! with the horizon obscurance, and GPU vs CPU twin on the built-in scene.

mod common;

use linesweep::apps::ao::directional::{EnvMap, pattern_azimuths_radians};
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{
    AoParams, DepthMap, Estimator, directional_occlusion, directional_occlusion_cpu, patterns, sweep_cpu,
};

fn run(depth: &DepthMap, p: &AoParams, env: &EnvMap) -> (Vec<f32>, Option<Vec<f32>>) {
    let cpu = directional_occlusion_cpu(depth, p, env, false).unwrap();
    let gpu = common::gpu().map(|ctx| directional_occlusion(&ctx, depth, p, env, false).unwrap().0);
    (cpu, gpu)
}

#[test]
fn a_constant_sky_gives_its_colour_times_the_horizon_obscurance() {
    let env = EnvMap::new(16, 8, [0.2f32, 0.5, 0.9].repeat(128)).unwrap();
    let p = AoParams { directions: 16, ..Default::default() };
    let flat = DepthMap::new(30, 20, vec![3.0; 600]).unwrap();
    let (cpu, gpu) = run(&flat, &p, &env);
    for out in std::iter::once(&cpu).chain(gpu.as_ref()) {
        assert!(
            out.chunks_exact(3)
                .all(|c| (c[0] - 0.2).abs() < 1e-6 && (c[1] - 0.5).abs() < 1e-6 && (c[2] - 0.9).abs() < 1e-6)
        );
    }
    let scene = builtin_scene(64, 48);
    let ao = sweep_cpu(&scene, &AoParams { estimator: Estimator::Horizon, ..p.clone() }).unwrap();
    let (cpu, _) = run(&scene, &p, &env);
    for (c, a) in cpu.chunks_exact(3).zip(&ao) {
        assert!((c[1] - 0.5 * a).abs() < 1e-5, "{} vs {}", c[1], 0.5 * a);
    }
}

#[test]
fn an_azimuth_varying_sky_on_a_plane_is_averaged_over_the_sweep_azimuths() {
    let (w, h) = (32u32, 4u32);
    let rgb: Vec<f32> = (0..w * h).flat_map(|i| [(i % w) as f32 / w as f32, 1.0, 0.0]).collect();
    let env = EnvMap::new(w, h, rgb).unwrap();
    let p = AoParams { directions: 8, ..Default::default() };
    let flat = DepthMap::new(20, 20, vec![1.0; 400]).unwrap();
    let (_, pats) = patterns(&flat, &p).unwrap();
    let want: f32 = pattern_azimuths_radians(&pats)
        .iter()
        .map(|a| env.texel(*a as f64, 0.0).0 as f32 / w as f32)
        .sum::<f32>()
        / 8.0;
    let (cpu, gpu) = run(&flat, &p, &env);
    for out in std::iter::once(&cpu).chain(gpu.as_ref()) {
        assert!(out.chunks_exact(3).all(|c| (c[0] - want).abs() < 1e-5), "want {want}, got {}", out[0]);
    }
}

#[test]
fn gpu_matches_cpu_on_the_builtin_scene() {
    let Some(ctx) = common::gpu() else { return };
    let (w, h) = (64u32, 16u32);
    let rgb: Vec<f32> = (0..w * h)
        .flat_map(|i| [0.3 + 0.4 * ((i % w) as f32 / w as f32), (i / w) as f32 / h as f32, 0.7])
        .collect();
    let env = EnvMap::new(w, h, rgb).unwrap();
    let mut depth = builtin_scene(96, 72);
    depth.depth[40 * 96 + 10] = f32::NAN;
    let p = AoParams { directions: 16, ..Default::default() };
    let gpu = directional_occlusion(&ctx, &depth, &p, &env, false).unwrap().0;
    let cpu = directional_occlusion_cpu(&depth, &p, &env, false).unwrap();
    assert!(gpu[3 * (40 * 96 + 10)].is_nan() && cpu[3 * (40 * 96 + 10)].is_nan());
    // The nearest texel of a horizon that sits on a texel edge may round differently in f32;
    // such a flip moves one direction's lookup by one texel: at most 1/16 (one row of G) / 16.
    let diffs: Vec<f32> =
        gpu.iter().zip(&cpu).filter(|(g, _)| !g.is_nan()).map(|(g, c)| (g - c).abs()).collect();
    let close = diffs.iter().filter(|&&d| d <= 1e-5).count();
    let worst = diffs.iter().cloned().fold(0.0, f32::max);
    assert!(close * 200 >= diffs.len() * 199, "{close} of {} values agree", diffs.len());
    assert!(worst <= 1.0 / 256.0 + 1e-5, "largest difference {worst}");
}

#[test]
fn bad_environment_maps_are_errors() {
    assert!(EnvMap::new(0, 4, vec![]).is_err());
    assert!(EnvMap::new(2, 2, vec![0.0; 11]).is_err());
    assert!(EnvMap::new(1, 1, vec![0.0, f32::NAN, 0.0]).is_err());
}
