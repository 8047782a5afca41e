// Depth-only rendering of a triangle list for `examples/ao_frames.rs`: positions in world
// units, transformed by the camera's view-projection matrix (no fragment stage).

struct Camera {
    view_proj: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;

@vertex
fn main(@location(0) position: vec3<f32>) -> @builtin(position) vec4<f32> {
    return camera.view_proj * vec4<f32>(position, 1.0);
}
