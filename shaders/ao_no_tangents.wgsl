// A piece of the AO sweep kernel (src/apps/ao/sweep.rs assembles it) without a normal map:
// every tangent elevation is 0.
fn tangent_sin(sample: Sample) -> f32 {
    return 0.0;
}

fn tangent_drop(state: ptr<function, CondenserState>) -> f32 {
    return 0.0;
}
