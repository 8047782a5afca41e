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
