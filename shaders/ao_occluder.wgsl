// The occluder a sample makes: a piece of the AO sweep kernel (src/apps/ao/occluder.rs holds
// its CPU twin).
struct Occluder {
    h: f32,
    fwd: f32,
    bwd: f32,
    res: f32,
}

// The depths an occluder is made of (the condenser's `Fetched`): the sample's cell, then its
// next and previous neighbours along the minor axis when occluders are interpolated; NaN
// (no geometry) for each that is missing. The neighbours are the words beside the sample's
// `lane_index`, except along y in the row-major plane (a part that reads rows without
// COLUMN_PLANE); the cell's coordinate along that axis comes from the sample's position (the
// cell centre), which spares an integer division by the width. All three loads are issued
// at once, none waiting on another.
fn occluder_depths(sample: Sample) -> vec3<f32> {
    let none = bitcast<f32>(0x7fc00000u);
    if (sample.cell == NO_CELL) {
        return vec3<f32>(none);
    }
    let lane = lane_index(sample);
    var depths = vec3<f32>(depth_at(lane), none, none);
    if (INTERPOLATE && sample.kind == KIND_SNAP) {
        let axis = 1u - sample.major;
        let coord = u32(sample.position[axis]);
        let stride = select(1u, params.dims[0], axis == 1u && !COLUMN_PLANE);
        if (coord + 1u < params.dims[axis]) {
            depths.y = depth_at(lane + stride);
        }
        if (coord > 0u) {
            depths.z = depth_at(lane - stride);
        }
    }
    return depths;
}

// The occluder `sample` makes from its `occluder_depths` (its own depth is geometry), with the
// sample's line offset.
fn occluder_at(sample: Sample, depths: vec3<f32>) -> Occluder {
    let h = -depths.x;
    var o = Occluder(h, 0.0, 0.0, 0.0);
    if (!INTERPOLATE || sample.kind != KIND_SNAP) {
        return o;
    }
    if (depth_valid(depths.y)) {
        o.fwd = -depths.y - h;
    }
    if (depth_valid(depths.z)) {
        o.bwd = h + depths.z;
    }
    o.res = line_offset_of(sample);
    return o;
}

// The sample's offset from its ray's exact line along the minor axis (0 without
// interpolation; the walk leaves the major axis's offset, and every offset off the snap
// pattern, at 0).
fn line_offset_of(sample: Sample) -> f32 {
    return select(0.0, sample.line_offset.x + sample.line_offset.y, INTERPOLATE);
}

fn occluder_height(o: Occluder, rho: f32) -> f32 {
    let e = o.res - rho;
    return o.h + e * select(o.bwd, o.fwd, e > 0.0);
}

// A stack entry's second word: ray step (low 20 bits) and line offset (high 12 bits, in
// units of 1/4096 plus 2048).
fn pack_entry(step: u32, res: f32) -> u32 {
    return step | (u32(i32(res * 4096.0) + 2048) << 20u);
}

fn entry_step(word: u32) -> u32 {
    return word & 0xfffffu;
}

fn entry_offset(word: u32) -> f32 {
    return f32(i32(word >> 20u) - 2048) / 4096.0;
}

// An occluder with its heights at the ends of the receivers' offsets, -1/2 (`lo`) and 1/2
// (`hi`), which the dominance and chord tests and `upper_height` read at every step: the head
// and the entry below it keep theirs in the condenser's state, so that a push computes them
// once per occluder rather than at every test. Its height at its own kink `o.res` is `o.h`.
struct Spanned {
    o: Occluder,
    lo: f32,
    hi: f32,
}

fn spanned(o: Occluder) -> Spanned {
    return Spanned(o, occluder_height(o, -0.5), occluder_height(o, 0.5));
}

// The highest an occluder is on the exact line through any receiver (offsets in [-1/2, 1/2]):
// at an end of the interval or at its kink.
fn upper_height(s: Spanned) -> f32 {
    return max(max(s.lo, s.hi), s.o.h);
}

// Whether older occluder a is nowhere higher than newer b for any receiver offset in
// [-1/2, 1/2] (checked at the interval's ends and both kinks, where the piecewise-linear
// difference peaks).
fn dominated_by(a: Spanned, b: Spanned) -> bool {
    return a.lo <= b.lo && a.hi <= b.hi && a.o.h <= occluder_height(b.o, a.o.res)
        && occluder_height(a.o, b.o.res) <= b.o.h;
}

// Whether occluder x, `steps` ray steps behind the newer occluder n, lies on or under the
// chord from n to the farther occluder f (`farther_steps` behind n) for every receiver offset
// in [-1/2, 1/2] (checked at the interval's ends and the three kinks).
fn under_chord(x: Spanned, n: Spanned, f: Spanned, steps: f32, farther_steps: f32) -> bool {
    return under_chord_at(x.lo, n.lo, f.lo, steps, farther_steps)
        && under_chord_at(x.hi, n.hi, f.hi, steps, farther_steps)
        && under_chord_at(x.o.h, occluder_height(n.o, x.o.res), occluder_height(f.o, x.o.res), steps,
                          farther_steps)
        && under_chord_at(occluder_height(x.o, f.o.res), occluder_height(n.o, f.o.res), f.o.h, steps,
                          farther_steps)
        && under_chord_at(occluder_height(x.o, n.o.res), n.o.h, occluder_height(f.o, n.o.res), steps,
                          farther_steps);
}

// The chord test at one receiver offset, from the three occluders' heights there.
fn under_chord_at(x: f32, n: f32, f: f32, steps: f32, farther_steps: f32) -> bool {
    return (x - n) * farther_steps <= (f - n) * steps;
}
