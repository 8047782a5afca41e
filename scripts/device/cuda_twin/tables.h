// Host code and table records shared by the CUDA twin (sweep.cu) and the lean prototype
// (lean.cu): the records an `LS_DUMP_TABLES` run writes, reading them, the depth planes, the
// longest-first workgroup order, the mean AO of the two output planes. Not the product.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <vector>
#include <cmath>
#include <algorithm>
#include <cuda_runtime.h>

typedef uint32_t u32;
typedef int32_t i32;

struct PartRecord {
    u32 ray_base, ray_count, first_ray, table_base, storage_base, storage_start, stride, direction,
        kind, major, forward, segment_base, segment_steps;
    i32 spacing, layers, segment_origin;
    float step_length, grid;
    i32 lattice_min[1];
    u32 lattice_dims[1];
    float anchor[2];
    float basis[4];
    i32 numer[2];
    i32 box_lo[2];
    i32 box_size[2];
};
static_assert(sizeof(PartRecord) == 128, "part record");
struct RayRecord { u32 lattice_cell; i32 first_step; u32 steps; u32 offset; };
struct SweepParams { u32 dims[2]; u32 cell_offset, cell_count, part_count, ray_count, thread_count, first_batch, directions_swept; };

static std::vector<char> slurp(const char* dir, const char* name) {
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE* f = fopen(path, "rb");
    if (!f) { fprintf(stderr, "open %s\n", path); exit(1); }
    fseek(f, 0, SEEK_END); long n = ftell(f); fseek(f, 0, SEEK_SET);
    std::vector<char> v(n);
    if (fread(v.data(), 1, n, f) != (size_t)n) exit(1);
    fclose(f);
    return v;
}
template <class T> static T* upload(const std::vector<char>& v) {
    void* d; cudaMalloc(&d, v.size()); cudaMemcpy(d, v.data(), v.size(), cudaMemcpyHostToDevice); return (T*)d;
}
#define CK(x) do { cudaError_t e = (x); if (e != cudaSuccess) { fprintf(stderr, "%s: %s\n", #x, cudaGetErrorString(e)); exit(1); } } while (0)

// The depth binding's contents: the row-major plane, then the column-major one.
static std::vector<char> depth_planes(const float* d0, u32 W, u32 H) {
    size_t cells = (size_t)W * H;
    std::vector<char> planes(2 * cells * 4);
    float* pl = (float*)planes.data();
    for (size_t i = 0; i < cells; i++) pl[i] = d0[i];
    for (u32 x = 0; x < W; x++) for (u32 y = 0; y < H; y++) pl[cells + (size_t)x * H + y] = d0[(size_t)y * W + x];
    return planes;
}

// What both mains read from an `LS_DUMP_TABLES` folder: the raw tables (the workgroup order is
// ranked from `parts` and `rays`), the parameters, the depth as dumped (row-major, `depth0`) and
// the device copies of the parameters, parts, rays and depth planes.
struct DumpedTables {
    std::vector<char> params, parts, rays, depth0;
    SweepParams hp;
    u32 W, H, cells;
    const SweepParams* d_params;
    const PartRecord* d_parts;
    const RayRecord* d_rays;
    const float* d_depth;
    const float* depth() const { return (const float*)depth0.data(); }
};
static DumpedTables load_tables(const char* dir) {
    DumpedTables t;
    t.params = slurp(dir, "params.bin"); t.parts = slurp(dir, "parts.bin"); t.rays = slurp(dir, "rays.bin");
    t.depth0 = slurp(dir, "depth.bin");
    memcpy(&t.hp, t.params.data(), sizeof t.hp);
    t.W = t.hp.dims[0]; t.H = t.hp.dims[1]; t.cells = t.W * t.H;
    t.d_params = upload<SweepParams>(t.params);
    t.d_parts = upload<PartRecord>(t.parts);
    t.d_rays = upload<RayRecord>(t.rays);
    t.d_depth = upload<float>(depth_planes(t.depth(), t.W, t.H));
    return t;
}

// The dispatch's workgroups of 64 longest walk first (src/workgroup_order.rs), ranked by each
// workgroup's own longest walk (`lpt`) or its block's (`blk`, as built); warm-ups of `memory`
// cells start at a multiple of `align` steps. Uploaded; null for `mode` neither.
static u32* longest_first(const char* mode, const SweepParams& hp, const std::vector<char>& parts,
                          const std::vector<char>& rays, float memory, u32 align) {
    bool blk = mode && strcmp(mode, "blk") == 0;
    if (!mode || !(blk || strcmp(mode, "lpt") == 0)) return nullptr;
    const PartRecord* P = (const PartRecord*)parts.data();
    const RayRecord* R = (const RayRecord*)rays.data();
    u32 nblocks = (hp.thread_count + 63) / 64;
    std::vector<long> cost(nblocks, 0), bmax(64 * 64, 0);
    std::vector<u32> tkey(hp.thread_count, 0xffffffffu);
    for (u32 t = 0; t < hp.thread_count; t++) {
        u32 p = 0;
        while (p + 1 < hp.part_count && P[p + 1].segment_base <= t) p++;
        u32 local = t - P[p].segment_base;
        const RayRecord& r = R[P[p].ray_base + local % P[p].ray_count];
        long len = P[p].segment_steps;
        long start = P[p].segment_origin + (long)(local / P[p].ray_count) * len - r.first_step;
        long stop = start + len;
        if (stop <= 0 || start >= (long)r.steps) continue;
        long first = start > 0 ? start : 0, end = stop < (long)r.steps ? stop : (long)r.steps;
        long work = end - first;
        if (first > 0) {
            long wu = (long)ceilf(memory / P[p].step_length);
            long rs = first - (first < wu ? first : wu);
            rs -= rs % align;
            work += first - rs;
        }
        if (blk) {
            u32 key = p * 64 + local / P[p].ray_count;
            if (work > bmax[key]) bmax[key] = work;
            tkey[t] = key;
        } else if (work > cost[t / 64]) cost[t / 64] = work;
    }
    if (blk) for (u32 t = 0; t < hp.thread_count; t++) if (tkey[t] != 0xffffffffu && bmax[tkey[t]] > cost[t / 64]) cost[t / 64] = bmax[tkey[t]];
    std::vector<u32> ord(nblocks);
    for (u32 i = 0; i < nblocks; i++) ord[i] = i;
    std::stable_sort(ord.begin(), ord.end(), [&](u32 a, u32 c) { return cost[a] > cost[c]; });
    u32* dord; CK(cudaMalloc(&dord, nblocks * 4)); CK(cudaMemcpy(dord, ord.data(), nblocks * 4, cudaMemcpyHostToDevice));
    return dord;
}

// Prints `"ms": [...]`, the GPU time of each of `runs` calls of `launch` (0 on the CPU
// build, whose events time nothing), with the `out_bytes` of `output` zeroed before each.
template <class Launch> static void print_run_times(int runs, float* output, size_t out_bytes, Launch launch) {
    cudaEvent_t e0, e1; cudaEventCreate(&e0); cudaEventCreate(&e1);
    printf("\"ms\": [");
    for (int r = 0; r < runs; r++) {
        CK(cudaMemset(output, 0, out_bytes));
        cudaEventRecord(e0);
        launch();
        cudaEventRecord(e1);
        CK(cudaEventSynchronize(e1));
        float ms; cudaEventElapsedTime(&ms, e0, e1);
        printf("%s%.4f", r ? ", " : "", ms);
    }
    CK(cudaGetLastError());
}

// The AO image from the summed obscurance of both output planes (`out`, as the crate's finish
// adds them), NaN without geometry; returns its mean over the pixels with geometry.
static double finish_image(const std::vector<float>& out, const float* d0, u32 W, u32 H, u32 dirs, float* ao) {
    size_t cells = (size_t)W * H;
    double sum = 0; size_t n = 0;
    for (u32 y = 0; y < H; y++) for (u32 x = 0; x < W; x++) {
        size_t i = (size_t)y * W + x;
        if (!std::isfinite(d0[i])) { if (ao) ao[i] = NAN; continue; }
        float v = fminf(fmaxf(1.0f - (out[i] + out[cells + (size_t)x * H + y]) / (float)dirs, 0.f), 1.f);
        if (ao) ao[i] = v;
        sum += v; n++;
    }
    return sum / n;
}
