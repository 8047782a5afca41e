// A piece of the AO sweep kernel (src/apps/ao/sweep.rs assembles it): the push and the walk of the
// ends hull.
// A stack entry's occluder's heights at the receiver offsets -1/2 and 1/2.
fn end_heights(e: vec4<u32>) -> vec2<f32> {
    let o = entry_occluder(e);
    return vec2<f32>(occluder_height(o, -0.5), occluder_height(o, 0.5));
}

// Whether the entry at step bx (end heights b) pops for the new occluder at step x (end
// heights n), with the entry at step fx (end heights f) below it where `has_f`.
fn ends_hull_pops(bx: u32, b: vec2<f32>, fx: u32, f: vec2<f32>, has_f: bool, x: u32, n: vec2<f32>,
                  step_length: f32) -> bool {
    if (all(b <= n)) {
        return true;
    }
    return has_f && f32(x - fx) * step_length <= MAX_REACH_CELLS
        && all((b - n) * f32(x - fx) <= (f - n) * f32(x - bx));
}

// Pushes the occluder of `sample` (geometry; `depths` its `occluder_depths`) onto the ends hull:
// every entry is tested by its heights at the two ends of the receivers' offsets, -1/2 and 1/2
// (`end_heights`), alone. The entry below the new one pops where it is no higher at both, or
// where it lies on or under the chord from the new one to the entry below it (that one within
// the new sample's reach) at both. The head's test reads the state's `second`, not a slot, so a
// push that pops at most the head (flat ground, a convex slope) touches no stack memory but the
// head's own slot; only a second pop on enters the loop. No slope bounds: the walk stops at the
// tangent instead.
fn stack_push(state: ptr<function, CondenserState>, sample: Sample, depths: vec3<f32>) {
    let o = occluder_at(sample, depths);
    let h = vec2<f32>(occluder_height(o, -0.5), occluder_height(o, 0.5));
    let x = sample.step;
    let old_top = (*state).top;
    var top = old_top;
    var bottom = (*state).bottom;
    // The entry that stays below the new one once the pops end with top > bottom.
    var b = (*state).head;
    var bx = entry_step(b.w);
    var bh = end_heights(b);
    var popping = false;
    if (top != bottom) {
        let f = (*state).second;
        let fx = entry_step(f.w);
        let fh = end_heights(f);
        if (ends_hull_pops(bx, bh, fx, fh, top - 1u > bottom, x, h, sample.step_length)) {
            top -= 1u;
            popping = top != bottom;
            b = f;
            bx = fx;
            bh = fh;
        }
    }
    loop {
        if (!popping) { break; }
        let has_f = top - 1u > bottom;
        var f = b;
        if (has_f) { f = stack_slot(state, top - 2u).entry; }
        let fx = entry_step(f.w);
        let fh = end_heights(f);
        if (!ends_hull_pops(bx, bh, fx, fh, has_f, x, h, sample.step_length)) { break; }
        top -= 1u;
        popping = top != bottom;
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
        top = stack_moved_down(state, bottom, top);
        bottom = 0u;
    }
    (*state).head = vec4<u32>(bitcast<u32>(o.h), bitcast<u32>(o.fwd), bitcast<u32>(o.bwd), pack_entry(x, o.res));
    (*state).second = b;
    (*state).top = top + 1u;
    (*state).bottom = bottom;
}

// The obscurance of the receiver of `sample` (geometry, depth `z`) along its azimuth: the walk
// of the ends hull from the head outwards, each entry at the receiver's own line offset, until
// the reach ends, the elevation falls (past the tangent every farther hull entry is lower and,
// being farther, weighs less) or the weight cannot beat the best (no elevation sine exceeds
// 1). The head's visit reads the state only; the loop starts at the second entry, also in the
// state.
fn stack_walk(state: ptr<function, CondenserState>, sample: Sample, z: f32) -> f32 {
    let hp = -z;
    let rho = line_offset_of(sample);
    let step_world = sample.step_length * receiver_pixel_size(z);
    var occlusion = 0.0;
    var prev = -2.0;
    let top = (*state).top;
    let bottom = (*state).bottom;
    var walking = top != bottom;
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
            e = stack_slot(state, k).entry;
        }
    }
    return occlusion;
}
