//! The brute-force reference: every pixel marches outward along every azimuth with a fixed
//! step, sampling the nearest pixel (`shaders/ao_brute.wgsl` on the GPU, [`brute_cpu`] here).

use linesweep_core::pattern::SweepPattern;
use rayon::prelude::*;

use super::estimator::{Camera, Estimator, Walk, depth_valid, distance_f32, obscurance};
use super::{AoError, AoParams, DepthMap};
use crate::context::GpuContext;
use crate::pointwise::run_pointwise;

const SHADER: &str = include_str!("../../../shaders/ao_brute.wgsl");

/// `k` evenly spaced azimuths (angle `2 pi (i + 0.5) / k`) as step vectors of `step` pixels.
pub fn uniform_azimuths(k: usize, step: f64) -> Vec<[f64; 2]> {
    (0..k)
        .map(|i| {
            let a = std::f64::consts::TAU * (i as f64 + 0.5) / k as f64;
            [step * a.cos(), step * a.sin()]
        })
        .collect()
}

/// The result of a brute-force run.
#[derive(Debug, Clone)]
pub struct BruteOutput {
    /// Obscurance per pixel (NaN where the depth is not geometry).
    pub ao: Vec<f32>,
    /// GPU time, ms (None on the CPU or without timestamps).
    pub gpu_ms: Option<f64>,
    /// Wall time, ms.
    pub wall_ms: f64,
}

fn check(azimuths: &[[f64; 2]]) -> Result<(), AoError> {
    if azimuths.is_empty() {
        return Err(AoError::Input("brute force needs at least one azimuth".into()));
    }
    if azimuths.iter().any(|s| !(s[0].is_finite() && s[1].is_finite()) || s[0].hypot(s[1]) < 1e-6) {
        return Err(AoError::Input("every brute-force step vector must be finite and non-zero".into()));
    }
    Ok(())
}

/// Brute force on the GPU over the step vectors `azimuths` (pixels per step).
pub fn brute(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    azimuths: &[[f64; 2]],
) -> Result<BruteOutput, AoError> {
    check(azimuths)?;
    params.validate()?;
    let mut p: Vec<u32> = vec![depth.width, depth.height, azimuths.len() as u32, params.estimator.tag()];
    for x in [
        params.camera.pixel_size_at(0.0),
        match params.camera {
            Camera::Ortho { .. } => 0.0,
            Camera::Pinhole { focal } => focal as f32,
        },
        params.falloff.radius_sq.unwrap_or(0.0) as f32,
        params.falloff.max_distance_f32(),
        params.no_geometry_below(),
    ] {
        p.push(x.to_bits());
    }
    let steps: Vec<f32> = azimuths.iter().flat_map(|s| [s[0] as f32, s[1] as f32]).collect();
    let out = run_pointwise(
        ctx,
        "shaders/ao_brute.wgsl",
        SHADER,
        bytemuck::cast_slice(&p),
        &[bytemuck::cast_slice(&steps), bytemuck::cast_slice(&depth.depth)],
        depth.depth.len() as u64 * 4,
        depth.depth.len() as u64,
    )?;
    Ok(BruteOutput {
        ao: bytemuck::pod_collect_to_vec(&out.output),
        gpu_ms: out.gpu_ms,
        wall_ms: out.wall_ms,
    })
}

/// The obscurance of one pixel along one azimuth, marching with step vector `s`.
fn march(depth: &DepthMap, params: &AoParams, x: u32, y: u32, s: [f64; 2], estimator: Estimator) -> f64 {
    let zp = depth.at(x, y);
    let hp = -(zp as f64);
    let pixel = params.camera.pixel_size_at(zp) as f64;
    let invalid_below = params.no_geometry_below();
    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
    let step_length = s[0].hypot(s[1]);
    let mut walk = Walk::new(estimator);
    for j in 1u32.. {
        let (qx, qy) = (px + j as f64 * s[0], py + j as f64 * s[1]);
        if qx < 0.0 || qy < 0.0 || qx >= depth.width as f64 || qy >= depth.height as f64 {
            break;
        }
        let d = distance_f32(j, step_length, pixel);
        if params.falloff.beyond(d) {
            break;
        }
        let d = d as f64;
        let zq = depth.at(qx as u32, qy as u32);
        if depth_valid(zq, invalid_below) {
            walk.visit(-(zq as f64) - hp, d, params.falloff.weight(d));
        }
    }
    walk.occlusion()
}

/// Brute force on the CPU (all cores), the twin of the GPU shader.
pub fn brute_cpu(depth: &DepthMap, params: &AoParams, azimuths: &[[f64; 2]]) -> Result<Vec<f32>, AoError> {
    check(azimuths)?;
    params.validate()?;
    Ok((0..depth.depth.len())
        .into_par_iter()
        .map(|i| {
            let (x, y) = ((i % depth.width as usize) as u32, (i / depth.width as usize) as u32);
            if !depth_valid(depth.at(x, y), params.no_geometry_below()) {
                return f32::NAN;
            }
            let total: f64 = azimuths.iter().map(|&s| march(depth, params, x, y, s, params.estimator)).sum();
            obscurance(total, azimuths.len()) as f32
        })
        .collect())
}

/// Brute force over exactly the samples the sweep uses: for every pixel and pattern, walk
/// the pixel's own ray backwards from the pixel's sample, evaluating every earlier sample.
/// Equal to the sweep up to the occluder stack's capacity; it checks the stack's pruning.
pub fn brute_along_patterns_cpu(
    depth: &DepthMap,
    params: &AoParams,
    patterns: &[SweepPattern],
) -> Result<Vec<f32>, AoError> {
    let pixels: Vec<(u32, u32)> =
        (0..depth.height).flat_map(|y| (0..depth.width).map(move |x| (x, y))).collect();
    brute_along_patterns_at(depth, params, patterns, &pixels)
}

/// [`brute_along_patterns_cpu`] at the given pixels only.
pub fn brute_along_patterns_at(
    depth: &DepthMap,
    params: &AoParams,
    patterns: &[SweepPattern],
    pixels: &[(u32, u32)],
) -> Result<Vec<f32>, AoError> {
    params.validate()?;
    if let Some(&(x, y)) = pixels.iter().find(|&&(x, y)| x >= depth.width || y >= depth.height) {
        return Err(AoError::Input(format!(
            "pixel ({x}, {y}) lies outside the {}x{} depth map",
            depth.width, depth.height
        )));
    }
    Ok(pixels
        .par_iter()
        .map(|&(x, y)| {
            if !depth_valid(depth.at(x, y), params.no_geometry_below()) {
                return f32::NAN;
            }
            let zp = depth.at(x, y);
            let hp = -(zp as f64);
            let pixel = params.camera.pixel_size_at(zp) as f64;
            let centre = [x as f64 + 0.5, y as f64 + 0.5];
            let total: f64 = patterns
                .iter()
                .map(|pattern| {
                    let Some((ray, step)) = pattern.nearest_sample(&centre) else {
                        return 0.0;
                    };
                    let mut walk = Walk::new(params.estimator);
                    for j in (0..step).rev() {
                        let d = distance_f32(step - j, pattern.step_length(), pixel);
                        if params.falloff.beyond(d) {
                            break;
                        }
                        let d = d as f64;
                        let q = pattern.sample_position(ray, j);
                        let (qx, qy) = (q[0].floor(), q[1].floor());
                        if qx < 0.0 || qy < 0.0 || qx >= depth.width as f64 || qy >= depth.height as f64 {
                            continue;
                        }
                        let zq = depth.at(qx as u32, qy as u32);
                        if depth_valid(zq, params.no_geometry_below()) {
                            walk.visit(-(zq as f64) - hp, d, params.falloff.weight(d));
                        }
                    }
                    walk.occlusion()
                })
                .sum();
            obscurance(total, params.directions) as f32
        })
        .collect())
}
