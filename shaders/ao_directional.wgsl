// A piece of the directional-occlusion kernel (src/apps/ao/directional.rs assembles it): the
// sky's accumulator.

// Adds `direction`'s light to the cell's RGB: `data` is the sine of the azimuth's horizon
// elevation h (the `horizon` estimator's), and the light is the environment map's nearest texel
// at that azimuth and elevation (pre-averaged: the mean sky above h) times 1 - sin h, the
// cosine-weighted part of the elevations left open.
fn sky_add(state: ptr<function, vec4<f32>>, data: f32, direction: u32) {
    let turns = fract(azimuth[direction] / 6.283185307179586);
    let x = min(u32(turns * f32(ENV_WIDTH)), ENV_WIDTH - 1u);
    let elevation = asin(clamp(data, 0.0, 1.0));
    let y = min(u32((1.0 - elevation / 1.5707963267948966) * f32(ENV_HEIGHT)), ENV_HEIGHT - 1u);
    let t = 3u * (y * ENV_WIDTH + x);
    let open = 1.0 - clamp(data, 0.0, 1.0);
    *state += vec4<f32>(env[t], env[t + 1u], env[t + 2u], 0.0) * open;
}
