//! Inpainting's bad inputs and failure modes: size mismatch, nothing unknown, nothing known,
//! holes at the image border, single known pixels, thin strokes, 1x1 and 8192x8192 images,
//! alpha masks, many channels, non-finite values.

mod common;

use linesweep::apps::inpaint::laplace::{LaplaceOptions, solve};
use linesweep::apps::inpaint::scene::{disc_mask, smooth_image};
use linesweep::apps::inpaint::{InpaintError, InpaintParams, Mask, Weight, compare, inpaint, inpaint_cpu};
use linesweep::io::Raster;

const WEIGHTS: [Weight; 3] = [Weight::Uniform, Weight::Inverse, Weight::TwoSided];

fn params(weight: Weight, directions: usize) -> InpaintParams {
    InpaintParams { weight, directions, ..Default::default() }
}

fn mask_of(width: u32, height: u32, unknown: impl Fn(u32, u32) -> bool) -> Mask {
    Mask::new(width, height, (0..width * height).map(|i| unknown(i % width, i / width)).collect()).unwrap()
}

/// Whether every unknown pixel of `out` lies within the range of `image`'s known values
/// (weighted means of known pixels always do).
fn within_known_range(image: &Raster, mask: &Mask, out: &Raster) -> bool {
    let c = image.channels as usize;
    (0..c).all(|k| {
        let known =
            || mask.unknown.iter().enumerate().filter(|(_, u)| !**u).map(|(i, _)| image.data[i * c + k]);
        let (lo, hi) = (known().fold(f32::INFINITY, f32::min), known().fold(f32::NEG_INFINITY, f32::max));
        mask.unknown.iter().enumerate().filter(|(_, u)| **u).all(|(i, _)| {
            let v = out.data[i * c + k];
            v >= lo - 1e-6 && v <= hi + 1e-6
        })
    })
}

fn laplace(image: &Raster, mask: &Mask) -> Raster {
    solve(image, mask, &LaplaceOptions::default()).unwrap().image
}

#[test]
fn mask_and_image_of_different_sizes_are_refused() {
    let image = smooth_image(20, 10, 3);
    let mask = Mask::new(10, 20, vec![false; 200]).unwrap();
    let err = inpaint_cpu(&image, &mask, &InpaintParams::default()).unwrap_err();
    assert!(matches!(err, InpaintError::SizeMismatch { image: (20, 10), mask: (10, 20) }), "{err}");
    assert_eq!(err.to_string(), "the mask is 10x20 but the image is 20x10");
    assert!(matches!(
        solve(&image, &mask, &LaplaceOptions::default()),
        Err(InpaintError::SizeMismatch { .. })
    ));
    if let Some(ctx) = common::gpu() {
        assert!(matches!(
            inpaint(&ctx, &image, &mask, &InpaintParams::default()),
            Err(InpaintError::SizeMismatch { .. })
        ));
    }
}

#[test]
fn without_unknown_pixels_the_output_is_the_input() {
    let mut image = smooth_image(17, 9, 3);
    image.source_bits = Some(8);
    let mask = Mask::new(17, 9, vec![false; 153]).unwrap();
    let out = inpaint_cpu(&image, &mask, &InpaintParams::default()).unwrap();
    assert_eq!(out.image, image);
    assert_eq!((out.report.swept, out.report.swept_cells), (None, 0));
    assert_eq!(solve(&image, &mask, &LaplaceOptions::default()).unwrap().image, image);
    if let Some(ctx) = common::gpu() {
        assert_eq!(inpaint(&ctx, &image, &mask, &InpaintParams::default()).unwrap().image, image);
    }
}

#[test]
fn without_known_pixels_there_is_nothing_to_diffuse_from() {
    let image = smooth_image(8, 6, 1);
    let mask = Mask::new(8, 6, vec![true; 48]).unwrap();
    let err = inpaint_cpu(&image, &mask, &InpaintParams::default()).unwrap_err();
    assert!(err.to_string().starts_with("nothing to diffuse from"), "{err}");
    if let Some(ctx) = common::gpu() {
        let err = inpaint(&ctx, &image, &mask, &InpaintParams::default()).unwrap_err();
        assert!(matches!(err, InpaintError::NothingToDiffuseFrom));
    }
}

#[test]
fn one_by_one_images() {
    let image = Raster::new(1, 1, 3, vec![0.1, 0.2, 0.3]).unwrap();
    let known = Mask::new(1, 1, vec![false]).unwrap();
    assert_eq!(inpaint_cpu(&image, &known, &InpaintParams::default()).unwrap().image, image);
    let unknown = Mask::new(1, 1, vec![true]).unwrap();
    assert!(matches!(
        inpaint_cpu(&image, &unknown, &InpaintParams::default()),
        Err(InpaintError::NothingToDiffuseFrom)
    ));
    if let Some(ctx) = common::gpu() {
        assert_eq!(inpaint(&ctx, &image, &known, &InpaintParams::default()).unwrap().image, image);
        assert!(inpaint(&ctx, &image, &unknown, &InpaintParams::default()).is_err());
    }
}

#[test]
fn holes_touching_the_image_border() {
    // A corner notch, a band along the left edge and a hole spanning the image top to bottom.
    let image = smooth_image(64, 48, 1);
    let masks = [
        mask_of(64, 48, |x, y| x < 20 && y < 15),
        mask_of(64, 48, |x, _| x < 6),
        mask_of(64, 48, |x, _| (30..38).contains(&x)),
    ];
    let ctx = common::gpu();
    for (m, mask) in masks.iter().enumerate() {
        let reference = laplace(&image, mask);
        for weight in WEIGHTS {
            let out = inpaint_cpu(&image, mask, &params(weight, 64)).unwrap();
            assert!(out.image.data.iter().all(|v| v.is_finite()));
            assert!(within_known_range(&image, mask, &out.image), "mask {m} {weight:?}");
            let c = compare(&out.image, &reference, mask).unwrap();
            println!(
                "mask {m} {weight:?}: RMSE {:.5}, max {:.5}, unreached {}",
                c.rmse, c.max_error, out.report.unreached
            );
            // Lines leaving the image contribute one hit or none (the rule of the issue),
            // which costs accuracy where a hole spans the image: measured RMSE up to 0.033
            // (uniform) and 0.027 (two-sided) for the full-height band, 0.005 for inverse.
            let bound = if weight == Weight::Inverse { 0.01 } else { 0.05 };
            assert!(c.rmse <= bound, "mask {m} {weight:?}: RMSE {}", c.rmse);
            if let Some(ctx) = &ctx {
                let gpu = inpaint(ctx, &image, mask, &params(weight, 64)).unwrap();
                let diff = gpu
                    .image
                    .data
                    .iter()
                    .zip(&out.image.data)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f32::max);
                assert!(diff <= 1e-5, "mask {m} {weight:?}: GPU differs by {diff}");
            }
        }
    }
}

#[test]
fn single_known_pixels() {
    // One known pixel: the Laplace solution and every sweep are that pixel's value.
    let image = Raster::new(40, 30, 1, vec![0.37; 1200]).unwrap();
    let lone = mask_of(40, 30, |x, y| (x, y) != (31, 4));
    for weight in WEIGHTS {
        let out = inpaint_cpu(&image, &lone, &params(weight, 16)).unwrap();
        assert!(out.image.data.iter().all(|&v| (v - 0.37).abs() < 1e-6), "{weight:?}");
        assert!(out.report.unreached > 0, "16 lines cannot reach every pixel from one");
    }
    assert!(laplace(&image, &lone).data.iter().all(|&v| (v - 0.37).abs() < 1e-5));
    // A sparse grid of single known pixels of a smooth image. The discrete Laplace solution
    // has a cusp at each isolated constraint (RMSE 0.066 between it and the sweep here), so
    // the check is that every pixel is reached and lies within the known values' range.
    let image = smooth_image(48, 48, 1);
    let sparse = mask_of(48, 48, |x, y| x % 6 != 2 || y % 6 != 3);
    let out = inpaint_cpu(&image, &sparse, &params(Weight::TwoSided, 32)).unwrap();
    assert_eq!(out.report.unreached, 0);
    assert!(within_known_range(&image, &sparse, &out.image));
    if let Some(ctx) = common::gpu() {
        let gpu = inpaint(&ctx, &image, &sparse, &params(Weight::TwoSided, 32)).unwrap();
        assert!(gpu.image.data.iter().zip(&out.image.data).all(|(a, b)| (a - b).abs() <= 1e-5));
    }
}

#[test]
fn thin_strokes() {
    // Unknown scratches 1 and 2 pixels wide: every pixel has known neighbours close by.
    let image = smooth_image(64, 64, 3);
    let scratches = mask_of(64, 64, |x, y| x == y || (40..42).contains(&y) || x + 2 * y == 90);
    let reference = laplace(&image, &scratches);
    for (weight, bound) in [(Weight::Inverse, 0.004), (Weight::TwoSided, 0.008)] {
        let out = inpaint_cpu(&image, &scratches, &params(weight, 32)).unwrap();
        let c = compare(&out.image, &reference, &scratches).unwrap();
        println!("scratches {weight:?}: RMSE {:.5}, max {:.5}", c.rmse, c.max_error);
        // Lines grazing a 2-pixel band hit known pixels far along it (measured 0.0044 two-sided).
        assert!(c.rmse < bound, "{weight:?}: {c:?}");
    }
    // Known strokes (diffusion-curve style): two 4-connected rings, everything else unknown.
    // Rays cannot slip through a 4-connected stroke, so inside the inner ring only its value
    // is seen; the Laplace solution is constant there too.
    // The pixels inside radius r with an 8-neighbour outside: a 4-connected closed curve.
    let ring = |x: u32, y: u32, r: f64| {
        let inside =
            |dx: f64, dy: f64| (x as f64 + dx - 32.0).powi(2) + (y as f64 + dy - 32.0).powi(2) < r * r;
        inside(0.0, 0.0)
            && [
                (-1.0, -1.0),
                (0.0, -1.0),
                (1.0, -1.0),
                (-1.0, 0.0),
                (1.0, 0.0),
                (-1.0, 1.0),
                (0.0, 1.0),
                (1.0, 1.0),
            ]
            .iter()
            .any(|&(dx, dy)| !inside(dx, dy))
    };
    let data = (0..64 * 64).map(|i| if ring(i % 64, i / 64, 10.0) { 0.2 } else { 0.9 }).collect();
    let rings = Raster::new(64, 64, 1, data).unwrap();
    let curves = mask_of(64, 64, |x, y| !ring(x, y, 10.0) && !ring(x, y, 22.0));
    let inside = |i: usize| ((i % 64) as f64 - 32.0).powi(2) + ((i / 64) as f64 - 32.0).powi(2) < 64.0;
    for weight in WEIGHTS {
        let out = inpaint_cpu(&rings, &curves, &params(weight, 32)).unwrap();
        let worst =
            (0..64 * 64).filter(|&i| inside(i)).map(|i| (out.image.data[i] - 0.2).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-6, "{weight:?}: a ray leaked into the inner ring ({worst})");
    }
    let solved = laplace(&rings, &curves);
    assert!((0..64 * 64).filter(|&i| inside(i)).all(|i| (solved.data[i] - 0.2).abs() < 1e-5));
}

#[test]
fn an_alpha_channel_is_the_mask() {
    let rgb = smooth_image(32, 24, 3);
    let hole = disc_mask(32, 24, 16.0, 12.0, 7.0);
    let rgba: Vec<f32> = rgb
        .data
        .chunks_exact(3)
        .zip(&hole.unknown)
        .flat_map(|(px, &u)| [px[0], px[1], px[2], if u { 0.0 } else { 1.0 }])
        .collect();
    let rgba = Raster::new(32, 24, 4, rgba).unwrap();
    let (colour, mask) = Mask::split_alpha(&rgba).unwrap();
    assert_eq!((colour.channels, &colour.data), (3, &rgb.data));
    assert_eq!(mask, hole);
    assert!(Mask::split_alpha(&rgb).is_err(), "RGB has no alpha");
}

#[test]
fn more_than_four_channels_run_four_at_a_time() {
    let six = smooth_image(30, 20, 6);
    let mask = disc_mask(30, 20, 12.0, 10.0, 6.0);
    let out = inpaint_cpu(&six, &mask, &params(Weight::TwoSided, 16)).unwrap();
    for c in 0..6 {
        let channel = |r: &Raster| r.data.iter().skip(c).step_by(6).copied().collect::<Vec<f32>>();
        let alone = Raster::new(30, 20, 1, channel(&six)).unwrap();
        let single = inpaint_cpu(&alone, &mask, &params(Weight::TwoSided, 16)).unwrap();
        assert_eq!(channel(&out.image), single.image.data, "channel {c}");
    }
    if let Some(ctx) = common::gpu() {
        let gpu = inpaint(&ctx, &six, &mask, &params(Weight::TwoSided, 16)).unwrap();
        assert_eq!(gpu.report.runs.len(), 2);
        assert!(gpu.image.data.iter().zip(&out.image.data).all(|(a, b)| (a - b).abs() <= 1e-5));
    }
}

#[test]
fn non_finite_values() {
    let mut image = smooth_image(16, 16, 1);
    let mask = disc_mask(16, 16, 8.0, 8.0, 4.0);
    image.data[8 * 16 + 8] = f32::NAN;
    assert!(
        inpaint_cpu(&image, &mask, &InpaintParams::default()).is_ok(),
        "unknown pixels may hold anything"
    );
    // Known pixels outside the swept region are never read and pass through unchanged.
    image.data[0] = f32::INFINITY;
    assert_eq!(inpaint_cpu(&image, &mask, &InpaintParams::default()).unwrap().image.data[0], f32::INFINITY);
    image.data[3 * 16 + 8] = f32::INFINITY;
    let err = inpaint_cpu(&image, &mask, &InpaintParams::default()).unwrap_err();
    assert!(err.to_string().contains("known pixel (8, 3)"), "{err}");
    let odd = InpaintParams { directions: 7, ..Default::default() };
    assert!(inpaint_cpu(&smooth_image(4, 4, 1), &mask_of(4, 4, |x, _| x == 1), &odd).is_err());
}

#[test]
fn an_8192_square_image_sweeps_only_around_its_holes_and_batches() {
    let Some(ctx) = common::gpu() else { return };
    let n = 8192u32;
    let data: Vec<f32> = (0..n * n).map(|i| ((i % n) as f32 * 3e-5 + (i / n) as f32 * 7e-5) % 1.0).collect();
    let image = Raster::new(n, n, 1, data).unwrap();
    // A small hole far from the border: the sweep covers its 14x14 box (12x12 grown by one), not 67 M pixels.
    let hole = disc_mask(n, n, 5000.0, 3000.0, 6.5);
    let out = inpaint(&ctx, &image, &hole, &params(Weight::TwoSided, 32)).unwrap();
    assert_eq!(out.report.swept_cells, 14 * 14, "{:?}", out.report.swept);
    let c = compare(&out.image, &laplace(&image, &hole), &hole).unwrap();
    assert!(c.max_error < 1e-3, "{c:?}");
    // A scratch across the whole width, swept in many batches under a small budget: the
    // same result as the CPU twin.
    let scratch = mask_of(n, n, |_, y| y == 4000);
    let small = InpaintParams { max_binding_bytes: Some(256 << 10), ..params(Weight::TwoSided, 32) };
    let out = inpaint(&ctx, &image, &scratch, &small).unwrap();
    assert_eq!(out.report.swept_cells, n as u64 * 3);
    let batches = out.report.runs[0].batches.len();
    assert!(batches > 4, "{batches} batches");
    let cpu = inpaint_cpu(&image, &scratch, &params(Weight::TwoSided, 32)).unwrap();
    let row = 4000 * n as usize..4001 * n as usize;
    let diff = out.image.data[row.clone()]
        .iter()
        .zip(&cpu.image.data[row])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(diff <= 1e-5, "{diff}");
}
