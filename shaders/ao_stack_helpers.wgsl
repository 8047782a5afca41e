// A piece of the AO sweep kernel (src/apps/ao/sweep.rs assembles it): the stack walk's and push's
// shared helpers.
// The slope bound of an entry with nothing below it.
const NO_SLOPE: f32 = -3.4e38;
// The integral's walk stops where no farther entry can raise sin(phi*) by more than this: the
// skipped occluders add at most this much obscurance per azimuth.
const SKIP_BELOW: f32 = 1e-6;

// Whether the sample's ray runs nearer the x axis than the y axis, so that neighbouring rays
// (a warp's lanes at one step) are neighbouring rows: it reads depth from, and stores into,
// the column-major plane, where those are neighbouring words.
fn reads_columns(sample: Sample) -> bool {
    return sample.major == 0u;
}

// The index of the sample's cell (not NO_CELL) in the planes of the depth binding and of
// the direct-mode output: the row-major index in plane 0, or with COLUMN_PLANE the
// column-major one in plane 1 for a part that reads columns.
fn lane_index(sample: Sample) -> u32 {
    if (COLUMN_PLANE && reads_columns(sample)) {
        return column_plane_index(u32(sample.position.x), u32(sample.position.y));
    }
    return sample.cell;
}

// The index of pixel (x, y) in the column-major plane (plane 1) of the depth binding and of
// the direct-mode output.
fn column_plane_index(x: u32, y: u32) -> u32 {
    return params.dims[0] * params.dims[1] + x * params.dims[1] + y;
}

fn depth_valid(z: f32) -> bool {
    return (bitcast<u32>(z) & 0x7f800000u) != 0x7f800000u && z >= INVALID_BELOW;
}

// World units per pixel for a receiver at depth z: PIXEL_SIZE (orthographic) or z / FOCAL
// (pinhole).
fn receiver_pixel_size(z: f32) -> f32 {
    if (FOCAL > 0.0) {
        return z / FOCAL;
    }
    return PIXEL_SIZE;
}

// The sine of the elevation of a rise over a horizontal run whose square is `run_sq` (> 0),
// without a division; the rise is clamped to +-1e15 so that its square stays finite (the
// NO_SLOPE bound then gives -1).
fn elevation_sin(rise: f32, run_sq: f32) -> f32 {
    let r = clamp(rise, -1e15, 1e15);
    return r * inverseSqrt(r * r + run_sq);
}

fn falloff_weight(d: f32) -> f32 {
    if (FALLOFF_R <= 0.0) {
        return 1.0;
    }
    return FALLOFF_R / (FALLOFF_R + d * d);
}

// Moves the live entries `bottom..top` of a full stack down to slot 0, dropping the farthest
// if every slot is live, and returns the new top (the bottom is then 0, `far_step` its step).
fn stack_moved_down(state: ptr<function, CondenserState>, bottom: u32, top: u32) -> u32 {
    let first = select(bottom, 1u, bottom == 0u);
    for (var k = first; k < top; k++) {
        stack_set(state, k - first, stack_slot(state, k));
    }
    (*state).far_step = entry_step(stack_slot(state, 0u).entry.w);
    return top - first;
}

// A stack entry and its slope bound.
struct StackEntry {
    entry: vec4<u32>,
    slope: f32,
}

// The entry below the head, which the state keeps as it keeps the head (stale where the stack
// holds fewer than two entries, where it is not used).
fn stack_second(state: ptr<function, CondenserState>) -> StackEntry {
    return StackEntry((*state).second, (*state).second_slope);
}

// A stack entry with its occluder spanned (`spanned`): the head's and the second's come from
// the state, a slot's from its entry.
struct LiveEntry {
    e: StackEntry,
    s: Spanned,
}

fn live_head(state: ptr<function, CondenserState>) -> LiveEntry {
    let head = (*state).head;
    return LiveEntry(StackEntry(head, (*state).head_slope),
                     Spanned(entry_occluder(head), (*state).head_lo, (*state).head_hi));
}

fn live_second(state: ptr<function, CondenserState>) -> LiveEntry {
    let second = (*state).second;
    return LiveEntry(StackEntry(second, (*state).second_slope),
                     Spanned(entry_occluder(second), (*state).second_lo, (*state).second_hi));
}

fn live_slot(state: ptr<function, CondenserState>, slot: u32) -> LiveEntry {
    let e = stack_slot(state, slot);
    return LiveEntry(e, spanned(entry_occluder(e.entry)));
}

// The live entry in slot `slot` (below `top`): the head for the top one, the state's copy of
// the second for the one below it, else the slot itself.
fn stack_entry(state: ptr<function, CondenserState>, slot: u32) -> StackEntry {
    if (slot + 1u == (*state).top) {
        return StackEntry((*state).head, (*state).head_slope);
    }
    if (slot + 2u == (*state).top) {
        return stack_second(state);
    }
    return stack_slot(state, slot);
}

// The occluder of a stack entry.
fn entry_occluder(e: vec4<u32>) -> Occluder {
    return Occluder(bitcast<f32>(e.x), bitcast<f32>(e.y), bitcast<f32>(e.z), entry_offset(e.w));
}

// Whether the occluder of entry `x`, lowered by the tangent margin `drop` per pixel of
// distance to `sample`, is nowhere higher than `o`: it can never occlude a later pixel.
fn entry_covered(x: LiveEntry, o: Spanned, drop: f32, sample: Sample) -> bool {
    var older = x.s;
    if (drop != 0.0) {
        var lifted = older.o;
        lifted.h += drop * f32(sample.step - entry_step(x.e.entry.w)) * sample.step_length;
        older = spanned(lifted);
    }
    return dominated_by(older, o);
}

// Whether the hull pops entry `x` for the new occluder `o` of `sample`: `x` lies on or under
// the chord from `o` to the entry `b` below it for every receiver offset, `b` in the same block
// of HULL_BLOCK_STEPS ray steps as `x` and within the reach of `sample` (Timonen's hull, see
// the module's doc in src/apps/ao/sweep.rs).
fn entry_under_chord(x: LiveEntry, b: LiveEntry, o: Spanned, sample: Sample) -> bool {
    let step_x = entry_step(x.e.entry.w);
    let step_b = entry_step(b.e.entry.w);
    if (step_x / HULL_BLOCK_STEPS != step_b / HULL_BLOCK_STEPS
        || f32(sample.step - step_b) * sample.step_length > MAX_REACH_CELLS) {
        return false;
    }
    return under_chord(x.s, o, b.s, f32(sample.step - step_x), f32(sample.step - step_b));
}

// What the walk needs of one stack entry for a receiver at height `hp` and line offset `rho`
// (`step_world` world units per ray step): its distance `d`, elevation sine `sin_phi`, and
// `bound`, the largest elevation sine of it or any farther entry (the larger of its highest
// point's and its `slope` bound's at the reach's end).
struct WalkVisit {
    d: f32,
    sin_phi: f32,
    bound: f32,
}

fn walk_visit(live: LiveEntry, step: u32, step_world: f32, step_world_sq: f32, hp: f32, rho: f32) -> WalkVisit {
    let d = f32(step - entry_step(live.e.entry.w)) * step_world;
    let d_sq = d * d;
    let sin_phi = elevation_sin(occluder_height(live.s.o, rho) - hp, d_sq);
    // A farther entry k steps on is at most k * slope higher than this one's highest point and
    // lies within the reach, so its elevation is at most the larger of this entry's and that
    // of the rise at the reach's end (the elevation is monotone in k); without a finite reach,
    // the slope's own elevation.
    let upper = upper_height(live.s) - hp;
    let reach = min(MAX_DISTANCE, 1e15);
    let slope = live.e.slope;
    let far = select(elevation_sin(slope, step_world_sq),
                     elevation_sin(upper + slope * (max(reach - d, 0.0) / step_world), reach * reach),
                     MAX_DISTANCE < 1e15);
    let bound = max(elevation_sin(upper, d_sq), far);
    return WalkVisit(d, sin_phi, bound);
}

// Adds visit `v` to the receiver's `occlusion` (the integral's `sin_star` is the highest
// elevation sine met so far; `sin_t` the tangent's) and says whether the walk stops: beyond
// the reach, or where no farther entry can add (for the integral, up to SKIP_BELOW in sine).
// Both estimators add by `max` rather than by a branch (a visit that adds nothing adds 0), so
// that a warp's lanes do not part ways at every visit; on an H200 this took `integral` from
// 1.51-1.55 to 1.49 ms at 1080p with 16 directions, same results.
fn visit_stops(v: WalkVisit, sin_t: f32, sin_star: ptr<function, f32>, occlusion: ptr<function, f32>) -> bool {
    if (v.d > MAX_DISTANCE) {
        return true;
    }
    if (ESTIMATOR == 0u) {
        *occlusion += max(v.sin_phi - *sin_star, 0.0) * falloff_weight(v.d);
        *sin_star = max(*sin_star, v.sin_phi);
        return v.bound <= *sin_star + SKIP_BELOW;
    }
    if (ESTIMATOR == 1u) {
        // The largest occluder: farther entries weigh less and sin(phi) <= 1, so once the
        // weight cannot beat it, none does (and this visit's candidate, at most that bound,
        // leaves the occlusion as it is).
        let w = falloff_weight(v.d);
        let spent = (1.0 - sin_t) * w <= *occlusion;
        *occlusion = max(*occlusion, max(v.sin_phi - sin_t, 0.0) * w);
        return spent || (v.bound - sin_t) * w <= *occlusion;
    }
    *occlusion = max(*occlusion, v.sin_phi);
    return v.bound <= *occlusion;
}


// Drops the far end beyond every receiver's reach (the nearest receiver's, in pinhole mode) for
// good: each entry once, so O(1) per sample over the ray. `far_step` is the ray step of the
// bottom entry, so that a step that drops nothing reads no entry, and the loop is entered only
// where that entry is out of reach, so that a common step runs none (naga bounds every loop
// with a counter).
fn drop_far_end(state: ptr<function, CondenserState>, sample: Sample) {
    if ((*state).bottom != (*state).top
        && f32(sample.step - (*state).far_step) * sample.step_length > MAX_REACH_CELLS) {
        loop {
            if ((*state).bottom == (*state).top) { break; }
            if (f32(sample.step - (*state).far_step) * sample.step_length <= MAX_REACH_CELLS) { break; }
            (*state).bottom += 1u;
            if ((*state).bottom < (*state).top) {
                (*state).far_step = entry_step(stack_entry(state, (*state).bottom).entry.w);
            }
        }
    }
}
