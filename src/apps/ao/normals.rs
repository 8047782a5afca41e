//! Normal maps: each receiver's obscurance starts at its tangent elevation instead of the
//! horizontal.
//!
//! # Convention
//!
//! A [`NormalMap`] holds one normal per pixel of the depth map, same size, row-major, row 0 at
//! the top, in the height-field frame of the depth map: **x** to the right along a pixel row,
//! **y** down the rows (as the image is stored), **z** up, i.e. towards the camera, the height
//! direction `H = -depth`. (This frame is left-handed; an OpenGL-style view-space normal with
//! y up maps to it as `(x, -y, z)`.) Normals are normalised when the map is built. Files are
//! read with [`NormalMap::from_raster`]: float EXR, PFM or NPY `(H, W, 3)` hold the components
//! as they are; 8/16-bit PNG (and integer NPY) hold `n * 0.5 + 0.5` per channel, the usual
//! normal-map encoding; a fourth channel is ignored.
//!
//! Where the depth is geometry, a normal must be finite, non-zero and have `z > 0` (facing the
//! camera); anything else is an [`AoError::Input`] naming the first such pixel. Where the depth
//! is no geometry the normal is never read and may hold anything (a zero vector, NaN). A map
//! of another size than the depth map is an error.
//!
//! # Tangent elevation
//!
//! For a receiver with unit normal `n` and azimuth `u` (a unit vector in pixel space, y down),
//! the tangent plane rises along `u` with slope `-(n.x u.x + n.y u.y) / n.z`, world height per
//! world distance, so the tangent elevation is `t = atan(slope)` and
//! `sin t = a / sqrt(a^2 + n.z^2)` with `a = -(n.x u.x + n.y u.y)` ([`tangent_sin`], bounded
//! for normals close to the horizontal). Both estimators start from it: `integral` starts its
//! running maximum at `sin phi* = sin t` and `largest` computes
//! `max_j (sin phi_j - sin t)+ * W(d_j)`. `t` may be negative: occluders below the horizontal
//! but above the tangent plane occlude. A tilted plane with its exact normals is unoccluded.
//! The normals are world-space directions, so the slope needs no pixel size: under the
//! orthographic camera world x is `pixel_size` times pixel x; under the pinhole camera each
//! receiver is its own local orthographic camera with `z_p / F` world units per pixel (the
//! screen-space approximation the sweep uses for distances), so a view-space normal is taken
//! in that local frame (exact on the optical axis, ignoring the perspective tilt elsewhere).
//! [`normals_from_depth`] makes normals that match either camera from the depth itself.
//!
//! # The occluder stack with tangents
//!
//! Without normals the stack pops an older (farther) occluder that is no higher than a newer
//! (nearer) one, because from every later receiver the farther one then has a lower elevation
//! than the nearer one, which the outward walk meets first, so it is never a record of
//! `integral` nor the maximum of `largest` (its `sin phi` is lower and its weight `W` smaller).
//! That argument needs the nearer one to be above the receiver, which is all that counts when
//! `t >= 0`. With `t < 0` occluders below the receiver count too, and there it fails: two
//! samples at the same height below a receiver, the farther one is seen at the higher
//! elevation. The stack stays exact by shearing: let `s_min <= 0` be the lowest tangent slope
//! along the direction of any receiver the stack serves (those of the thread's ray or ray
//! segment, gathered by the condenser's scan before the walk; 0 when none is negative) and
//! `P` the largest world
//! size of a pixel (the pixel size, or the farthest depth over `F` for the pinhole camera).
//! Heights `h' = h + s_min x` (x = world distance along the ray) keep the order of
//! elevations from every receiver, and from each receiver only occluders with `h'` above its
//! own `h'` can be above its tangent plane, which is the `t >= 0` case in sheared heights. So
//! an older occluder is popped only when it is no higher than the newer one by at least
//! `|s_min| P` per pixel of distance between them (the largest [`Tangents::drop_at`] of those
//! receivers); without normals, or when no tangent slope is negative, that margin is 0 and the
//! rule is the plain one.
//!
//! Any margin above 0 keeps flat ground on the stack: an older ground sample is never lower
//! than a newer one. So one stack with the margin of every receiver in its ray segment holds
//! nearly every sample within the falloff reach wherever the segment crosses one downhill
//! tangent, and every receiver's walk goes through it. Counted at 1920x1080 with the scene's
//! derived normals, 16 directions: 2.3% of the receivers have a downhill tangent, yet the
//! others visited 4.3 entries each against 2.0 without normals. So each thread sweeps its
//! samples twice. The first sweep pops by no margin and serves the receivers with a margin
//! of 0. The second serves only those with a downhill tangent, and pops by the largest of
//! their margins, over the steps from the first of them to the last (warmed up over the
//! reach before it). The other receivers are pushed in both sweeps but walked in one. Each
//! sweep is exact for the receivers it serves, by the argument above (the second up to the
//! cutoff while the reach fits the stack, which then holds most samples within it).

use linesweep_core::pattern::SweepPattern;

use super::estimator::{Camera, depth_valid};
use super::{AoError, AoParams, DepthMap};
use crate::io::Raster;

/// A per-pixel unit normal map in the depth map's height-field frame (see the
/// [module docs](self) for the convention).
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Normal per pixel, row-major: x right, y down, z up (towards the camera).
    pub normals: Vec<[f32; 3]>,
}

impl NormalMap {
    /// A normal map, checked for size; finite non-zero normals are normalised, others are kept
    /// as they are (they may only sit where the depth is no geometry, see
    /// [`Tangents::new`]).
    pub fn new(width: u32, height: u32, normals: Vec<[f32; 3]>) -> Result<Self, AoError> {
        if width == 0 || height == 0 || normals.len() as u64 != width as u64 * height as u64 {
            return Err(AoError::Input(format!(
                "a {width}x{height} normal map needs {} normals, got {}",
                width as u64 * height as u64,
                normals.len()
            )));
        }
        Ok(Self { width, height, normals: normals.into_iter().map(normalised).collect() })
    }

    /// The normal map of a raster of at least 3 channels (x, y, z; a fourth is ignored):
    /// rasters read from integer files (8/16-bit PNG, integer NPY, scaled to `[0, 1]` on
    /// reading) are decoded as `2 v - 1`, float rasters are taken as they are.
    pub fn from_raster(raster: &Raster) -> Result<Self, AoError> {
        let c = raster.channels as usize;
        if c < 3 {
            return Err(AoError::Input(format!(
                "a normal map needs 3 channels (x, y, z), the file has {}",
                raster.channels
            )));
        }
        let decode = |v: f32| if raster.source_bits.is_some() { 2.0 * v - 1.0 } else { v };
        let normals =
            raster.data.chunks_exact(c).map(|p| [decode(p[0]), decode(p[1]), decode(p[2])]).collect();
        Self::new(raster.width, raster.height, normals)
    }

    /// The normals as a 3-channel raster in the float convention (for writing EXR or NPY).
    pub fn to_raster(&self) -> Raster {
        Raster {
            width: self.width,
            height: self.height,
            channels: 3,
            data: self.normals.iter().flatten().copied().collect(),
            source_bits: None,
        }
    }
}

/// `v / |v|` for finite non-zero `v`, else `v` unchanged.
fn normalised(v: [f32; 3]) -> [f32; 3] {
    let len = (v[0] as f64).hypot(v[1] as f64).hypot(v[2] as f64);
    if len.is_finite() && len > 0.0 { v.map(|c| (c as f64 / len) as f32) } else { v }
}

/// Normals of a depth map by central differences of the height `H = -depth`: at pixel p with
/// world pixel size `P` (`camera.pixel_size_at(depth(p))`), `dH/dx = (H(x+1) - H(x-1)) / 2P`,
/// one-sided (`/ P`) where one neighbour is outside the image or no geometry, 0 where both
/// are; likewise along y; the normal is `(-dH/dx, -dH/dy, 1)` normalised. Exact for a plane.
/// Pixels whose depth is no geometry get `(0, 0, 1)`. Across a depth discontinuity (a box's
/// rim) the difference tilts the rim pixels' normals far outwards, so they see the ground below
/// as an occluder: a thin dark outline that a rendered normal map would not have.
pub fn normals_from_depth(depth: &DepthMap, camera: Camera, no_geometry_below: f32) -> NormalMap {
    let (w, h) = (depth.width as i64, depth.height as i64);
    let height_at = |x: i64, y: i64| {
        let inside = x >= 0 && y >= 0 && x < w && y < h;
        inside
            .then(|| depth.at(x as u32, y as u32))
            .filter(|&z| depth_valid(z, no_geometry_below))
            .map(|z| -z)
    };
    let slope = |here: f32, before: Option<f32>, after: Option<f32>| match (before, after) {
        (Some(b), Some(a)) => (a - b) / 2.0,
        (None, Some(a)) => a - here,
        (Some(b), None) => here - b,
        (None, None) => 0.0,
    };
    let normals = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let Some(here) = height_at(x, y) else {
                return [0.0, 0.0, 1.0];
            };
            let pixel = camera.pixel_size_at(-here);
            let gx = slope(here, height_at(x - 1, y), height_at(x + 1, y)) / pixel;
            let gy = slope(here, height_at(x, y - 1), height_at(x, y + 1)) / pixel;
            normalised([-gx, -gy, 1.0])
        })
        .collect();
    NormalMap { width: depth.width, height: depth.height, normals }
}

/// `sin t` of the tangent elevation of a receiver with unit normal `(n.x, n.y)` (z recovered as
/// `sqrt(1 - x^2 - y^2)`) along unit azimuth `u`, in the kernels' f32 arithmetic (the WGSL
/// `tangent_sin` is its twin).
pub fn tangent_sin(normal_xy: [f32; 2], u: [f32; 2]) -> f32 {
    let [x, y] = normal_xy;
    let nz = (1.0 - x * x - y * y).max(0.0).sqrt();
    let a = -(x * u[0] + y * u[1]);
    a / (a * a + nz * nz).sqrt().max(1e-30)
}

/// The tangent slope `-(n . u) / n.z` of a receiver (world height per world distance), with
/// `n.z` recovered as [`tangent_sin`] does, at most [`MAX_DROP`] in magnitude.
fn tangent_slope(normal_xy: [f32; 2], u: [f32; 2]) -> f32 {
    let [x, y] = normal_xy;
    let nz = (1.0 - x * x - y * y).max(0.0).sqrt();
    let a = -(x * u[0] + y * u[1]);
    (a / nz.max(1.0 / MAX_DROP)).clamp(-MAX_DROP, MAX_DROP)
}

/// Bound of [`Tangents::drop_at`] (world height per pixel of ray distance), so that the kernels'
/// `drop * steps * step_length` stays finite for every ray length (2^20 steps of at most 2
/// pixels).
pub const MAX_DROP: f32 = 1e30;

/// The unit azimuth `step / |step|` as the kernels read it (f32).
pub fn unit_azimuth(step: [f64; 2]) -> [f32; 2] {
    let len = step[0].hypot(step[1]);
    [(step[0] / len) as f32, (step[1] / len) as f32]
}

/// What the kernels read for the normals of one run: each pixel's unit normal `(x, y)` (zero
/// where the depth is no geometry) and per direction its azimuth and stack margin.
#[derive(Debug, Clone)]
pub struct Tangents {
    /// Normal `(x, y)` per pixel (`z = sqrt(1 - x^2 - y^2) > 0`); zero where the depth is no
    /// geometry, so that such a pixel's tangent slope and stack margin are 0.
    pub normal_xy: Vec<[f32; 2]>,
    /// Per direction `[u.x, u.y, P, 0]`: the unit azimuth `u` and the largest world size of a
    /// pixel `P` (the same for every direction), which [`Tangents::drop_at`] scales by.
    pub azimuths: Vec<[f32; 4]>,
}

impl Tangents {
    /// The tangents of `normals` over `depth` for the unit azimuths `azimuths` (one per
    /// direction), with `params`' camera and no-geometry rule. Fails when the sizes differ or
    /// a pixel whose depth is geometry has a non-finite, zero or downward (`z <= 0`) normal.
    pub fn new(
        normals: &NormalMap,
        depth: &DepthMap,
        params: &AoParams,
        azimuths: &[[f32; 2]],
    ) -> Result<Self, AoError> {
        let invalid_below = params.no_geometry_below();
        let normal_xy = receiver_normals(normals, depth, invalid_below)?;
        let pixel = largest_pixel(depth, params.camera, invalid_below);
        let azimuths = azimuths.iter().map(|&u| [u[0], u[1], pixel, 0.0]).collect();
        Ok(Self { normal_xy, azimuths })
    }

    /// The tangents of a run of `params` over `depth` sweeping `patterns` (azimuth `-d` for
    /// each direction `d`), or `None` without a normal map.
    pub fn for_patterns(
        depth: &DepthMap,
        params: &AoParams,
        patterns: &[SweepPattern],
    ) -> Result<Option<Self>, AoError> {
        let Some(normals) = &params.normals else {
            return Ok(None);
        };
        let azimuths: Vec<[f32; 2]> = patterns
            .iter()
            .map(|p| {
                let d = p.direction();
                unit_azimuth([-d[0], -d[1]])
            })
            .collect();
        Self::new(normals, depth, params, &azimuths).map(Some)
    }

    /// `sin t` of the receiver at `cell` along direction `direction`'s azimuth.
    pub fn sin_at(&self, cell: usize, direction: usize) -> f32 {
        let a = self.azimuths[direction];
        tangent_sin(self.normal_xy[cell], [a[0], a[1]])
    }

    /// The stack margin the receiver at `cell` needs along direction `direction`: world
    /// height per pixel of distance, `|s| P` for its tangent slope `s < 0` (0 otherwise, at
    /// most [`MAX_DROP`]); a stack pops by the largest of its receivers' (see the
    /// [module docs](self)). The WGSL `receiver_drop` is its twin.
    pub fn drop_at(&self, cell: usize, direction: usize) -> f32 {
        let a = self.azimuths[direction];
        let s = tangent_slope(self.normal_xy[cell], [a[0], a[1]]);
        if s < 0.0 { (-s * a[2]).min(MAX_DROP) } else { 0.0 }
    }
}

/// The unit normal `(x, y)` of every receiver of `depth` (normalised; `z` is then
/// `sqrt(1 - x^2 - y^2)`), zero where the depth is no geometry (below `invalid_below` or not
/// finite). Fails when the sizes differ or a receiver's normal is not finite or has `z <= 0`
/// (a zero normal included).
pub fn receiver_normals(
    normals: &NormalMap,
    depth: &DepthMap,
    invalid_below: f32,
) -> Result<Vec<[f32; 2]>, AoError> {
    check_size(normals, depth)?;
    let mut normal_xy = vec![[0.0f32; 2]; depth.depth.len()];
    for (i, (&z, n)) in depth.depth.iter().zip(&normals.normals).enumerate() {
        if !depth_valid(z, invalid_below) {
            continue;
        }
        if !(n.iter().all(|c| c.is_finite()) && n[2] > 0.0) {
            let (x, y) = (i % depth.width as usize, i / depth.width as usize);
            return Err(AoError::Input(format!(
                "the normal at pixel ({x}, {y}) is ({}, {}, {}); where the depth is geometry a normal must be finite with z > 0 (towards the camera)",
                n[0], n[1], n[2]
            )));
        }
        // Normalised again: the fields are public, so a map need not come from `new`.
        let [x, y, _] = normalised(*n);
        normal_xy[i] = [x, y];
    }
    Ok(normal_xy)
}

/// Fails when `normals` and `depth` differ in size.
pub fn check_size(normals: &NormalMap, depth: &DepthMap) -> Result<(), AoError> {
    if (normals.width, normals.height) != (depth.width, depth.height) {
        return Err(AoError::Input(format!(
            "the normal map is {}x{} but the depth map is {}x{}",
            normals.width, normals.height, depth.width, depth.height
        )));
    }
    Ok(())
}

/// The largest world size of a pixel over the receivers of `depth`: the pixel size, or under
/// the pinhole camera the farthest valid depth over the focal length (1 if no depth is valid).
fn largest_pixel(depth: &DepthMap, camera: Camera, invalid_below: f32) -> f32 {
    match camera {
        Camera::Ortho { .. } => camera.pixel_size_at(0.0),
        Camera::Pinhole { .. } => {
            let farthest =
                depth.depth.iter().copied().filter(|&z| depth_valid(z, invalid_below)).reduce(f32::max);
            farthest.map_or(1.0, |z| camera.pixel_size_at(z))
        }
    }
}

/// The condenser's WGSL hooks `tangent_sin(sample)` and `tangent_drop(state)`, read from the
/// bindings `normal` (chunked, `vec2<f32>` per pixel) and `normal_azimuth` (`vec4<f32>` per
/// direction) when `enabled` (`shaders/ao_tangents.wgsl`, with the scan's `scan_receiver`, the
/// second sweep's `second_sweep_range` and `keep_served`, the two sweeps' split); else both
/// hooks give 0 (no normal map, `shaders/ao_no_tangents.wgsl`).
pub fn tangent_wgsl(enabled: bool) -> &'static str {
    if enabled { TANGENTS_WGSL } else { NO_TANGENTS_WGSL }
}

const TANGENTS_WGSL: &str = include_str!("../../../shaders/ao_tangents.wgsl");
const NO_TANGENTS_WGSL: &str = include_str!("../../../shaders/ao_no_tangents.wgsl");
