//! Runs the `examples/` programs as a user would and checks what they compute.

mod common;

#[path = "../examples/custom_condenser.rs"]
mod custom_condenser;

#[path = "../examples/ambient_obscurance.rs"]
mod ambient_obscurance;

#[path = "../examples/inpainting.rs"]
mod inpainting;
#[path = "../examples/voxelise.rs"]
mod voxelise;

#[test]
fn custom_condenser_example_runs_on_the_gpu() {
    let Some(ctx) = common::gpu() else { return };
    let mean = custom_condenser::obstacle_distance(&ctx).unwrap();
    let at = |x: usize, y: usize| mean[y * 64 + x];
    assert_eq!(at(20, 10), 0.0, "a wall pixel is at distance 0 in every direction");
    assert!(at(21, 10) > 0.0 && at(21, 10) < at(63, 47), "{} vs {}", at(21, 10), at(63, 47));
    assert!(mean.iter().all(|v| v.is_finite() && *v >= 0.0));
}

#[test]
fn ambient_obscurance_example_runs_on_the_gpu() {
    let Some(ctx) = common::gpu() else { return };
    let flat = linesweep::apps::ao::DepthMap::new(32, 24, vec![4.0; 32 * 24]).unwrap();
    assert!(ambient_obscurance::obscurance(&ctx, &flat).unwrap().iter().all(|&v| v == 1.0));
    let scene = linesweep::apps::ao::scene::builtin_scene(64, 48);
    let ao = ambient_obscurance::obscurance(&ctx, &scene).unwrap();
    assert!(ao.iter().all(|v| (0.0..=1.0).contains(v)) && ao.iter().any(|&v| v < 0.9));
}

#[test]
fn inpainting_example_runs_on_the_gpu() {
    let Some(ctx) = common::gpu() else { return };
    let (image, mask) = linesweep::apps::inpaint::scene::builtin_scene(80, 60);
    let (result, rmse) = inpainting::fill(&ctx, &image, &mask).unwrap();
    assert!(rmse < 0.02, "RMSE {rmse} vs Laplace");
    let known = |i: &usize| !mask.unknown[*i / 3];
    assert!((0..image.data.len()).filter(known).all(|i| result.data[i] == image.data[i]));
    assert!(result.data.iter().all(|v| v.is_finite()));
}

#[test]
fn voxelise_example_runs_on_the_gpu() {
    let Some(ctx) = common::gpu() else { return };
    let mesh = linesweep::apps::inside::shapes::axis_box([0.0; 3], [2.0, 1.0, 1.0]);
    let (occ, grid) = voxelise::occupancy(&ctx, &mesh, 20).unwrap();
    assert_eq!(grid.dims, [20, 11, 11], "18 voxels over the box, 1 of padding on each side");
    let inside = occ.iter().filter(|&&o| o == 1).count();
    assert_eq!(inside, 18 * 9 * 9, "the box covers exactly 18 x 9 x 9 voxel centres");
}

#[path = "../examples/ao_frames.rs"]
mod ao_frames;

#[test]
fn ao_frames_example_equals_the_cli_path_on_the_same_depth() {
    use linesweep::apps::ao::{AoParams, sweep};
    // Alone, since the example opens a device of its own (see `common`).
    let Some(_alone) = common::alone() else { return };
    let (device, queue, info) = ao_frames::open_app_device().unwrap();
    let ctx = linesweep::GpuContext::from_device(device, queue, &info);
    let frames = ao_frames::run_frames(&ctx, 3, 96, 64, None).unwrap();
    let renderer = &frames.renderer;
    let ao = renderer.read_output(&ctx).unwrap();
    let depth = renderer.read_depth(&ctx).unwrap();
    let ground = depth.depth.iter().filter(|z| z.is_finite()).count();
    assert!(ground > 96 * 64 / 2, "the scene covers most of the frame ({ground} pixels)");
    assert!(depth.depth.iter().any(|z| z.is_infinite()), "the background is no geometry");
    let params = renderer.params().clone();
    assert_eq!(params.seed, AoParams::default().seed + 2, "the last frame's direction set");
    let cli = sweep(&ctx, &depth, &params).unwrap().ao;
    let mut worst = 0.0f32;
    for (i, (a, b)) in ao.iter().zip(&cli).enumerate() {
        assert_eq!(a.is_nan(), b.is_nan(), "pixel {i}: {a} vs {b}");
        if a.is_finite() {
            worst = worst.max((a - b).abs());
        }
    }
    assert!(worst < 1e-5, "largest difference to the CLI path {worst}");
    assert!(ao.iter().any(|&v| v < 0.8), "the boxes occlude the ground");
    if ctx.summary.timestamps {
        assert_eq!(frames.gpu_ms.len(), 3);
        assert!(frames.gpu_ms.iter().all(|&t| t > 0.0 && t.is_finite()), "{:?}", frames.gpu_ms);
    }
}
