// A piece of the AO sweep kernel (src/apps/ao/sweep.rs assembles it) with a normal map: the
// receivers' tangents, the scan and the two sweeps' split (src/apps/ao/normals.rs).
// Sine of the receiver's tangent elevation along its azimuth.
fn tangent_sin(sample: Sample) -> f32 {
    let n = normal_at(sample.cell);
    let u = normal_azimuth[sample.direction].xy;
    let nz = sqrt(max(1.0 - n.x * n.x - n.y * n.y, 0.0));
    let a = -(n.x * u.x + n.y * u.y);
    return a / max(sqrt(a * a + nz * nz), 1e-30);
}

// Bound of the margins (normals.rs MAX_DROP), so that `drop * steps * step_length` stays finite.
const MAX_DROP: f32 = 1e30;

// The stack margin the receiver of `sample` needs (Tangents::drop_at): world height per pixel
// of distance, |s| P for a downhill tangent slope s < 0, else 0.
fn receiver_drop(sample: Sample) -> f32 {
    let n = normal_at(sample.cell);
    let a4 = normal_azimuth[sample.direction];
    let nz = sqrt(max(1.0 - n.x * n.x - n.y * n.y, 0.0));
    let a = -(n.x * a4.x + n.y * a4.y);
    let s = clamp(a / max(nz, 1.0 / MAX_DROP), -MAX_DROP, MAX_DROP);
    return select(0.0, min(-s * a4.z, MAX_DROP), s < 0.0);
}

// Whether the current sweep serves the receiver of `sample`: the first (sweep 0) those whose
// margin is 0, the second (sweep 1) those with a downhill tangent.
fn receiver_served(state: ptr<function, CondenserState>, sample: Sample) -> bool {
    let downhill = sample.cell != NO_CELL && receiver_drop(sample) > 0.0;
    return downhill == ((*state).sweep == 1u);
}

// World height per pixel of distance by which an older occluder must be lower than a newer
// one to be popped: 0 in the first sweep, whose receivers need none; in the second the
// largest margin of its receivers (the scan's).
fn tangent_drop(state: ptr<function, CondenserState>) -> f32 {
    return select(0.0, (*state).drop, (*state).sweep == 1u);
}

// The scan before the sweeps: the largest margin of the receivers, and the steps of the first
// and last receiver that needs one (the second sweep's). A pixel that is no geometry has a
// zero normal, whose margin is 0.
fn scan_receiver(state: ptr<function, CondenserState>, sample: Sample) {
    if (sample.cell == NO_CELL) { return; }
    let drop = receiver_drop(sample);
    (*state).drop = max((*state).drop, drop);
    if (drop > 0.0) {
        (*state).again_first = min((*state).again_first, sample.step);
        (*state).again_end = sample.step + 1u;
    }
}

// The second sweep's steps, from the first receiver with a downhill tangent to the last, over an
// emptied stack that its margin pops; the first sweep served the others.
fn second_sweep_range(state: ptr<function, CondenserState>) -> vec2<u32> {
    (*state).sweep = 1u;
    (*state).top = 0u;
    (*state).bottom = 0u;
    return vec2<u32>((*state).again_first, (*state).again_end);
}

// Whether the current sweep serves the receiver of `sample`, also kept in the state (`kept`)
// for the store.
fn keep_served(state: ptr<function, CondenserState>, sample: Sample) -> bool {
    let served = receiver_served(state, sample);
    (*state).kept = select(0u, 1u, served);
    return served;
}
