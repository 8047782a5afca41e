//! Snapshots of generated WGSL (2-D, 3-D and 5-D kernels) and error reporting of bad snippets.

use linesweep::core::CellGrid;
use linesweep::demos::running_max::{MaxOverDirections, RunningMax};
use linesweep::demos::sample_count::SampleCount;
use linesweep::wgsl::kernel::{self, KernelOptions};
use linesweep::wgsl::{
    AtomicAddF32, AtomicAddU32, CodegenError, Condenser, RayMemory, StructDef, THREAD_SCRATCH_BINDING,
    ThreadScratch, WgslType,
};

fn running_max_source(dims: Vec<u32>) -> String {
    let grid = CellGrid::new(dims).unwrap();
    let field = vec![0.0; grid.len()];
    let condenser = RunningMax { grid: &grid, field: &field };
    kernel::two_pass(KernelOptions::new(grid.dim()), &condenser, &MaxOverDirections).unwrap().source
}

#[test]
fn two_pass_2d_kernel() {
    insta::assert_snapshot!(running_max_source(vec![8, 8]));
}

#[test]
fn two_pass_3d_kernel() {
    insta::assert_snapshot!(running_max_source(vec![4, 4, 4]));
}

#[test]
fn two_pass_5d_kernel() {
    insta::assert_snapshot!(running_max_source(vec![2, 2, 2, 2, 2]));
}

#[test]
fn direct_kernels_validate_in_every_dimension() {
    for dim in 1..=6 {
        let grid = CellGrid::new(vec![3; dim]).unwrap();
        let condenser = SampleCount::new(&grid, &[]);
        kernel::direct(KernelOptions::new(dim), &condenser, &AtomicAddU32).unwrap();
        kernel::direct(KernelOptions::new(dim), &Broken(""), &AtomicAddF32 { native: false }).unwrap();
        kernel::direct(KernelOptions::new(dim), &Broken(""), &AtomicAddF32 { native: true }).unwrap();
    }
}

/// A loop-probing kernel declares the `loop_cut` word at its binding and sets it from the
/// probe at the sweep's end; a kernel without the probe has neither.
#[test]
fn the_loop_probe_adds_its_binding_only_when_asked() {
    use linesweep::wgsl::LOOP_CUT_BINDING;
    let grid = CellGrid::new(vec![8, 8]).unwrap();
    let condenser = SampleCount::new(&grid, &[]);
    let binding = format!("@group(0) @binding({LOOP_CUT_BINDING}) var<storage, read_write> loop_cut");
    let probed =
        kernel::direct(KernelOptions::new(2).with_loop_probe(true), &condenser, &AtomicAddU32).unwrap();
    assert!(probed.source.contains(&binding) && probed.source.contains("if (loop_limit_reached())"));
    let plain = kernel::direct(KernelOptions::new(2), &condenser, &AtomicAddU32).unwrap();
    assert!(
        !plain.source.contains("var<storage, read_write> loop_cut")
            && plain.source.contains("fn report_loop_cut() {}")
    );
}

#[test]
fn direct_3d_kernel() {
    let grid = CellGrid::new(vec![4, 4, 4]).unwrap();
    let condenser = SampleCount::new(&grid, &[]);
    insta::assert_snapshot!(kernel::direct(KernelOptions::new(3), &condenser, &AtomicAddU32).unwrap().source);
}

struct Broken(&'static str);

impl Condenser for Broken {
    fn name(&self) -> &str {
        "Broken"
    }
    fn state(&self) -> StructDef {
        StructDef::new("S").field("x", WgslType::F32)
    }
    fn sweep_data(&self) -> WgslType {
        WgslType::F32
    }
    fn init(&self) -> String {
        String::new()
    }
    fn digest(&self) -> String {
        self.0.into()
    }
    fn emit(&self) -> String {
        "return state.x;".into()
    }
}

#[test]
fn a_bad_snippet_names_itself_and_its_line() {
    let err = kernel::two_pass(
        KernelOptions::new(2),
        &Broken("(*state).x = 1.0;\n(*state).x = undefined_thing;"),
        &MaxOverDirections,
    )
    .unwrap_err();
    match &err {
        CodegenError::Parse { snippet, line, .. } | CodegenError::Validation { snippet, line, .. } => {
            assert_eq!(snippet, "condenser Broken: digest", "{err}");
            assert_eq!(*line, 2, "{err}");
        }
        other => panic!("unexpected {other:?}"),
    }
    let type_error =
        kernel::two_pass(KernelOptions::new(3), &Broken("(*state).x = 1u;"), &MaxOverDirections).unwrap_err();
    assert!(type_error.to_string().contains("condenser Broken: digest, line 1"), "{type_error}");
}

#[test]
fn bad_options_are_errors() {
    let mut options = KernelOptions::new(0);
    assert!(matches!(
        kernel::two_pass(options, &Broken(""), &MaxOverDirections),
        Err(CodegenError::Options(_))
    ));
    options = KernelOptions { workgroup_size: 0, ..KernelOptions::new(2) };
    assert!(matches!(
        kernel::two_pass(options, &Broken(""), &MaxOverDirections),
        Err(CodegenError::Options(_))
    ));
    // The snap pattern's steps floor by a shift.
    options = KernelOptions { snap_denominator: 3000, ..KernelOptions::new(2) };
    let err = kernel::two_pass(options, &Broken(""), &MaxOverDirections).unwrap_err();
    assert!(matches!(&err, CodegenError::Options(m) if m.contains("power of two")), "{err}");
}

#[test]
fn segments_of_an_unbounded_memory_warm_up_from_the_ray_start() {
    // A condenser that remembers the whole ray (the default memory) may still be cut into
    // segments: each warms up over every step before it.
    let segmented = KernelOptions::new(2).with_segments(64);
    let k = kernel::two_pass(segmented, &Broken(""), &MaxOverDirections).unwrap();
    assert!(k.source.contains("const MEMORY_CELLS: f32 = -1.0f;"), "{}", k.source);
    assert!(k.source.contains("if (MEMORY_CELLS < 0.0) {\n        return 0xffffffffu;"));
}

/// [`Broken`] with an empty digest and the memory given.
struct Remembering(RayMemory);

impl Condenser for Remembering {
    fn name(&self) -> &str {
        "Remembering"
    }
    fn state(&self) -> StructDef {
        Broken("").state()
    }
    fn sweep_data(&self) -> WgslType {
        Broken("").sweep_data()
    }
    fn init(&self) -> String {
        Broken("").init()
    }
    fn digest(&self) -> String {
        Broken("").digest()
    }
    fn emit(&self) -> String {
        Broken("").emit()
    }
    fn memory(&self) -> RayMemory {
        self.0
    }
}

#[test]
fn a_bounded_memory_may_align_its_warm_up() {
    let segmented = || KernelOptions::new(2).with_segments(64);
    let aligned = Remembering(RayMemory::Bounded { cells: 12.0, align_steps: 8 });
    let k = kernel::two_pass(segmented(), &aligned, &MaxOverDirections).unwrap();
    assert!(k.source.contains("const MEMORY_CELLS: f32 = 12.0f;\nconst MEMORY_ALIGN_STEPS: u32 = 8u;"));
    assert!(k.source.contains("let warm_from = warm_up_from(p, first);"));
    for bad in [
        RayMemory::Bounded { cells: 12.0, align_steps: 0 },
        RayMemory::Bounded { cells: -1.0, align_steps: 1 },
    ] {
        let err = kernel::two_pass(segmented(), &Remembering(bad), &MaxOverDirections).unwrap_err();
        assert!(matches!(&err, CodegenError::Options(m) if m.contains("Remembering")), "{err}");
    }
}

/// A condenser that notes each sample's step in a thread-scratch array of `per_thread` slots
/// (and keeps a second array it never reads).
struct Scratching(u32);

impl Condenser for Scratching {
    fn name(&self) -> &str {
        "Scratching"
    }
    fn state(&self) -> StructDef {
        StructDef::new("S").field("thread", WgslType::U32)
    }
    fn sweep_data(&self) -> WgslType {
        WgslType::F32
    }
    fn init(&self) -> String {
        "(*state).thread = ray.thread;".into()
    }
    fn digest(&self) -> String {
        "notes[scratch_index((*state).thread, sample.step % 4u)] = sample.step;".into()
    }
    fn emit(&self) -> String {
        "return f32(notes[scratch_index((*state).thread, sample.step % 4u)]);".into()
    }
    fn thread_scratch(&self) -> Vec<ThreadScratch> {
        vec![
            ThreadScratch::new("notes", WgslType::U32, self.0),
            ThreadScratch::new("unread", WgslType::VecF32(4), self.0),
        ]
    }
}

#[test]
fn thread_scratch_arrays_are_bound_after_the_frame() {
    let k = kernel::two_pass(KernelOptions::new(2), &Scratching(4), &MaxOverDirections).unwrap();
    let b = THREAD_SCRATCH_BINDING;
    assert!(
        k.source.contains(&format!("@group(0) @binding({b}) var<storage, read_write> notes: array<u32>;"))
    );
    assert!(k.source.contains(&format!(
        "@group(0) @binding({}) var<storage, read_write> unread: array<vec4<f32>>;",
        b + 1
    )));
    assert!(k.source.contains("return k * params.thread_count + thread;"), "{}", k.source);
    assert!(
        k.source.contains("RayInfo(walk.ray.lattice_cell, walk.ray.steps, parts[p].direction, lane, thread)")
    );
    let bytes: Vec<u64> = k.thread_scratch.iter().map(|a| a.bytes_per_thread()).collect();
    assert_eq!(bytes, [16, 64]);
    let plain = kernel::two_pass(KernelOptions::new(2), &Broken(""), &MaxOverDirections).unwrap();
    assert!(plain.thread_scratch.is_empty() && !plain.source.contains("fn scratch_index"));
    let err = kernel::two_pass(KernelOptions::new(2), &Scratching(0), &MaxOverDirections).unwrap_err();
    assert!(matches!(&err, CodegenError::Options(m) if m.contains("notes")), "{err}");
}

#[test]
fn vector_helpers_are_generated_on_request() {
    let body = "let p = sample.position;\n\
                let q = vec_normalize(vec_add(vec_scale(p, 2.0), vec_sub(p, vec_mul(p, vec_div(p, p)))));\n\
                let r = vec_from_ivec(vec_round(q));\n\
                (*state).x = vec_dot(q, r) + vec_length(p) + vec_get(p, 0u);";
    for dim in [1, 2, 3, 4, 5, 7] {
        let k = kernel::two_pass(KernelOptions::new(dim), &Broken(body), &MaxOverDirections).unwrap();
        assert!(k.source.contains("fn vec_normalize("), "{dim}-D");
        if dim > 4 {
            assert!(
                k.source.contains(&format!("a[{}] + b[{}]", dim - 1, dim - 1)),
                "{dim}-D add is unrolled"
            );
        }
    }
    let plain =
        kernel::two_pass(KernelOptions::new(5), &Broken("(*state).x = 1.0;"), &MaxOverDirections).unwrap();
    assert!(!plain.source.contains("fn vec_add("), "helpers nobody calls are left out");
}

/// Hand-written shaders that are whole modules, validated by naga as they are; the others
/// are pieces that the kernel generator (with its stores' `atomic_add_f32_cas.wgsl`) or an
/// app's kernel builder (`ao_*`, `inpaint_*`, `inside_*`, the demo's `running_max_field.wgsl`)
/// assembles, validated with every kernel built.
const WHOLE_SHADERS: [&str; 4] =
    ["ao_brute.wgsl", "buffer_to_texture.wgsl", "depth_to_buffer.wgsl", "scene_depth.wgsl"];
const ASSEMBLED_PIECES: [&str; 19] = [
    "ao_directional.wgsl",
    "ao_ends_hull.wgsl",
    "ao_no_tangents.wgsl",
    "ao_occluder.wgsl",
    "ao_offset_stack.wgsl",
    "ao_stack_helpers.wgsl",
    "ao_tangents.wgsl",
    "atomic_add_f32_cas.wgsl",
    "direct.wgsl",
    "direct_finish.wgsl",
    "inpaint_accumulator.wgsl",
    "inpaint_condenser.wgsl",
    "inside_bvh.wgsl",
    "inside_condenser.wgsl",
    "inside_lines.wgsl",
    "inside_triangle.wgsl",
    "prelude.wgsl",
    "running_max_field.wgsl",
    "two_pass.wgsl",
];

#[test]
fn every_hand_written_shader_is_validated() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    names.sort();
    let mut known: Vec<&str> = WHOLE_SHADERS.iter().chain(&ASSEMBLED_PIECES).copied().collect();
    known.sort();
    assert_eq!(names, known, "a new shader must be listed as a whole module or an assembled piece");
    for name in WHOLE_SHADERS {
        let source = std::fs::read_to_string(format!("{dir}/{name}")).unwrap();
        linesweep::pointwise::validate_wgsl(name, &source).unwrap_or_else(|e| panic!("{e}"));
    }
}
