// A piece of the running-maximum demo's kernel (src/demos/running_max.rs assembles it): the
// field at `position` (cell units), interpolated multilinearly from the cell-centred values of
// `field` (clamped at the border), in any dimension DIM.
fn field_at(position: Vec) -> f32 {
    var p = position;
    var base: array<i32, DIM>;
    var frac: array<f32, DIM>;
    for (var a = 0u; a < DIM; a++) {
        let u = vec_get(p, a) - 0.5;
        let f = floor(u);
        base[a] = i32(f);
        frac[a] = u - f;
    }
    var total = 0.0;
    for (var corner = 0u; corner < (1u << DIM); corner++) {
        var weight = 1.0;
        var index = 0u;
        for (var k = 0u; k < DIM; k++) {
            let a = DIM - 1u - k;
            let upper = (corner >> a) & 1u;
            weight *= select(1.0 - frac[a], frac[a], upper == 1u);
            let c = clamp(base[a] + i32(upper), 0, i32(params.dims[a]) - 1);
            index = index * params.dims[a] + u32(c);
        }
        total += weight * field[index];
    }
    return total;
}
