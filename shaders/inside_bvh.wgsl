// Next-hit queries for inside-outside voxelisation: a BVH2 in obvhs's 32-byte
// `small_bvh2_node` layout, triangles in BVH order, and a watertight ray-triangle test.
//
// The including kernel declares `bvh_nodes: array<BvhNode>`, `bvh_tris: array<vec4<f32>>`
// (three corners per triangle; the first corner's w holds the triangle's component bit) and
// the constants BVH_STACK (>= tree depth), T_END (beyond any hit) and MISS_T (> T_END).
//
// Ray-triangle test after Woop, Benthin and Wald 2013: the corners are sheared into a frame
// where the ray runs along +z from the origin, and the 2-D edge functions decide the hit. Each
// edge function is computed from the edge's corners in one canonical order (lexicographic in
// the corners' coordinates), so two triangles sharing an edge get exactly opposite values.
// An edge function that is exactly zero takes the sign it would have with the origin moved by
// (d1, d2), 0 < d2 << d1 << 1 (a symbolic perturbation): a ray through an edge or a vertex
// then hits exactly one triangle of a surface it crosses, and two or none where it grazes it.
// The Rust twin is src/apps/inside/intersect.rs; keep the two identical operation by operation.

struct BvhNode {
    min: vec3<f32>,
    prim_count: u32,
    max: vec3<f32>,
    first_index: u32,
}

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

// Corner `v` in the ray's sheared frame: (x, y) across the ray, z along it.
fn shear_corner(f: RayFrame, v: vec3<f32>) -> vec3<f32> {
    let a = v - f.org;
    return vec3<f32>(a[f.kx] - f.shear.x * a[f.kz], a[f.ky] - f.shear.y * a[f.kz], f.shear.z * a[f.kz]);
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
        return p.x * q.y - p.y * q.x;
    }
    return -(q.x * p.y - q.y * p.x);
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
    return (u * a.z + v * b.z + w * c.z) / det;
}

// Nearest ray parameter in [lo, hi] inside the node's box, or MISS_T.
fn box_entry(f: RayFrame, n: BvhNode, lo: f32, hi: f32) -> f32 {
    let t0 = (n.min - f.org) * f.inv_dir;
    let t1 = (n.max - f.org) * f.inv_dir;
    let near = min(t0, t1);
    let far = max(t0, t1);
    let t_near = max(max(near.x, near.y), max(near.z, lo));
    let t_far = min(min(far.x, far.y), min(far.z, hi));
    if (t_near <= t_far) {
        return t_near;
    }
    return MISS_T;
}

// The first hit after (lo_t, lo_id) in the order of (t, triangle id); Hit(T_END, NO_HIT) if none.
fn next_hit(f: RayFrame, lo_t: f32, lo_id: u32) -> Hit {
    var best = Hit(T_END, NO_HIT);
    if (box_entry(f, bvh_nodes[0], lo_t, best.t) == MISS_T) {
        return best;
    }
    var stack: array<u32, BVH_STACK>;
    var stack_t: array<f32, BVH_STACK>;
    var sp = 0u;
    var node = 0u;
    loop {
        let n = bvh_nodes[node];
        if (n.prim_count > 0u) {
            for (var i = n.first_index; i < n.first_index + n.prim_count; i++) {
                let t = triangle_t(f, bvh_tris[3u * i].xyz, bvh_tris[3u * i + 1u].xyz, bvh_tris[3u * i + 2u].xyz);
                let after = t > lo_t || (t == lo_t && i > lo_id);
                let before = t < best.t || (t == best.t && i < best.id);
                if (t != MISS_T && after && before) {
                    best = Hit(t, i);
                }
            }
        } else {
            let l = n.first_index;
            let tl = box_entry(f, bvh_nodes[l], lo_t, best.t);
            let tr = box_entry(f, bvh_nodes[l + 1u], lo_t, best.t);
            if (tl != MISS_T && tr != MISS_T) {
                let left_first = tl <= tr;
                stack[sp] = select(l, l + 1u, left_first);
                stack_t[sp] = select(tl, tr, left_first);
                sp += 1u;
                node = select(l + 1u, l, left_first);
                continue;
            }
            if (tl != MISS_T) {
                node = l;
                continue;
            }
            if (tr != MISS_T) {
                node = l + 1u;
                continue;
            }
        }
        var found = false;
        while (sp > 0u) {
            sp -= 1u;
            if (stack_t[sp] <= best.t) {
                node = stack[sp];
                found = true;
                break;
            }
        }
        if (!found) {
            break;
        }
    }
    return best;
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
