"""WGSL variants of the dumped AO kernel, for timing only (string replacements; each must match)."""
import re
import sys

src = open(sys.argv[1]).read()
out_dir = sys.argv[2]

# The push's call in the digest and the warm-up: before a11dbd0 it passed the entry below the
# head, since then the state keeps it.
SECOND_ARG = ", second" if "stack_push(state, sample, fetched, second);" in src else ""
# The walk's result as the digest stores it: since the walk moved into shaders/ as
# `stack_walk`, a call; before, the digest's own local.
WALK_FN = "fn stack_walk(state: ptr<function, CondenserState>, sample: Sample, z: f32) -> f32 {\n"
WALKED = "stack_walk(state, sample, z)" if WALK_FN in src else "occlusion"
# A variant that stores something else still runs the walk (for its visit count).
WALK_KEPT = f"_ = {WALKED};\n" if WALK_FN in src else ""
# The far-end drop's entry test: since it moved into shaders/, in `drop_far_end`.
DROP_IF = ("    if ((*state).bottom != (*state).top\n        && f32(sample.step - (*state).far_step)"
           if "fn drop_far_end(" in src else "if ((*state).bottom != (*state).top\n    && f32(sample.step - (*state).far_step)")
PUSH_DIGEST = f"(*state).occlusion = {WALKED};\nstack_push(state, sample, fetched{SECOND_ARG});"
WARM = ("if (!depth_valid(fetched.x)) { return; }\nstack_push(state, sample, fetched"
        + (", stack_second(state));" if SECOND_ARG else ");"))
VISIT_STOPS = "fn visit_stops(v: WalkVisit, sin_t: f32, sin_star: ptr<function, f32>, occlusion: ptr<function, f32>) -> bool {\n"
STORE_NATIVE = "atomicAdd(&output[lane_index(sample)], data);"
FETCH = "return occluder_depths(sample);"
SLOPE = "elevation_sin(live.slope, step_world_sq)"
DIGEST_HEAD = "fn condenser_digest(state: ptr<function, CondenserState>, sample: Sample, fetched: Fetched) {\n"


def rep(s, pairs):
    for old, new in pairs:
        n = s.count(old)
        if n != 1:
            raise SystemExit(f"{n} x {old[:50]!r}")
        s = s.replace(old, new)
    return s


nopush = [(PUSH_DIGEST, f"(*state).occlusion = {WALKED};"), (WARM, "if (!depth_valid(fetched.x)) { return; }")]
nostore = [(STORE_NATIVE, "if (data == 123.25) { atomicAdd(&output[lane_index(sample)], data); }")]
nofetch = [(FETCH, "let v = -f32(sample.cell & 1023u) * 0.01 - 100.0;\nreturn vec3<f32>(v, v - 0.01, v + 0.01);")]
# The digest only passes its fetched depth on: the framework's walk, fetch and store alone.
nodigest = [(DIGEST_HEAD, DIGEST_HEAD + "(*state).occlusion = fetched.x * 1e-9;\nif (fetched.y != 12.5) { return; }\n")] + nopush
# No visit at all: the push alone (occlusion stays 0).
nowalk = [("var walking = live >= 1u;", "var walking = false;")]
# No warm-up before a segment (wrong output; times what the warm-up costs).
nowarm = [("    if (first > 0u) {\n        let warm_from", "    if (false) {\n        let warm_from")]
noslope = [(SLOPE, "elevation_sin(bitcast<f32>(e.z), step_world_sq)")]
# Counts the entries each sample visits (data = 0.001 per visit): mean visits = (1 - mean AO) * 1000.
# Every visit of the walk, the head's and the second's included, goes through `visit_stops`.
count = [(VISIT_STOPS, "var<private> visits: u32;\n" + VISIT_STOPS + "    visits += 1u;\n"),
         ("var occlusion = 0.0;\n", "var occlusion = 0.0;\nvisits = 0u;\n"),
         (PUSH_DIGEST, f"{WALK_KEPT}(*state).occlusion = f32(visits) * 0.001;\nstack_push(state, sample, fetched{SECOND_ARG});")]

# `count` for direction d only (the others emit 0): the visits of each pixel's sample of that
# direction, for scripts/device/warp_divergence.py.
count_direction = lambda d: count[:2] + [(PUSH_DIGEST, f"{WALK_KEPT}(*state).occlusion = select(0.0, f32(visits) * 0.001, "
                                          f"sample.direction == {d}u);\nstack_push(state, sample, fetched{SECOND_ARG});")]

# Only direction d's threads sweep (every other thread returns at once): with about 1/16 of
# the threads at 16 directions the GPU is far from full, so the time is one thread's chain of
# steps, the per-step latency times (segment + warm-up) steps, and directions can be compared.
only_direction = lambda d: [("    let p = find_part(thread);\n",
                             f"    let p = find_part(thread);\n    if (parts[p].direction != {d}u) {{\n        return;\n    }}\n")]

SEG_LOOP = """var sample = walk_sample(&walk, first);
    var fetched = condenser_fetch(sample);
    for (var j = first; j < end; j++) {
        // The last step fetches its own sample again rather than one past the ray's end.
        let next = walk_sample(&walk, min(j + 1u, end - 1u));
        let next_fetched = condenser_fetch(next);
        condenser_digest(&state, sample, fetched);
        store_sweep_data(sample, condenser_emit(&state, sample));
        sample = next;
        fetched = next_fetched;
    }"""
SEG_AHEAD2 = """var sample = walk_sample(&walk, first);
    var fetched = condenser_fetch(sample);
    var sample1 = walk_sample(&walk, min(first + 1u, end - 1u));
    var fetched1 = condenser_fetch(sample1);
    for (var j = first; j < end; j++) {
        let next = walk_sample(&walk, min(j + 2u, end - 1u));
        let next_fetched = condenser_fetch(next);
        condenser_digest(&state, sample, fetched);
        store_sweep_data(sample, condenser_emit(&state, sample));
        sample = sample1;
        fetched = fetched1;
        sample1 = next;
        fetched1 = next_fetched;
    }"""
WARM_LOOP = """var sample = walk_sample(&walk, warm_from);
        var fetched = condenser_fetch(sample);
        for (var j = warm_from; j < first; j++) {
            let next = walk_sample(&walk, j + 1u);
            let next_fetched = condenser_fetch(next);
            condenser_warm(&state, sample, fetched);
            sample = next;
            fetched = next_fetched;
        }"""
WARM_AHEAD2 = """var sample = walk_sample(&walk, warm_from);
        var fetched = condenser_fetch(sample);
        var sample1 = walk_sample(&walk, warm_from + 1u);
        var fetched1 = condenser_fetch(sample1);
        for (var j = warm_from; j < first; j++) {
            let next = walk_sample(&walk, j + 2u);
            let next_fetched = condenser_fetch(next);
            condenser_warm(&state, sample, fetched);
            sample = sample1;
            fetched = fetched1;
            sample1 = next;
            fetched1 = next_fetched;
        }"""
ahead2 = [(SEG_LOOP, SEG_AHEAD2), (WARM_LOOP, WARM_AHEAD2)]
# Each sample fetched in its own step rather than a step ahead (HEAD's `sweep_steps`): fewer
# live registers (no second Sample and Fetched across the digest), no overlap of the loads.
STEPS_LOOP = """    var sample = walk_sample(walk, first);
    var fetched = condenser_fetch(sample);
    for (var j = first; j < end; j++) {
        // The last step fetches its own sample again rather than one past the ray's end.
        let next = walk_sample(walk, min(j + 1u, end - 1u));
        let next_fetched = condenser_fetch(next);
        condenser_digest(state, sample, fetched);"""
STEPS_NOAHEAD = """    for (var j = first; j < end; j++) {
        let sample = walk_sample(walk, j);
        let fetched = condenser_fetch(sample);
        condenser_digest(state, sample, fetched);"""
STEPS_TAIL = """        sample = next;
        fetched = next_fetched;
    }
}"""
STEPS_WARM = """        var sample = walk_sample(walk, warm_from);
        var fetched = condenser_fetch(sample);
        for (var j = warm_from; j < first; j++) {
            let next = walk_sample(walk, j + 1u);
            let next_fetched = condenser_fetch(next);
            condenser_warm(state, sample, fetched);
            sample = next;
            fetched = next_fetched;
        }"""
STEPS_WARM_NOAHEAD = """        for (var j = warm_from; j < first; j++) {
            let sample = walk_sample(walk, j);
            condenser_warm(state, sample, condenser_fetch(sample));
        }"""
noahead = [(STEPS_LOOP, STEPS_NOAHEAD), (STEPS_TAIL, "    }\n}"), (STEPS_WARM, STEPS_WARM_NOAHEAD)]


def ahead(k):
    """Each step computes its sample anew and fetches the one k steps on (same results)."""
    pre = "".join(f"    var f{i} = condenser_fetch(walk_sample(walk, min(first + {i}u, end - 1u)));\n" for i in range(k))
    loop = (pre + "    for (var j = first; j < end; j++) {\n"
            f"        let nf = condenser_fetch(walk_sample(walk, min(j + {k}u, end - 1u)));\n"
            "        let sample = walk_sample(walk, j);\n"
            "        condenser_digest(state, sample, f0);")
    shift = "".join(f"        f{i} = f{i + 1};\n" for i in range(k - 1))
    warm_pre = "".join(f"        var f{i} = condenser_fetch(walk_sample(walk, warm_from + {i}u));\n" for i in range(k))
    warm_shift = "".join(f"            f{i} = f{i + 1};\n" for i in range(k - 1))
    warm = (warm_pre + "        for (var j = warm_from; j < first; j++) {\n"
            f"            let nf = condenser_fetch(walk_sample(walk, j + {k}u));\n"
            "            condenser_warm(state, walk_sample(walk, j), f0);\n"
            + warm_shift + f"            f{k - 1} = nf;\n        }}")
    return [(STEPS_LOOP, loop), (STEPS_TAIL, shift + f"        f{k - 1} = nf;\n    }}\n}}"), (STEPS_WARM, warm)]


# Parts of the push cut out (timing only; wrong results): the store of the head's slot, the
# compaction, the slope bound's division, the pop loop, the hull's chord tests, the far-end drop.
push_cuts = {
    "noset": [("    } else if (top == old_top) {\n        stack_set(state, top - 1u, below);\n    }", "    }")],
    "nocompact": [("    if (top == STACK_CAPACITY) {\n        let first", "    if (false) {\n        let first")],
    "noslopepush": [("        slope = max(rise / f32(sample.step - entry_step(below.entry.w)), below.slope);",
                     "        slope = max(rise, below.slope);")],
    "noloop": [("    if (popping) {\n        loop {\n            if (top == bottom) { break; }",
                "    if (false) {\n        loop {\n            if (top == bottom) { break; }")],
    "nochord": [("    if (HULL && !head_pops && live >= 2u) {", "    if (false) {"),
                ("        if (HULL && !popping && live >= 3u) {", "        if (false) {"),
                ("            if (HULL && !pops && top - 1u > bottom) {", "            if (false) {")],
    "nodrop": [(DROP_IF, DROP_IF.replace("(*state).bottom != (*state).top", "false"))],
}
# The SnapToGrid step in vector operations (2-D kernels), no loop or array indexed by axis.
WALK_SNAP = """    var pos: array<f32, DIM>;
    var offset: array<f32, DIM>;
    var cell: array<i32, DIM>;
    if (rec.kind == KIND_SNAP) {"""
WALK_SNAP_VEC = """    var pos: array<f32, DIM>;
    var offset: array<f32, DIM>;
    var cell: array<i32, DIM>;
    if (rec.kind == KIND_SNAP) {
        let kk = rec.spacing * t;
        let kn = kk * IVec((*w).snap_numer[0], (*w).snap_numer[1]);
        let rr = (kn + IVec(SNAP_Q / 2)) >> vec2<u32>(SNAP_SHIFT);
        let cv = IVec((*w).snap_base[0], (*w).snap_base[1]) + rr;
        var index = NO_CELL;
        if (all(cv >= IVec(0)) && all(cv < IVec(i32(params.dims[0]), i32(params.dims[1])))) {
            index = u32(cv.y) * params.dims[0] + u32(cv.x);
        }
        return Sample(Vec(cv) + 0.5, Vec(kn - SNAP_Q * rr) / f32(SNAP_Q), index, j, rec.direction, rec.step_length,
                      (*w).ray.offset + j * rec.stride, (*w).part);
    }
    if (false) {"""
vecwalk = [(WALK_SNAP, WALK_SNAP_VEC)]
def stack_moved(src, index, decl):
    """The state without its stack arrays: every `(*state).entries[i]` / `.slope[i]` becomes
    `NAME[index(i)]` for NAME `stack_entries` / `stack_slope`, declared by `decl` before the
    state's struct."""
    out = rep(src, [("    entries: array<vec4<u32>, 256>,\n", ""), ("    slope: array<f32, 256>,\n", "")])
    for field in ("entries", "slope"):
        out = re.sub(rf"\(\*state\)\.{field}\[([^\]]+)\]", lambda m: f"stack_{field}[{index(m.group(1))}]", out)
    if "(*state).entries" in out or "(*state).slope" in out:
        raise SystemExit("stack access left")
    return out.replace("struct CondenserState {", decl + "struct CondenserState {", 1)
# The stack's arrays as module-scope private variables, apart from the state's scalars (which
# a driver may then keep in registers however it places the arrays).
def private_stack(src):
    decl = "var<private> stack_entries: array<vec4<u32>, 256>;\nvar<private> stack_slope: array<f32, 256>;\n"
    return stack_moved(src, lambda i: i, decl)
# vecwalk, and the ray's start (snap_base, snap_numer) set without indexing by the runtime
# major axis, so that no array of the walk is indexed by a runtime value (2-D kernels).
RAY_START = """        let m = w.rec.major;
        for (var a = 0u; a < DIM; a++) {
            w.snap_base[a] = w.rec.box_lo[a];
            w.snap_numer[a] = w.rec.numer[a];
        }
        if (w.rec.forward == 1u) {
            w.snap_numer[m] = SNAP_Q;
        } else {
            w.snap_base[m] += w.rec.box_size[m] - 1;
            w.snap_numer[m] = -SNAP_Q;
        }
        for (var i = 0u; i + 1u < DIM; i++) {
            w.snap_base[minor_axis(m, i)] += w.rec.spacing * w.coords[i];
        }"""
RAY_START_VEC = """        let is_major = vec2<bool>(w.rec.major == 0u, w.rec.major == 1u);
        let fwd = w.rec.forward == 1u;
        let numer = select(IVec(w.rec.numer[0], w.rec.numer[1]), IVec(select(-SNAP_Q, SNAP_Q, fwd)), is_major);
        let size = IVec(w.rec.box_size[0], w.rec.box_size[1]);
        let base = IVec(w.rec.box_lo[0], w.rec.box_lo[1])
            + select(IVec(0), size - 1, is_major & vec2<bool>(!fwd))
            + select(IVec(w.rec.spacing * w.coords[0]), IVec(0), is_major);
        w.snap_base[0] = base.x;
        w.snap_base[1] = base.y;
        w.snap_numer[0] = numer.x;
        w.snap_numer[1] = numer.y;"""
vecwalk2 = vecwalk + [(RAY_START, RAY_START_VEC)]
# The state made in place (one zero-initialised variable) instead of returned by value from
# condenser_init and copied.
noinitcopy = [("    var state = condenser_init(RayInfo(walk.ray.lattice_cell, walk.ray.steps, parts[p].direction));",
               "    var state: CondenserState;")]
# The stack's arrays in workgroup memory, `n` slots per lane, slot-major (lanes at one slot in
# neighbouring words); the capacity becomes n.
def wgstack(src, n, wg=64):
    decl = (f"var<workgroup> stack_entries: array<vec4<u32>, {n * wg}>;\nvar<workgroup> stack_slope: array<f32, {n * wg}>;\n"
            "var<private> wg_lane: u32;\n")
    out = stack_moved(src, lambda i: f"({i}) * WORKGROUP_SIZE + wg_lane", decl)
    return rep(out, [("const STACK_CAPACITY: u32 = 256u;", f"const STACK_CAPACITY: u32 = {n}u;"),
                    ("const WORKGROUP_SIZE: u32 = 64u;", f"const WORKGROUP_SIZE: u32 = {wg}u;"),
                    ("    let thread = gid.x + gid.y * groups.x * WORKGROUP_SIZE;\n",
                     "    let thread = gid.x + gid.y * groups.x * WORKGROUP_SIZE;\n    wg_lane = gid.x % WORKGROUP_SIZE;\n")])
cap = lambda n: [("array<vec4<u32>, 256>", f"array<vec4<u32>, {n}>"), ("slope: array<f32, 256>", f"slope: array<f32, {n}>"),
                 ("const STACK_CAPACITY: u32 = 256u;", f"const STACK_CAPACITY: u32 = {n}u;")]
wg = lambda n: [("const WORKGROUP_SIZE: u32 = 64u;", f"const WORKGROUP_SIZE: u32 = {n}u;")]

# The walk's first two visits (the head and the slot below it, both already in registers)
# computed side by side before either is applied, so that a GPU waits on one chain of
# latencies for both rather than on two in a row; the loop walks only the third visit on.
# Same arithmetic in the same order: the results are the base kernel's.
WALK_LOOP = """for (var slot = (*state).top; slot > (*state).bottom; slot--) {
    let live = stack_entry(state, slot - 1u, second);"""
WALK_END = """        occlusion = max(occlusion, sin_phi);
        if (bound <= occlusion) {
            break;
        }
    }
}
(*state).occlusion = occlusion;"""
VISIT_FNS = """struct WalkVisit {
    d: f32,
    sin_phi: f32,
    bound: f32,
}

fn walk_visit(live: StackEntry, step: u32, step_world: f32, step_world_sq: f32, hp: f32, rho: f32) -> WalkVisit {
    let e = live.entry;
    let d = f32(step - entry_step(e.w)) * step_world;
    let d_sq = d * d;
    let o = entry_occluder(e);
    let sin_phi = elevation_sin(occluder_height(o, rho) - hp, d_sq);
    let bound = max(elevation_sin(upper_height(o) - hp, d_sq), elevation_sin(live.slope, step_world_sq));
    return WalkVisit(d, sin_phi, bound);
}

fn visit_stops(v: WalkVisit, sin_t: f32, sin_star: ptr<function, f32>, occlusion: ptr<function, f32>) -> bool {
    if (v.d > MAX_DISTANCE) {
        return true;
    }
    if (ESTIMATOR == 0u) {
        if (v.sin_phi > *sin_star) {
            *occlusion += (v.sin_phi - *sin_star) * falloff_weight(v.d);
            *sin_star = v.sin_phi;
        }
        return v.bound <= *sin_star + SKIP_BELOW;
    }
    if (ESTIMATOR == 1u) {
        // The largest occluder: farther entries weigh less and sin(phi) <= 1, so once the
        // weight cannot beat it, none does.
        let w = falloff_weight(v.d);
        if ((1.0 - sin_t) * w <= *occlusion) {
            return true;
        }
        if (v.sin_phi > sin_t) {
            *occlusion = max(*occlusion, (v.sin_phi - sin_t) * w);
        }
        return (v.bound - sin_t) * w <= *occlusion;
    }
    *occlusion = max(*occlusion, v.sin_phi);
    return v.bound <= *occlusion;
}

fn condenser_digest("""
PEELED_WALK = """let top = (*state).top;
let live_count = top - (*state).bottom;
let v_head = walk_visit(StackEntry((*state).head, (*state).head_slope), sample.step, step_world, step_world_sq, hp, rho);
let v_second = walk_visit(second, sample.step, step_world, step_world_sq, hp, rho);
var walking = live_count >= 1u;
if (walking) {
    walking = !visit_stops(v_head, sin_t, &sin_star, &occlusion);
}
if (walking && live_count >= 2u) {
    walking = !visit_stops(v_second, sin_t, &sin_star, &occlusion);
} else {
    walking = false;
}
if (walking) {
    for (var slot = top - 2u; slot > (*state).bottom; slot--) {
        let v = walk_visit(StackEntry((*state).entries[slot - 1u], (*state).slope[slot - 1u]), sample.step, step_world,
                           step_world_sq, hp, rho);
        if (visit_stops(v, sin_t, &sin_star, &occlusion)) {
            break;
        }
    }
}
(*state).occlusion = occlusion;"""
def peel(src):
    start = src.index(WALK_LOOP)
    end = src.index(WALK_END, start) + len(WALK_END)
    out = src[:start] + PEELED_WALK + src[end:]
    return rep(out, [("fn condenser_digest(", VISIT_FNS)])
# The push's first two dominance tests (against the head and the slot below it) computed side
# by side, as `peel` does for the walk.
PUSH_LOOP = """    var below = StackEntry(vec4<u32>(0u), NO_SLOPE);
    loop {
        if (top == bottom) { break; }
        below = stack_entry(state, top - 1u, second);
        var older = entry_occluder(below.entry);
        older.h += drop * f32(sample.step - entry_step(below.entry.w)) * sample.step_length;
        if (!dominated_by(older, o)) { break; }
        top -= 1u;
    }"""
PEELED_PUSH = """    var below = StackEntry(vec4<u32>(0u), NO_SLOPE);
    let head_entry = StackEntry((*state).head, (*state).head_slope);
    let head_covered = entry_covered(head_entry, o, drop, sample);
    let second_covered = entry_covered(second, o, drop, sample);
    var popping = top != bottom;
    if (popping) {
        below = head_entry;
        popping = head_covered;
        if (popping) { top -= 1u; }
    }
    if (popping && top != bottom) {
        below = second;
        popping = second_covered;
        if (popping) { top -= 1u; }
    } else {
        popping = false;
    }
    if (popping) {
        loop {
            if (top == bottom) { break; }
            below = StackEntry((*state).entries[top - 1u], (*state).slope[top - 1u]);
            if (!entry_covered(below, o, drop, sample)) { break; }
            top -= 1u;
        }
    }"""
COVERED_FN = """// Whether the occluder of entry `e`, lowered by the tangent margin `drop` per pixel to
// `sample`, is dominated by `o`.
fn entry_covered(e: StackEntry, o: Occluder, drop: f32, sample: Sample) -> bool {
    var older = entry_occluder(e.entry);
    older.h += drop * f32(sample.step - entry_step(e.entry.w)) * sample.step_length;
    return dominated_by(older, o);
}

fn stack_push("""
peelpush = [(PUSH_LOOP, PEELED_PUSH), ("fn stack_push(", COVERED_FN)]
# The far-end drop's loop entered only where the bottom entry is out of reach (rarely), so that
# a common step runs no loop of the digest (naga bounds every loop with a counter).
FAR_LOOP = """loop {
    if ((*state).bottom == (*state).top) { break; }
    if (f32(sample.step - (*state).far_step) * sample.step_length <= MAX_REACH_CELLS) { break; }"""
FAR_GUARDED = """if ((*state).bottom != (*state).top
    && f32(sample.step - (*state).far_step) * sample.step_length > MAX_REACH_CELLS) {
loop {
    if ((*state).bottom == (*state).top) { break; }
    if (f32(sample.step - (*state).far_step) * sample.step_length <= MAX_REACH_CELLS) { break; }"""
FAR_END = """        (*state).far_step = entry_step(stack_entry(state, (*state).bottom, second).entry.w);
    }
}"""
farguard = [(FAR_LOOP, FAR_GUARDED), (FAR_END, FAR_END + "\n}")]

WALK_LOOP = """    for (var slot = top - 2u; slot > (*state).bottom; slot--) {
        let entry = stack_slot(state, slot - 1u);
        if (visit_stops(walk_visit(entry, sample.step, step_world, step_world_sq, hp, rho), sin_t, &sin_star,
                        &occlusion)) {
            break;
        }
    }"""


def walk_batched(k):
    """The walk's loop loads k slots before visiting any (clamped to the bottom slot), so that a
    long walk waits on one load latency per k entries instead of one per entry."""
    loads = "".join(f"        let e{i} = stack_slot(state, max(s, bottom + {i}u) - {i}u);\n" for i in range(k))
    visits = ""
    for i in range(k):
        if i > 0:
            visits += f"        if (s <= bottom + {i - 1}u) {{ break; }}\n"
        visits += (f"        if (visit_stops(walk_visit(e{i}, sample.step, step_world, step_world_sq, hp, rho), sin_t, "
                   "&sin_star, &occlusion)) { break; }\n")
    body = ("    let bottom = (*state).bottom;\n    var slot = top - 2u;\n    loop {\n"
            "        if (slot <= bottom) { break; }\n        let s = slot - 1u;\n"
            + loads + visits + f"        if (s < bottom + {k}u) {{ break; }}\n        slot = s - {k - 1}u;\n    }}")
    return [(WALK_LOOP, body)]


# `visit_stops` without its inner branches: the integral adds max(rise, 0) times the weight
# (computed at every visit), `largest` takes the max of its candidate at every visit (where the
# weight cannot beat the occlusion the candidate is no larger, so the value is the same), for
# a GPU that waits on branch resolution (15.7% of the CUDA twin's instructions are branches
# and reconvergence). Same results.
select_visit = [
    ("""        if (v.sin_phi > *sin_star) {
            *occlusion += (v.sin_phi - *sin_star) * falloff_weight(v.d);
            *sin_star = v.sin_phi;
        }
        return v.bound <= *sin_star + SKIP_BELOW;""",
     """        *occlusion += max(v.sin_phi - *sin_star, 0.0) * falloff_weight(v.d);
        *sin_star = max(*sin_star, v.sin_phi);
        return v.bound <= *sin_star + SKIP_BELOW;"""),
    ("""        if ((1.0 - sin_t) * w <= *occlusion) {
            return true;
        }
        if (v.sin_phi > sin_t) {
            *occlusion = max(*occlusion, (v.sin_phi - sin_t) * w);
        }
        return (v.bound - sin_t) * w <= *occlusion;""",
     """        let spent = (1.0 - sin_t) * w <= *occlusion;
        *occlusion = max(*occlusion, max(v.sin_phi - sin_t, 0.0) * w);
        return spent || (v.bound - sin_t) * w <= *occlusion;"""),
]

# The kernel's three divisions (the falloff weight and the walk's bound at every visit, the
# push's slope at every step) as multiplications by a reciprocal from `inverseSqrt` of the
# square, one MUFU instruction each, in case the driver's division is longer; same results to
# a few ulp. Timed on an H200 on 2026-12-24 (fifth session) and not kept: never faster, up to
# 5% slower (1080p, 16 directions: `integral` 1.499-1.544 ms against 1.486-1.488, `largest`
# 1.256-1.313 against 1.247-1.287), the same 80 registers and a 128-byte longer binary.
fastdiv = [("    return FALLOFF_R / (FALLOFF_R + d * d);",
            "    let r = inverseSqrt(FALLOFF_R + d * d);\n    return FALLOFF_R * r * r;"),
           ("(max(reach - d, 0.0) / step_world)", "(max(reach - d, 0.0) * inverseSqrt(step_world_sq))"),
           ("slope = max(rise / f32(sample.step - entry_step(below.e.entry.w)), below.e.slope);",
            "let k = f32(sample.step - entry_step(below.e.entry.w));\n"
            "        slope = max(rise * inverseSqrt(k * k), below.e.slope);")]

# The walk's visit to the entry below the head computed only where the head's visit does not
# stop the walk, rather than beside it (on lavapipe `largest` visits 1.35 entries per sample
# and `integral` 2.06 at 1080p, so the side-by-side visit is often spent): fewer instructions
# where the GPU is near its issue rate, a longer chain where the walk goes on. Same results.
# On an H200 on 2026-12-24 (fifth session) the driver made the same binary of it as of the
# base kernel (same size and registers): it schedules the visit as the base kernel does.
lazy_second = [("let second_visit = walk_visit(live_second(state), sample.step, step_world, step_world_sq, hp, rho);\n", ""),
               ("walking = !visit_stops(second_visit, sin_t, &sin_star, &occlusion);",
                "walking = !visit_stops(walk_visit(live_second(state), sample.step, step_world, step_world_sq, hp, rho),\n"
                "                           sin_t, &sin_star, &occlusion);")]


# `largest`'s hull on the line's own heights ("line hull", timing and accuracy of a candidate
# model; see scripts/device/cuda_twin/lean.cu): the push tests each entry by its height on
# the ray's exact line (offset 0) alone, one dominance and one chord test (chords in one
# 64-step block and within the reach, as the kernel's), and the walk evaluates each entry at
# the receiver's own offset, from the head outwards, stopping past the tangent (its elevation
# falls), where the weight cannot beat the best, or beyond the reach. No slope bounds.
LINEHULL_PUSH = """fn line_height_of(e: vec4<u32>) -> f32 {
    return occluder_height(entry_occluder(e), 0.0);
}

fn stack_push(state: ptr<function, CondenserState>, sample: Sample, depths: vec3<f32>) {
    let o = occluder_at(sample, depths);
    let h = occluder_height(o, 0.0);
    let x = sample.step;
    let old_top = (*state).top;
    var top = old_top;
    var bottom = (*state).bottom;
    var b = (*state).head;
    var bx = entry_step(b.w);
    var bh = line_height_of(b);
    var popping = top != bottom;
    loop {
        if (!popping) { break; }
        var pops = bh <= h;
        let has_f = top - 1u > bottom;
        var f = (*state).second;
        if (has_f && top != old_top) { f = stack_slot(state, top - 2u).entry; }
        let fx = entry_step(f.w);
        let fh = line_height_of(f);
        if (!pops && has_f && bx / HULL_BLOCK_STEPS == fx / HULL_BLOCK_STEPS
            && f32(x - fx) * sample.step_length <= MAX_REACH_CELLS) {
            pops = (bh - h) * f32(x - fx) <= (fh - h) * f32(x - bx);
        }
        if (!pops) { break; }
        top -= 1u;
        if (top == bottom) { break; }
        b = f;
        bx = fx;
        bh = fh;
    }
    if (top == bottom) {
        top = 0u;
        bottom = 0u;
        (*state).far_step = x;
    } else if (top == old_top) {
        stack_set(state, top - 1u, StackEntry(b, NO_SLOPE));
    }
    if (top == STACK_CAPACITY) {
        let first = select(bottom, 1u, bottom == 0u);
        for (var k = first; k < top; k++) {
            stack_set(state, k - first, stack_slot(state, k));
        }
        top -= first;
        bottom = 0u;
        (*state).far_step = entry_step(stack_slot(state, 0u).entry.w);
    }
    (*state).head = vec4<u32>(bitcast<u32>(o.h), bitcast<u32>(o.fwd), bitcast<u32>(o.bwd), pack_entry(x, o.res));
    (*state).second = b;
    (*state).top = top + 1u;
    (*state).bottom = bottom;
}
"""
LINEHULL_WALK = """let hp = -z;
let rho = line_offset_of(sample);
let step_world = sample.step_length * receiver_pixel_size(z);
var occlusion = 0.0;
var prev = -2.0;
let top = (*state).top;
let bottom = (*state).bottom;
if (top != bottom) {
    var e = (*state).head;
    var k = top - 1u;
    loop {
        let d = f32(sample.step - entry_step(e.w)) * step_world;
        if (d > MAX_DISTANCE) { break; }
        let sn = elevation_sin(occluder_height(entry_occluder(e), rho) - hp, d * d);
        if (sn < prev) { break; }
        let w = falloff_weight(d);
        if (w <= occlusion) { break; }
        occlusion = max(occlusion, sn * w);
        prev = sn;
        if (k == bottom) { break; }
        k -= 1u;
        if (k + 2u == top) { e = (*state).second; } else { e = stack_slot(state, k).entry; }
    }
}
(*state).occlusion = occlusion;
"""


def linehull(src):
    if "const ESTIMATOR: u32 = 1u;" not in src or "const HULL: bool = true;" not in src:
        raise ValueError("linehull needs a `largest` hull kernel")
    a = src.index("fn stack_push(state: ptr<function, CondenserState>")
    b = src.index("\n}\n", a) + 3
    src = src[:a] + LINEHULL_PUSH + src[b:]
    if WALK_FN in src:
        a = src.index(WALK_FN)
        b = src.index("\n}\n", a) + 3
        return src[:a] + WALK_FN + LINEHULL_WALK + "return (*state).occlusion;\n}\n" + src[b:]
    a = src.index("let hp = -z;\\nlet rho = line_offset_of(sample);".replace("\\n", "\n"))
    b = src.index("(*state).occlusion = occlusion;\n", a) + len("(*state).occlusion = occlusion;\n")
    return src[:a] + LINEHULL_WALK + src[b:]

# `linehull` with the first test of the push and the walk's first visit (the head's, from
# registers) taken before any loop, as the base kernel does: a common step then runs no loop.
LINEHULL_PUSH_PEELED = LINEHULL_PUSH.replace("""    var popping = top != bottom;
    loop {
        if (!popping) { break; }""", """    var popping = top != bottom;
    if (popping) {
        var pops = bh <= h;
        let has_f = top - 1u > bottom;
        let f = (*state).second;
        let fx = entry_step(f.w);
        let fh = line_height_of(f);
        if (!pops && has_f && bx / HULL_BLOCK_STEPS == fx / HULL_BLOCK_STEPS
            && f32(x - fx) * sample.step_length <= MAX_REACH_CELLS) {
            pops = (bh - h) * f32(x - fx) <= (fh - h) * f32(x - bx);
        }
        popping = pops;
        if (pops) {
            top -= 1u;
            if (top == bottom) {
                popping = false;
            } else {
                b = f;
                bx = fx;
                bh = fh;
            }
        }
    }
    loop {
        if (!popping) { break; }""")
LINEHULL_WALK_PEELED = LINEHULL_WALK.replace("""if (top != bottom) {
    var e = (*state).head;
    var k = top - 1u;
    loop {""", """var walking = top != bottom;
if (walking) {
    let e = (*state).head;
    let d = f32(sample.step - entry_step(e.w)) * step_world;
    let sn = elevation_sin(occluder_height(entry_occluder(e), rho) - hp, d * d);
    walking = d <= MAX_DISTANCE && top - 1u != bottom;
    if (d <= MAX_DISTANCE) {
        occlusion = max(sn, 0.0) * falloff_weight(d);
    }
    prev = sn;
}
if (walking) {
    var e = (*state).second;
    var k = top - 2u;
    loop {""")


def linehull_peeled(src):
    src = linehull(src)
    return src.replace(LINEHULL_PUSH, LINEHULL_PUSH_PEELED).replace(LINEHULL_WALK, LINEHULL_WALK_PEELED)

# `linehull_peeled` with chords across the hull's blocks (a chord's far end anywhere within
# the reach of the new sample) and warm-ups from the reach itself, not a block boundary: what
# the blocks cost (segments then differ slightly from whole rays).
def linehull_free(src):
    src = linehull_peeled(src)
    src = rep(src, [("const MEMORY_ALIGN_STEPS: u32 = 64u;", "const MEMORY_ALIGN_STEPS: u32 = 1u;")])
    return src.replace("!pops && has_f && bx / HULL_BLOCK_STEPS == fx / HULL_BLOCK_STEPS\n", "!pops && has_f\n")



# The ends hull's chord pops only where the chord's far end rises at most K height units per
# pixel above the popped entry (by their heights at the receiver offsets' ends), so that a
# chord to a thin spike pops nothing nearer (timing of a candidate; `--ends-hull` kernels).
ENDS_POPS = """    return has_f && f32(x - fx) * step_length <= MAX_REACH_CELLS
        && all((b - n) * f32(x - fx) <= (f - n) * f32(x - bx));"""
def chord_slope(k):
    return [(ENDS_POPS, ENDS_POPS.replace("&& all((b - n)", f"&& f.x + f.y - b.x - b.y <= {2 * k:.1f} * f32(bx - fx) * step_length * PIXEL_SIZE\n        && all((b - n)"))]
variants = {
    "base": [],
    "lazy_second": lazy_second,
    "fastdiv": fastdiv,
    "select_visit": select_visit,
    "walk2": walk_batched(2),
    "walk4": walk_batched(4),
    "walk8": walk_batched(8),
    "nopush": nopush,
    "nopush_nostore": nopush + nostore,
    "nopush_nostore_nofetch": nopush + nostore + nofetch,
    "nodigest": nodigest,
    "nodigest_nofetch": nodigest + nofetch,
    "nowalk": nowalk,
    "nowarm": nowarm,
    "vecwalk": vecwalk,
    "vecwalk2": vecwalk2,
    "raystart": [(RAY_START, RAY_START_VEC)],
    "nostore": nostore,
    "nofetch": nofetch,
    "noslope": noslope,
    "count": count,
    "ahead2": ahead2,
    "noahead": noahead,
    **{f"ahead{k}r": ahead(k) for k in (1, 2, 3, 4)},
    **push_cuts,
    "allpush": sum((push_cuts[n] for n in ("noset", "nocompact", "noslopepush", "noloop", "nodrop")), []),
    "wg32": wg(32),
    "wg128": wg(128),
    "wg256": wg(256),
    # Each step reads its part's record from the parts buffer (one cached load per field it
    # uses) instead of a copy kept in the walk: fewer live registers if the copy stays in them.
    "norec": [("    let rec = (*w).rec;", "    let rec = parts[(*w).part];")],
    # The push's pop loop keeps the entry its chord test loaded (slot top - 2) for the next
    # iteration, which loads slot top - 1 again otherwise (same results).
    "pop_carry": [(
        """        loop {
            if (top == bottom) { break; }
            below = stack_slot(state, top - 1u);
            var pops = entry_covered(below, o, drop, sample);
            if (HULL && !pops && top - 1u > bottom) {
                pops = entry_under_chord(below, stack_slot(state, top - 2u), o, sample);
            }""",
        """        var carried = false;
        var next = below;
        loop {
            if (top == bottom) { break; }
            if (carried) { below = next; } else { below = stack_slot(state, top - 1u); }
            var pops = entry_covered(below, o, drop, sample);
            carried = false;
            if (HULL && !pops && top - 1u > bottom) {
                next = stack_slot(state, top - 2u);
                carried = true;
                pops = entry_under_chord(below, next, o, sample);
            }""")],
    # The thread-scratch stride read once per thread into a private variable, rather than
    # from the params buffer at every stack access (a load a driver may not hoist past the
    # stack's own stores to another storage buffer).
    "stride_private": [
        ("fn scratch_index(thread: u32, k: u32) -> u32 {\n    return k * params.thread_count + thread;",
         "var<private> scratch_stride: u32;\nfn scratch_index(thread: u32, k: u32) -> u32 {\n    return k * scratch_stride + thread;"),
        ("    if (thread >= params.thread_count) {\n        return;\n    }\n",
         "    if (thread >= params.thread_count) {\n        return;\n    }\n    scratch_stride = params.thread_count;\n"),
    ],
    **{f"chordslope{k}": chord_slope(k) for k in (2, 8, 32)},
    "cap2": cap(2),
    "cap8": cap(8),
    "cap32": cap(32),
    "cap64": cap(64),
    "cap128": cap(128),
    "cap512": cap(512),
    "noinitcopy": noinitcopy,
    **{f"count_d{d}": count_direction(d) for d in range(16)},
    **{f"only_d{d}": only_direction(d) for d in range(16)},
}

# A lean `largest` sweep in place of the kernel's (timing and the line-point model's error
# only; 2-D SnapToGrid, storage stacks), the WGSL twin of cuda_twin/lean.cu without HYBRID or
# BLOCKS: each sample stands for the point of its ray's exact line in its column (its height
# interpolated along the minor axis towards the line), the receiver too (its own height where
# that neighbour is more than 3 units off); Timonen's hull on those heights, walked to the
# tangent; warm-ups from the reach, unaligned. `leanintegral`: the same line points for `integral`,
# with lean.cu's dominance stack and slope bounds. `leanfloor`: the loads and the store only.
# The lean sweeps' stack slot: one to a `vec4<u32>` (16 bytes); `LEAN_SLOT_PAIRS` packs two.
LEAN_SLOT = """fn lean_slot(s: ptr<function, LeanStack>, k: u32) -> vec2<f32> {
    return bitcast<vec2<f32>>(stack_entries[k * params.thread_count + (*s).thread].xy);
}
fn lean_set(s: ptr<function, LeanStack>, k: u32, e: vec2<f32>) {
    stack_entries[k * params.thread_count + (*s).thread] = vec4<u32>(bitcast<vec2<u32>>(e), 0u, 0u);
}"""
LEAN_FNS = """
struct LeanRay {
    major0: i32,
    dir: i32,
    minor0: i32,
    numer: i32,
    major: u32,
    minor_size: u32,
    major_size: u32,
    step_length: f32,
}
struct LeanSample {
    height: f32,
    own: f32,
    cell: u32,
    valid: bool,
}
fn lean_sample(r: LeanRay, t: i32) -> LeanSample {
    let kn = t * r.numer;
    let q = (kn + SNAP_Q / 2) >> SNAP_SHIFT;
    let res = f32(kn - SNAP_Q * q) / f32(SNAP_Q);
    let mj = r.major0 + r.dir * t;
    let mn = r.minor0 + q;
    if (u32(mn) >= r.minor_size || u32(mj) >= r.major_size) {
        return LeanSample(0.0, 0.0, NO_CELL, false);
    }
    let w = params.dims[0];
    var idx = u32(mj) * w + u32(mn);
    var stride = 1u;
    if (r.major == 0u) {
        if (COLUMN_PLANE) {
            idx = w * params.dims[1] + u32(mj) * params.dims[1] + u32(mn);
        } else {
            idx = u32(mn) * w + u32(mj);
            stride = w;
        }
    }
    let z = depth_at(idx);
    let nb = select(mn - 1, mn + 1, res > 0.0);
    var zn = z;
    if (u32(nb) < r.minor_size) {
        zn = depth_at(select(idx - stride, idx + stride, res > 0.0));
    }
    let h = -z;
    let hn = select(h, -zn, depth_valid(zn));
    let hl = h + abs(res) * (hn - h);
    return LeanSample(hl, select(h, hl, abs(hn - h) <= 3.0), idx, depth_valid(z));
}
struct LeanStack {
    thread: u32,
    bottom: u32,
    top: u32,
    hx: f32,
    hh: f32,
    hs: f32,
}
""" + LEAN_SLOT + """
fn lean_receive(s: ptr<function, LeanStack>, x: f32, hp: f32, sl: f32) -> f32 {
    if ((*s).top == (*s).bottom) {
        return 0.0;
    }
    var best = 0.0;
    var ex = (*s).hx;
    var eh = (*s).hh;
    var k = (*s).top - 1u;
    var prev = -2.0;
    loop {
        let d = (x - ex) * sl;
        if (d > MAX_DISTANCE) { break; }
        let rise = eh - hp;
        let sn = rise * inverseSqrt(rise * rise + d * d);
        if (sn < prev) { break; }
        let wt = FALLOFF_R / (FALLOFF_R + d * d);
        if (wt <= best) { break; }
        best = max(best, sn * wt);
        prev = sn;
        if (k == (*s).bottom) { break; }
        k -= 1u;
        let e = lean_slot(s, k);
        ex = e.x;
        eh = e.y;
    }
    return best;
}
fn lean_drop_far(s: ptr<function, LeanStack>, x: f32, sl: f32) {
    loop {
        if ((*s).bottom == (*s).top) { break; }
        var fx = (*s).hx;
        if ((*s).bottom + 1u != (*s).top) { fx = lean_slot(s, (*s).bottom).x; }
        if ((x - fx) * sl <= MEMORY_CELLS) { break; }
        (*s).bottom += 1u;
    }
}
fn lean_receive_integral(s: ptr<function, LeanStack>, x: f32, hp: f32, sl: f32) -> f32 {
    if ((*s).top == (*s).bottom) {
        return 0.0;
    }
    var best = 0.0;
    var star = 0.0;
    var ex = (*s).hx;
    var eh = (*s).hh;
    var es = (*s).hs;
    var k = (*s).top - 1u;
    loop {
        let d = (x - ex) * sl;
        if (d > MAX_DISTANCE) { break; }
        let rise = eh - hp;
        let dsq = d * d;
        let sn = rise * inverseSqrt(rise * rise + dsq);
        best += max(sn - star, 0.0) * (FALLOFF_R / (FALLOFF_R + dsq));
        star = max(star, sn);
        let far_rise = rise + es * max(MAX_DISTANCE - d, 0.0) / sl;
        let bound = max(sn, far_rise * inverseSqrt(far_rise * far_rise + MAX_DISTANCE * MAX_DISTANCE));
        if (es == NO_SLOPE || bound <= star + SKIP_BELOW) { break; }
        if (k == (*s).bottom) { break; }
        k -= 1u;
        let e = lean_slot(s, k);
        ex = e.x;
        eh = e.y;
        es = stack_slopes[k * params.thread_count + (*s).thread];
    }
    return best;
}
fn lean_push_integral(s: ptr<function, LeanStack>, x: f32, h: f32, sl: f32) {
    lean_drop_far(s, x, sl);
    let bottom = (*s).bottom;
    var top = (*s).top;
    var bx = (*s).hx;
    var bh = (*s).hh;
    var bs = (*s).hs;
    var popping = top != bottom;
    var head_live = popping;
    loop {
        if (!popping) { break; }
        popping = bh <= h;
        if (popping) {
            top -= 1u;
            head_live = false;
            if (top == bottom) { break; }
            let f = lean_slot(s, top - 1u);
            bx = f.x;
            bh = f.y;
            bs = stack_slopes[(top - 1u) * params.thread_count + (*s).thread];
        }
    }
    if (top == bottom) {
        top = 0u;
        (*s).bottom = 0u;
    } else if (head_live) {
        lean_set(s, top - 1u, vec2<f32>(bx, bh));
        stack_slopes[(top - 1u) * params.thread_count + (*s).thread] = bs;
    }
    if (top == STACK_CAPACITY) {
        for (var k = (*s).bottom; k < top; k++) {
            lean_set(s, k - (*s).bottom, lean_slot(s, k));
            stack_slopes[(k - (*s).bottom) * params.thread_count + (*s).thread] = stack_slopes[k * params.thread_count + (*s).thread];
        }
        top -= (*s).bottom;
        (*s).bottom = 0u;
    }
    var slope = NO_SLOPE;
    if (top > (*s).bottom) { slope = max((bh - h) / (x - bx), bs); }
    (*s).hx = x;
    (*s).hh = h;
    (*s).hs = slope;
    (*s).top = top + 1u;
}
fn lean_push(s: ptr<function, LeanStack>, x: f32, h: f32, sl: f32) {
    lean_drop_far(s, x, sl);
    let bottom = (*s).bottom;
    var top = (*s).top;
    var bx = (*s).hx;
    var bh = (*s).hh;
    var popping = top != bottom;
    var head_live = popping;
    loop {
        if (!popping) { break; }
        var pops = bh <= h;
        let has_f = top - 1u > bottom;
        var f = vec2<f32>(0.0);
        if (has_f) { f = lean_slot(s, top - 2u); }
        if (!pops && has_f) {
            pops = (bh - h) * (x - f.x) <= (f.y - h) * (x - bx);
        }
        popping = pops;
        if (popping) {
            top -= 1u;
            head_live = false;
            if (top == bottom) { break; }
            bx = f.x;
            bh = f.y;
        }
    }
    if (top == bottom) {
        top = 0u;
        (*s).bottom = 0u;
    } else if (head_live) {
        lean_set(s, top - 1u, vec2<f32>(bx, bh));
    }
    if (top == STACK_CAPACITY) {
        for (var k = (*s).bottom; k < top; k++) {
            lean_set(s, k - (*s).bottom, lean_slot(s, k));
        }
        top -= (*s).bottom;
        (*s).bottom = 0u;
    }
    (*s).hx = x;
    (*s).hh = h;
    (*s).top = top + 1u;
}
"""
LEAN_BODY = """    let p = find_part(thread);
    let P = parts[p];
    let local = thread - P.segment_base;
    let rr = rays[P.ray_base + local % P.ray_count];
    let length = i32(P.segment_steps);
    let start = P.segment_origin + i32((local / P.ray_count) * u32(length)) - rr.first_step;
    let stop = start + length;
    if (stop <= 0 || start >= i32(rr.steps)) {
        return;
    }
    let first = u32(max(start, 0));
    let end = min(rr.steps, u32(stop));
    let fwd = P.forward == 1u;
    var r: LeanRay;
    r.major = P.major;
    let a = 1u - r.major;
    r.dir = select(-1, 1, fwd);
    r.major0 = P.box_lo[r.major] + select(P.box_size[r.major] - 1, 0, fwd);
    let coord = P.lattice_min[0] + i32(rr.lattice_cell % P.lattice_dims[0]);
    r.minor0 = P.box_lo[a] + P.spacing * coord;
    r.numer = P.numer[a];
    r.minor_size = params.dims[a];
    r.major_size = params.dims[r.major];
    r.step_length = P.step_length;
    let sl = P.step_length;
    var s = LeanStack(thread, 0u, 0u, 0.0, 0.0, NO_SLOPE);
    let warm = u32(ceil(MEMORY_CELLS / sl));
    var j = first - min(first, warm);
    var cur = lean_sample(r, rr.first_step + i32(j));
    for (; j < first; j++) {
        let next = lean_sample(r, rr.first_step + i32(j) + 1);
        if (cur.valid) { PUSH_WARM }
        cur = next;
    }
    for (; j < end; j++) {
        let next = lean_sample(r, rr.first_step + i32(min(j + 1u, end - 1u)));
        if (cur.valid) {
            RECEIVE
        }
        cur = next;
    }
}
"""
def lean(src, floor, suffix=""):
    i = src.index("    let p = find_part(thread);\n    let local = thread - parts[p].segment_base;")
    j = src.index("    report_loop_cut();\n}\n", i) + len("    report_loop_cut();\n}\n")
    body = LEAN_BODY
    if floor:
        body = body.replace("PUSH_WARM", "").replace("RECEIVE", "atomicAdd(&output[cur.cell], cur.own * 1e-9);")
    else:
        body = body.replace("PUSH_WARM", f"lean_push{suffix}(&s, f32(j), cur.height, sl);").replace(
            "RECEIVE", f"atomicAdd(&output[cur.cell], lean_receive{suffix}(&s, f32(j), cur.own, sl));\n            lean_push{suffix}(&s, f32(j), cur.height, sl);")
    out = src[:i] + body + src[j:]
    return out.replace("@compute @workgroup_size(WORKGROUP_SIZE)\nfn sweep(", LEAN_FNS + "@compute @workgroup_size(WORKGROUP_SIZE)\nfn sweep(", 1)
# `leanintegral` / `leanpoints` with two stack slots to a `vec4<u32>` (8 bytes a slot, as
# lean.cu's float2, against 16): whether the slot's width is part of the lean WGSL's gap to CUDA.
LEAN_SLOT_PAIRS = """fn lean_slot(s: ptr<function, LeanStack>, k: u32) -> vec2<f32> {
    let v = stack_entries[(k >> 1u) * params.thread_count + (*s).thread];
    return bitcast<vec2<f32>>(select(v.xy, v.zw, (k & 1u) == 1u));
}
fn lean_set(s: ptr<function, LeanStack>, k: u32, e: vec2<f32>) {
    let i = (k >> 1u) * params.thread_count + (*s).thread;
    let b = bitcast<vec2<u32>>(e);
    if ((k & 1u) == 0u) {
        stack_entries[i].x = b.x;
        stack_entries[i].y = b.y;
    } else {
        stack_entries[i].z = b.x;
        stack_entries[i].w = b.y;
    }
}"""
def lean_pairs(src, suffix):
    out = lean(src, False, suffix)
    if out.count(LEAN_SLOT) != 1:
        raise ValueError("lean_slot / lean_set not found")
    return out.replace(LEAN_SLOT, LEAN_SLOT_PAIRS)
functions = {
    "private_stack": private_stack,
    "vecwalk2_private": lambda src: private_stack(rep(src, vecwalk2)),
    "noinitcopy_private": lambda src: private_stack(rep(src, noinitcopy)),
    "wgstack32": lambda src: wgstack(src, 32),
    "wgstack64_wg32": lambda src: wgstack(src, 64, 32),
    "wgstack32_noinitcopy": lambda src: wgstack(rep(src, noinitcopy), 32),
    "peel": peel,
    "peel_push": lambda src: peel(rep(src, peelpush)),
    "push_peel": lambda src: rep(src, peelpush),
    "peel_all": lambda src: peel(rep(src, peelpush + farguard)),
    "linehull": linehull,
    "linehull_peeled": linehull_peeled,
    "linehull_free": linehull_free,
    "leanpoints": lambda src: lean(src, False),
    "leanfloor": lambda src: lean(src, True),
    "leanintegral": lambda src: lean(src, False, "_integral"),
    "leanpoints_pairs": lambda src: lean_pairs(src, ""),
    "leanintegral_pairs": lambda src: lean_pairs(src, "_integral"),
}
names = sys.argv[3:] or list(variants) + list(functions)
for name in names:
    try:
        # `a+b+...`: the replacements of list variants a, b, ... together.
        text = functions[name](src) if name in functions else rep(src, sum((variants[n] for n in name.split("+")), []))
    except (SystemExit, ValueError) as e:
        print(f"variant {name}: {e}", file=sys.stderr)
        continue
    open(f"{out_dir}/{name}.wgsl", "w").write(text)
    print(name)
