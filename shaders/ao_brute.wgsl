// Brute-force ambient obscurance from a depth map (height field; orthographic camera, or
// pinhole with distances measured at each receiver's depth): for every pixel and azimuth, march outward from the pixel centre with a fixed step, sampling
// the nearest pixel, and evaluate the `integral` or `largest` estimator exactly as defined in
// linesweep::apps::ao. The reference the line sweep is measured against.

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
}

@group(0) @binding(0) var<storage, read> params: BruteParams;
// Per azimuth: the step vector in pixels (direction times step length).
@group(0) @binding(1) var<storage, read> steps: array<vec2<f32>>;
@group(0) @binding(2) var<storage, read> depth: array<f32>;
@group(0) @binding(3) var<storage, read_write> output: array<f32>;

fn depth_valid(z: f32) -> bool {
    return (bitcast<u32>(z) & 0x7f800000u) != 0x7f800000u && z >= params.invalid_below;
}

fn falloff_weight(d: f32) -> f32 {
    if (params.falloff <= 0.0) {
        return 1.0;
    }
    return params.falloff / (params.falloff + d * d);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let index = gid.x + gid.y * groups.x * 64u;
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
    var total = 0.0;
    for (var a = 0u; a < params.azimuths; a++) {
        let s = steps[a];
        let step_world = length(s) * pixel;
        var sin_star = 0.0;
        var occlusion = 0.0;
        for (var j = 1u; ; j++) {
            let q = p + f32(j) * s;
            if (q.x < 0.0 || q.y < 0.0 || q.x >= size.x || q.y >= size.y) {
                break;
            }
            let d = f32(j) * step_world;
            if (d > params.max_distance) {
                break;
            }
            let w = falloff_weight(d);
            let cell = vec2<u32>(floor(q));
            let zq = depth[cell.y * params.width + cell.x];
            if (!depth_valid(zq)) {
                continue;
            }
            let dh = -zq - hp;
            if (dh <= 0.0) {
                continue;
            }
            let sin_phi = dh / sqrt(dh * dh + d * d);
            if (params.estimator == 0u) {
                if (sin_phi > sin_star) {
                    occlusion += (sin_phi - sin_star) * w;
                    sin_star = sin_phi;
                }
            } else if (params.estimator == 1u) {
                occlusion = max(occlusion, sin_phi * w);
            } else {
                occlusion = max(occlusion, sin_phi);
            }
        }
        total += occlusion;
    }
    output[index] = clamp(1.0 - total / f32(params.azimuths), 0.0, 1.0);
}
