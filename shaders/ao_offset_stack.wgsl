// A piece of the AO sweep kernel (src/apps/ao/sweep.rs assembles it): the push and the walk of
// the dominance stack and of the offset hull.
// Pushes the occluder of `sample` (geometry; `depths` its `occluder_depths`) onto the stack:
// pops every entry that is no higher for any receiver, by the tangent margin (it can never
// occlude a later pixel), and where the stack is the hull (HULL: `largest` without normals)
// every entry under the chord from the new one to the entry below it (`entry_under_chord`),
// moves the live entries down to slot 0 when the last slot is taken, dropping the farthest if
// every slot is live. Each entry also keeps `slope`, a bound on the
// rise per ray step of `upper_height` from it to any entry below it: the larger of the rise to
// the entry just below and that entry's bound (a rise over two spans is at most the larger of
// their rises). The top entry is `head` (and `head_slope`), not its slot: it is written to the
// slot only when a newer entry covers it, so that a push that pops the top (flat ground) and
// the walk's first visit touch no stack memory. The entry below it is also kept in the state
// (`second`): it is the one the pops stop at, so the push knows it without a load, and the
// next sample's walk and push start from two entries in registers.
fn stack_push(state: ptr<function, CondenserState>, sample: Sample, depths: vec3<f32>) {
    let o = spanned(occluder_at(sample, depths));
    let head = live_head(state);
    let second = live_second(state);
    let drop = tangent_drop(state);
    let old_top = (*state).top;
    var top = old_top;
    var bottom = (*state).bottom;
    // The entry at slot top - 1, which stays below the new one once the pops end with
    // top > bottom. The head and the slot below it are tested side by side, before either
    // pop is decided, so that a GPU waits on one chain of latencies for both; only a third
    // pop on takes the loop.
    var below = LiveEntry(StackEntry(vec4<u32>(0u), NO_SLOPE), Spanned(Occluder(0.0, 0.0, 0.0, 0.0), 0.0, 0.0));
    let live = top - bottom;
    var head_pops = entry_covered(head, o, drop, sample);
    let second_covered = entry_covered(second, o, drop, sample);
    if (HULL && !head_pops && live >= 2u) {
        head_pops = entry_under_chord(head, second, o, sample);
    }
    var popping = top != bottom;
    if (popping) {
        below = head;
        popping = head_pops;
        if (popping) { top -= 1u; }
    }
    if (popping && top != bottom) {
        below = second;
        popping = second_covered;
        if (HULL && !popping && live >= 3u) {
            popping = entry_under_chord(second, live_slot(state, top - 2u), o, sample);
        }
        if (popping) { top -= 1u; }
    } else {
        popping = false;
    }
    if (popping) {
        loop {
            if (top == bottom) { break; }
            below = live_slot(state, top - 1u);
            var pops = entry_covered(below, o, drop, sample);
            if (HULL && !pops && top - 1u > bottom) {
                pops = entry_under_chord(below, live_slot(state, top - 2u), o, sample);
            }
            if (!pops) { break; }
            top -= 1u;
        }
    }
    if (top == bottom) {
        top = 0u;
        bottom = 0u;
        (*state).far_step = sample.step;
    } else if (top == old_top) {
        stack_set(state, top - 1u, below.e);
    }
    if (top == STACK_CAPACITY) {
        top = stack_moved_down(state, bottom, top);
        bottom = 0u;
    }
    var slope = NO_SLOPE;
    if (top > bottom) {
        let rise = upper_height(below.s) - upper_height(o);
        slope = max(rise / f32(sample.step - entry_step(below.e.entry.w)), below.e.slope);
    }
    (*state).head = vec4<u32>(bitcast<u32>(o.o.h), bitcast<u32>(o.o.fwd), bitcast<u32>(o.o.bwd),
                              pack_entry(sample.step, o.o.res));
    (*state).head_slope = slope;
    (*state).head_lo = o.lo;
    (*state).head_hi = o.hi;
    (*state).second = below.e.entry;
    (*state).second_slope = below.e.slope;
    (*state).second_lo = below.s.lo;
    (*state).second_hi = below.s.hi;
    (*state).top = top + 1u;
    (*state).bottom = bottom;
}

// The obscurance of the receiver of `sample` (geometry, depth `z`) along its azimuth: the walk
// of the stack from the head outwards, each entry at the receiver's own line offset, until
// `visit_stops`. The head and the slot below it (both in registers) are visited side by side:
// their elevations are computed before either is added, so that a GPU waits on one chain of
// latencies for both. Only a third visit on reads the stack's array.
fn stack_walk(state: ptr<function, CondenserState>, sample: Sample, z: f32) -> f32 {
    let hp = -z;
    let rho = line_offset_of(sample);
    let step_world = sample.step_length * receiver_pixel_size(z);
    let step_world_sq = step_world * step_world;
    let sin_t = tangent_sin(sample);
    var sin_star = sin_t;
    var occlusion = 0.0;
    let top = (*state).top;
    let live = top - (*state).bottom;
    let head_visit = walk_visit(live_head(state), sample.step, step_world, step_world_sq, hp, rho);
    let second_visit = walk_visit(live_second(state), sample.step, step_world, step_world_sq, hp, rho);
    var walking = live >= 1u;
    if (walking) {
        walking = !visit_stops(head_visit, sin_t, &sin_star, &occlusion);
    }
    if (walking && live >= 2u) {
        walking = !visit_stops(second_visit, sin_t, &sin_star, &occlusion);
    } else {
        walking = false;
    }
    // From the third visit on, the walk reads the stack's slots four at a time (clamped to the
    // bottom one, WALK_SLOTS in sweep.rs): their loads are issued together before any of them
    // is visited, so that a long walk waits on one memory latency per four entries, not per
    // entry.
    if (walking) {
        let bottom = (*state).bottom;
        var slot = top - 2u;
        loop {
            if (slot <= bottom) { break; }
            let s = slot - 1u;
            let e0 = live_slot(state, s);
            let e1 = live_slot(state, max(s, bottom + 1u) - 1u);
            let e2 = live_slot(state, max(s, bottom + 2u) - 2u);
            let e3 = live_slot(state, max(s, bottom + 3u) - 3u);
            if (visit_stops(walk_visit(e0, sample.step, step_world, step_world_sq, hp, rho), sin_t, &sin_star,
                            &occlusion) || s == bottom) { break; }
            if (visit_stops(walk_visit(e1, sample.step, step_world, step_world_sq, hp, rho), sin_t, &sin_star,
                            &occlusion) || s == bottom + 1u) { break; }
            if (visit_stops(walk_visit(e2, sample.step, step_world, step_world_sq, hp, rho), sin_t, &sin_star,
                            &occlusion) || s == bottom + 2u) { break; }
            if (visit_stops(walk_visit(e3, sample.step, step_world, step_world_sq, hp, rho), sin_t, &sin_star,
                            &occlusion)) { break; }
            slot = s - 3u;
        }
    }
    return occlusion;
}
