//! Runs the `examples/` programs as a user would and checks what they compute.

mod common;

#[path = "../examples/custom_condenser.rs"]
mod custom_condenser;

#[test]
fn custom_condenser_example_runs_on_the_gpu() {
    let Some(ctx) = common::gpu() else { return };
    let mean = custom_condenser::obstacle_distance(&ctx).unwrap();
    let at = |x: usize, y: usize| mean[y * 64 + x];
    assert_eq!(
        at(20, 10),
        0.0,
        "a wall pixel is at distance 0 in every direction"
    );
    assert!(
        at(21, 10) > 0.0 && at(21, 10) < at(63, 47),
        "{} vs {}",
        at(21, 10),
        at(63, 47)
    );
    assert!(mean.iter().all(|v| v.is_finite() && *v >= 0.0));
}
