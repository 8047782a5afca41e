// Writes a row-major `f32` buffer (a sweep's per-pixel output, e.g. ambient obscurance) into
// an `R32Float` storage texture of the same size.

struct TextureParams {
    width: u32,
    height: u32,
}

@group(0) @binding(0) var<uniform> params: TextureParams;
@group(0) @binding(1) var<storage, read> values: array<f32>;
@group(0) @binding(2) var target_texture: texture_storage_2d<r32float, write>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= params.width || gid.y >= params.height) {
        return;
    }
    textureStore(target_texture, gid.xy, vec4<f32>(values[gid.y * params.width + gid.x], 0.0, 0.0, 1.0));
}
