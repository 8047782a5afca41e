//! The watertight ray-triangle test and the BVH next-hit query: Rust twins of
//! `shaders/inside_triangle.wgsl` and `shaders/inside_bvh.wgsl`, operation by operation in
//! `f32` (see those files for the method).

use super::bvh::MeshBvh;

/// Marks "no triangle".
pub const NO_HIT: u32 = u32::MAX;
/// Ray parameter meaning "no further hit"; beyond any hit in a grid of up to 2^13 voxels.
pub const T_END: f32 = 1.0e30;
/// Returned by the tests for a miss; larger than [`T_END`].
pub const MISS_T: f32 = 3.0e38;
const INV_ZERO: f32 = 1.0e30;

/// A hit: ray parameter (in units of the ray's direction vector) and triangle (BVH order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter.
    pub t: f32,
    /// Triangle index in BVH order, or [`NO_HIT`].
    pub id: u32,
}

/// A ray prepared for the sheared-frame test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayFrame {
    org: [f32; 3],
    dir: [f32; 3],
    inv_dir: [f32; 3],
    shear: [f32; 3],
    k: [usize; 3],
}

impl RayFrame {
    /// The ray `org + t * dir`.
    pub fn new(org: [f32; 3], dir: [f32; 3]) -> Self {
        let a = dir.map(f32::abs);
        let kz = if a[0] >= a[1] && a[0] >= a[2] {
            0
        } else if a[1] >= a[2] {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let dz = dir[kz];
        let inv_dir = dir.map(|d| if d != 0.0 { 1.0 / d } else { INV_ZERO });
        Self { org, dir, inv_dir, shear: [dir[kx] / dz, dir[ky] / dz, 1.0 / dz], k: [kx, ky, kz] }
    }

    /// The direction vector.
    pub fn dir(&self) -> [f32; 3] {
        self.dir
    }

    fn shear_corner(&self, v: [f32; 3]) -> [f32; 3] {
        let a = [v[0] - self.org[0], v[1] - self.org[1], v[2] - self.org[2]];
        let [kx, ky, kz] = self.k;
        [a[kx] - self.shear[0] * a[kz], a[ky] - self.shear[1] * a[kz], self.shear[2] * a[kz]]
    }

    /// Ray parameter of the hit with triangle `(v0, v1, v2)`, or [`MISS_T`].
    pub fn triangle_t(&self, v0: [f32; 3], v1: [f32; 3], v2: [f32; 3]) -> f32 {
        let a = self.shear_corner(v0);
        let b = self.shear_corner(v1);
        let c = self.shear_corner(v2);
        let u = edge_value(b, c, v1, v2);
        let v = edge_value(c, a, v2, v0);
        let w = edge_value(a, b, v0, v1);
        let su = edge_side(u, b, c);
        let sv = edge_side(v, c, a);
        let sw = edge_side(w, a, b);
        if su == 0 || su != sv || su != sw {
            return MISS_T;
        }
        let det = u + v + w;
        if det == 0.0 {
            return MISS_T;
        }
        (u * a[2] + v * b[2] + w * c[2]) / det
    }

    fn box_entry(&self, min: [f32; 3], max: [f32; 3], lo: f32, hi: f32) -> f32 {
        let mut near = [0.0f32; 3];
        let mut far = [0.0f32; 3];
        for i in 0..3 {
            let t0 = (min[i] - self.org[i]) * self.inv_dir[i];
            let t1 = (max[i] - self.org[i]) * self.inv_dir[i];
            near[i] = t0.min(t1);
            far[i] = t0.max(t1);
        }
        let t_near = near[0].max(near[1]).max(near[2].max(lo));
        let t_far = far[0].min(far[1]).min(far[2].min(hi));
        if t_near <= t_far { t_near } else { MISS_T }
    }

    /// The first hit after `(lo_t, lo_id)` in the order of `(t, triangle id)`.
    pub fn next_hit(&self, bvh: &MeshBvh, lo_t: f32, lo_id: u32) -> Hit {
        let mut best = Hit { t: T_END, id: NO_HIT };
        let node_box = |i: usize| (bvh.nodes[i].min.to_array(), bvh.nodes[i].max.to_array());
        let (min, max) = node_box(0);
        if self.box_entry(min, max, lo_t, best.t) == MISS_T {
            return best;
        }
        let mut stack: Vec<(u32, f32)> = Vec::with_capacity(bvh.depth as usize + 1);
        let mut node = 0usize;
        loop {
            let n = &bvh.nodes[node];
            if n.prim_count > 0 {
                for i in n.first_index..n.first_index + n.prim_count {
                    let [v0, v1, v2] = bvh.corners(i as usize);
                    let t = self.triangle_t(v0, v1, v2);
                    let after = t > lo_t || (t == lo_t && i > lo_id);
                    let before = t < best.t || (t == best.t && i < best.id);
                    if t != MISS_T && after && before {
                        best = Hit { t, id: i };
                    }
                }
            } else {
                let l = n.first_index as usize;
                let (lmin, lmax) = node_box(l);
                let (rmin, rmax) = node_box(l + 1);
                let tl = self.box_entry(lmin, lmax, lo_t, best.t);
                let tr = self.box_entry(rmin, rmax, lo_t, best.t);
                if tl != MISS_T && tr != MISS_T {
                    if tl <= tr {
                        stack.push((l as u32 + 1, tr));
                        node = l;
                    } else {
                        stack.push((l as u32, tl));
                        node = l + 1;
                    }
                    continue;
                }
                if tl != MISS_T {
                    node = l;
                    continue;
                }
                if tr != MISS_T {
                    node = l + 1;
                    continue;
                }
            }
            let mut found = false;
            while let Some((next, t)) = stack.pop() {
                if t <= best.t {
                    node = next as usize;
                    found = true;
                    break;
                }
            }
            if !found {
                break;
            }
        }
        best
    }
}

/// Whether triangle `id` faces against `dir` (the ray enters through it, by its normal): twin
/// of `hit_enters`.
pub fn hit_enters(bvh: &MeshBvh, id: u32, dir: [f32; 3]) -> bool {
    let [v0, v1, v2] = bvh.corners(id as usize);
    let (e1, e2) = (sub(v1, v0), sub(v2, v0));
    let n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
    n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2] < 0.0
}

/// Whether the segment before hit `id`, with inside bits `bits`, agrees with the hit's facing
/// (no hit: the line ends outside): twin of `segment_agrees`.
pub fn segment_agrees(bvh: &MeshBvh, bits: u32, id: u32, dir: [f32; 3]) -> bool {
    if id == NO_HIT {
        return bits == 0;
    }
    hit_enters(bvh, id, dir) == (bits & bvh.bit(id as usize) == 0)
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn corner_less(p: [f32; 3], q: [f32; 3]) -> bool {
    if p[0] != q[0] {
        return p[0] < q[0];
    }
    if p[1] != q[1] {
        return p[1] < q[1];
    }
    p[2] < q[2]
}

fn edge_value(p: [f32; 3], q: [f32; 3], p_world: [f32; 3], q_world: [f32; 3]) -> f32 {
    if corner_less(p_world, q_world) { p[0] * q[1] - p[1] * q[0] } else { -(q[0] * p[1] - q[1] * p[0]) }
}

fn edge_side(e: f32, p: [f32; 3], q: [f32; 3]) -> i32 {
    if e > 0.0 {
        return 1;
    }
    if e < 0.0 {
        return -1;
    }
    let dx = q[0] - p[0];
    let dy = q[1] - p[1];
    if dy < 0.0 || (dy == 0.0 && dx > 0.0) {
        return 1;
    }
    if dy > 0.0 || dx < 0.0 {
        return -1;
    }
    0
}
