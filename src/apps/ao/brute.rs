//! The brute-force reference: every pixel marches outward along every azimuth with a fixed
//! step, sampling the depth bilinearly (`shaders/ao_brute.wgsl` on the GPU, [`brute_cpu`]
//! here), starting at the pixel's tangent elevation with a normal map.

use linesweep_core::pattern::SweepPattern;
use rayon::prelude::*;

use super::estimator::{Walk, depth_valid, distance_f32, obscurance};
use super::normals::{Tangents, receiver_normals, tangent_sin, unit_azimuth};
use super::occluder::{Occluder, snap_minor_axis};
use super::{AoError, AoParams, DepthMap};
use crate::context::{AdapterSummary, GpuContext};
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

/// Loop iterations one march step of `shaders/ao_brute.wgsl` may count against a loop limit:
/// the step itself, the four corners of the interpolated depth and the corner loop's exit
/// test. With 5 (the exit not counted), 256 azimuths at 1024x436 went in dispatches of 65 and
/// came back from lavapipe with too little occlusion (mean 0.9499 against 0.9446).
const ITERATIONS_PER_STEP: f64 = 6.0;

/// Azimuths one dispatch of the GPU brute force marches per pixel: all of them, or on a
/// device that ends long-running loops ([`AdapterSummary::loop_iteration_limit`], lavapipe)
/// as many as provably fit its limit. A march stops at the image's edge or beyond the falloff
/// reach, whichever is nearer. Lavapipe's limit is why marches of more than 64 azimuths per
/// pixel in one dispatch came back with too little occlusion there.
pub fn azimuths_per_dispatch(
    summary: &AdapterSummary,
    depth: &DepthMap,
    params: &AoParams,
    azimuths: &[[f64; 2]],
) -> usize {
    let Some(limit) = summary.loop_iteration_limit else {
        return azimuths.len().max(1);
    };
    let span = (depth.width + depth.height) as f64;
    let reach = params.reach_pixels(depth).map_or(span, |r| r.min(span));
    let longest = azimuths.iter().map(|s| reach / s[0].hypot(s[1]) + 1.0).fold(1.0, f64::max);
    // The azimuth loop's iteration and the step loop's exit test.
    let per_azimuth = longest * ITERATIONS_PER_STEP + 2.0;
    ((limit as f64 / per_azimuth) as usize).clamp(1, azimuths.len().max(1))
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
    let per_dispatch = azimuths_per_dispatch(&ctx.summary, depth, params, azimuths);
    let normal_xy = normals_of(depth, params)?;
    // wgpu refuses empty bindings: one unused normal without a normal map.
    let normal_input: &[u8] = match &normal_xy {
        Some(n) => bytemuck::cast_slice(n),
        None => &[0; 8],
    };
    let scalars = [
        params.camera.pixel_size_at(0.0),
        params.camera.focal() as f32,
        params.falloff.radius_sq.unwrap_or(0.0) as f32,
        params.falloff.max_distance_f32(),
        params.no_geometry_below(),
    ];
    let mut total = vec![0.0f32; depth.depth.len()];
    let (mut gpu_ms, mut wall_ms) = (Some(0.0), 0.0);
    for chunk in azimuths.chunks(per_dispatch) {
        let mut p: Vec<u32> = vec![depth.width, depth.height, chunk.len() as u32, params.estimator.tag()];
        p.extend(scalars.map(f32::to_bits));
        p.push(normal_xy.is_some() as u32);
        let steps: Vec<f32> = chunk
            .iter()
            .flat_map(|&s| {
                let u = unit_azimuth(s);
                [s[0] as f32, s[1] as f32, u[0], u[1]]
            })
            .collect();
        let out = run_pointwise(
            ctx,
            "shaders/ao_brute.wgsl",
            SHADER,
            bytemuck::cast_slice(&p),
            &[bytemuck::cast_slice(&steps), bytemuck::cast_slice(&depth.depth), normal_input],
            depth.depth.len() as u64 * 4,
            depth.depth.len() as u64,
        )?;
        let sums: Vec<f32> = bytemuck::pod_collect_to_vec(&out.output);
        total.iter_mut().zip(sums).for_each(|(t, s)| *t += s);
        gpu_ms = gpu_ms.zip(out.gpu_ms).map(|(a, b)| a + b);
        wall_ms += out.wall_ms;
    }
    let k = azimuths.len();
    let ao =
        total.iter().map(|&t| if t.is_nan() { f32::NAN } else { obscurance(t as f64, k) as f32 }).collect();
    Ok(BruteOutput { ao, gpu_ms, wall_ms })
}

/// The shader's `interpolated_depth`: depth at point `q` (pixel coordinates) interpolated
/// bilinearly between pixel centres (relative to the pixel holding `q`, so that a constant
/// depth interpolates exactly), or the depth of the pixel holding `q` where a corner with
/// non-zero weight lies outside the image or is no geometry.
pub fn interpolated_depth(depth: &DepthMap, q: [f32; 2], invalid_below: f32) -> f32 {
    let (nx, ny) = (
        q[0].floor().clamp(0.0, (depth.width - 1) as f32),
        q[1].floor().clamp(0.0, (depth.height - 1) as f32),
    );
    let nearest = depth.at(nx as u32, ny as u32);
    let (gx, gy) = (q[0] - 0.5, q[1] - 0.5);
    let (cx, cy) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - cx, gy - cy);
    let mut sum = 0.0;
    for k in 0..4u32 {
        let (dx, dy) = (k & 1, k >> 1);
        let w = if dx == 1 { fx } else { 1.0 - fx } * if dy == 1 { fy } else { 1.0 - fy };
        if w == 0.0 {
            continue;
        }
        let (x, y) = (cx as i64 + dx as i64, cy as i64 + dy as i64);
        if x < 0 || y < 0 || x >= depth.width as i64 || y >= depth.height as i64 {
            return nearest;
        }
        let z = depth.at(x as u32, y as u32);
        if !depth_valid(z, invalid_below) {
            return nearest;
        }
        sum += w * (z - nearest);
    }
    nearest + sum
}

/// Each receiver's unit normal `(x, y)` where `params` has a normal map.
fn normals_of(depth: &DepthMap, params: &AoParams) -> Result<Option<Vec<[f32; 2]>>, AoError> {
    params.normals.as_ref().map(|n| receiver_normals(n, depth, params.no_geometry_below())).transpose()
}

/// The obscurance of one pixel along one azimuth, marching with step vector `s` from the
/// tangent elevation of sine `sin_t`.
fn march(depth: &DepthMap, params: &AoParams, x: u32, y: u32, s: [f64; 2], sin_t: f32) -> f64 {
    let zp = depth.at(x, y);
    let hp = -(zp as f64);
    let pixel = params.camera.pixel_size_at(zp) as f64;
    let invalid_below = params.no_geometry_below();
    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
    let step_length = s[0].hypot(s[1]);
    let mut walk = Walk::from_tangent(params.estimator, sin_t as f64);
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
        let zq = interpolated_depth(depth, [qx as f32, qy as f32], invalid_below);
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
    let normal_xy = normals_of(depth, params)?;
    let units: Vec<[f32; 2]> = azimuths.iter().map(|&s| unit_azimuth(s)).collect();
    Ok((0..depth.depth.len())
        .into_par_iter()
        .map(|i| {
            let (x, y) = ((i % depth.width as usize) as u32, (i / depth.width as usize) as u32);
            if !depth_valid(depth.at(x, y), params.no_geometry_below()) {
                return f32::NAN;
            }
            let sin_t = |u: [f32; 2]| normal_xy.as_ref().map_or(0.0, |n| tangent_sin(n[i], u));
            let total: f64 =
                azimuths.iter().zip(&units).map(|(&s, &u)| march(depth, params, x, y, s, sin_t(u))).sum();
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
    let valid_from = params.no_geometry_below();
    let dims = [depth.width, depth.height];
    let tangents = Tangents::for_patterns(depth, params, patterns)?;
    Ok(pixels
        .par_iter()
        .map(|&(x, y)| {
            if !depth_valid(depth.at(x, y), params.no_geometry_below()) {
                return f32::NAN;
            }
            let zp = depth.at(x, y);
            let hp = -zp;
            let pixel = params.camera.pixel_size_at(zp) as f64;
            let centre = [x as f64 + 0.5, y as f64 + 0.5];
            let cell = y as usize * depth.width as usize + x as usize;
            let total: f64 = patterns
                .iter()
                .enumerate()
                .map(|(direction, pattern)| {
                    let Some((ray, step)) = pattern.nearest_sample(&centre) else {
                        return 0.0;
                    };
                    let minor = snap_minor_axis(pattern, params.interpolate);
                    let rho = minor.map_or(0.0, |a| pattern.line_offset(ray, step)[a] as f32);
                    let sin_t = tangents.as_ref().map_or(0.0, |t| t.sin_at(cell, direction));
                    let mut walk = Walk::from_tangent(params.estimator, sin_t as f64);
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
                        if depth_valid(zq, valid_from) {
                            let cell = qy as usize * depth.width as usize + qx as usize;
                            let line = minor.map(|a| (a, pattern.line_offset(ray, j)[a] as f32));
                            let valid = |z| depth_valid(z, valid_from);
                            let o = Occluder::at(&depth.depth, dims, cell, line, valid);
                            walk.visit((o.height(rho) - hp) as f64, d, params.falloff.weight(d));
                        }
                    }
                    walk.occlusion()
                })
                .sum();
            obscurance(total, params.directions) as f32
        })
        .collect())
}
