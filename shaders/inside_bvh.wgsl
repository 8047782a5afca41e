// Next-hit queries for inside-outside voxelisation: a BVH2 in obvhs's 32-byte
// `small_bvh2_node` layout over the triangles of inside_triangle.wgsl (in BVH order).
//
// The including kernel puts inside_triangle.wgsl first, declares `bvh_nodes: array<BvhNode>`
// and the constants BVH_STACK (>= tree depth) and T_END (beyond any hit, < MISS_T).
// The Rust twin is RayFrame::next_hit in src/apps/inside/intersect.rs.

struct BvhNode {
    min: vec3<f32>,
    prim_count: u32,
    max: vec3<f32>,
    first_index: u32,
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
