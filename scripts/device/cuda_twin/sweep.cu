// CUDA twin of linesweep's generated AO sweep kernel at 1920x1080 (`largest` with -DESTIMATOR=1u,
// `integral` with 0u; storage stacks, column plane, 384-sample segments, the default falloff),
// translated by hand from the WGSL that c7f7fba generates (`LS_DUMP_WGSL`) and brought up to
// 9e6aaff's kernel (the occluders' `Spanned` heights, the walk adding by max), for what Vulkan
// cannot give on the device: Nsight Compute's stall reasons and quick variants. Not the
// product: it reads the tables and depth a run dumped (`LS_DUMP_TABLES=DIR`, see
// kernel_override.patch) and prints JSON (registers, GPU ms of sweep + finish per run, mean
// AO over both output planes). `bash cpu_check.sh DIR` builds it for the CPU with g++ and
// prints the mean AO, which must equal the lscli run's (0.9648545197 `largest`, 0.9642081666
// `integral` on the built-in scene). Variants (macros): STACK_CAP (entries; default 256),
// SHARED_STACK (the stack in shared memory, for a small STACK_CAP), MINBLOCKS (launch bounds:
// 16 caps registers at 64), CHAINS (walks a thread advances in turn); the third argument
// `lpt` / `blk` dispatches the workgroups longest walk first, ranked by their own walk or by
// their block's (src/workgroup_order.rs). Its timings and Nsight Compute's reading on an H200
// are in docs/ao_h100_history.md (2026-12-24, second session).
#include "tables.h"

#ifndef ESTIMATOR
#define ESTIMATOR 1u
#endif
#ifndef HULL
#define HULL (ESTIMATOR == 1u)
#endif

#define WORKGROUP_SIZE 64u
#define SEGMENT_STEPS 384u
#define NO_RAY 4294967295u
#define NO_CELL 4294967295u
#define NO_SAMPLE 4294967295u
#define SNAP_Q 4096
#define SNAP_SHIFT 12u
#define KIND_UNIFORM 0u
#define KIND_SNAP 1u
#define MAX_REACH_CELLS 198.99748f
#define FALLOFF_R 400.0f
#define MAX_DISTANCE 198.99748f
#define INVALID_BELOW (-3.4028235e38f)
#ifndef STACK_CAP
#define STACK_CAP 256
#endif
#define STACK_CAPACITY ((u32)STACK_CAP)
#ifndef SHARED_STACK
#define SHARED_STACK 0
#endif
#ifndef MINBLOCKS
#define MINBLOCKS 1
#endif
#define HULL_BLOCK_STEPS 64u
#define INTERPOLATE true
#define COLUMN_PLANE true
#define MEMORY_CELLS 199.99748f
#ifndef MEMORY_ALIGN_STEPS
#define MEMORY_ALIGN_STEPS (HULL ? 64u : 1u)
#endif
#define NO_SLOPE (-3.4e38f)
#define SKIP_BELOW 1e-6f

struct Sample {
    float px, py, ox, oy;
    u32 cell, step, direction;
    float step_length;
    u32 storage, part, kind, major;
};
struct Occluder { float h, fwd, bwd, res; };
struct StackEntry { uint4 entry; float slope; };
struct State {
    uint4 head, second;
    u32 thread;
    float head_slope, second_slope, head_lo, head_hi, second_lo, second_hi;
    u32 bottom, far_step, top;
    float occlusion, drop;
};
struct RayWalk {
    u32 part;
    PartRecord rec;
    RayRecord ray;
    i32 coords[1];
    float origin[2];
    i32 snap_base[2];
    i32 snap_numer[2];
};

struct Bufs {
    const SweepParams* params;
    const PartRecord* parts;
    const RayRecord* rays;
    const u32* cell_ray;
    const float* depth;
    float* output;
    uint4* stack_entries;
    float* stack_slopes;
    const u32* order;
};

#define D __device__ __forceinline__

D u32 scratch_index(const Bufs& b, u32 thread, u32 k) { return k * b.params->thread_count + thread; }

D bool reads_columns(const Sample& s) { return s.major == 0u; }
D u32 column_plane_index(const Bufs& b, u32 x, u32 y) { return b.params->dims[0] * b.params->dims[1] + x * b.params->dims[1] + y; }
D u32 lane_index(const Bufs& b, const Sample& s) {
    if (COLUMN_PLANE && reads_columns(s)) return column_plane_index(b, (u32)s.px, (u32)s.py);
    return s.cell;
}
D bool depth_valid(float z) { return (__float_as_uint(z) & 0x7f800000u) != 0x7f800000u && z >= INVALID_BELOW; }
D float receiver_pixel_size(float z) { return 1.0f; }
D float elevation_sin(float rise, float run_sq) {
    float r = fminf(fmaxf(rise, -1e15f), 1e15f);
    return r * rsqrtf(r * r + run_sq);
}
D float falloff_weight(float d) { return FALLOFF_R / (FALLOFF_R + d * d); }

D Occluder entry_occluder(uint4 e);
D float occluder_height(const Occluder& o, float rho) {
    float e = o.res - rho;
    return o.h + e * (e > 0.0f ? o.fwd : o.bwd);
}
D u32 pack_entry(u32 step, float res) { return step | ((u32)((i32)(res * 4096.0f) + 2048) << 20u); }
D u32 entry_step(u32 w) { return w & 0xfffffu; }
D float entry_offset(u32 w) { return (float)((i32)(w >> 20u) - 2048) / 4096.0f; }
D Occluder entry_occluder(uint4 e) {
    return Occluder{__uint_as_float(e.x), __uint_as_float(e.y), __uint_as_float(e.z), entry_offset(e.w)};
}
struct Spanned { Occluder o; float lo, hi; };
D Spanned spanned(const Occluder& o) { return Spanned{o, occluder_height(o, -0.5f), occluder_height(o, 0.5f)}; }
D float upper_height(const Spanned& s) { return fmaxf(fmaxf(s.lo, s.hi), s.o.h); }
D bool dominated_by(const Spanned& a, const Spanned& b) {
    return a.lo <= b.lo && a.hi <= b.hi && a.o.h <= occluder_height(b.o, a.o.res) && occluder_height(a.o, b.o.res) <= b.o.h;
}
D bool under_chord_at(float x, float n, float f, float steps, float fsteps) { return (x - n) * fsteps <= (f - n) * steps; }
D bool under_chord(const Spanned& x, const Spanned& n, const Spanned& f, float steps, float fsteps) {
    return under_chord_at(x.lo, n.lo, f.lo, steps, fsteps) && under_chord_at(x.hi, n.hi, f.hi, steps, fsteps)
        && under_chord_at(x.o.h, occluder_height(n.o, x.o.res), occluder_height(f.o, x.o.res), steps, fsteps)
        && under_chord_at(occluder_height(x.o, f.o.res), occluder_height(n.o, f.o.res), f.o.h, steps, fsteps)
        && under_chord_at(occluder_height(x.o, n.o.res), n.o.h, occluder_height(f.o, n.o.res), steps, fsteps);
}
struct LiveEntry { StackEntry e; Spanned s; };

#if SHARED_STACK
__shared__ uint4 sh_entries[STACK_CAP][64];
__shared__ float sh_slopes[STACK_CAP][64];
D StackEntry stack_slot(const Bufs& b, const State& st, u32 slot) {
    return StackEntry{sh_entries[slot][threadIdx.x], sh_slopes[slot][threadIdx.x]};
}
D void stack_set(const Bufs& b, const State& st, u32 slot, const StackEntry& e) {
    sh_entries[slot][threadIdx.x] = e.entry;
    sh_slopes[slot][threadIdx.x] = e.slope;
}
#else
D StackEntry stack_slot(const Bufs& b, const State& st, u32 slot) {
    u32 i = scratch_index(b, st.thread, slot);
    return StackEntry{b.stack_entries[i], b.stack_slopes[i]};
}
D void stack_set(const Bufs& b, const State& st, u32 slot, const StackEntry& e) {
    u32 i = scratch_index(b, st.thread, slot);
    b.stack_entries[i] = e.entry;
    b.stack_slopes[i] = e.slope;
}
#endif
D StackEntry stack_second(const State& st) { return StackEntry{st.second, st.second_slope}; }
D LiveEntry live_head(const State& st) { return LiveEntry{StackEntry{st.head, st.head_slope}, Spanned{entry_occluder(st.head), st.head_lo, st.head_hi}}; }
D LiveEntry live_second(const State& st) { return LiveEntry{StackEntry{st.second, st.second_slope}, Spanned{entry_occluder(st.second), st.second_lo, st.second_hi}}; }
D LiveEntry live_slot(const Bufs& b, const State& st, u32 slot) { StackEntry e = stack_slot(b, st, slot); return LiveEntry{e, spanned(entry_occluder(e.entry))}; }
D StackEntry stack_entry(const Bufs& b, const State& st, u32 slot) {
    if (slot + 1u == st.top) return StackEntry{st.head, st.head_slope};
    if (slot + 2u == st.top) return stack_second(st);
    return stack_slot(b, st, slot);
}
D float line_offset_of(const Sample& s) { return INTERPOLATE ? s.ox + s.oy : 0.0f; }

D bool entry_covered(const LiveEntry& x, const Spanned& o, float drop, const Sample& s) { return dominated_by(x.s, o); }
D bool entry_under_chord(const LiveEntry& x, const LiveEntry& bb, const Spanned& o, const Sample& s) {
    u32 sx = entry_step(x.e.entry.w), sb = entry_step(bb.e.entry.w);
    if (sx / HULL_BLOCK_STEPS != sb / HULL_BLOCK_STEPS || (float)(s.step - sb) * s.step_length > MAX_REACH_CELLS) return false;
    return under_chord(x.s, o, bb.s, (float)(s.step - sx), (float)(s.step - sb));
}

struct WalkVisit { float d, sin_phi, bound; };
D WalkVisit walk_visit(const LiveEntry& live, u32 step, float sw, float sw_sq, float hp, float rho) {
    float d = (float)(step - entry_step(live.e.entry.w)) * sw;
    float d_sq = d * d;
    float sin_phi = elevation_sin(occluder_height(live.s.o, rho) - hp, d_sq);
    float upper = upper_height(live.s) - hp;
    float reach = fminf(MAX_DISTANCE, 1e15f);
    float far = elevation_sin(upper + live.e.slope * (fmaxf(reach - d, 0.0f) / sw), reach * reach);
    float bound = fmaxf(elevation_sin(upper, d_sq), far);
    return WalkVisit{d, sin_phi, bound};
}
D bool visit_stops(const WalkVisit& v, float sin_t, float* sin_star, float* occlusion) {
    if (v.d > MAX_DISTANCE) return true;
    if (ESTIMATOR == 0u) {
        *occlusion += fmaxf(v.sin_phi - *sin_star, 0.0f) * falloff_weight(v.d);
        *sin_star = fmaxf(*sin_star, v.sin_phi);
        return v.bound <= *sin_star + SKIP_BELOW;
    }
    float w = falloff_weight(v.d);
    bool spent = (1.0f - sin_t) * w <= *occlusion;
    *occlusion = fmaxf(*occlusion, fmaxf(v.sin_phi - sin_t, 0.0f) * w);
    return spent || (v.bound - sin_t) * w <= *occlusion;
}

D Occluder occluder_at(const Sample& s, float3 depths) {
    float h = -depths.x;
    Occluder o{h, 0.f, 0.f, 0.f};
    if (!INTERPOLATE || s.kind != KIND_SNAP) return o;
    if (depth_valid(depths.y)) o.fwd = -depths.y - h;
    if (depth_valid(depths.z)) o.bwd = h + depths.z;
    o.res = line_offset_of(s);
    return o;
}

D void stack_push(const Bufs& b, State& st, const Sample& s, float3 depths) {
    Spanned o = spanned(occluder_at(s, depths));
    LiveEntry head = live_head(st);
    LiveEntry second = live_second(st);
    float drop = 0.0f;
    u32 old_top = st.top, top = old_top, bottom = st.bottom;
    LiveEntry below{StackEntry{make_uint4(0, 0, 0, 0), NO_SLOPE}, Spanned{Occluder{0.f, 0.f, 0.f, 0.f}, 0.f, 0.f}};
    u32 live = top - bottom;
    bool head_pops = entry_covered(head, o, drop, s);
    bool second_covered = entry_covered(second, o, drop, s);
    if (HULL && !head_pops && live >= 2u) head_pops = entry_under_chord(head, second, o, s);
    bool popping = top != bottom;
    if (popping) {
        below = head;
        popping = head_pops;
        if (popping) top -= 1u;
    }
    if (popping && top != bottom) {
        below = second;
        popping = second_covered;
        if (HULL && !popping && live >= 3u) popping = entry_under_chord(second, live_slot(b, st, top - 2u), o, s);
        if (popping) top -= 1u;
    } else {
        popping = false;
    }
    if (popping) {
        for (;;) {
            if (top == bottom) break;
            below = live_slot(b, st, top - 1u);
            bool pops = entry_covered(below, o, drop, s);
            if (HULL && !pops && top - 1u > bottom) pops = entry_under_chord(below, live_slot(b, st, top - 2u), o, s);
            if (!pops) break;
            top -= 1u;
        }
    }
    if (top == bottom) {
        top = 0u; bottom = 0u; st.far_step = s.step;
    } else if (top == old_top) {
        stack_set(b, st, top - 1u, below.e);
    }
    if (top == STACK_CAPACITY) {
        u32 first = bottom == 0u ? 1u : bottom;
        for (u32 k = first; k < top; k++) stack_set(b, st, k - first, stack_slot(b, st, k));
        top -= first; bottom = 0u;
        st.far_step = entry_step(stack_slot(b, st, 0u).entry.w);
    }
    float slope = NO_SLOPE;
    if (top > bottom) {
        float rise = upper_height(below.s) - upper_height(o);
        slope = fmaxf(rise / (float)(s.step - entry_step(below.e.entry.w)), below.e.slope);
    }
    st.head = make_uint4(__float_as_uint(o.o.h), __float_as_uint(o.o.fwd), __float_as_uint(o.o.bwd), pack_entry(s.step, o.o.res));
    st.head_slope = slope;
    st.head_lo = o.lo; st.head_hi = o.hi;
    st.second = below.e.entry;
    st.second_slope = below.e.slope;
    st.second_lo = below.s.lo; st.second_hi = below.s.hi;
    st.top = top + 1u;
    st.bottom = bottom;
}

D float depth_at(const Bufs& b, u32 i) { return b.depth[i]; }
D float3 occluder_depths(const Bufs& b, const Sample& s) {
    float none = __uint_as_float(0x7fc00000u);
    if (s.cell == NO_CELL) return make_float3(none, none, none);
    u32 lane = lane_index(b, s);
    float3 d = make_float3(depth_at(b, lane), none, none);
    if (INTERPOLATE && s.kind == KIND_SNAP) {
        u32 axis = 1u - s.major;
        u32 coord = (u32)(axis == 0 ? s.px : s.py);
        u32 stride = (axis == 1u && !COLUMN_PLANE) ? b.params->dims[0] : 1u;
        if (coord + 1u < b.params->dims[axis]) d.y = depth_at(b, lane + stride);
        if (coord > 0u) d.z = depth_at(b, lane - stride);
    }
    return d;
}

D void digest(const Bufs& b, State& st, const Sample& s, float3 fetched) {
    st.occlusion = 0.0f;
    float z = fetched.x;
    if (!depth_valid(z)) return;
    if (st.bottom != st.top && (float)(s.step - st.far_step) * s.step_length > MAX_REACH_CELLS) {
        for (;;) {
            if (st.bottom == st.top) break;
            if ((float)(s.step - st.far_step) * s.step_length <= MAX_REACH_CELLS) break;
            st.bottom += 1u;
            if (st.bottom < st.top) st.far_step = entry_step(stack_entry(b, st, st.bottom).entry.w);
        }
    }
    float hp = -z;
    float rho = line_offset_of(s);
    float sw = s.step_length * receiver_pixel_size(z);
    float sw_sq = sw * sw;
    float sin_t = 0.0f;
    float sin_star = sin_t, occlusion = 0.0f;
    u32 top = st.top;
    u32 live = top - st.bottom;
    WalkVisit hv = walk_visit(live_head(st), s.step, sw, sw_sq, hp, rho);
    WalkVisit sv = walk_visit(live_second(st), s.step, sw, sw_sq, hp, rho);
    bool walking = live >= 1u;
    if (walking) walking = !visit_stops(hv, sin_t, &sin_star, &occlusion);
    if (walking && live >= 2u) walking = !visit_stops(sv, sin_t, &sin_star, &occlusion);
    else walking = false;
    if (walking) {
        u32 bottom = st.bottom;
        u32 slot = top - 2u;
        for (;;) {
            if (slot <= bottom) break;
            u32 sl = slot - 1u;
            LiveEntry e0 = live_slot(b, st, sl);
            LiveEntry e1 = live_slot(b, st, max(sl, bottom + 1u) - 1u);
            LiveEntry e2 = live_slot(b, st, max(sl, bottom + 2u) - 2u);
            LiveEntry e3 = live_slot(b, st, max(sl, bottom + 3u) - 3u);
            if (visit_stops(walk_visit(e0, s.step, sw, sw_sq, hp, rho), sin_t, &sin_star, &occlusion) || sl == bottom) break;
            if (visit_stops(walk_visit(e1, s.step, sw, sw_sq, hp, rho), sin_t, &sin_star, &occlusion) || sl == bottom + 1u) break;
            if (visit_stops(walk_visit(e2, s.step, sw, sw_sq, hp, rho), sin_t, &sin_star, &occlusion) || sl == bottom + 2u) break;
            if (visit_stops(walk_visit(e3, s.step, sw, sw_sq, hp, rho), sin_t, &sin_star, &occlusion)) break;
            slot = sl - 3u;
        }
    }
    st.occlusion = occlusion;
    stack_push(b, st, s, fetched);
}
D void warm(const Bufs& b, State& st, const Sample& s, float3 f) {
    if (!depth_valid(f.x)) return;
    stack_push(b, st, s, f);
}

D i32 snap_offset(i32 numer, i32 k) { return (k * numer + SNAP_Q / 2) >> SNAP_SHIFT; }

D u32 find_part(const Bufs& b, u32 thread) {
    u32 lo = 0u, hi = b.params->part_count - 1u;
    while (lo < hi) {
        u32 mid = (lo + hi + 1u) / 2u;
        if (b.parts[mid].segment_base <= thread) lo = mid; else hi = mid - 1u;
    }
    return lo;
}
D u32 cell_linear(const Bufs& b, const i32 c[2]) {
    u32 index = 0u;
    for (int k = 0; k < 2; k++) {
        int a = 1 - k;
        i32 v = c[a];
        if (v < 0 || v >= (i32)b.params->dims[a]) return NO_CELL;
        index = index * b.params->dims[a] + (u32)v;
    }
    return index;
}
D void ray_walk(const Bufs& b, RayWalk& w, u32 p, u32 ray) {
    w.part = p;
    w.rec = b.parts[p];
    w.ray = b.rays[ray];
    {
        u32 d = w.rec.lattice_dims[0];
        w.coords[0] = w.rec.lattice_min[0] + (i32)(w.ray.lattice_cell % d);
    }
    if (w.rec.kind == KIND_SNAP) {
        u32 m = w.rec.major;
        bool forward = w.rec.forward == 1u;
        for (u32 a = 0; a < 2; a++) {
            i32 base = w.rec.box_lo[a];
            i32 numer = w.rec.numer[a];
            if (a == m) {
                numer = forward ? SNAP_Q : -SNAP_Q;
                base += forward ? 0 : w.rec.box_size[a] - 1;
            } else {
                base += w.rec.spacing * w.coords[0];
            }
            w.snap_base[a] = base;
            w.snap_numer[a] = numer;
        }
    } else {
        for (u32 a = 0; a < 2; a++) w.origin[a] = w.rec.anchor[a] + w.rec.grid * (float)w.coords[0] * w.rec.basis[2 + a];
    }
}
D Sample walk_sample(const Bufs& b, const RayWalk& w, u32 j) {
    const PartRecord& rec = w.rec;
    i32 t = w.ray.first_step + (i32)j;
    float pos[2], off[2] = {0.f, 0.f};
    i32 cell[2];
    if (rec.kind == KIND_SNAP) {
        i32 k = rec.spacing * t;
        for (int a = 0; a < 2; a++) {
            i32 numer = w.snap_numer[a];
            i32 r = snap_offset(numer, k);
            cell[a] = w.snap_base[a] + r;
            off[a] = (float)(k * numer - SNAP_Q * r) / (float)SNAP_Q;
            pos[a] = (float)cell[a] + 0.5f;
        }
    } else {
        float sc = (float)t * rec.grid;
        for (int a = 0; a < 2; a++) {
            pos[a] = w.origin[a] + sc * rec.basis[a];
            cell[a] = (i32)floorf(pos[a]);
        }
    }
    return Sample{pos[0], pos[1], off[0], off[1], cell_linear(b, cell), j, rec.direction, rec.step_length,
                  w.ray.offset + j * rec.stride, w.part, rec.kind, rec.major};
}
D void store(const Bufs& b, const Sample& s, float data) {
    if (s.cell != NO_CELL) atomicAdd(&b.output[lane_index(b, s)], data);
}
D u32 warm_up_steps(const Bufs& b, u32 p) { return (u32)ceilf(MEMORY_CELLS / b.parts[p].step_length); }
D u32 warm_up_from(const Bufs& b, u32 p, u32 first) {
    u32 rs = first - min(first, warm_up_steps(b, p));
    return rs - rs % MEMORY_ALIGN_STEPS;
}
D void sweep_steps(const Bufs& b, RayWalk& w, State& st, u32 p, u32 first, u32 end) {
    if (first >= end) return;
    if (first > 0u) {
        u32 wf = warm_up_from(b, p, first);
        Sample s = walk_sample(b, w, wf);
        float3 f = occluder_depths(b, s);
        for (u32 j = wf; j < first; j++) {
            Sample n = walk_sample(b, w, j + 1u);
            float3 nf = occluder_depths(b, n);
            warm(b, st, s, f);
            s = n; f = nf;
        }
    }
    Sample s = walk_sample(b, w, first);
    float3 f = occluder_depths(b, s);
    for (u32 j = first; j < end; j++) {
        Sample n = walk_sample(b, w, min(j + 1u, end - 1u));
        float3 nf = occluder_depths(b, n);
        digest(b, st, s, f);
        store(b, s, st.occlusion);
        s = n; f = nf;
    }
}

// A thread's walk as a cursor, advanced one step at a time (CHAINS > 1: a thread advances
// several independent walks in turn, so that their dependent chains overlap).
struct Cursor {
    RayWalk w;
    State st;
    u32 p, j, first, end;
    Sample s;
    float3 f;
    bool active;
};
D void cursor_start(const Bufs& b, Cursor& c, u32 thread) {
    c.active = false;
    if (thread >= b.params->thread_count) return;
    u32 p = find_part(b, thread);
    u32 local = thread - b.parts[p].segment_base;
    u32 ray_count = b.parts[p].ray_count;
    u32 ray = b.parts[p].ray_base + local % ray_count;
    ray_walk(b, c.w, p, ray);
    u32 first = 0u, end = c.w.ray.steps;
    u32 length = b.parts[p].segment_steps;
    i32 start = b.parts[p].segment_origin + (i32)((local / ray_count) * length) - c.w.ray.first_step;
    i32 stop = start + (i32)length;
    if (stop <= 0 || start >= (i32)end) return;
    first = (u32)max(start, 0);
    end = min(end, (u32)stop);
    memset(&c.st, 0, sizeof c.st);
    c.st.thread = thread;
    c.p = p; c.first = first; c.end = end;
    c.j = first > 0u ? warm_up_from(b, p, first) : first;
    c.s = walk_sample(b, c.w, c.j);
    c.f = occluder_depths(b, c.s);
    c.active = first < end;
}
D void cursor_step(const Bufs& b, Cursor& c) {
    u32 j = c.j;
    if (j < c.first) {
        Sample n = walk_sample(b, c.w, j + 1u);
        float3 nf = occluder_depths(b, n);
        warm(b, c.st, c.s, c.f);
        c.s = n; c.f = nf;
    } else {
        Sample n = walk_sample(b, c.w, min(j + 1u, c.end - 1u));
        float3 nf = occluder_depths(b, n);
        digest(b, c.st, c.s, c.f);
        store(b, c.s, c.st.occlusion);
        c.s = n; c.f = nf;
    }
    c.j = j + 1u;
    c.active = c.j < c.end;
}
#ifndef CHAINS
#define CHAINS 1
#endif
__global__ void __launch_bounds__(64, MINBLOCKS) sweep_chains(Bufs b) {
    u32 base = (b.order ? b.order[blockIdx.x] : blockIdx.x) * WORKGROUP_SIZE * CHAINS + threadIdx.x;
    Cursor c[CHAINS];
#pragma unroll
    for (int k = 0; k < CHAINS; k++) cursor_start(b, c[k], base + k * WORKGROUP_SIZE);
    for (;;) {
        bool any = false;
#pragma unroll
        for (int k = 0; k < CHAINS; k++) if (c[k].active) { cursor_step(b, c[k]); any = true; }
        if (!any) break;
    }
}

__global__ void __launch_bounds__(64, MINBLOCKS) sweep(Bufs b) {
    u32 thread = (b.order ? b.order[blockIdx.x] : blockIdx.x) * WORKGROUP_SIZE + threadIdx.x;
    if (thread >= b.params->thread_count) return;
    u32 p = find_part(b, thread);
    u32 local = thread - b.parts[p].segment_base;
    u32 ray_count = b.parts[p].ray_count;
    u32 ray = b.parts[p].ray_base + local % ray_count;
    RayWalk w;
    ray_walk(b, w, p, ray);
    u32 first = 0u, end = w.ray.steps;
    {
        u32 length = b.parts[p].segment_steps;
        i32 start = b.parts[p].segment_origin + (i32)((local / ray_count) * length) - w.ray.first_step;
        i32 stop = start + (i32)length;
        if (stop <= 0 || start >= (i32)end) return;
        first = (u32)max(start, 0);
        end = min(end, (u32)stop);
    }
    State st;
    memset(&st, 0, sizeof st);
    st.thread = thread;
    sweep_steps(b, w, st, p, first, end);
}

__global__ void finish(const float* acc, const float* depth, float* result, u32 cells, u32 dirs) {
    u32 c = blockIdx.x * 64 + threadIdx.x;
    if (c >= cells) return;
    if (!depth_valid(depth[c])) { result[c] = __uint_as_float(0x7fc00000u); return; }
    result[c] = fminf(fmaxf(1.0f - acc[c] / (float)dirs, 0.0f), 1.0f);
}

int main(int argc, char** argv) {
    const char* dir = argc > 1 ? argv[1] : "data";
    int runs = argc > 2 ? atoi(argv[2]) : 5;
    DumpedTables t = load_tables(dir);
    const SweepParams& hp = t.hp;
    u32 cells = t.cells;
    Bufs b;
    b.params = t.d_params;
    b.parts = t.d_parts;
    b.rays = t.d_rays;
    b.cell_ray = upload<u32>(slurp(dir, "table.bin"));
    b.depth = t.d_depth;
    size_t out_bytes = 2 * (size_t)cells * 4;
    CK(cudaMalloc(&b.output, out_bytes));
    CK(cudaMalloc(&b.stack_entries, (size_t)hp.thread_count * STACK_CAPACITY * 16));
    CK(cudaMalloc(&b.stack_slopes, (size_t)hp.thread_count * STACK_CAPACITY * 4));
    float* result; CK(cudaMalloc(&result, (size_t)cells * 4));
    b.order = longest_first(argc > 3 ? argv[3] : nullptr, hp, t.parts, t.rays, MEMORY_CELLS, MEMORY_ALIGN_STEPS);
    cudaFuncAttributes attr; CK(cudaFuncGetAttributes(&attr, CHAINS > 1 ? sweep_chains : sweep));
    printf("{\"threads\": %u, \"regs\": %d, \"local_bytes\": %zu, ", hp.thread_count, attr.numRegs, attr.localSizeBytes);
    u32 blocks = (hp.thread_count + 63) / 64;
    print_run_times(runs, b.output, out_bytes, [&] {
#ifdef TWIN_ON_CPU
        u32 launched = CHAINS > 1 ? (blocks + CHAINS - 1) / CHAINS : blocks;
        for (blockIdx.x = 0; blockIdx.x < launched; blockIdx.x++)
            for (threadIdx.x = 0; threadIdx.x < 64; threadIdx.x++) {
                if (CHAINS > 1) sweep_chains(b); else sweep(b);
            }
#else
        if (CHAINS > 1) sweep_chains<<<(blocks + CHAINS - 1) / CHAINS, 64>>>(b); else sweep<<<blocks, 64>>>(b);
        // Times a finish of the same cost as the crate's (which adds the column plane in).
        finish<<<(cells + 63) / 64, 64>>>(b.output, b.depth, result, cells, hp.directions_swept);
#endif
    });
    std::vector<float> out(2 * (size_t)cells);
    CK(cudaMemcpy(out.data(), b.output, out_bytes, cudaMemcpyDeviceToHost));
    double mean = finish_image(out, t.depth(), t.W, t.H, hp.directions_swept, nullptr);
    printf("], \"mean_ao\": %.10f}\n", mean);
    return 0;
}
