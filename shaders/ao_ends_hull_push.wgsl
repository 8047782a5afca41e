// A piece of the AO sweep kernel (src/apps/ao/sweep.rs assembles it): the push of the ends hull.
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
