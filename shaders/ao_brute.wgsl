// Ambient obscurance from a depth map by marching (height field; orthographic camera, or
// pinhole with distances measured at each receiver's depth): for every pixel and azimuth, march
// outward from the pixel centre, sampling the depth bilinearly, and evaluate the `integral` or
// `largest` estimator exactly as defined in linesweep::apps::ao, from the pixel's tangent
// elevation where a normal map is given (linesweep::apps::ao::normals). Two samplers:
// - brute force (`samples` 0): a fixed step vector per azimuth, every step out to the falloff
//   reach or the image's edge; the reference the line sweep is measured against;
// - fixed-step (`samples` N, HBAO-style): N samples per azimuth spread evenly over the pixel's
//   own reach, with `jitter` each pixel's azimuths rotated and its samples offset by its own
//   hash (linesweep::apps::ao::brute::FixedStepSampler).
// Each pixel's output is the sum of its per-azimuth obscurance over this dispatch's azimuths
// (NaN where the pixel is no geometry); the host adds the dispatches up and forms 1 - sum / k.

struct BruteParams {
    width: u32,
    height: u32,
    azimuths: u32,
    estimator: u32,     // 0 = integral, 1 = largest, 2 = horizon
    pixel_size: f32,    // world units per pixel (orthographic camera)
    focal: f32,         // pinhole focal length in pixels (pixel = depth / focal); 0 = orthographic
    falloff: f32,       // R of W(d) = R / (R + d^2); <= 0 means no falloff
    max_distance: f32,  // stop beyond this distance, where W(d) < cutoff
    invalid_below: f32, // depth below this is "no geometry"
    normals: u32,       // 1: `normal` holds each pixel's unit normal (x, y); 0: tangents are 0
    samples: u32,       // 0: brute force (every step); N: N samples over each pixel's reach
    jitter: u32,        // 1: per-pixel rotation and sample offset (with samples > 0)
}

@group(0) @binding(0) var<storage, read> params: BruteParams;
// Per azimuth: the step vector in pixels (direction times step length; the unit azimuth with
// samples > 0), then the unit azimuth.
@group(0) @binding(1) var<storage, read> steps: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> depth: array<f32>;
// Per pixel: the unit normal's (x, y), z = sqrt(1 - x^2 - y^2) (one unused entry without normals).
@group(0) @binding(3) var<storage, read> normal: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> output: array<f32>;
// First thread (pixel) of this dispatch: CPU devices get the image in several dispatches.
@group(0) @binding(5) var<storage, read> first: u32;

// The PCG hash of one word (Jarzynski and Olano 2020); the twin of
// linesweep::apps::ao::brute::pcg_hash.
fn pcg_hash(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// Pixel `index`'s jitter in [0, 1)^2: the rotation of its azimuths in units of their spacing
// and the offset of its samples in steps (0 without jitter); the twin of
// linesweep::apps::ao::brute::pixel_jitter.
fn pixel_jitter(index: u32) -> vec2<f32> {
    if (params.jitter == 0u) {
        return vec2<f32>(0.0);
    }
    let a = pcg_hash(index);
    let b = pcg_hash(a);
    return vec2<f32>(f32(a >> 8u), f32(b >> 8u)) * (1.0 / 16777216.0);
}

fn depth_valid(z: f32) -> bool {
    return (bitcast<u32>(z) & 0x7f800000u) != 0x7f800000u && z >= params.invalid_below;
}

// Sine of the tangent elevation of pixel `index` along unit azimuth u (0 without normals); the
// twin of linesweep::apps::ao::normals::tangent_sin.
fn tangent_sin(index: u32, u: vec2<f32>) -> f32 {
    if (params.normals == 0u) {
        return 0.0;
    }
    let n = normal[index];
    let nz = sqrt(max(1.0 - n.x * n.x - n.y * n.y, 0.0));
    let a = -(n.x * u.x + n.y * u.y);
    return a / max(sqrt(a * a + nz * nz), 1e-30);
}

fn falloff_weight(d: f32) -> f32 {
    if (params.falloff <= 0.0) {
        return 1.0;
    }
    return params.falloff / (params.falloff + d * d);
}

// Depth at point q (pixel coordinates) interpolated bilinearly between pixel centres
// (relative to the pixel holding q, so that a constant depth interpolates exactly); where a
// corner with non-zero weight lies outside the image or is no geometry, the depth of the pixel
// holding q instead.
fn interpolated_depth(q: vec2<f32>) -> f32 {
    let n = min(vec2<u32>(floor(q)), vec2<u32>(params.width - 1u, params.height - 1u));
    let nearest = depth[n.y * params.width + n.x];
    let g = q - 0.5;
    let c = floor(g);
    let f = g - c;
    var sum = 0.0;
    for (var k = 0u; k < 4u; k++) {
        let dx = k & 1u;
        let dy = k >> 1u;
        let w = select(1.0 - f.x, f.x, dx == 1u) * select(1.0 - f.y, f.y, dy == 1u);
        if (w == 0.0) {
            continue;
        }
        let x = i32(c.x) + i32(dx);
        let y = i32(c.y) + i32(dy);
        if (x < 0 || y < 0 || x >= i32(params.width) || y >= i32(params.height)) {
            return nearest;
        }
        let z = depth[u32(y) * params.width + u32(x)];
        if (!depth_valid(z)) {
            return nearest;
        }
        sum += w * (z - nearest);
    }
    return nearest + sum;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let index = first + gid.x + gid.y * groups.x * 64u;
    if (index >= params.width * params.height) {
        return;
    }
    let zp = depth[index];
    if (!depth_valid(zp)) {
        output[index] = bitcast<f32>(0x7fc00000u);
        return;
    }
    let hp = -zp;
    var pixel = params.pixel_size;
    if (params.focal > 0.0) {
        pixel = zp / params.focal;
    }
    let p = vec2<f32>(f32(index % params.width) + 0.5, f32(index / params.width) + 0.5);
    let size = vec2<f32>(f32(params.width), f32(params.height));
    let jitter = pixel_jitter(index);
    // The fixed-step sampler's rotation of every azimuth (2 pi jitter.x / azimuths) and its
    // step: the reach at this pixel (the image's diagonal without a falloff cutoff) over N.
    let turn = 6.2831855 * jitter.x / f32(params.azimuths);
    let rotation = vec2<f32>(cos(turn), sin(turn));
    let reach = min(params.max_distance / pixel, length(size));
    var total = 0.0;
    for (var a = 0u; a < params.azimuths; a++) {
        var s = steps[a].xy;
        var u = steps[a].zw;
        if (params.samples > 0u) {
            u = vec2<f32>(rotation.x * u.x - rotation.y * u.y, rotation.y * u.x + rotation.x * u.y);
            s = u * (reach / f32(params.samples));
        }
        let step_world = length(s) * pixel;
        let sin_t = tangent_sin(index, u);
        var sin_star = sin_t;
        var occlusion = 0.0;
        for (var j = 1u; ; j++) {
            if (params.samples > 0u && j > params.samples) {
                break;
            }
            let t = f32(j) - jitter.y;
            let q = p + t * s;
            if (q.x < 0.0 || q.y < 0.0 || q.x >= size.x || q.y >= size.y) {
                break;
            }
            let d = t * step_world;
            if (params.samples == 0u && d > params.max_distance) {
                break;
            }
            let w = falloff_weight(d);
            let zq = interpolated_depth(q);
            if (!depth_valid(zq)) {
                continue;
            }
            let dh = -zq - hp;
            let sin_phi = dh / sqrt(dh * dh + d * d);
            if (!(sin_phi > sin_t)) {
                continue;
            }
            if (params.estimator == 0u) {
                if (sin_phi > sin_star) {
                    occlusion += (sin_phi - sin_star) * w;
                    sin_star = sin_phi;
                }
            } else if (params.estimator == 1u) {
                occlusion = max(occlusion, (sin_phi - sin_t) * w);
            } else {
                occlusion = max(occlusion, sin_phi);
            }
        }
        total += occlusion;
    }
    output[index] = total;
}
