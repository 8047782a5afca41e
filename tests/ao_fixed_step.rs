//! The HBAO-style fixed-step sampler: GPU against its CPU twin, the brute force it must equal
//! where its step is one pixel, a flat plane, and its error against the brute-force reference
//! as its samples grow.

#[path = "common/ao_errors.rs"]
mod ao_errors;
mod common;

use ao_errors::{max_error, rmse};

use linesweep::apps::ao::brute::{
    FixedStepSampler, brute, brute_cpu, fixed_step, fixed_step_cpu, uniform_azimuths,
};
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{AoError, AoParams, Camera, DepthMap, Estimator, Falloff};

fn sampler(azimuths: usize, samples: u32, jitter: bool) -> FixedStepSampler {
    FixedStepSampler { azimuths, samples, jitter }
}

#[test]
fn gpu_matches_its_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let depth = builtin_scene(96, 64);
    for estimator in [Estimator::Integral, Estimator::Largest] {
        for s in [sampler(8, 8, true), sampler(6, 12, false)] {
            let p = AoParams { estimator, ..Default::default() };
            let gpu = fixed_step(&ctx, &depth, &p, &s).unwrap().ao;
            let cpu = fixed_step_cpu(&depth, &p, &s).unwrap();
            // The GPU's sine and cosine of a pixel's rotation may differ in the last bits,
            // which moves a sample by ~1e-5 pixels.
            assert!(rmse(&gpu, &cpu) < 1e-5, "{estimator:?} {s:?}: RMSE {}", rmse(&gpu, &cpu));
            assert!(max_error(&gpu, &cpu) < 1e-3, "{estimator:?} {s:?}: {}", max_error(&gpu, &cpu));
        }
    }
}

/// With the falloff reach exactly N pixels (R = 400, cutoff 0.2: sqrt(400 * 4) = 40) and N
/// samples without jitter, every step is one pixel: the brute force's samples exactly.
#[test]
fn one_pixel_steps_are_the_brute_force() {
    let depth = builtin_scene(80, 60);
    let p = AoParams { falloff: Falloff { radius_sq: Some(400.0), cutoff: 0.2 }, ..Default::default() };
    let fixed = sampler(8, 40, false);
    let reference = brute_cpu(&depth, &p, &uniform_azimuths(8, 1.0)).unwrap();
    let cpu = fixed_step_cpu(&depth, &p, &fixed).unwrap();
    assert!(max_error(&cpu, &reference) < 1e-5, "CPU: {}", max_error(&cpu, &reference));
    if let Some(ctx) = common::gpu() {
        let gpu = fixed_step(&ctx, &depth, &p, &fixed).unwrap().ao;
        let gpu_brute = brute(&ctx, &depth, &p, &uniform_azimuths(8, 1.0)).unwrap().ao;
        assert!(max_error(&gpu, &gpu_brute) < 1e-5, "GPU: {}", max_error(&gpu, &gpu_brute));
    }
}

#[test]
fn a_flat_plane_is_unoccluded() {
    let depth = DepthMap::new(40, 30, vec![5.0; 1200]).unwrap();
    for camera in [Camera::Ortho { pixel_size: 1.0 }, Camera::Pinhole { focal: 30.0 }] {
        let p = AoParams { camera, ..Default::default() };
        let s = sampler(8, 8, true);
        assert!(fixed_step_cpu(&depth, &p, &s).unwrap().iter().all(|&v| v == 1.0));
        if let Some(ctx) = common::gpu() {
            assert!(fixed_step(&ctx, &depth, &p, &s).unwrap().ao.iter().all(|&v| v == 1.0));
        }
    }
}

/// Against the 128-azimuth brute force the error falls as samples and azimuths grow, down to
/// under 0.02 at 32 azimuths of 64 samples.
#[test]
fn error_falls_as_samples_grow() {
    let depth = builtin_scene(128, 96);
    let p = AoParams::default();
    let reference = brute_cpu(&depth, &p, &uniform_azimuths(128, 1.0)).unwrap();
    let errors: Vec<f64> = [sampler(8, 4, true), sampler(8, 16, true), sampler(32, 64, true)]
        .iter()
        .map(|s| rmse(&fixed_step_cpu(&depth, &p, s).unwrap(), &reference))
        .collect();
    println!("RMSE vs 128-azimuth brute force at 8x4 / 8x16 / 32x64: {errors:?}");
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
    assert!(errors[2] < 0.02, "32 azimuths x 64 samples: {}", errors[2]);
}

#[test]
fn holes_are_nan_and_everything_else_finite() {
    let mut depth = builtin_scene(48, 40);
    for i in (0..depth.depth.len()).step_by(7) {
        depth.depth[i] = f32::NAN;
    }
    let p = AoParams::default();
    let s = sampler(8, 8, true);
    let check = |ao: &[f32]| {
        for (z, v) in depth.depth.iter().zip(ao) {
            assert_eq!(z.is_finite(), v.is_finite(), "depth {z} gave {v}");
        }
    };
    check(&fixed_step_cpu(&depth, &p, &s).unwrap());
    if let Some(ctx) = common::gpu() {
        check(&fixed_step(&ctx, &depth, &p, &s).unwrap().ao);
    }
}

#[test]
fn no_azimuths_or_samples_is_an_input_error() {
    let depth = builtin_scene(8, 8);
    for s in [sampler(0, 8, true), sampler(8, 0, true)] {
        assert!(matches!(fixed_step_cpu(&depth, &AoParams::default(), &s), Err(AoError::Input(_))));
    }
}
