// The watertight ray-triangle test of inside-outside voxelisation, shared by the BVH traversal
// (inside_bvh.wgsl) and the line kernel (inside_lines.wgsl).
//
// The including kernel declares `bvh_tris: array<vec4<f32>>` (three corners per triangle; the
// first corner's w holds the triangle's component bit) and the constant MISS_T.
//
// Ray-triangle test after Woop, Benthin and Wald 2013: the corners are sheared into a frame
// where the ray runs along +z from the origin, and the 2-D edge functions decide the hit. Each
// edge function is computed from the edge's corners in one canonical order (lexicographic in
// the corners' coordinates), so two triangles sharing an edge get exactly opposite values.
// An edge function that is exactly zero takes the sign it would have with the origin moved by
// (d1, d2), 0 < d2 << d1 << 1 (a symbolic perturbation): a ray through an edge or a vertex
// then hits exactly one triangle of a surface it crosses, and two or none where it grazes it.
// The Rust twin is src/apps/inside/intersect.rs; keep the two identical operation by operation.

struct Hit {
    t: f32,
    id: u32,
}

const NO_HIT: u32 = 0xffffffffu;
// Replaces 1 / 0 in the slab test; large, but finite after multiplying by a coordinate.
const INV_ZERO: f32 = 1.0e30;

struct RayFrame {
    org: vec3<f32>,
    dir: vec3<f32>,
    inv_dir: vec3<f32>,
    shear: vec3<f32>,
    kx: u32,
    ky: u32,
    kz: u32,
}

fn ray_frame(org: vec3<f32>, dir: vec3<f32>) -> RayFrame {
    let a = abs(dir);
    var kz = 2u;
    if (a.x >= a.y && a.x >= a.z) {
        kz = 0u;
    } else if (a.y >= a.z) {
        kz = 1u;
    }
    let kx = (kz + 1u) % 3u;
    let ky = (kx + 1u) % 3u;
    let dz = dir[kz];
    var inv = vec3<f32>(INV_ZERO);
    for (var i = 0u; i < 3u; i++) {
        if (dir[i] != 0.0) {
            inv[i] = 1.0 / dir[i];
        }
    }
    return RayFrame(org, dir, inv, vec3<f32>(dir[kx] / dz, dir[ky] / dz, 1.0 / dz), kx, ky, kz);
}

// `x * y` rounded to f32 where it stands, never fused into a multiply-add: the product goes
// through an integer xor with a zero the compiler cannot see (the triangle table's length is a
// multiple of 3, never 12345679). GPU compilers (NVIDIA's) fuse a * b - c * d on their own and
// may fuse one call site and not another; a shared edge evaluated at two sites that round
// differently is not watertight, and the Rust twin never fuses.
fn product(x: f32, y: f32) -> f32 {
    let guard = select(0u, 1u, arrayLength(&bvh_tris) == 12345679u);
    return bitcast<f32>(bitcast<u32>(x * y) ^ guard);
}

// Corner `v` in the ray's sheared frame: (x, y) across the ray, z along it.
fn shear_corner(f: RayFrame, v: vec3<f32>) -> vec3<f32> {
    let a = v - f.org;
    return vec3<f32>(
        a[f.kx] - product(f.shear.x, a[f.kz]),
        a[f.ky] - product(f.shear.y, a[f.kz]),
        f.shear.z * a[f.kz],
    );
}

fn corner_less(p: vec3<f32>, q: vec3<f32>) -> bool {
    if (p.x != q.x) {
        return p.x < q.x;
    }
    if (p.y != q.y) {
        return p.y < q.y;
    }
    return p.z < q.z;
}

// 2-D edge function of the edge p -> q at the origin, in the canonical corner order.
fn edge_value(p: vec3<f32>, q: vec3<f32>, p_world: vec3<f32>, q_world: vec3<f32>) -> f32 {
    if (corner_less(p_world, q_world)) {
        return product(p.x, q.y) - product(p.y, q.x);
    }
    return -(product(q.x, p.y) - product(q.y, p.x));
}

// Sign of an edge function; a zero takes the sign at the perturbed origin (0 only for an edge
// that is a point in the sheared frame).
fn edge_side(e: f32, p: vec3<f32>, q: vec3<f32>) -> i32 {
    if (e > 0.0) {
        return 1;
    }
    if (e < 0.0) {
        return -1;
    }
    let dx = q.x - p.x;
    let dy = q.y - p.y;
    if (dy < 0.0 || (dy == 0.0 && dx > 0.0)) {
        return 1;
    }
    if (dy > 0.0 || dx < 0.0) {
        return -1;
    }
    return 0;
}

// Ray parameter of the hit with triangle (v0, v1, v2), or MISS_T.
fn triangle_t(f: RayFrame, v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>) -> f32 {
    let a = shear_corner(f, v0);
    let b = shear_corner(f, v1);
    let c = shear_corner(f, v2);
    let u = edge_value(b, c, v1, v2);
    let v = edge_value(c, a, v2, v0);
    let w = edge_value(a, b, v0, v1);
    let su = edge_side(u, b, c);
    let sv = edge_side(v, c, a);
    let sw = edge_side(w, a, b);
    if (su == 0 || su != sv || su != sw) {
        return MISS_T;
    }
    let det = u + v + w;
    if (det == 0.0) {
        return MISS_T;
    }
    return (product(u, a.z) + product(v, b.z) + product(w, c.z)) / det;
}

// Whether triangle `id` faces against `dir` (the ray enters through it, by its normal).
fn hit_enters(id: u32, dir: vec3<f32>) -> bool {
    let v0 = bvh_tris[3u * id].xyz;
    let n = cross(bvh_tris[3u * id + 1u].xyz - v0, bvh_tris[3u * id + 2u].xyz - v0);
    return dot(n, dir) < 0.0;
}

// The inside bit of triangle `id`'s component group.
fn hit_bit(id: u32) -> u32 {
    return 1u << (bitcast<u32>(bvh_tris[3u * id].w) & 31u);
}

// Whether the segment before hit `id`, with inside bits `bits`, agrees with the hit's facing
// (no hit: the line ends outside).
fn segment_agrees(bits: u32, id: u32, dir: vec3<f32>) -> bool {
    if (id == NO_HIT) {
        return bits == 0u;
    }
    return hit_enters(id, dir) == ((bits & hit_bit(id)) == 0u);
}
