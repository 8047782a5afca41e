// linesweep framework prelude: ray walking and storage lookup for every pattern.
//
// The generator puts in front of this file: the constants DIM, LATTICE_DIM, WORKGROUP_SIZE,
// NO_RAY, NO_CELL, NO_SAMPLE, SNAP_Q, SNAP_SHIFT, KIND_UNIFORM, KIND_SNAP; the alias `Vec`;
// the structs Sample, RayInfo, RayRecord, PartRecord, SweepParams; `to_vec`;
// `report_loop_cut` (with `KernelOptions::loop_probe`, the `loop_cut` binding); and the
// bindings `params`, `parts`, `rays` and `cell_ray` of group 0. Arrays of length DIM hold points,
// LATTICE_DIM the (n-1) ray-lattice coordinates (at least one entry, unused in 1-D).
//
// The generator writes out its loops over the axes (`for (var a = 0u; a < DIM; a++)` and
// `for (var i = 0u; i + 1u < DIM; i++)`) iteration by iteration (linesweep_wgsl::unroll), so
// that no driver has to unroll a loop naga has bounded; a body that breaks or continues stays
// a loop.

// Floor division for b > 0 (WGSL `/` truncates towards zero).
fn floor_div(a: i32, b: i32) -> i32 {
    let q = a / b;
    return select(q, q - 1, (a % b != 0) && (a < 0));
}

// round(a / b) for b > 0, halves rounded up.
fn round_div(a: i32, b: i32) -> i32 {
    return floor_div(2 * a + b, 2 * b);
}

// SnapToGrid: rounded base-line offset R_axis(k) = floor((k p + q/2) / q), q = 2^SNAP_SHIFT
// (the arithmetic shift floors). `numer` is the axis's numerator p.
fn snap_offset(numer: i32, k: i32) -> i32 {
    return (k * numer + SNAP_Q / 2) >> SNAP_SHIFT;
}

// Space axis of lattice axis i for SnapToGrid (the minor axes in increasing order).
fn minor_axis(major: u32, i: u32) -> u32 {
    return select(i, i + 1u, i >= major);
}

// The part of the batch that owns dispatch thread `thread` (binary search over the parts'
// first threads).
fn find_part(thread: u32) -> u32 {
    var lo = 0u;
    var hi = params.part_count - 1u;
    while (lo < hi) {
        let mid = (lo + hi + 1u) / 2u;
        if (parts[mid].segment_base <= thread) {
            lo = mid;
        } else {
            hi = mid - 1u;
        }
    }
    return lo;
}

// Lattice coordinates of linear lattice cell `index` of part p.
fn lattice_coords(p: u32, index: u32) -> array<i32, LATTICE_DIM> {
    var c: array<i32, LATTICE_DIM>;
    var rest = index;
    for (var i = 0u; i + 1u < DIM; i++) {
        let d = parts[p].lattice_dims[i];
        c[i] = parts[p].lattice_min[i] + i32(rest % d);
        rest = rest / d;
    }
    return c;
}

// Linear lattice cell of coordinates `c`, or NO_RAY outside the lattice.
fn lattice_index(p: u32, c: ptr<function, array<i32, LATTICE_DIM>>) -> u32 {
    var index = 0u;
    for (var k = 0u; k + 1u < DIM; k++) {
        let i = DIM - 2u - k;
        let rel = (*c)[i] - parts[p].lattice_min[i];
        if (rel < 0 || rel >= i32(parts[p].lattice_dims[i])) {
            return NO_RAY;
        }
        index = index * parts[p].lattice_dims[i] + u32(rel);
    }
    return index;
}

// Linear cell index of integer cell coordinates, or NO_CELL outside the grid (x fastest).
fn cell_linear(c: ptr<function, array<i32, DIM>>) -> u32 {
    var index = 0u;
    for (var k = 0u; k < DIM; k++) {
        let a = DIM - 1u - k;
        let v = (*c)[a];
        if (v < 0 || v >= i32(params.dims[a])) {
            return NO_CELL;
        }
        index = index * params.dims[a] + u32(v);
    }
    return index;
}

// Integer coordinates of linear cell `index`.
fn cell_coords(index: u32) -> array<i32, DIM> {
    var c: array<i32, DIM>;
    var rest = index;
    for (var a = 0u; a < DIM; a++) {
        c[a] = i32(rest % params.dims[a]);
        rest = rest / params.dims[a];
    }
    return c;
}

// Centre of cell `c` in cell coordinates.
fn cell_centre(c: ptr<function, array<i32, DIM>>) -> Vec {
    var x: array<f32, DIM>;
    for (var a = 0u; a < DIM; a++) {
        x[a] = f32((*c)[a]) + 0.5;
    }
    return to_vec(x);
}

// A ray being walked: its part (index and a copy of the record, so that each step reads
// registers rather than the parts buffer), record, lattice coordinates, (Uniform) origin and
// (SnapToGrid) the ray's cell at k = 0 and the numerator of every axis, the major one
// +-SNAP_Q: the cell at pattern step k is then snap_base + snap_offset(snap_numer, k) on every
// axis alike, so that a step indexes no array by the part's major axis.
struct RayWalk {
    part: u32,
    rec: PartRecord,
    ray: RayRecord,
    coords: array<i32, LATTICE_DIM>,
    origin: array<f32, DIM>,
    snap_base: array<i32, DIM>,
    snap_numer: array<i32, DIM>,
}

// Starts walking batch ray `ray` of part p (thesis `init_framework`).
fn ray_walk(p: u32, ray: u32) -> RayWalk {
    var w: RayWalk;
    w.part = p;
    w.rec = parts[p];
    w.ray = rays[ray];
    var coords = lattice_coords(p, w.ray.lattice_cell);
    w.coords = coords;
    if (parts[p].kind == KIND_SNAP) {
        // The walk's arrays are indexed by the loop's axis only, never by the runtime major
        // axis, so that a driver can keep them in registers (the lattice coordinates, read
        // here once, are indexed through their own copy).
        let m = w.rec.major;
        let forward = w.rec.forward == 1u;
        for (var a = 0u; a < DIM; a++) {
            var base = parts[p].box_lo[a];
            var numer = parts[p].numer[a];
            if (a == m) {
                numer = select(-SNAP_Q, SNAP_Q, forward);
                base += select(parts[p].box_size[a] - 1, 0, forward);
            } else {
                base += parts[p].spacing * coords[select(a, a - 1u, a > m)];
            }
            w.snap_base[a] = base;
            w.snap_numer[a] = numer;
        }
    } else {
        for (var a = 0u; a < DIM; a++) {
            var o = parts[p].anchor[a];
            for (var i = 0u; i + 1u < DIM; i++) {
                o += parts[p].grid * f32(w.coords[i]) * parts[p].basis[(i + 1u) * DIM + a];
            }
            w.origin[a] = o;
        }
    }
    return w;
}

// Sample j of the walked ray (thesis `sweep_step`).
fn walk_sample(w: ptr<function, RayWalk>, j: u32) -> Sample {
    let rec = (*w).rec;
    let t = (*w).ray.first_step + i32(j);
    var pos: array<f32, DIM>;
    var offset: array<f32, DIM>;
    var cell: array<i32, DIM>;
    if (rec.kind == KIND_SNAP) {
        let k = rec.spacing * t;
        for (var a = 0u; a < DIM; a++) {
            let numer = (*w).snap_numer[a];
            let r = snap_offset(numer, k);
            cell[a] = (*w).snap_base[a] + r;
            // The rounding residual k p / q - R(k): exact in f32 (a multiple of 1/q; 0 on the
            // major axis).
            offset[a] = f32(k * numer - SNAP_Q * r) / f32(SNAP_Q);
            pos[a] = f32(cell[a]) + 0.5;
        }
    } else {
        let s = f32(t) * rec.grid;
        for (var a = 0u; a < DIM; a++) {
            pos[a] = (*w).origin[a] + s * rec.basis[a];
            cell[a] = i32(floor(pos[a]));
        }
    }
    return Sample(to_vec(pos), to_vec(offset), cell_linear(&cell), j, rec.direction, rec.step_length,
                  (*w).ray.offset + j * rec.stride, (*w).part, rec.kind, rec.major);
}

// Direction-local storage index of sample t on the ray at lattice coordinates `c`, clamped to
// the ray; NO_SAMPLE if no ray of part p passes there.
fn storage_lookup(p: u32, c: ptr<function, array<i32, LATTICE_DIM>>, t: i32) -> u32 {
    let cell = lattice_index(p, c);
    if (cell == NO_RAY) {
        return NO_SAMPLE;
    }
    let r = cell_ray[parts[p].table_base + cell];
    if (r == NO_RAY || r < parts[p].first_ray || r - parts[p].first_ray >= parts[p].ray_count) {
        return NO_SAMPLE;
    }
    let ray = rays[parts[p].ray_base + r - parts[p].first_ray];
    let j = clamp(t - ray.first_step, 0, i32(ray.steps) - 1);
    return ray.offset + u32(j) * parts[p].stride;
}

// Storage index for a point projected into part p's frame ([step, lattice...], lattice
// units): the nearest lattice point (thesis `get_storage_preprojected`).
fn storage_index_preprojected(p: u32, proj: ptr<function, array<f32, DIM>>) -> u32 {
    var c: array<i32, LATTICE_DIM>;
    for (var i = 0u; i + 1u < DIM; i++) {
        c[i] = i32(floor((*proj)[i + 1u] + 0.5));
    }
    return storage_lookup(p, &c, i32(floor((*proj)[0] + 0.5)));
}

// Projection of point x into part p's frame (thesis `get_intermediate_storage_projection`).
fn storage_projection(p: u32, x: ptr<function, array<f32, DIM>>) -> array<f32, DIM> {
    var proj: array<f32, DIM>;
    if (parts[p].kind == KIND_SNAP) {
        let m = parts[p].major;
        let rel = (*x)[m] - 0.5 - f32(parts[p].box_lo[m]);
        let k = select(f32(parts[p].box_size[m]) - 1.0 - rel, rel, parts[p].forward == 1u);
        let s = f32(parts[p].spacing);
        proj[0] = k / s;
        for (var i = 0u; i + 1u < DIM; i++) {
            let a = minor_axis(parts[p].major, i);
            // Shifted by half a unit of 1/q so that rounding never meets a tie (matches the CPU).
            let base = (k * f32(parts[p].numer[a]) + 0.5) / f32(SNAP_Q);
            proj[i + 1u] = ((*x)[a] - 0.5 - f32(parts[p].box_lo[a]) - base) / s;
        }
    } else {
        for (var b = 0u; b < DIM; b++) {
            var acc = 0.0;
            for (var a = 0u; a < DIM; a++) {
                acc += ((*x)[a] - parts[p].anchor[a]) * parts[p].basis[b * DIM + a];
            }
            proj[b] = acc / parts[p].grid;
        }
    }
    return proj;
}

// Storage index of the sample nearest to the centre of cell `c` (thesis
// `get_intermediate_storage`); exact for SnapToGrid.
fn storage_index_cell(p: u32, c: ptr<function, array<i32, DIM>>) -> u32 {
    if (parts[p].kind == KIND_SNAP) {
        for (var a = 0u; a < DIM; a++) {
            let rel = (*c)[a] - parts[p].box_lo[a];
            if (rel < 0 || rel >= parts[p].box_size[a]) {
                return NO_SAMPLE;
            }
        }
        let m = parts[p].major;
        let rel = (*c)[m] - parts[p].box_lo[m];
        let layer = select(parts[p].box_size[m] - 1 - rel, rel, parts[p].forward == 1u);
        let t = clamp(round_div(layer, parts[p].spacing), 0, parts[p].layers - 1);
        let k = parts[p].spacing * t;
        var w: array<i32, LATTICE_DIM>;
        for (var i = 0u; i + 1u < DIM; i++) {
            let a = minor_axis(parts[p].major, i);
            w[i] = round_div((*c)[a] - parts[p].box_lo[a] - snap_offset(parts[p].numer[a], k), parts[p].spacing);
        }
        return storage_lookup(p, &w, t);
    }
    var x: array<f32, DIM>;
    for (var a = 0u; a < DIM; a++) {
        x[a] = f32((*c)[a]) + 0.5;
    }
    var proj = storage_projection(p, &x);
    return storage_index_preprojected(p, &proj);
}

// Warm-up samples before a segment of part p: the condenser's memory in steps, or every step
// before the segment (from the ray's start) where the memory is unbounded (MEMORY_CELLS < 0).
fn warm_up_steps(p: u32) -> u32 {
    if (MEMORY_CELLS < 0.0) {
        return 0xffffffffu;
    }
    return u32(ceil(MEMORY_CELLS / parts[p].step_length));
}

// The ray step a segment starting at step `first` of part p warms up from: its memory before
// `first`, moved back to a multiple of MEMORY_ALIGN_STEPS (the ray's start at the latest).
fn warm_up_from(p: u32, first: u32) -> u32 {
    let reach_start = first - min(first, warm_up_steps(p));
    return reach_start - reach_start % MEMORY_ALIGN_STEPS;
}

// Sweeps steps [first, end) of the walked ray of part p: warms the condenser up over the
// samples its memory reaches before `first`, then walks the steps, condenses, and stores the
// sweep data of each sample the condenser keeps (every sample, without a second sweep). Each
// sample's `condenser_fetch` is issued a step before its digest, so that its loads are in
// flight while the previous sample is digested. The warm-up and the steps keep loops of their
// own: one loop branching on the step made 1080p AO 1.4x slower on lavapipe, whose SIMD lanes
// then ran both branches at every step.
fn sweep_steps(walk: ptr<function, RayWalk>, state: ptr<function, CondenserState>, p: u32, first: u32,
               end: u32) {
    if (first >= end) {
        return;
    }
    if (first > 0u) {
        let warm_from = warm_up_from(p, first);
        var sample = walk_sample(walk, warm_from);
        var fetched = condenser_fetch(sample);
        for (var j = warm_from; j < first; j++) {
            let next = walk_sample(walk, j + 1u);
            let next_fetched = condenser_fetch(next);
            condenser_warm(state, sample, fetched);
            sample = next;
            fetched = next_fetched;
        }
    }
    var sample = walk_sample(walk, first);
    var fetched = condenser_fetch(sample);
    for (var j = first; j < end; j++) {
        // The last step fetches its own sample again rather than one past the ray's end.
        let next = walk_sample(walk, min(j + 1u, end - 1u));
        let next_fetched = condenser_fetch(next);
        condenser_digest(state, sample, fetched);
        if (!CONDENSER_SECOND_SWEEP || condenser_keeps(state, sample)) {
            store_sweep_data(sample, condenser_emit(state, sample));
        }
        sample = next;
        fetched = next_fetched;
    }
}

// Whether this invocation reached the device's loop limit (called by `report_loop_cut` with
// `KernelOptions::loop_probe`): a loop that must run two iterations, whose trip count the
// driver cannot know, runs only one on a device that has ended the invocation's loops.
fn loop_limit_reached() -> bool {
    let want = max(2u, params.thread_count >> 31u);
    var trips = 0u;
    loop {
        trips += 1u;
        if (trips >= want) {
            break;
        }
    }
    return trips < want;
}

// One thread per ray segment (the whole ray when SEGMENT_STEPS is 0): scan the segment if the
// condenser scans, sweep it, and sweep again the part the condenser asks for if it has a
// second sweep, then report a loop limit reached (`report_loop_cut`). Segment s of every ray
// of a part covers the part's segment_steps (at most SEGMENT_STEPS) ray steps from
// segment_origin + s * segment_steps on, and consecutive threads take consecutive rays of
// one segment, so that a warp's lanes walk neighbouring parallel rays in step. The dispatch's
// workgroups take the threads of the workgroups `workgroup_order` names (on GPUs the longest
// walks first, src/workgroup_order.rs).
@compute @workgroup_size(WORKGROUP_SIZE)
fn sweep(@builtin(workgroup_id) group: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>,
         @builtin(local_invocation_index) lane: u32) {
    let slot = group.x + group.y * groups.x;
    if (slot * WORKGROUP_SIZE >= params.thread_count) {
        return;
    }
    let thread = workgroup_order[slot] * WORKGROUP_SIZE + lane;
    if (thread >= params.thread_count) {
        return;
    }
    let p = find_part(thread);
    let local = thread - parts[p].segment_base;
    let ray_count = parts[p].ray_count;
    let ray = parts[p].ray_base + local % ray_count;
    var walk = ray_walk(p, ray);
    var first = 0u;
    var end = walk.ray.steps;
    if (SEGMENT_STEPS > 0u) {
        let length = parts[p].segment_steps;
        let start = parts[p].segment_origin + i32((local / ray_count) * length) - walk.ray.first_step;
        let stop = start + i32(length);
        if (stop <= 0 || start >= i32(end)) {
            return;
        }
        first = u32(max(start, 0));
        end = min(end, u32(stop));
    }
    var state: CondenserState;
    condenser_init(&state, RayInfo(walk.ray.lattice_cell, walk.ray.steps, parts[p].direction, lane, thread));
    if (CONDENSER_SCANS) {
        for (var j = first; j < end; j++) {
            condenser_scan(&state, walk_sample(&walk, j));
        }
    }
    sweep_steps(&walk, &state, p, first, end);
    if (CONDENSER_SECOND_SWEEP) {
        let again = condenser_second_range(&state, first, end);
        sweep_steps(&walk, &state, p, max(again.x, first), min(again.y, end));
    }
    report_loop_cut();
}
