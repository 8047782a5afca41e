//! Diffusion inpainting: GPU sweep vs its CPU twin, and accuracy against the exact discrete
//! Laplace solution.

mod common;

use linesweep::apps::inpaint::laplace::{LaplaceOptions, solve};
use linesweep::apps::inpaint::scene::{builtin_scene, disc_mask, smooth_image};
use linesweep::apps::inpaint::{InpaintParams, Mask, Weight, compare, inpaint, inpaint_cpu};
use linesweep::io::Raster;

const WEIGHTS: [Weight; 3] = [Weight::Uniform, Weight::Inverse, Weight::TwoSided];

fn max_difference(a: &Raster, b: &Raster) -> f64 {
    a.data.iter().zip(&b.data).map(|(x, y)| (*x as f64 - *y as f64).abs()).fold(0.0, f64::max)
}

/// A 96x96 smooth grey image with a disc hole of radius 30 in the middle.
fn disc_case() -> (Raster, Mask) {
    (smooth_image(96, 96, 1), disc_mask(96, 96, 48.0, 48.0, 30.0))
}

fn params(weight: Weight, directions: usize) -> InpaintParams {
    InpaintParams { weight, directions, ..Default::default() }
}

#[test]
fn gpu_matches_cpu_twin() {
    let Some(ctx) = common::gpu() else { return };
    let (image, mask) = builtin_scene(72, 48);
    for weight in WEIGHTS {
        for spacing in [1, 2] {
            let p = InpaintParams { spacing, ..params(weight, 12) };
            let cpu = inpaint_cpu(&image, &mask, &p).unwrap();
            for interleave in [None, Some(32)] {
                let gpu = inpaint(&ctx, &image, &mask, &InpaintParams { interleave, ..p.clone() }).unwrap();
                let diff = max_difference(&gpu.image, &cpu.image);
                assert!(diff <= 1e-5, "{weight:?} spacing {spacing} {interleave:?}: |gpu - cpu| = {diff}");
                assert_eq!(gpu.report.unreached, cpu.report.unreached);
            }
        }
    }
}

#[test]
fn gpu_in_many_batches_matches_one_batch() {
    let Some(ctx) = common::gpu() else { return };
    let (image, mask) = builtin_scene(64, 64);
    for weight in WEIGHTS {
        let one = inpaint(&ctx, &image, &mask, &params(weight, 16)).unwrap();
        let small = InpaintParams { max_binding_bytes: Some(16 << 10), ..params(weight, 16) };
        let many = inpaint(&ctx, &image, &mask, &small).unwrap();
        let batches = many.report.runs[0].batches.len();
        assert!(batches >= 8, "a 16 KiB budget splits 16 directions of 64x64 into {batches} batches");
        assert_eq!(one.report.runs[0].batches.len(), 1);
        let diff = max_difference(&one.image, &many.image);
        assert!(diff <= 1e-6, "{weight:?}: batched differs by {diff}");
    }
}

#[test]
fn two_sided_reaches_the_laplace_solution_on_a_disc() {
    let (image, mask) = disc_case();
    let reference = solve(&image, &mask, &LaplaceOptions::default()).unwrap().image;
    let mut errors = Vec::new();
    for weight in WEIGHTS {
        let out = inpaint_cpu(&image, &mask, &params(weight, 64)).unwrap();
        let c = compare(&out.image, &reference, &mask).unwrap();
        println!("{weight:?}, 64 directions: RMSE {:.5}, max error {:.5}", c.rmse, c.max_error);
        errors.push(c.rmse);
    }
    assert!(errors[2] <= 0.01, "two-sided RMSE {} > 0.01", errors[2]);
    assert!(errors[2] < errors[0] && errors[2] < errors[1], "two-sided is the most accurate: {errors:?}");
}

/// A grey image whose values vary quickly around the disc's rim (wavelengths of 20-30 px).
fn textured_disc_case() -> (Raster, Mask) {
    let data = (0..96 * 96)
        .map(|i| {
            let (x, y) = ((i % 96) as f32, (i / 96) as f32);
            0.5 + 0.3 * (0.25 * x + 0.1 * y).sin() * (0.2 * y - 0.05 * x).cos()
        })
        .collect();
    (Raster::new(96, 96, 1, data).unwrap(), disc_mask(96, 96, 48.0, 48.0, 30.0))
}

#[test]
fn error_falls_as_directions_grow() {
    let (image, mask) = textured_disc_case();
    let reference = solve(&image, &mask, &LaplaceOptions::default()).unwrap().image;
    let rmse: Vec<f64> = [4, 8, 16, 32, 64, 128]
        .iter()
        .map(|&k| {
            let out = inpaint_cpu(&image, &mask, &params(Weight::TwoSided, k)).unwrap();
            compare(&out.image, &reference, &mask).unwrap().rmse
        })
        .collect();
    println!("two-sided RMSE at 4/8/16/32/64/128 directions: {rmse:?}");
    assert!(rmse.windows(2).all(|w| w[1] < w[0]), "{rmse:?}");
}

/// Inputs uploaded once serve inpaintings with other parameters, and an upload of another
/// image size is refused.
#[test]
fn uploaded_inputs_serve_later_inpaintings() {
    let Some(ctx) = common::gpu() else { return };
    let (image, mask) = builtin_scene(48, 40);
    let upload = linesweep::apps::inpaint::upload(&ctx, &image, &mask).unwrap();
    for weight in [Weight::TwoSided, Weight::Uniform] {
        let p = InpaintParams { directions: 8, weight, ..Default::default() };
        let fresh = inpaint(&ctx, &image, &mask, &p).unwrap().image;
        let reused =
            linesweep::apps::inpaint::inpaint_uploaded(&ctx, &image, &mask, &upload, &p).unwrap().image;
        assert_eq!(fresh.data, reused.data, "{weight:?}");
    }
    let (other, other_mask) = builtin_scene(40, 40);
    let p = InpaintParams::default();
    assert!(linesweep::apps::inpaint::inpaint_uploaded(&ctx, &other, &other_mask, &upload, &p).is_err());
}
