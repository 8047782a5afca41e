//! Diffusion inpainting from Rust: the built-in scene (or an RGBA image whose alpha = 0 marks
//! the holes, given as the first argument), 64 directions with two-sided weights, written to
//! `inpainting.png`, with the error against the exact Laplace solution.

use linesweep::GpuContext;
use linesweep::apps::inpaint::laplace::{LaplaceOptions, solve};
use linesweep::apps::inpaint::scene::builtin_scene;
use linesweep::apps::inpaint::{InpaintParams, Mask, compare, inpaint};
use linesweep::io::{Raster, WriteOptions, read_raster, write_raster};

/// Fills the unknown pixels of `image` and returns the result and its RMSE against the
/// Laplace solution over the unknown pixels.
pub(crate) fn fill(
    ctx: &GpuContext,
    image: &Raster,
    mask: &Mask,
) -> Result<(Raster, f64), Box<dyn std::error::Error>> {
    let out = inpaint(ctx, image, mask, &InpaintParams::default())?;
    let reference = solve(image, mask, &LaplaceOptions::default())?;
    let error = compare(&out.image, &reference.image, mask)?;
    println!(
        "{}x{}: swept {} of {} pixels, {:.2} ms GPU on {}, RMSE {:.4} vs Laplace",
        image.width,
        image.height,
        out.report.swept_cells,
        image.width as u64 * image.height as u64,
        out.report.gpu_ms.unwrap_or(f64::NAN),
        ctx.summary.name,
        error.rmse
    );
    Ok((out.image, error.rmse))
}

#[allow(dead_code, reason = "the test includes this file as a module and calls fill")]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (image, mask) = match std::env::args().nth(1) {
        Some(path) => Mask::split_alpha(&read_raster(&path)?)?,
        None => builtin_scene(640, 480),
    };
    let (result, _) = fill(&GpuContext::new()?, &image, &mask)?;
    write_raster("inpainting.png", &result, &WriteOptions::matching(&image))?;
    println!("wrote inpainting.png");
    Ok(())
}
