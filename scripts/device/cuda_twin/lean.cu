// A lean prototype of the 1080p AO sweep with a simpler occluder model ("line points"), for
// the floor of the method on the device and its error against the exact model; not the
// product. Every sample of a SnapToGrid ray stands for the point of the ray's exact line in
// its column (major-axis layer): its height is interpolated linearly along the minor axis
// between the sample's cell and the neighbour towards the line (the cell's own height where
// that neighbour has no geometry or is off the grid), and the receiver is that point too. So
// each ray is a 1-D height profile: `largest` keeps Timonen's upper convex hull exactly (pop
// while the top lies on or under the chord from the new point to the entry below it) and its
// walk stops past the tangent (elevations fall from there on, and so do the weights);
// `integral` keeps the dominance stack (pop every older entry no higher than the new one) and
// the slope bound of the crate's kernel for its early exit. The rays, segments, warm-ups and
// the workgroup order come from the tables an `LS_DUMP_TABLES` run wrote (see sweep.cu).
// `./lean DIR RUNS [lpt|blk] [OUT.f32]` prints JSON (registers, ms, mean AO) and writes the AO
// image (row-major f32, NaN without geometry). ESTIMATOR 1u: `largest`, 0u: `integral`.
#include "tables.h"

#ifndef ESTIMATOR
#define ESTIMATOR 1u
#endif

#define WG 64u
#define SNAP_Q 4096
#define SNAP_SHIFT 12u
#define FALLOFF_R 400.0f
#define MAX_DISTANCE 198.99748f
#define MEMORY_CELLS 199.99748f
#define STACK_CAP 256u
#define SKIP_BELOW 1e-6f
#define NO_SLOPE (-3.4e38f)

struct Bufs {
    const SweepParams* params;
    const PartRecord* parts;
    const RayRecord* rays;
    const float* depth;   // row-major plane, then the column-major plane
    float* output;        // the same two planes
    float2* stack;        // slot-major: slot s of thread t at s * threads + t (step as float, height)
    float* slopes;
    float4* aux;          // HYBRID: each slot's occluder (centre height, slopes to the next and previous cell, line offset)
    const u32* order;
};

#define D __device__ __forceinline__

D bool valid(float z) { return (__float_as_uint(z) & 0x7f800000u) != 0x7f800000u; }
D float weight(float d) { return FALLOFF_R / (FALLOFF_R + d * d); }

// One ray of a part as the sweep walks it: per step k the major coordinate moves by `dir`,
// the minor one is base + round(k numer / q), and the line lies `res` cells off the cell's
// centre along the minor axis.
struct Ray {
    i32 major0, dir, minor0, numer, first_step;
    u32 major, w, h, plane, minor_size, major_size;
    float step_length;
};

// The height of the ray's exact line at step t (NaN where the cell has no geometry), and the
// index of the cell in the plane the part reads (its output goes there too).
#ifndef TAU
#define TAU 3.0f
#endif
// `*own`: the receiver's height, the line's where the neighbour is within TAU of the cell, else
// the cell's own (a receiver is not moved across a depth discontinuity).
#ifndef BLOCKS
#define BLOCKS 0
#endif
#ifndef HYBRID
#define HYBRID 0
#endif
D float line_height(const Bufs& b, const Ray& r, i32 t, u32* cell, float* own, float4* occ) {
    i32 kn = t * r.numer;
    i32 q = (kn + SNAP_Q / 2) >> SNAP_SHIFT;
    float res = (float)(kn - SNAP_Q * q) * (1.0f / SNAP_Q);
    i32 mj = r.major0 + r.dir * t;
    i32 mn = r.minor0 + q;
    // Column plane for rays along x (neighbouring rays are neighbouring rows there).
    // Either way the minor axis is the plane's fast one.
    u32 idx = (r.major == 0u ? r.plane + (u32)mj * r.h : (u32)mj * r.w) + (u32)mn;
    if ((u32)mn >= r.minor_size || (u32)mj >= r.major_size) { *cell = 0xffffffffu; return NAN; }
    *cell = idx;
    float z = b.depth[idx];
#if HYBRID
    {
        float zf = (u32)(mn + 1) < r.minor_size ? b.depth[idx + 1u] : NAN;
        float zb = (u32)(mn - 1) < r.minor_size ? b.depth[idx - 1u] : NAN;
        if (!valid(z)) return NAN;
        float hc = -z;
        float f = valid(zf) ? -zf - hc : 0.0f, bk = valid(zb) ? hc + zb : 0.0f;
        *occ = make_float4(hc, f, bk, res);
        *own = hc;
        return hc + res * (res > 0.0f ? f : bk);
    }
#endif
    i32 nb = res > 0.0f ? mn + 1 : mn - 1;
    float zn = ((u32)nb < r.minor_size) ? b.depth[res > 0.0f ? idx + 1u : idx - 1u] : z;
    if (!valid(z)) return NAN;
    float h = -z;
    float hn = valid(zn) ? -zn : h;
    float hl = h + fabsf(res) * (hn - h);
    *own = fabsf(hn - h) <= TAU ? hl : h;
    return hl;
}

struct Stack {
    u32 thread, threads, bottom, top;  // live slots [bottom, top); the top one is also `head`
    float hx, hh, hs;                  // head: step, height, slope bound
    float4 ha;                         // HYBRID: the head's occluder
};
D float occ_height(float4 o, float rho) { float e = o.w - rho; return o.x + e * (e > 0.0f ? o.y : o.z); }
D float2 slot(const Bufs& b, const Stack& s, u32 k) { return b.stack[k * s.threads + s.thread]; }
D void set(const Bufs& b, const Stack& s, u32 k, float2 e) { b.stack[k * s.threads + s.thread] = e; }

// Adds receiver (x, hp) of the ray (step_length sl) against the stack and returns its
// obscurance for this azimuth.
D float receive(const Bufs& b, const Stack& s, float x, float hp, float sl, float rho) {
    if (s.top == s.bottom) return 0.0f;
    float best = 0.0f;
    float ex = s.hx, eh = s.hh;
#if HYBRID
    eh = occ_height(s.ha, rho);
#endif
    u32 k = s.top - 1u;
#if ESTIMATOR == 1u
    float prev = -2.0f;
    for (;;) {
        float d = (x - ex) * sl;
        if (d > MAX_DISTANCE) break;
        float rise = eh - hp;
        float sn = rise * rsqrtf(rise * rise + d * d);
        if (sn < prev) break;            // past the tangent: lower and lighter from here on
        float w = weight(d);
        if (w <= best) break;            // no farther occluder can weigh more
        best = fmaxf(best, sn * w);
        prev = sn;
        if (k == s.bottom) break;
        k--;
        float2 e = slot(b, s, k); ex = e.x; eh = e.y;
#if HYBRID
        eh = occ_height(b.aux[k * s.threads + s.thread], rho);
#endif
    }
#else
    float es = s.hs;
    float star = 0.0f;
    for (;;) {
        float d = (x - ex) * sl;
        if (d > MAX_DISTANCE) break;
        float rise = eh - hp;
        float dsq = d * d;
        float sn = rise * rsqrtf(rise * rise + dsq);
        best += fmaxf(sn - star, 0.0f) * weight(d);
        star = fmaxf(star, sn);
        float far_rise = rise + es * fmaxf(MAX_DISTANCE - d, 0.0f) / sl;
        float bound = fmaxf(rise * rsqrtf(rise * rise + dsq),
                            far_rise * rsqrtf(far_rise * far_rise + MAX_DISTANCE * MAX_DISTANCE));
        if (es == NO_SLOPE || bound <= star + SKIP_BELOW) break;
        if (k == s.bottom) break;
        k--;
        float2 e = slot(b, s, k); ex = e.x; eh = e.y; es = b.slopes[k * s.threads + s.thread];
#if HYBRID
        eh = occ_height(b.aux[k * s.threads + s.thread], rho);
#endif
    }
#endif
    return best;
}

// Pushes point (x, h): drops the far end beyond the reach, pops what the new point makes
// useless, and makes it the head.
D void push(const Bufs& b, Stack& s, float x, float h, float sl, float4 occ) {
    while (s.bottom != s.top) {
        float fx = s.bottom + 1u == s.top ? s.hx : slot(b, s, s.bottom).x;
        if ((x - fx) * sl <= MEMORY_CELLS) break;
        s.bottom++;
    }
    u32 top = s.top;
    float bx = s.hx, bh = s.hh;  // the entry that stays below the new one
#if ESTIMATOR == 0u
    float bs = s.hs;
#endif
    bool popping = top != s.bottom;
    bool head_live = popping;
    while (popping) {
#if ESTIMATOR == 1u
        // (bx, bh) is no higher than the new point, or lies on or under the chord from the
        // new point to the entry f below it (with BLOCKS, f in the same block of 64 steps
        // and within the reach, so that segments equal whole rays).
        bool pops = bh <= h;
        bool has_f = top - 1u > s.bottom;
        float2 f = has_f ? slot(b, s, top - 2u) : make_float2(0.f, 0.f);
        if (!pops && has_f) {
            bool chord = !BLOCKS || ((u32)bx / 64u == (u32)f.x / 64u && (x - f.x) * sl <= MAX_DISTANCE);
            pops = chord && (bh - h) * (x - f.x) <= (f.y - h) * (x - bx);
        }
        popping = pops;
        if (popping) {
            top--;
            head_live = false;
            if (top == s.bottom) break;
            bx = f.x; bh = f.y;
        }
#else
        popping = bh <= h;
        if (popping) {
            top--;
            head_live = false;
            if (top == s.bottom) break;
            float2 f = slot(b, s, top - 1u);
            bx = f.x; bh = f.y; bs = b.slopes[(top - 1u) * s.threads + s.thread];
        }
#endif
    }
    if (top == s.bottom) {
        top = 0u; s.bottom = 0u;
    } else if (head_live) {
        set(b, s, top - 1u, make_float2(bx, bh));
#if HYBRID
        b.aux[(top - 1u) * s.threads + s.thread] = s.ha;
#endif
#if ESTIMATOR == 0u
        b.slopes[(top - 1u) * s.threads + s.thread] = bs;
#endif
    }
    if (top == STACK_CAP) {
        for (u32 k = s.bottom; k < top; k++) {
            set(b, s, k - s.bottom, slot(b, s, k));
#if HYBRID
            b.aux[(k - s.bottom) * s.threads + s.thread] = b.aux[k * s.threads + s.thread];
#endif
#if ESTIMATOR == 0u
            b.slopes[(k - s.bottom) * s.threads + s.thread] = b.slopes[k * s.threads + s.thread];
#endif
        }
        top -= s.bottom; s.bottom = 0u;
    }
    float slope = NO_SLOPE;
#if ESTIMATOR == 0u
    if (top > s.bottom) slope = fmaxf((bh - h) / (x - bx), bs);
#endif
    s.hx = x; s.hh = h; s.hs = slope; s.ha = occ;
    s.top = top + 1u;
}

D u32 find_part(const Bufs& b, u32 thread) {
    u32 lo = 0u, hi = b.params->part_count - 1u;
    while (lo < hi) {
        u32 mid = (lo + hi + 1u) / 2u;
        if (b.parts[mid].segment_base <= thread) lo = mid; else hi = mid - 1u;
    }
    return lo;
}

__global__ void __launch_bounds__(64, 1) sweep(Bufs b) {
    u32 thread = (b.order ? b.order[blockIdx.x] : blockIdx.x) * WG + threadIdx.x;
    u32 threads = b.params->thread_count;
    if (thread >= threads) return;
    u32 p = find_part(b, thread);
    const PartRecord& P = b.parts[p];
    u32 local = thread - P.segment_base;
    RayRecord rr = b.rays[P.ray_base + local % P.ray_count];
    i32 length = (i32)P.segment_steps;
    i32 start = P.segment_origin + (i32)((local / P.ray_count) * (u32)length) - rr.first_step;
    i32 stop = start + length;
    if (stop <= 0 || start >= (i32)rr.steps) return;
    u32 first = (u32)max(start, 0), end = min(rr.steps, (u32)stop);
    Ray r;
    r.major = P.major;
    u32 a = 1u - r.major;
    bool fwd = P.forward == 1u;
    r.dir = fwd ? 1 : -1;
    r.major0 = P.box_lo[r.major] + (fwd ? 0 : P.box_size[r.major] - 1);
    i32 coord = P.lattice_min[0] + (i32)(rr.lattice_cell % P.lattice_dims[0]);
    r.minor0 = P.box_lo[a] + P.spacing * coord;
    r.numer = P.numer[a];
    r.first_step = rr.first_step;
    r.w = b.params->dims[0]; r.h = b.params->dims[1];
    r.plane = r.w * r.h;
    r.minor_size = b.params->dims[a];
    r.major_size = b.params->dims[r.major];
    r.step_length = P.step_length;
    float sl = r.step_length;
    Stack s;
    s.thread = thread; s.threads = threads; s.bottom = 0u; s.top = 0u;
    s.hx = 0.f; s.hh = 0.f; s.hs = NO_SLOPE;
    u32 warm = (u32)ceilf(MEMORY_CELLS / sl);
    u32 j = first - min(first, warm);
    if (BLOCKS) j -= j % 64u;
    u32 cell;
    float own, own_next;
    float4 occ = make_float4(0.f, 0.f, 0.f, 0.f), occ_next = occ;
    float h = line_height(b, r, r.first_step + (i32)j, &cell, &own, &occ);
    for (; j < first; j++) {
        u32 next_cell;
        float hn = line_height(b, r, r.first_step + (i32)j + 1, &next_cell, &own_next, &occ_next);
#ifndef NOPUSH
        if (h == h) push(b, s, (float)j, h, sl, occ);
#endif
        h = hn; cell = next_cell; own = own_next; occ = occ_next;
    }
    for (; j < end; j++) {
        u32 next_cell;
        float hn = line_height(b, r, r.first_step + (i32)min(j + 1u, end - 1u), &next_cell, &own_next, &occ_next);
#ifdef NOPUSH
        if (h == h) { atomicAdd(&b.output[cell], own * 1e-9f); }
        if (false) {
#else
        if (h == h) {
#endif
            float o = receive(b, s, (float)j, own, sl, occ.w);
            atomicAdd(&b.output[cell], o);
            push(b, s, (float)j, h, sl, occ);
        }
        h = hn; cell = next_cell; own = own_next; occ = occ_next;
    }
}

int main(int argc, char** argv) {
    const char* dir = argc > 1 ? argv[1] : "data";
    int runs = argc > 2 ? atoi(argv[2]) : 5;
    DumpedTables t = load_tables(dir);
    const SweepParams& hp = t.hp;
    u32 W = t.W, H = t.H, cells = t.cells;
    Bufs b;
    b.params = t.d_params;
    b.parts = t.d_parts;
    b.rays = t.d_rays;
    b.depth = t.d_depth;
    size_t out_bytes = 2 * (size_t)cells * 4;
    CK(cudaMalloc(&b.output, out_bytes));
    CK(cudaMalloc(&b.stack, (size_t)hp.thread_count * STACK_CAP * 8));
    CK(cudaMalloc(&b.slopes, (size_t)hp.thread_count * STACK_CAP * 4));
    CK(cudaMalloc(&b.aux, HYBRID ? (size_t)hp.thread_count * STACK_CAP * 16 : 16));
    b.order = longest_first(argc > 3 ? argv[3] : nullptr, hp, t.parts, t.rays, MEMORY_CELLS, BLOCKS ? 64u : 1u);
    cudaFuncAttributes attr; CK(cudaFuncGetAttributes(&attr, sweep));
    printf("{\"threads\": %u, \"regs\": %d, \"local_bytes\": %zu, ", hp.thread_count, attr.numRegs, attr.localSizeBytes);
    u32 blocks = (hp.thread_count + 63) / 64;
    print_run_times(runs, b.output, out_bytes, [&] {
#ifdef TWIN_ON_CPU
        for (blockIdx.x = 0; blockIdx.x < blocks; blockIdx.x++)
            for (threadIdx.x = 0; threadIdx.x < 64; threadIdx.x++) sweep(b);
#else
        sweep<<<blocks, 64>>>(b);
#endif
    });
    std::vector<float> out(2 * (size_t)cells), ao(cells);
    CK(cudaMemcpy(out.data(), b.output, out_bytes, cudaMemcpyDeviceToHost));
    printf("], \"mean_ao\": %.10f}\n", finish_image(out, t.depth(), W, H, hp.directions_swept, ao.data()));
    if (argc > 4) { FILE* f = fopen(argv[4], "wb"); fwrite(ao.data(), 4, cells, f); fclose(f); }
    return 0;
}
