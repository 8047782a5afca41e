// A piece of the inpainting sweep kernel (src/apps/inpaint/sweep.rs assembles it): the
// accumulator's helpers.
fn hit_colour(hit: u32) -> vec4<f32> {
    return colours_at(hit);
}

fn hit_distance(cell: u32, hit: u32) -> f32 {
    let dx = f32(i32(hit % REGION_WIDTH) - i32(cell % REGION_WIDTH));
    let dy = f32(i32(hit / REGION_WIDTH) - i32(cell / REGION_WIDTH));
    return sqrt(dx * dx + dy * dy);
}

fn add_line(state: ptr<function, InpaintState>, behind: u32, ahead: u32) {
    if (behind == NO_HIT && ahead == NO_HIT) {
        return;
    }
    var c: vec4<f32>;
    if (behind == NO_HIT) {
        c = hit_colour(ahead);
    } else if (ahead == NO_HIT) {
        c = hit_colour(behind);
    } else {
        let t = hit_distance((*state).cell, behind);
        let u = hit_distance((*state).cell, ahead);
        c = (u * hit_colour(behind) + t * hit_colour(ahead)) / (t + u);
    }
    (*state).sum += c;
    (*state).weight += 1.0;
}

// Adds the last known pixel that `direction`'s ray carried to the cell (`data`, NO_HIT for
// none): with WEIGHT 2 (`two-sided`, Gordon-Wixom) the two opposite directions of a line are
// paired, the even one held pending until its odd partner arrives, and the pair adds the
// interpolation of its two hits; else the hit's colour, weighted by 1 (WEIGHT 0, `uniform`) or
// by its inverse distance (WEIGHT 1, `inverse`).
fn hit_mean_add(state: ptr<function, InpaintState>, data: u32, direction: u32) {
    if (WEIGHT == 2u) {
        if ((direction & 1u) == 0u) {
            (*state).pending = data;
            (*state).pending_direction = direction;
            return;
        }
        var behind = NO_HIT;
        if ((*state).pending_direction == direction - 1u) { behind = (*state).pending; }
        (*state).pending_direction = NO_HIT;
        add_line(state, behind, data);
        return;
    }
    if (data == NO_HIT) { return; }
    var w = 1.0;
    if (WEIGHT == 1u) { w = 1.0 / hit_distance((*state).cell, data); }
    (*state).sum += w * hit_colour(data);
    (*state).weight += w;
}

// The cell's colour: its own where known, else the weighted mean of what its rays carried,
// NaN where none carried anything.
fn hit_mean_finish(state: InpaintState, cell: u32) -> vec4<f32> {
    if (is_known(cell)) { return hit_colour(cell); }
    if (state.weight > 0.0) { return state.sum / state.weight; }
    return vec4<f32>(bitcast<f32>(0x7fc00000u));
}
