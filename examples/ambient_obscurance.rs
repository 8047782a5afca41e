//! Line-sweep ambient obscurance of a depth map from Rust: the built-in scene (or a depth
//! file given as the first argument), 32 directions, written to `ao.png`.

use linesweep::GpuContext;
use linesweep::apps::ao::scene::builtin_scene;
use linesweep::apps::ao::{AoParams, DepthMap, Estimator, sweep};
use linesweep::io::{Raster, WriteOptions, read_raster, write_raster};

/// Obscurance of `depth` with 32 directions of the exact integral estimator.
pub(crate) fn obscurance(ctx: &GpuContext, depth: &DepthMap) -> Result<Vec<f32>, Box<dyn std::error::Error>> {
    let params = AoParams { directions: 32, estimator: Estimator::Integral, ..Default::default() };
    let out = sweep(ctx, depth, &params)?;
    println!(
        "{}x{}: {:.2} ms GPU on {}",
        depth.width,
        depth.height,
        out.report.gpu_ms.unwrap_or(f64::NAN),
        out.report.adapter
    );
    Ok(out.ao)
}

#[allow(dead_code, reason = "the test includes this file as a module and calls obscurance")]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let depth = match std::env::args().nth(1) {
        Some(path) => {
            let r = read_raster(&path)?;
            DepthMap::new(r.width, r.height, r.data)?
        }
        None => builtin_scene(640, 480),
    };
    let ao = obscurance(&GpuContext::new()?, &depth)?;
    write_raster("ao.png", &Raster::new(depth.width, depth.height, 1, ao)?, &WriteOptions::default())?;
    println!("wrote ao.png");
    Ok(())
}
