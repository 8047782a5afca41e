//! The Laplace reference solver: exact on discrete harmonic functions, the Neumann border,
//! a dense direct solve of the same equations, and its residual.

use linesweep::apps::inpaint::laplace::{LaplaceOptions, solve};
use linesweep::apps::inpaint::scene::builtin_scene;
use linesweep::apps::inpaint::{InpaintError, Mask};
use linesweep::io::Raster;

fn image_of(width: u32, height: u32, f: impl Fn(f64, f64) -> f64) -> Raster {
    let data = (0..width * height).map(|i| f((i % width) as f64, (i / width) as f64) as f32).collect();
    Raster::new(width, height, 1, data).unwrap()
}

fn mask_of(width: u32, height: u32, unknown: impl Fn(u32, u32) -> bool) -> Mask {
    Mask::new(width, height, (0..width * height).map(|i| unknown(i % width, i / width)).collect()).unwrap()
}

fn max_error(a: &Raster, b: &Raster) -> f64 {
    a.data.iter().zip(&b.data).map(|(x, y)| (*x as f64 - *y as f64).abs()).fold(0.0, f64::max)
}

#[test]
fn reproduces_a_discrete_harmonic_function() {
    // x^2 - y^2, xy and linear functions satisfy the 5-point equation exactly.
    let f = |x: f64, y: f64| 0.4 + 0.01 * x - 0.004 * y + 2e-4 * (x * x - y * y) + 3e-4 * x * y;
    let image = image_of(48, 40, f);
    let mask = mask_of(48, 40, |x, y| {
        let (dx, dy) = (x as f64 - 20.0, y as f64 - 18.0);
        dx * dx + 2.0 * dy * dy < 180.0 || (30..44).contains(&x) && (5..9).contains(&y)
    });
    let mut holed = image.clone();
    for (i, _) in mask.unknown.iter().enumerate().filter(|(_, u)| **u) {
        holed.data[i] = 0.0;
    }
    let out = solve(&holed, &mask, &LaplaceOptions::default()).unwrap();
    let err = max_error(&out.image, &image);
    assert!(err < 1e-5, "error {err}");
    assert!(out.report.relative_residual[0] <= 1e-6);
}

#[test]
fn zero_gradient_at_the_image_border() {
    // A function of y alone has zero x-gradient, so holes touching the left and right border
    // keep it exactly under the Neumann condition.
    let f = |_x: f64, y: f64| 0.2 + 0.015 * y;
    let image = image_of(40, 32, f);
    let mask = mask_of(40, 32, |x, y| (x < 9 && (4..28).contains(&y)) || (x > 33 && (10..20).contains(&y)));
    let mut holed = image.clone();
    for (i, _) in mask.unknown.iter().enumerate().filter(|(_, u)| **u) {
        holed.data[i] = 1.0;
    }
    let out = solve(&holed, &mask, &LaplaceOptions::default()).unwrap();
    let err = max_error(&out.image, &image);
    assert!(err < 1e-5, "error {err}");
}

/// Solves the same equations densely by Gaussian elimination with partial pivoting.
fn dense_solution(image: &Raster, mask: &Mask) -> Vec<f64> {
    let (w, h) = (image.width as i64, image.height as i64);
    let unknowns: Vec<usize> = (0..mask.unknown.len()).filter(|&i| mask.unknown[i]).collect();
    let index = |i: usize| unknowns.iter().position(|&u| u == i);
    let n = unknowns.len();
    let mut a = vec![vec![0.0f64; n + 1]; n];
    for (row, &i) in unknowns.iter().enumerate() {
        let (x, y) = (i as i64 % w, i as i64 / w);
        for (nx, ny) in [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)] {
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            let j = (ny * w + nx) as usize;
            a[row][row] += 1.0;
            match index(j) {
                Some(col) => a[row][col] -= 1.0,
                None => a[row][n] += image.data[j] as f64,
            }
        }
    }
    for col in 0..n {
        let pivot = (col..n).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs())).unwrap();
        a.swap(col, pivot);
        let pivot_row = a[col].clone();
        for (_, values) in a.iter_mut().enumerate().filter(|(row, _)| *row != col) {
            let factor = values[col] / pivot_row[col];
            for (v, p) in values.iter_mut().zip(&pivot_row).skip(col) {
                *v -= factor * p;
            }
        }
    }
    let mut out: Vec<f64> = image.data.iter().map(|&v| v as f64).collect();
    for (row, &i) in unknowns.iter().enumerate() {
        out[i] = a[row][n] / a[row][row];
    }
    out
}

#[test]
fn matches_a_dense_direct_solve() {
    let (w, h) = (19, 13);
    let mut state = 12345u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 33) as f64 / (1u64 << 31) as f64
    };
    let image = Raster::new(w, h, 1, (0..w * h).map(|_| next() as f32).collect()).unwrap();
    let flags: Vec<bool> = (0..w * h).map(|_| next() < 0.6).collect();
    let mask = Mask::new(w, h, flags).unwrap();
    let out = solve(&image, &mask, &LaplaceOptions { tolerance: 1e-10, ..Default::default() }).unwrap();
    let dense = dense_solution(&image, &mask);
    let err = out.image.data.iter().zip(&dense).map(|(a, b)| (*a as f64 - b).abs()).fold(0.0, f64::max);
    assert!(err < 1e-6, "error {err}");
}

#[test]
fn converges_in_few_iterations_on_the_builtin_scene() {
    let (image, mask) = builtin_scene(240, 180);
    let out = solve(&image, &mask, &LaplaceOptions::default()).unwrap();
    let r = &out.report;
    println!(
        "{} unknowns, {} levels, iterations {:?}, residual {:?}",
        r.unknowns, r.levels, r.iterations, r.relative_residual
    );
    assert_eq!(r.iterations.len(), 3);
    assert!(r.relative_residual.iter().all(|&x| x <= 1e-6), "{:?}", r.relative_residual);
    assert!(r.iterations.iter().all(|&i| (1..60).contains(&i)), "{:?}", r.iterations);
}

#[test]
fn refuses_an_image_without_known_pixels() {
    let image = Raster::filled(5, 4, 1, 0.5).unwrap();
    let mask = Mask::new(5, 4, vec![true; 20]).unwrap();
    let err = solve(&image, &mask, &LaplaceOptions::default()).unwrap_err();
    assert!(matches!(err, InpaintError::NothingToDiffuseFrom));
    assert!(err.to_string().contains("nothing to diffuse from"));
}
