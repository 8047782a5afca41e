// Inside-outside voxelisation along the straight lines of snap directions (thesis ch. 7).
//
// For a snap direction whose samples form straight sub-lines (src/apps/inside/directions.rs),
// every voxel centre lies on exactly one line `base + i d` of integer step d (|d[major]| = L,
// the direction's sub-line count). A line is named by `(rho, a, b)`: its cell in the layer
// `major = rho` (0 <= rho < L, the line extended beyond the box if need be) has minor
// coordinates (a, b), the two minor axes in increasing order. Its samples are its voxels in
// the box, in sweep order; sample m sits at ray parameter m L along `step = d / L` from
// sample 0, in the frame of the triangle test.
//
// Three passes per batch of directions:
//   collect_hits  one thread per (triangle, direction): every line whose projection may meet
//                 the triangle is tested with the watertight test; each hit (t, triangle)
//                 is pushed onto its line's list (a node counted by `alloc`, linked by
//                 `heads`).
//   vote_lines    one thread per line: walks the hits in (t, triangle) order, flipping the
//                 inside bits, and votes for whole runs of samples between two hits: +1 per
//                 inside sample, +0x10000 per abstaining sample (trusted normals); outside
//                 samples cost nothing.
//   finish_votes  one thread per voxel, after the last batch: (directions - abstentions) in
//                 the high half, inside votes in the low half.
// The Rust twin is src/apps/inside/lines.rs; keep the two identical operation by operation.
//
// The including kernel puts inside_triangle.wgsl first and declares the constants T_START,
// T_END, TRUST_NORMALS and CANDIDATE_MARGIN.

struct LineParams {
    // Voxels of the swept box (a z-slab of the grid) per axis.
    dims: vec3<u32>,
    // First thread of this dispatch.
    first_thread: u32,
    // Position of the box's corner in the grid, cells (triangles are in grid cells).
    offset: vec3<f32>,
    // Triangles.
    triangles: u32,
    // Directions of the batch (LineFrame records).
    frames: u32,
    // Line table entries of the batch.
    table_len: u32,
    // Hit nodes the node buffer holds.
    capacity: u32,
    // Directions over all batches (votes per voxel).
    directions: u32,
    // Voxels of the box.
    voxels: u32,
    // Threads per (triangle, direction) of `collect_hits`, each taking its share of the rows
    // of lines (1 unless the device limits a thread's loop iterations).
    pieces: u32,
    pad1: u32,
    pad2: u32,
}

struct LineFrame {
    // d / L, cell units (the triangle test's ray direction).
    step: vec3<f32>,
    // L: sub-lines of the direction, |d[major]|.
    lines: u32,
    // Integer step d between consecutive samples of a line, cells.
    d: vec3<i32>,
    major: u32,
    // Smallest minor coordinates of the table.
    a_min: i32,
    b_min: i32,
    // Table extent along the two minor coordinates.
    a_count: u32,
    b_count: u32,
    // The batch holds the direction's lines [first_line, end_line), line first_line at
    // table entry table_base.
    table_base: u32,
    first_line: u32,
    end_line: u32,
    pad0: u32,
}

@group(0) @binding(0) var<storage, read> params: LineParams;
@group(0) @binding(1) var<storage, read> frames: array<LineFrame>;
@group(0) @binding(2) var<storage, read> bvh_tris: array<vec4<f32>>;
// Per line: 1 + the first node of its hit list, 0 for none.
@group(0) @binding(3) var<storage, read_write> heads: array<atomic<u32>>;
// Per hit node: t (f32 bits), triangle, 1 + the next node (0: end of list).
@group(0) @binding(4) var<storage, read_write> nodes: array<u32>;
@group(0) @binding(5) var<storage, read_write> alloc: atomic<u32>;
@group(0) @binding(6) var<storage, read_write> votes: array<atomic<u32>>;

// Votes of an abstaining sample, counted in the high half until the finish.
const ABSTAIN: u32 = 0x10000u;

fn thread_index(gid: vec3<u32>, groups: vec3<u32>) -> u32 {
    return params.first_thread + gid.x + gid.y * groups.x * 64u;
}

// floor(a / b) for 0 < b <= 16 and |a| < 2^16 (line steps and box coordinates), in f32
// (integer division is slow on CPU devices). (a + 1/2) / b lies at least 1/(2b) >= 1/32 from
// every integer, and GPUs divide f32 only to 2.5 ulp (NVIDIA: 7 / 7 need not be 1), an error
// below 0.01 for these quotients, so the floor is exact on every device.
fn floor_div(a: i32, b: i32) -> i32 {
    return i32(floor((f32(a) + 0.5) / f32(b)));
}

// ceil(a / b), as floor_div.
fn ceil_div(a: i32, b: i32) -> i32 {
    return -floor_div(-a, b);
}

// The two minor axes of `major`, in increasing order.
fn minor_axes(major: u32) -> vec2<u32> {
    return vec2<u32>(select(0u, 1u, major == 0u), select(2u, 1u, major == 2u));
}

// A line's samples: `first` is the i of sample 0 (cell base + i d), `count` the samples.
struct Span {
    first: i32,
    count: i32,
}

// Samples of the line through `base` with step `d` in the box [0, dims).
fn line_span(d: vec3<i32>, base: vec3<i32>) -> Span {
    var lo = -2147483647;
    var hi = 2147483647;
    for (var axis = 0u; axis < 3u; axis++) {
        let n = i32(params.dims[axis]);
        let b = base[axis];
        let s = d[axis];
        if (s > 0) {
            lo = max(lo, ceil_div(-b, s));
            hi = min(hi, floor_div(n - 1 - b, s));
        } else if (s < 0) {
            lo = max(lo, ceil_div(b - (n - 1), -s));
            hi = min(hi, floor_div(b, -s));
        } else if (b < 0 || b >= n) {
            return Span(0, 0);
        }
    }
    return Span(lo, max(hi - lo + 1, 0));
}

// Base cell of line (rho, a, b) of frame f.
fn line_base(f: LineFrame, rho: i32, a: i32, b: i32) -> vec3<i32> {
    let minor = minor_axes(f.major);
    var base = vec3<i32>(0);
    base[f.major] = rho;
    base[minor.x] = a;
    base[minor.y] = b;
    return base;
}

// Position of sample 0 of the line through `base`, grid cells.
fn line_origin(f: LineFrame, base: vec3<i32>, span: Span) -> vec3<f32> {
    let cell = base + span.first * f.d;
    return (vec3<f32>(cell) + 0.5) + params.offset;
}

// Index of line (rho, a, b) among its direction's (a, b inside the table).
fn line_index(f: LineFrame, rho: i32, a: i32, b: i32) -> u32 {
    let row = u32(rho) * f.b_count + u32(b - f.b_min);
    return row * f.a_count + u32(a - f.a_min);
}

fn push_hit(entry: u32, t: f32, id: u32) {
    let node = atomicAdd(&alloc, 1u);
    if (node < params.capacity) {
        nodes[3u * node] = bitcast<u32>(t);
        nodes[3u * node + 1u] = id;
        nodes[3u * node + 2u] = atomicExchange(&heads[entry], node + 1u);
    }
}

// Hits a thread keeps for its workgroup's one node reservation; further ones take a node each.
const KEPT_HITS: u32 = 16u;

struct KeptHits {
    count: u32,
    entry: array<u32, KEPT_HITS>,
    t: array<f32, KEPT_HITS>,
}

fn keep_hit(kept: ptr<function, KeptHits>, entry: u32, t: f32, id: u32) {
    let n = (*kept).count;
    if (n < KEPT_HITS) {
        (*kept).entry[n] = entry;
        (*kept).t[n] = t;
        (*kept).count = n + 1u;
    } else {
        push_hit(entry, t, id);
    }
}

var<workgroup> group_hits: atomic<u32>;
var<workgroup> group_base: u32;

// `params.pieces` threads per (triangle, direction), each over its share of the line rows;
// the workgroup reserves the nodes of its kept hits with one atomic on the node counter.
@compute @workgroup_size(64)
fn collect_hits(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lane: u32,
) {
    let thread = thread_index(gid, groups);
    var kept: KeptHits;
    if (thread < params.triangles * params.frames * params.pieces) {
        triangle_hits(thread, &kept);
    }
    let offset = atomicAdd(&group_hits, kept.count);
    workgroupBarrier();
    if (lane == 0u) {
        group_base = atomicAdd(&alloc, atomicLoad(&group_hits));
    }
    workgroupBarrier();
    let first = group_base + offset;
    let id = (thread / params.pieces) % params.triangles;
    for (var i = 0u; i < kept.count; i++) {
        let node = first + i;
        if (node < params.capacity) {
            nodes[3u * node] = bitcast<u32>(kept.t[i]);
            nodes[3u * node + 1u] = id;
            nodes[3u * node + 2u] = atomicExchange(&heads[kept.entry[i]], node + 1u);
        }
    }
}

// The hits of thread `thread`'s triangle with the lines of its direction in the thread's
// share of the line rows (b).
fn triangle_hits(thread: u32, kept: ptr<function, KeptHits>) {
    let work = thread / params.pieces;
    let f = frames[work / params.triangles];
    let id = work % params.triangles;
    let rows = (f.b_count + params.pieces - 1u) / params.pieces;
    let row_lo = f.b_min + i32((thread % params.pieces) * rows);
    let row_hi = min(row_lo + i32(rows), f.b_min + i32(f.b_count)) - 1;
    let v0 = bvh_tris[3u * id].xyz;
    let v1 = bvh_tris[3u * id + 1u].xyz;
    let v2 = bvh_tris[3u * id + 2u].xyz;
    let minor = minor_axes(f.major);
    let df = vec3<f32>(f.d);
    var ray = ray_frame(vec3<f32>(0.0), f.step);
    // The corners moved along d into the centre plane of layer major = 0 (box cells) and
    // shifted by -1/2, so that line (0, a, b) passes through (a, b); layer major = rho shifts
    // them all by rho d_minor / d_major.
    var q: array<vec2<f32>, 3>;
    for (var k = 0u; k < 3u; k++) {
        let p = bvh_tris[3u * id + k].xyz - params.offset;
        let s = (0.5 - p[f.major]) / df[f.major];
        q[k] = vec2<f32>(p[minor.x] + s * df[minor.x], p[minor.y] + s * df[minor.y]) - 0.5;
    }
    // Edge k runs from corner k to corner k + 1; a line further than CANDIDATE_MARGIN outside
    // an edge (on the side away from the third corner) misses the triangle.
    var edge: array<vec3<f32>, 3>;
    let turn = sign((q[1].x - q[0].x) * (q[2].y - q[0].y) - (q[1].y - q[0].y) * (q[2].x - q[0].x));
    for (var k = 0u; k < 3u; k++) {
        let e = q[(k + 1u) % 3u] - q[k];
        edge[k] = vec3<f32>(e, -CANDIDATE_MARGIN * length(e));
    }
    for (var rho = 0; rho < i32(f.lines); rho++) {
        let r = f32(rho) / df[f.major];
        let offset = vec2<f32>(r * df[minor.x], r * df[minor.y]);
        let lo = min(min(q[0], q[1]), q[2]) + offset;
        let hi = max(max(q[0], q[1]), q[2]) + offset;
        let a0 = max(i32(ceil(lo.x - CANDIDATE_MARGIN)), f.a_min);
        let a1 = min(i32(floor(hi.x + CANDIDATE_MARGIN)), f.a_min + i32(f.a_count) - 1);
        let b0 = max(i32(ceil(lo.y - CANDIDATE_MARGIN)), row_lo);
        let b1 = min(i32(floor(hi.y + CANDIDATE_MARGIN)), row_hi);
        for (var b = b0; b <= b1; b++) {
            for (var a = a0; a <= a1; a++) {
                let c = vec2<f32>(f32(a), f32(b)) - offset;
                var near = true;
                for (var k = 0u; k < 3u; k++) {
                    let w = c - q[k];
                    let side = turn * (edge[k].x * w.y - edge[k].y * w.x);
                    near = near && !(side < edge[k].z);
                }
                let index = line_index(f, rho, a, b);
                if (!near || index < f.first_line || index >= f.end_line) {
                    continue;
                }
                let base = line_base(f, rho, a, b);
                let span = line_span(f.d, base);
                if (span.count == 0) {
                    continue;
                }
                ray.org = line_origin(f, base, span);
                let t = triangle_t(ray, v0, v1, v2);
                if (t != MISS_T && t > T_START && t < T_END) {
                    keep_hit(kept, f.table_base + index - f.first_line, t, id);
                }
            }
        }
    }
}

// The first hit of the list at `head` after (lo_t, lo_id) in the order of (t, triangle).
fn next_in_list(head: u32, lo_t: f32, lo_id: u32) -> Hit {
    var best = Hit(T_END, NO_HIT);
    var n = head;
    while (n != 0u) {
        let node = n - 1u;
        let t = bitcast<f32>(nodes[3u * node]);
        let id = nodes[3u * node + 1u];
        let after = t > lo_t || (t == lo_t && id > lo_id);
        let before = t < best.t || (t == best.t && id < best.id);
        if (after && before) {
            best = Hit(t, id);
        }
        n = nodes[3u * node + 2u];
    }
    return best;
}

// Index of the batch frame owning table entry `entry`.
fn frame_of(entry: u32) -> u32 {
    var lo = 0u;
    var hi = params.frames - 1u;
    while (lo < hi) {
        let mid = (lo + hi + 1u) / 2u;
        if (frames[mid].table_base <= entry) {
            lo = mid;
        } else {
            hi = mid - 1u;
        }
    }
    return lo;
}

// Adds `vote` to samples [begin, end) of a line whose sample 0 is voxel `first` and whose
// samples are `stride` voxels apart.
fn vote_run(first: i32, stride: i32, begin: i32, end: i32, vote: u32) {
    for (var m = begin; m < end; m++) {
        atomicAdd(&votes[u32(first + m * stride)], vote);
    }
}

@compute @workgroup_size(64)
fn vote_lines(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let entry = thread_index(gid, groups);
    if (entry >= params.table_len) {
        return;
    }
    let head = atomicLoad(&heads[entry]);
    // Without hits a line is outside all along, and its samples agree with its (absent) hits.
    if (head == 0u) {
        return;
    }
    let f = frames[frame_of(entry)];
    let index = entry - f.table_base + f.first_line;
    let a = f.a_min + i32(index % f.a_count);
    let row = index / f.a_count;
    let b = f.b_min + i32(row % f.b_count);
    let rho = i32(row / f.b_count);
    let base = line_base(f, rho, a, b);
    let span = line_span(f.d, base);
    if (span.count == 0) {
        return;
    }
    let nx = i32(params.dims.x);
    let ny = i32(params.dims.y);
    let c0 = base + span.first * f.d;
    let first = c0.x + nx * (c0.y + ny * c0.z);
    let stride = f.d.x + nx * (f.d.y + ny * f.d.z);
    let spacing = f32(f.lines);
    var bits = 0u;
    var h = next_in_list(head, T_START, NO_HIT);
    var agrees = !TRUST_NORMALS || segment_agrees(0u, h.id, f.step);
    var m = 0;
    loop {
        // The samples before h: those at t = m L <= h.t.
        var end = span.count;
        if (h.id != NO_HIT) {
            end = i32(clamp(floor(h.t / spacing) + 1.0, 0.0, f32(span.count)));
        }
        if (!agrees) {
            vote_run(first, stride, m, end, ABSTAIN);
        } else if (bits != 0u) {
            vote_run(first, stride, m, end, 1u);
        }
        m = max(m, end);
        if (h.id == NO_HIT) {
            break;
        }
        let bit = hit_bit(h.id);
        if (TRUST_NORMALS) {
            bits = select(bits & ~bit, bits | bit, hit_enters(h.id, f.step));
        } else {
            bits = bits ^ bit;
        }
        h = next_in_list(head, h.t, h.id);
        agrees = !TRUST_NORMALS || segment_agrees(bits, h.id, f.step);
    }
}

@compute @workgroup_size(64)
fn finish_votes(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let voxel = thread_index(gid, groups);
    if (voxel >= params.voxels) {
        return;
    }
    let w = atomicLoad(&votes[voxel]);
    atomicStore(&votes[voxel], ((params.directions - (w >> 16u)) << 16u) | (w & 0xffffu));
}
