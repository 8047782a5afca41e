//! The kernel builder: assembles the generated header, the user's snippets and the prelude
//! from `shaders/`, then parses and validates the result with naga (thesis 5.6).

use naga::valid::{Capabilities, ValidationFlags, Validator};

use crate::error::CodegenError;
use crate::traits::WordSum;
use crate::traits::{
    Access, Accumulator, Binding, Condenser, DirectFinish, DirectOutput, DirectStore, Fetch, Parameter,
    ParameterValue, RayMemory, ThreadScratch, format_f32,
};
use crate::types::{StructDef, WgslType};
use crate::unroll::unroll_axis_loops;
use crate::vector::{helpers_used, to_vec, vector_types};

const PRELUDE: &str = include_str!("../../../shaders/prelude.wgsl");
const TWO_PASS: &str = include_str!("../../../shaders/two_pass.wgsl");
const DIRECT: &str = include_str!("../../../shaders/direct.wgsl");
const DIRECT_FINISH: &str = include_str!("../../../shaders/direct_finish.wgsl");

/// Marker for "no ray" in ray lattices and lookup tables.
pub const NO_RAY: u32 = u32::MAX;
/// Marker for "sample outside the grid" in `Sample::cell`.
pub const NO_CELL: u32 = u32::MAX;
/// Marker for "no sample of this direction here" from the storage lookups.
pub const NO_SAMPLE: u32 = u32::MAX;
/// Pattern kind tag of Uniform parts.
pub const KIND_UNIFORM: u32 = 0;
/// Pattern kind tag of SnapToGrid parts.
pub const KIND_SNAP: u32 = 1;

/// How sweep data reaches the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Sweep, gather and finish passes (entry points `sweep`, `gather`, `finish`).
    TwoPass,
    /// Atomic stores during the sweep (entry point `sweep`).
    Direct,
}

/// Options shared by every kernel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KernelOptions {
    /// Dimension n of the problem space (>= 1).
    pub dim: usize,
    /// Threads per workgroup.
    pub workgroup_size: u32,
    /// SnapToGrid denominator q, a power of two (see
    /// `linesweep_core::pattern::SNAP_DENOMINATOR`).
    pub snap_denominator: u32,
    /// Most samples per ray segment, or 0 to walk every ray in one thread. With segments, one
    /// thread walks each segment of a ray, first warming its state up over the condenser's
    /// [`RayMemory`] — more threads for the GPU at the price of the warm-up. The ray steps a
    /// part's rays span are cut into as few segments of at most `segment_steps` as cover
    /// them, all of one length (the span over their count, rounded up), so that no short
    /// last segment leaves the others the longest chains. With unbounded memory each segment
    /// warms up from the ray's start, so a ray's warm-ups grow with the square of its segment
    /// count: for devices that cannot run whole rays (a loop limit), not for speed. Segments
    /// are cut at the same ray steps on every ray of a part and neighbouring threads take
    /// neighbouring rays, so that a warp's lanes read neighbouring cells at each step.
    pub segment_steps: u32,
    /// With `segment_steps`, shorter segments for directions that drift slowly across a grid
    /// axis ([`DriftSegments`]); `None`: every direction's segments are of at most
    /// `segment_steps`. The runtime cuts the rays on the host, so the kernel is the same.
    pub drift_segments: Option<DriftSegments>,
    /// Whether the sweep entry ends with a probe of the device's loop limit, for devices that
    /// silently end every loop of an invocation once it has run a number of iterations
    /// (llvmpipe: 65,535 for all loops together, shared by a SIMD group's lanes). Each thread
    /// then runs a loop of two iterations whose second only a limit not yet reached allows,
    /// and where it was reached sets the word `loop_cut` (group 0, binding
    /// [`LOOP_CUT_BINDING`]): the run's results may then be cut short.
    pub loop_probe: bool,
    /// The order in which the sweep dispatch runs its workgroups.
    pub workgroup_order: WorkgroupOrder,
}

/// Segments bounded by a direction's drift across the grid: a ray whose direction steps
/// `drift` cells across a grid axis per cell along its major axis (0 to 1, the smallest over
/// the minor axes) runs beside a feature parallel to that axis for about `1 / drift` steps.
/// A condenser whose per-step work grows with the samples it keeps of such a feature (the AO
/// integral's walk, where every interpolated sample of a grid-parallel edge is a new maximum)
/// then walks about `segment / drift` entries per segment, so the direction's segments are
/// cut to at most `max(shortest, edge_visits * drift)` samples (never more than
/// [`KernelOptions::segment_steps`]), which bounds that walk by about `edge_visits` per
/// segment, as in a direction that crosses the grid steeply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriftSegments {
    /// Most entries a segment should walk beside one grid-parallel feature: the length of a
    /// direction's segments per unit of drift, in samples.
    pub edge_visits: u32,
    /// Fewest samples per segment (a segment shorter than its warm-up spends most of its time
    /// warming up).
    pub shortest: u32,
}

impl DriftSegments {
    /// The most samples per segment of a direction with drift `drift` (cells across per cell
    /// along the major axis) when segments are at most `longest` samples.
    pub fn segment_steps(self, drift: f64, longest: u32) -> u32 {
        let bounded = (self.edge_visits as f64 * drift).ceil().max(self.shortest as f64);
        if bounded >= longest as f64 { longest } else { bounded as u32 }
    }
}

/// The order in which a sweep dispatch runs its workgroups (the runtime writes it to the
/// binding [`WORKGROUP_ORDER_BINDING`]). The order changes which workgroup runs when, never
/// what a thread computes; only results summed by atomics in another order can differ, by
/// rounding.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum WorkgroupOrder {
    /// Longest walk first on GPUs, thread order on CPU devices (where ranking made lavapipe
    /// 5-10% slower).
    #[default]
    Auto,
    /// Thread order: the dispatch's workgroup w runs threads [w * size, (w + 1) * size).
    Thread,
    /// The workgroups whose longest walk (ray or segment steps and their warm-up) is longest
    /// run first, on every device.
    LongestFirst,
}

impl WorkgroupOrder {
    /// The order's name in reports and on the command line: "auto", "thread" or
    /// "longest-first".
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Thread => "thread",
            Self::LongestFirst => "longest-first",
        }
    }
}

/// The binding (in group 0) of the word a [`KernelOptions::loop_probe`] kernel sets where a
/// thread reached the device's loop limit.
pub const LOOP_CUT_BINDING: u32 = 7;

/// The first binding (in group 0) of a condenser's [`ThreadScratch`] arrays, one binding each
/// in declaration order.
pub const THREAD_SCRATCH_BINDING: u32 = 8;

/// The most [`ThreadScratch`] arrays a condenser may declare: they take the bindings from
/// [`THREAD_SCRATCH_BINDING`] up to [`WORKGROUP_ORDER_BINDING`].
pub const MAX_THREAD_SCRATCH: usize = (WORKGROUP_ORDER_BINDING - THREAD_SCRATCH_BINDING) as usize;

/// The binding (in group 0) of the sweep's workgroup order, `workgroup_order: array<u32>`: the
/// dispatch's workgroup w runs the threads of workgroup `workgroup_order[w]`, so that the
/// runtime can start the workgroups of the longest rays or segments first.
pub const WORKGROUP_ORDER_BINDING: u32 = 16;

impl KernelOptions {
    /// Options for dimension `dim` with the default workgroup size of 64.
    pub fn new(dim: usize) -> Self {
        Self {
            dim,
            workgroup_size: 64,
            snap_denominator: linesweep_core::pattern::SNAP_DENOMINATOR as u32,
            segment_steps: 0,
            drift_segments: None,
            loop_probe: false,
            workgroup_order: WorkgroupOrder::Auto,
        }
    }

    /// These options with the sweep's loop-limit probe on or off ([`Self::loop_probe`]).
    pub fn with_loop_probe(self, on: bool) -> Self {
        Self { loop_probe: on, ..self }
    }

    /// These options with the sweep dispatch's workgroups run in `order`.
    pub fn with_workgroup_order(self, order: WorkgroupOrder) -> Self {
        Self { workgroup_order: order, ..self }
    }

    /// These options with rays split into segments of `steps` samples (0: whole rays).
    pub fn with_segments(self, steps: u32) -> Self {
        Self { segment_steps: steps, ..self }
    }

    /// These options with segments shortened by drift ([`Self::drift_segments`]).
    pub fn with_drift_segments(self, drift: Option<DriftSegments>) -> Self {
        Self { drift_segments: drift, ..self }
    }

    /// These options with `threads` threads per workgroup (1..=1024). Keep it at 8 or more on
    /// lavapipe (Mesa 22.3.6, 8-lane SIMD): there, in a workgroup that fills only part of a
    /// SIMD group, a loop whose trip count differs between threads runs once if it follows the
    /// sweep entry's binary search for its part (`find_part`), so every ray stops after its
    /// first sample. A 20-line shader with the same search and loop, outside the framework,
    /// does the same at 4 threads and is right at 8: the driver's, not the generator's.
    pub fn with_workgroup_size(self, threads: u32) -> Self {
        Self { workgroup_size: threads, ..self }
    }

    fn lattice_dim(&self) -> usize {
        self.dim.saturating_sub(1).max(1)
    }
}

/// A generated, naga-validated kernel.
#[derive(Debug, Clone)]
pub struct Kernel {
    /// The complete WGSL source.
    pub source: String,
    /// The validated module.
    pub module: naga::Module,
    /// Accumulation mode.
    pub mode: Mode,
    /// Options it was built with.
    pub options: KernelOptions,
    /// The user bindings of group 1, in binding order.
    pub user_bindings: Vec<Binding>,
    /// Bytes per element of the sweep-data buffer (two-pass) or 0 (direct).
    pub sweep_data_bytes: u64,
    /// Bytes per cell of the accumulator state (two-pass) or 0.
    pub state_bytes: u64,
    /// Bytes per cell of the output.
    pub output_bytes: u64,
    /// Whether the kernel uses float atomics.
    pub float_atomics: bool,
    /// Direct mode with a [`DirectFinish`] pass: `output_bytes` is then the finished output per
    /// cell and `state_bytes` the store's atomic words per cell.
    pub direct_finish: bool,
    /// How the accumulated words of runs over disjoint sets of directions combine (from
    /// [`crate::Accumulator::combine`] or [`DirectStore::combine`]); `None`: they do not,
    /// and the kernel runs on one device only.
    pub combine: Option<WordSum>,
    /// The condenser's per-thread arrays ([`crate::Condenser::thread_scratch`]), bound from
    /// [`THREAD_SCRATCH_BINDING`] on: the runtime allocates each for every thread of a dispatch.
    pub thread_scratch: Vec<ThreadScratch>,
    /// How much of a ray's past the condenser's state depends on ([`crate::Condenser::memory`]):
    /// the warm-up a ray segment walks before its first sample.
    pub memory: RayMemory,
}

#[derive(Debug, Clone)]
struct Section {
    name: String,
    first_line: usize,
    lines: usize,
}

#[derive(Default)]
struct Assembler {
    source: String,
    sections: Vec<Section>,
}

impl Assembler {
    fn add(&mut self, name: impl Into<String>, code: &str) {
        let first_line = self.source.lines().count() + 1;
        let mut code = code.to_string();
        if !code.ends_with('\n') {
            code.push('\n');
        }
        let lines = code.lines().count();
        self.source.push_str(&code);
        self.sections.push(Section { name: name.into(), first_line, lines });
    }

    /// [`Self::add`] unless `code` is empty (a part without parameters or helpers).
    fn add_unless_empty(&mut self, name: impl Into<String>, code: &str) {
        if !code.is_empty() {
            self.add(name, code);
        }
    }
}

/// The generated `PartRecord`: one direction part of a batch, as the prelude reads it.
pub fn part_record(options: &KernelOptions) -> StructDef {
    let n = options.dim as u32;
    let ld = options.lattice_dim() as u32;
    let arr = |t: WgslType, len: u32| WgslType::Array(Box::new(t), len);
    let mut s = StructDef::new("PartRecord");
    for name in [
        "ray_base",
        "ray_count",
        "first_ray",
        "table_base",
        "storage_base",
        "storage_start",
        "stride",
        "direction",
        "kind",
        "major",
        "forward",
        "segment_base",
        "segment_steps",
    ] {
        s = s.field(name, WgslType::U32);
    }
    s.field("spacing", WgslType::I32)
        .field("layers", WgslType::I32)
        .field("segment_origin", WgslType::I32)
        .field("step_length", WgslType::F32)
        .field("grid", WgslType::F32)
        .field("lattice_min", arr(WgslType::I32, ld))
        .field("lattice_dims", arr(WgslType::U32, ld))
        .field("anchor", arr(WgslType::F32, n))
        .field("basis", arr(WgslType::F32, n * n))
        .field("numer", arr(WgslType::I32, n))
        .field("box_lo", arr(WgslType::I32, n))
        .field("box_size", arr(WgslType::I32, n))
}

/// The generated `SweepParams`: per-dispatch constants.
pub fn sweep_params(options: &KernelOptions) -> StructDef {
    StructDef::new("SweepParams")
        .field("dims", WgslType::Array(Box::new(WgslType::U32), options.dim as u32))
        .field("cell_offset", WgslType::U32)
        .field("cell_count", WgslType::U32)
        .field("part_count", WgslType::U32)
        .field("ray_count", WgslType::U32)
        .field("thread_count", WgslType::U32)
        .field("first_batch", WgslType::U32)
        .field("directions_swept", WgslType::U32)
}

fn header(options: &KernelOptions) -> String {
    let (vec, ivec) = vector_types(options.dim);
    format!(
        "// Generated by linesweep-wgsl for a {dim}-D sweep.\n\
         const DIM: u32 = {dim}u;\n\
         const LATTICE_DIM: u32 = {ld}u;\n\
         const WORKGROUP_SIZE: u32 = {wg}u;\n\
         const SEGMENT_STEPS: u32 = {seg}u;\n\
         const NO_RAY: u32 = {NO_RAY}u;\n\
         const NO_CELL: u32 = {NO_CELL}u;\n\
         const NO_SAMPLE: u32 = {NO_SAMPLE}u;\n\
         const SNAP_Q: i32 = {q}i;\n\
         const SNAP_SHIFT: u32 = {shift}u;\n\
         const KIND_UNIFORM: u32 = {KIND_UNIFORM}u;\n\
         const KIND_SNAP: u32 = {KIND_SNAP}u;\n\
         alias Vec = {vec};\n\
         alias IVec = {ivec};\n\
         struct Sample {{\n    position: Vec,\n    line_offset: Vec,\n    cell: u32,\n    step: u32,\n    direction: u32,\n    step_length: f32,\n    storage: u32,\n    part: u32,\n    kind: u32,\n    major: u32,\n}}\n\
         struct RayInfo {{\n    lattice_cell: u32,\n    steps: u32,\n    direction: u32,\n    lane: u32,\n    thread: u32,\n}}\n\
         struct RayRecord {{\n    lattice_cell: u32,\n    first_step: i32,\n    steps: u32,\n    offset: u32,\n}}\n\
         {part}{params}\
         @group(0) @binding(0) var<storage, read> params: SweepParams;\n\
         @group(0) @binding(1) var<storage, read> parts: array<PartRecord>;\n\
         @group(0) @binding(2) var<storage, read> rays: array<RayRecord>;\n\
         @group(0) @binding(3) var<storage, read> cell_ray: array<u32>;\n\
         @group(0) @binding({WORKGROUP_ORDER_BINDING}) var<storage, read> workgroup_order: array<u32>;\n\
         {loop_cut}{to_vec}",
        dim = options.dim,
        ld = options.lattice_dim(),
        wg = options.workgroup_size,
        seg = options.segment_steps,
        q = options.snap_denominator,
        shift = options.snap_denominator.trailing_zeros(),
        part = part_record(options).wgsl(),
        params = sweep_params(options).wgsl(),
        to_vec = to_vec(options.dim),
        loop_cut = loop_cut(options),
    )
}

/// The `loop_cut` binding and `report_loop_cut`, which the sweep entry calls last: with
/// [`KernelOptions::loop_probe`] it sets `loop_cut` where the device's loop limit was reached,
/// else it does nothing.
fn loop_cut(options: &KernelOptions) -> String {
    match options.loop_probe {
        true => format!(
            "@group(0) @binding({LOOP_CUT_BINDING}) var<storage, read_write> loop_cut: atomic<u32>;\n\
             fn report_loop_cut() {{\n    if (loop_limit_reached()) {{ atomicOr(&loop_cut, 1u); }}\n}}\n"
        ),
        false => "fn report_loop_cut() {}\n".into(),
    }
}

fn parameters_and_bindings(
    asm: &mut Assembler,
    owner: &str,
    parameters: &[Parameter],
    bindings: &[Binding],
    next_binding: &mut u32,
    all: &mut Vec<Binding>,
) {
    let mut code = String::new();
    for p in parameters {
        code.push_str(&p.wgsl());
    }
    for b in bindings {
        let access = match b.access {
            Access::Read => "read",
            Access::ReadWrite => "read_write",
        };
        match &b.chunking {
            None => {
                code.push_str(&format!(
                    "@group(1) @binding({}) var<storage, {access}> {}: {};\n",
                    next_binding, b.name, b.ty
                ));
                *next_binding += 1;
            }
            Some(c) => {
                for i in 0..c.chunks {
                    code.push_str(&format!(
                        "@group(1) @binding({}) var<storage, read> {}_{i}: array<{}>;\n",
                        *next_binding, b.name, c.element
                    ));
                    *next_binding += 1;
                }
                code.push_str(&chunk_accessor(&b.name, c));
            }
        }
        all.push(b.clone());
    }
    asm.add_unless_empty(format!("{owner}: parameters and bindings"), &code);
}

/// `fn NAME_at(index: u32) -> T` selecting the buffer of a chunked binding.
fn chunk_accessor(name: &str, c: &crate::traits::Chunking) -> String {
    let mut cases = String::new();
    for i in 0..c.chunks.saturating_sub(1) {
        cases.push_str(&format!("        case {i}u: {{ return {name}_{i}[o]; }}\n"));
    }
    format!(
        "fn {name}_at(index: u32) -> {t} {{\n    let c = index / {n}u;\n    let o = index - c * {n}u;\n    switch c {{\n{cases}        default: {{ return {name}_{last}[o]; }}\n    }}\n}}\n",
        t = c.element,
        n = c.elements_per_chunk,
        last = c.chunks - 1,
    )
}

fn function(asm: &mut Assembler, section: String, signature: &str, body: &str) {
    let first_line = asm.source.lines().count() + 2;
    asm.source.push_str(signature);
    asm.source.push_str(" {\n");
    let mut body = body.to_string();
    if !body.ends_with('\n') {
        body.push('\n');
    }
    let lines = body.lines().count();
    asm.source.push_str(&body);
    asm.source.push_str("}\n");
    asm.sections.push(Section { name: section, first_line, lines });
}

fn condenser_sections(asm: &mut Assembler, c: &dyn Condenser, next: &mut u32, all: &mut Vec<Binding>) {
    let who = format!("condenser {}", c.name());
    parameters_and_bindings(asm, &who, &c.parameters(), &c.bindings(), next, all);
    asm.add_unless_empty(format!("{who}: thread scratch"), &thread_scratch(&c.thread_scratch()));
    let mut state = c.state();
    state.name = "CondenserState".into();
    if state.fields.is_empty() {
        state = state.field("unused", WgslType::U32);
    }
    asm.add(
        format!("{who}: state and sweep data"),
        &format!("{}alias SweepData = {};\n", state.wgsl(), c.sweep_data()),
    );
    let (memory, align) = match c.memory() {
        RayMemory::Unbounded => (-1.0, 1),
        RayMemory::Bounded { cells, align_steps } => (cells, align_steps),
    };
    asm.add(
        format!("{who}: memory"),
        &format!(
            "const MEMORY_CELLS: f32 = {};\nconst MEMORY_ALIGN_STEPS: u32 = {align}u;\n",
            format_f32(memory)
        ),
    );
    asm.add_unless_empty(format!("{who}: helpers"), &c.helpers());
    function(
        asm,
        format!("{who}: init"),
        "fn condenser_init(state: ptr<function, CondenserState>, ray: RayInfo)",
        &c.init(),
    );
    let fetch = c.fetch().unwrap_or_else(|| Fetch { fetched: WgslType::U32, body: "return 0u;".into() });
    asm.add(format!("{who}: fetched"), &format!("alias Fetched = {};\n", fetch.fetched));
    function(asm, format!("{who}: fetch"), "fn condenser_fetch(sample: Sample) -> Fetched", &fetch.body);
    function(
        asm,
        format!("{who}: digest"),
        "fn condenser_digest(state: ptr<function, CondenserState>, sample: Sample, fetched: Fetched)",
        &c.digest(),
    );
    function(
        asm,
        format!("{who}: emit"),
        "fn condenser_emit(state: ptr<function, CondenserState>, sample: Sample) -> SweepData",
        &c.emit(),
    );
    function(
        asm,
        format!("{who}: warm-up"),
        "fn condenser_warm(state: ptr<function, CondenserState>, sample: Sample, fetched: Fetched)",
        &c.warm_up().unwrap_or_else(|| "condenser_digest(state, sample, fetched);".into()),
    );
    let scan = c.scan();
    asm.add(format!("{who}: scans"), &format!("const CONDENSER_SCANS: bool = {};\n", scan.is_some()));
    function(
        asm,
        format!("{who}: scan"),
        "fn condenser_scan(state: ptr<function, CondenserState>, sample: Sample)",
        &scan.unwrap_or_default(),
    );
    let second = c.second_sweep();
    asm.add(
        format!("{who}: second sweep"),
        &format!("const CONDENSER_SECOND_SWEEP: bool = {};\n", second.is_some()),
    );
    let (range, keeps) = match second {
        Some(s) => (s.range, s.keeps),
        None => ("return vec2<u32>(end, end);".into(), "return true;".into()),
    };
    function(
        asm,
        format!("{who}: second range"),
        "fn condenser_second_range(state: ptr<function, CondenserState>, first: u32, end: u32) -> vec2<u32>",
        &range,
    );
    function(
        asm,
        format!("{who}: keeps"),
        "fn condenser_keeps(state: ptr<function, CondenserState>, sample: Sample) -> bool",
        &keeps,
    );
}

/// The storage buffers of a condenser's [`ThreadScratch`] arrays and `scratch_index` (nothing
/// without arrays).
fn thread_scratch(arrays: &[ThreadScratch]) -> String {
    if arrays.is_empty() {
        return String::new();
    }
    let mut code: String = arrays
        .iter()
        .zip(THREAD_SCRATCH_BINDING..)
        .map(|(a, binding)| {
            format!(
                "@group(0) @binding({binding}) var<storage, read_write> {}: array<{}>;\n",
                a.name, a.element
            )
        })
        .collect();
    code.push_str(
        "// Element k of dispatch thread `thread` in a thread-scratch array: k-major, so that a warp's\n\
         // lanes at one k touch neighbouring elements.\n\
         fn scratch_index(thread: u32, k: u32) -> u32 {\n    return k * params.thread_count + thread;\n}\n",
    );
    code
}

fn check_scratch(c: &dyn Condenser) -> Result<(), CodegenError> {
    let arrays = c.thread_scratch();
    if arrays.len() > MAX_THREAD_SCRATCH {
        return Err(CodegenError::Options(format!(
            "condenser {} declares {} thread-scratch arrays; at most {MAX_THREAD_SCRATCH} fit",
            c.name(),
            arrays.len()
        )));
    }
    match arrays.iter().find(|a| a.per_thread == 0) {
        Some(a) => Err(CodegenError::Options(format!(
            "condenser {} declares the thread-scratch array {} with 0 elements per thread; it needs at least 1",
            c.name(),
            a.name
        ))),
        None => Ok(()),
    }
}

fn check_memory(c: &dyn Condenser) -> Result<(), CodegenError> {
    match c.memory() {
        RayMemory::Bounded { cells, .. } if !(cells.is_finite() && cells >= 0.0) => {
            Err(CodegenError::Options(format!(
                "condenser {} declares a memory of {cells} cells; it must be finite and >= 0",
                c.name()
            )))
        }
        RayMemory::Bounded { align_steps: 0, .. } => Err(CodegenError::Options(format!(
            "condenser {} aligns its warm-up to 0 steps; it must be at least 1",
            c.name()
        ))),
        _ => Ok(()),
    }
}

fn finish(
    mut asm: Assembler,
    options: KernelOptions,
    mode: Mode,
    user_bindings: Vec<Binding>,
    sizes: (u64, u64, u64),
    float_atomics: bool,
    direct_finish: bool,
) -> Result<Kernel, CodegenError> {
    // The framework's own loops over the axes are written out (see `unroll`).
    let dim = options.dim;
    let unrolled = |source: &str| unroll_axis_loops(source, dim);
    asm.add("shaders/prelude.wgsl", &unrolled(PRELUDE));
    match mode {
        Mode::TwoPass => asm.add("shaders/two_pass.wgsl", &unrolled(TWO_PASS)),
        Mode::Direct => asm.add("shaders/direct.wgsl", &unrolled(DIRECT)),
    }
    if direct_finish {
        asm.add("shaders/direct_finish.wgsl", &unrolled(DIRECT_FINISH));
    }
    let helpers = helpers_used(&asm.source, options.dim);
    if !helpers.is_empty() {
        let header_end = asm.sections[0].lines;
        let mut lines: Vec<&str> = asm.source.lines().collect();
        let helper_lines: Vec<&str> = helpers.lines().collect();
        let count = helper_lines.len();
        lines.splice(header_end..header_end, helper_lines);
        let source = lines.join("\n") + "\n";
        for s in asm.sections.iter_mut().skip(1) {
            s.first_line += count;
        }
        asm.sections.insert(
            1,
            Section { name: "generated vector helpers".into(), first_line: header_end + 1, lines: count },
        );
        asm.source = source;
    }
    let module = validate(&asm.source, &asm.sections, float_atomics)?;
    Ok(Kernel {
        source: asm.source,
        module,
        mode,
        options,
        user_bindings,
        sweep_data_bytes: sizes.0,
        state_bytes: sizes.1,
        output_bytes: sizes.2,
        float_atomics,
        direct_finish,
        combine: None,
        thread_scratch: Vec::new(),
        memory: RayMemory::Unbounded,
    })
}

fn locate(sections: &[Section], line: usize) -> (String, usize) {
    sections
        .iter()
        .rev()
        .find(|s| line >= s.first_line)
        .map(|s| (s.name.clone(), line + 1 - s.first_line))
        .unwrap_or_else(|| ("generated code".into(), line))
}

fn validate(source: &str, sections: &[Section], float_atomics: bool) -> Result<naga::Module, CodegenError> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| {
        let line = e.location(source).map(|l| l.line_number as usize).unwrap_or(0);
        let (snippet, line) = locate(sections, line);
        CodegenError::Parse { snippet, line, message: e.message().to_string() }
    })?;
    let mut caps = Capabilities::default();
    if float_atomics {
        caps |= Capabilities::SHADER_FLOAT32_ATOMIC;
    }
    Validator::new(ValidationFlags::all(), caps).validate(&module).map_err(|e| {
        let line = e.spans().next().map(|(span, _)| span.location(source).line_number as usize).unwrap_or(0);
        let (snippet, line) = locate(sections, line);
        let mut message = e.as_inner().to_string();
        let mut cause = std::error::Error::source(e.as_inner());
        while let Some(c) = cause {
            message.push_str(&format!(": {c}"));
            cause = c.source();
        }
        CodegenError::Validation { snippet, line, message }
    })?;
    Ok(module)
}

/// WGSL constants must be finite: a non-finite `f32` parameter is an error naming it.
fn check_parameters(parameters: &[Parameter]) -> Result<(), CodegenError> {
    match parameters.iter().find(|p| matches!(p.value, ParameterValue::F32(x) if !x.is_finite())) {
        Some(p) => Err(CodegenError::Options(format!(
            "parameter {} is not finite; WGSL constants must be finite numbers",
            p.name
        ))),
        None => Ok(()),
    }
}

fn check_options(options: &KernelOptions) -> Result<(), CodegenError> {
    if options.dim == 0 {
        return Err(CodegenError::Options("dimension must be at least 1".into()));
    }
    if !options.snap_denominator.is_power_of_two() {
        return Err(CodegenError::Options(format!(
            "snap denominator {} must be a power of two",
            options.snap_denominator
        )));
    }
    if options.workgroup_size == 0 || options.workgroup_size > 1024 {
        return Err(CodegenError::Options(format!(
            "workgroup size {} must lie in 1..=1024",
            options.workgroup_size
        )));
    }
    Ok(())
}

/// A two-pass kernel: `sweep` stores the condenser's sweep data, `gather` accumulates it per
/// cell, `finish` writes the output.
pub fn two_pass(
    options: KernelOptions,
    condenser: &dyn Condenser,
    accumulator: &dyn Accumulator,
) -> Result<Kernel, CodegenError> {
    check_options(&options)?;
    check_memory(condenser)?;
    check_scratch(condenser)?;
    check_parameters(&condenser.parameters())?;
    check_parameters(&accumulator.parameters())?;
    let mut asm = Assembler::default();
    asm.add("generated header", &header(&options));
    let (mut next, mut bindings) = (0, Vec::new());
    condenser_sections(&mut asm, condenser, &mut next, &mut bindings);
    let who = format!("accumulator {}", accumulator.name());
    parameters_and_bindings(
        &mut asm,
        &who,
        &accumulator.parameters(),
        &accumulator.bindings(),
        &mut next,
        &mut bindings,
    );
    asm.add(
        format!("{who}: types"),
        &format!(
            "alias AccumulatorState = {};\nalias Output = {};\n",
            accumulator.state(),
            accumulator.output()
        ),
    );
    asm.add_unless_empty(format!("{who}: helpers"), &accumulator.helpers());
    function(
        &mut asm,
        format!("{who}: begin"),
        "fn accumulator_begin(cell: u32, centre: Vec) -> AccumulatorState",
        &accumulator.begin(),
    );
    function(
        &mut asm,
        format!("{who}: add"),
        "fn accumulator_add(state: ptr<function, AccumulatorState>, data: SweepData, direction: u32)",
        &accumulator.add(),
    );
    function(
        &mut asm,
        format!("{who}: finish"),
        "fn accumulator_finish(state: AccumulatorState, cell: u32) -> Output",
        &accumulator.finish(),
    );
    function(
        &mut asm,
        format!("{who}: gathers"),
        "fn accumulator_gathers(cell: u32) -> bool",
        &accumulator.gathers(),
    );
    let sizes = (
        crate::types::stride_of(&condenser.sweep_data()) as u64,
        crate::types::stride_of(&accumulator.state()) as u64,
        crate::types::stride_of(&accumulator.output()) as u64,
    );
    let kernel = finish(asm, options, Mode::TwoPass, bindings, sizes, false, false)?;
    Ok(Kernel {
        combine: accumulator.combine(),
        thread_scratch: condenser.thread_scratch(),
        memory: condenser.memory(),
        ..kernel
    })
}

/// A direct-mode kernel: `sweep` hands each sample's sweep data to the store's atomics.
pub fn direct(
    options: KernelOptions,
    condenser: &dyn Condenser,
    store: &dyn DirectStore,
) -> Result<Kernel, CodegenError> {
    direct_kernel(options, condenser, store, None)
}

/// A direct-mode kernel whose atomics are turned into the final output by `finisher` in a
/// `finish` pass after the last batch (binding 5 holds the finished output).
pub fn direct_finished(
    options: KernelOptions,
    condenser: &dyn Condenser,
    store: &dyn DirectStore,
    finisher: &dyn DirectFinish,
) -> Result<Kernel, CodegenError> {
    direct_kernel(options, condenser, store, Some(finisher))
}

fn direct_kernel(
    options: KernelOptions,
    condenser: &dyn Condenser,
    store: &dyn DirectStore,
    finisher: Option<&dyn DirectFinish>,
) -> Result<Kernel, CodegenError> {
    check_options(&options)?;
    check_memory(condenser)?;
    check_scratch(condenser)?;
    check_parameters(&condenser.parameters())?;
    check_parameters(&store.parameters())?;
    if let Some(f) = finisher {
        check_parameters(&f.parameters())?;
    }
    let mut asm = Assembler::default();
    asm.add("generated header", &header(&options));
    let (mut next, mut bindings) = (0, Vec::new());
    condenser_sections(&mut asm, condenser, &mut next, &mut bindings);
    let who = format!("store {}", store.name());
    parameters_and_bindings(&mut asm, &who, &store.parameters(), &store.bindings(), &mut next, &mut bindings);
    let (element, float_atomics) = match store.output() {
        DirectOutput::AtomicU32 => ("atomic<u32>", false),
        DirectOutput::AtomicF32 => ("atomic<f32>", true),
    };
    asm.add(
        format!("{who}: output"),
        &format!(
            "const OUTPUT_WORDS_PER_CELL: u32 = {}u;\n@group(0) @binding(4) var<storage, read_write> output: array<{element}>;\n",
            store.words_per_cell()
        ),
    );
    asm.add_unless_empty(format!("{who}: helpers"), &store.helpers());
    function(
        &mut asm,
        format!("{who}: store"),
        "fn direct_store(sample: Sample, data: SweepData)",
        &store.store(),
    );
    let words = 4 * store.words_per_cell() as u64;
    let sizes = match finisher {
        Some(f) => {
            let who = format!("finish {}", f.name());
            parameters_and_bindings(&mut asm, &who, &f.parameters(), &f.bindings(), &mut next, &mut bindings);
            asm.add(format!("{who}: types"), &format!("alias FinishOutput = {};\n", f.output()));
            function(
                &mut asm,
                format!("{who}: finish"),
                "fn direct_finish(cell: u32) -> FinishOutput",
                &f.finish(),
            );
            (0, words, crate::types::stride_of(&f.output()) as u64)
        }
        None => (0, 0, words),
    };
    let kernel = finish(asm, options, Mode::Direct, bindings, sizes, float_atomics, finisher.is_some())?;
    Ok(Kernel {
        combine: store.combine(),
        thread_scratch: condenser.thread_scratch(),
        memory: condenser.memory(),
        ..kernel
    })
}

#[cfg(test)]
mod tests {
    use super::DriftSegments;

    #[test]
    fn drift_segments_shorten_slow_directions_only() {
        let d = DriftSegments { edge_visits: 5300, shortest: 64 };
        // 1.3 degrees off an axis: 5300 x 0.0227 = 120.3, rounded up.
        assert_eq!(d.segment_steps(1.3f64.to_radians().tan(), 254), 121);
        // Steep directions keep the longest segments.
        assert_eq!(d.segment_steps(10.3f64.to_radians().tan(), 384), 384);
        assert_eq!(d.segment_steps(1.0, 320), 320);
        // An exactly axis-parallel direction gets the shortest, never below it.
        assert_eq!(d.segment_steps(0.0, 384), 64);
        // Never longer than the longest, even where the shortest is.
        assert_eq!(d.segment_steps(0.0, 40), 40);
    }
}
