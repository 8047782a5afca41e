//! Per-pixel marches: every pixel marches outward along every azimuth, sampling the depth
//! bilinearly and starting at its tangent elevation with a normal map (`shaders/ao_brute.wgsl`
//! on the GPU, CPU twins here). [`brute`] steps a fixed step vector out to the falloff reach
//! (the reference); [`fixed_step`] takes a fixed number of samples per azimuth over the reach,
//! jittered per pixel ([`FixedStepSampler`], HBAO-style: the usual screen-space method).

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

/// An HBAO-style fixed-step sampler (after Bavoil, Sainz and Dimitrov 2008): per pixel
/// `azimuths` evenly spaced azimuths, each with `samples` samples spread evenly over the
/// pixel's falloff reach (the image's diagonal without a cutoff), the depth read bilinearly and
/// the estimator evaluated as in the sweep. Its cost per pixel is fixed; the reach between two
/// samples is not seen. With `jitter`, each pixel's azimuths are turned by its own fraction
/// of their spacing and its samples moved inwards by its own fraction of a step (a hash of the
/// pixel index), which trades banding for noise; no blur follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct FixedStepSampler {
    /// Azimuths per pixel.
    pub azimuths: usize,
    /// Samples per azimuth.
    pub samples: u32,
    /// Per-pixel rotation and sample offset.
    pub jitter: bool,
}

impl FixedStepSampler {
    fn check(&self) -> Result<(), AoError> {
        if self.azimuths == 0 || self.samples == 0 {
            return Err(AoError::Input(
                "the fixed-step sampler needs at least one azimuth and one sample".into(),
            ));
        }
        Ok(())
    }

    /// The jitter of pixel `index`: the rotation of its azimuths in units of their spacing
    /// and the offset of its samples in steps, each in [0, 1) (0 without jitter); the twin of
    /// the shader's `pixel_jitter`.
    pub fn pixel_jitter(&self, index: u32) -> [f32; 2] {
        if !self.jitter {
            return [0.0; 2];
        }
        let a = pcg_hash(index);
        let b = pcg_hash(a);
        [(a >> 8) as f32 / 16_777_216.0, (b >> 8) as f32 / 16_777_216.0]
    }
}

/// The PCG hash of one word (Jarzynski and Olano, "Hash Functions for GPU Rendering", 2020).
pub fn pcg_hash(v: u32) -> u32 {
    let state = v.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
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
    let span = (depth.width + depth.height) as f64;
    let reach = params.reach_pixels(depth).map_or(span, |r| r.min(span));
    let longest = azimuths.iter().map(|s| reach / s[0].hypot(s[1]) + 1.0).fold(1.0, f64::max);
    fitting_dispatch(summary, longest, azimuths.len())
}

/// Of `azimuths` marches of at most `steps` steps each, as many as one dispatch may take
/// within the device's loop limit (all of them without one).
fn fitting_dispatch(summary: &AdapterSummary, steps: f64, azimuths: usize) -> usize {
    let Some(limit) = summary.loop_iteration_limit else {
        return azimuths.max(1);
    };
    // The azimuth loop's iteration and the step loop's exit test.
    let per_azimuth = steps * ITERATIONS_PER_STEP + 2.0;
    ((limit as f64 / per_azimuth) as usize).clamp(1, azimuths.max(1))
}

/// Brute force on the GPU over the step vectors `azimuths` (pixels per step).
pub fn brute(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    azimuths: &[[f64; 2]],
) -> Result<BruteOutput, AoError> {
    check(azimuths)?;
    let per_dispatch = azimuths_per_dispatch(&ctx.summary, depth, params, azimuths);
    let steps: Vec<[f32; 4]> = azimuths
        .iter()
        .map(|&s| {
            let u = unit_azimuth(s);
            [s[0] as f32, s[1] as f32, u[0], u[1]]
        })
        .collect();
    march_gpu(ctx, depth, params, &steps, per_dispatch, [0, 0])
}

/// The fixed-step sampler on the GPU.
pub fn fixed_step(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    sampler: &FixedStepSampler,
) -> Result<BruteOutput, AoError> {
    sampler.check()?;
    let per_dispatch = fitting_dispatch(&ctx.summary, sampler.samples as f64 + 1.0, sampler.azimuths);
    let steps: Vec<[f32; 4]> = uniform_azimuths(sampler.azimuths, 1.0)
        .into_iter()
        .map(|s| {
            let u = unit_azimuth(s);
            [u[0], u[1], u[0], u[1]]
        })
        .collect();
    march_gpu(ctx, depth, params, &steps, per_dispatch, [sampler.samples, sampler.jitter as u32])
}

/// `shaders/ao_brute.wgsl` over the azimuths `steps` (step vector and unit azimuth each), in
/// dispatches of `per_dispatch`; `sampler` is the shader's `samples` and `jitter`.
fn march_gpu(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    steps: &[[f32; 4]],
    per_dispatch: usize,
    sampler: [u32; 2],
) -> Result<BruteOutput, AoError> {
    params.validate()?;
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
    for chunk in steps.chunks(per_dispatch) {
        let mut p: Vec<u32> = vec![depth.width, depth.height, chunk.len() as u32, params.estimator.tag()];
        p.extend(scalars.map(f32::to_bits));
        p.push(normal_xy.is_some() as u32);
        p.extend(sampler);
        let out = run_pointwise(
            ctx,
            "shaders/ao_brute.wgsl",
            SHADER,
            bytemuck::cast_slice(&p),
            &[bytemuck::cast_slice(chunk), bytemuck::cast_slice(&depth.depth), normal_input],
            depth.depth.len() as u64 * 4,
            depth.depth.len() as u64,
        )?;
        let sums: Vec<f32> = bytemuck::pod_collect_to_vec(&out.output);
        total.iter_mut().zip(sums).for_each(|(t, s)| *t += s);
        gpu_ms = gpu_ms.zip(out.gpu_ms).map(|(a, b)| a + b);
        wall_ms += out.wall_ms;
    }
    let k = steps.len();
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

/// The obscurance of one pixel of depth `zp` over its samples `points` (position in pixels
/// and distance in world units, nearest first, up to the first outside the image), from the
/// tangent elevation of sine `sin_t`.
fn walk_points(
    depth: &DepthMap,
    params: &AoParams,
    zp: f32,
    sin_t: f32,
    points: impl Iterator<Item = ([f64; 2], f32)>,
) -> f64 {
    let hp = -(zp as f64);
    let invalid_below = params.no_geometry_below();
    let mut walk = Walk::from_tangent(params.estimator, sin_t as f64);
    for (q, d) in points {
        if q[0] < 0.0 || q[1] < 0.0 || q[0] >= depth.width as f64 || q[1] >= depth.height as f64 {
            break;
        }
        let d = d as f64;
        let zq = interpolated_depth(depth, [q[0] as f32, q[1] as f32], invalid_below);
        if depth_valid(zq, invalid_below) {
            walk.visit(-(zq as f64) - hp, d, params.falloff.weight(d));
        }
    }
    walk.occlusion()
}

/// The obscurance of one pixel along one azimuth, marching with step vector `s` from the
/// tangent elevation of sine `sin_t`.
fn march(depth: &DepthMap, params: &AoParams, x: u32, y: u32, s: [f64; 2], sin_t: f32) -> f64 {
    let zp = depth.at(x, y);
    let pixel = params.camera.pixel_size_at(zp) as f64;
    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
    let step_length = s[0].hypot(s[1]);
    let points = (1u32..)
        .map(|j| ([px + j as f64 * s[0], py + j as f64 * s[1]], distance_f32(j, step_length, pixel)))
        .take_while(|&(_, d)| !params.falloff.beyond(d));
    walk_points(depth, params, zp, sin_t, points)
}

/// Runs `azimuth(i, x, y)` (the obscurance of pixel `i` at `(x, y)` along every azimuth,
/// summed) at every pixel that is geometry, on all cores, and forms `1 - sum / k`.
fn per_pixel(
    depth: &DepthMap,
    params: &AoParams,
    k: usize,
    azimuths: impl Fn(usize, u32, u32) -> f64 + Sync,
) -> Vec<f32> {
    (0..depth.depth.len())
        .into_par_iter()
        .map(|i| {
            let (x, y) = ((i % depth.width as usize) as u32, (i / depth.width as usize) as u32);
            if !depth_valid(depth.at(x, y), params.no_geometry_below()) {
                return f32::NAN;
            }
            obscurance(azimuths(i, x, y), k) as f32
        })
        .collect()
}

/// Brute force on the CPU (all cores), the twin of the GPU shader.
pub fn brute_cpu(depth: &DepthMap, params: &AoParams, azimuths: &[[f64; 2]]) -> Result<Vec<f32>, AoError> {
    check(azimuths)?;
    params.validate()?;
    let normal_xy = normals_of(depth, params)?;
    let units: Vec<[f32; 2]> = azimuths.iter().map(|&s| unit_azimuth(s)).collect();
    Ok(per_pixel(depth, params, azimuths.len(), |i, x, y| {
        let sin_t = |u: [f32; 2]| normal_xy.as_ref().map_or(0.0, |n| tangent_sin(n[i], u));
        azimuths.iter().zip(&units).map(|(&s, &u)| march(depth, params, x, y, s, sin_t(u))).sum()
    }))
}

/// The fixed-step sampler on the CPU (all cores), the twin of the GPU shader (its f32
/// arithmetic; the GPU's sine and cosine of the rotation may differ in the last bits).
pub fn fixed_step_cpu(
    depth: &DepthMap,
    params: &AoParams,
    sampler: &FixedStepSampler,
) -> Result<Vec<f32>, AoError> {
    sampler.check()?;
    params.validate()?;
    let normal_xy = normals_of(depth, params)?;
    let units: Vec<[f32; 2]> =
        uniform_azimuths(sampler.azimuths, 1.0).into_iter().map(unit_azimuth).collect();
    let diagonal = (depth.width as f32).hypot(depth.height as f32);
    let max_distance = params.falloff.max_distance_f32();
    Ok(per_pixel(depth, params, sampler.azimuths, |i, x, y| {
        let zp = depth.at(x, y);
        let pixel = params.camera.pixel_size_at(zp);
        let [turn, offset] = sampler.pixel_jitter(i as u32);
        let (sin, cos) = (std::f32::consts::TAU * turn / sampler.azimuths as f32).sin_cos();
        let step = (max_distance / pixel).min(diagonal) / sampler.samples as f32;
        let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
        units
            .iter()
            .map(|&[ux, uy]| {
                let u = [cos * ux - sin * uy, sin * ux + cos * uy];
                let s = [u[0] * step, u[1] * step];
                let step_world = s[0].hypot(s[1]) * pixel;
                let sin_t = normal_xy.as_ref().map_or(0.0, |n| tangent_sin(n[i], u));
                let points = (1..=sampler.samples).map(|j| {
                    let t = j as f32 - offset;
                    ([(px + t * s[0]) as f64, (py + t * s[1]) as f64], t * step_world)
                });
                walk_points(depth, params, zp, sin_t, points)
            })
            .sum()
    }))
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
