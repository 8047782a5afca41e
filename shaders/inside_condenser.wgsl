// A piece of the inside-outside sweep kernel (src/apps/inside/sweep.rs assembles it): the
// next-hit condenser of thesis alg. 15 over each ray's straight sub-lines.

// The state at a ray's start: its direction's step and sub-line mask, from `sweep_frames`.
fn line_votes_init(state: ptr<function, CondenserState>, ray: RayInfo) {
    let frame = sweep_frames[1u + ray.direction];
    (*state).dir = frame.xyz;
    (*state).line_mask = bitcast<u32>(frame.w) - 1u;
}

// The digest of `sample`: on the first sample of a sub-line, its first hit from T_START; then
// every hit before the sample is crossed (its component bit flipped, or with TRUST_NORMALS set
// or cleared by its facing), and the sample's vote is the state's (inside where any bit is
// set), or none where the sub-line's next hit contradicts it.
fn line_votes_digest(state: ptr<function, CondenserState>, sample: Sample) {
    let dir = (*state).dir;
    let r = sample.step & (*state).line_mask & (MAX_LINES - 1u);
    let t_here = f32(sample.step - r);
    if (sample.step <= (*state).line_mask) {
        let pos = sample.position + sweep_frames[0].xyz;
        let h = next_hit(ray_frame(pos, dir), T_START, NO_HIT);
        (*state).line[r] = vec4<f32>(pos, h.t);
        (*state).next[r] = h.id;
        (*state).bits[r] = 0u;
        (*state).votes[r] = select(1u, select(0u, 1u, segment_agrees(0u, h.id, dir)), TRUST_NORMALS);
    }
    if ((*state).line[r].w < t_here) {
        let f = ray_frame((*state).line[r].xyz, dir);
        loop {
            let t = (*state).line[r].w;
            if (!(t < t_here)) {
                break;
            }
            let id = (*state).next[r];
            let bit = hit_bit(id);
            var bits = (*state).bits[r] ^ bit;
            if (TRUST_NORMALS) {
                bits = select((*state).bits[r] & ~bit, (*state).bits[r] | bit, hit_enters(id, dir));
            }
            let h = next_hit(f, t, id);
            (*state).line[r].w = h.t;
            (*state).next[r] = h.id;
            (*state).bits[r] = bits;
            (*state).votes[r] = select(1u, select(0u, 1u, segment_agrees(bits, h.id, dir)), TRUST_NORMALS);
        }
    }
    (*state).vote = select(0u, select(VOTE_OUTSIDE, VOTE_INSIDE, (*state).bits[r] != 0u), (*state).votes[r] != 0u);
}
