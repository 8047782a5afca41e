//! The user's side of a kernel: condensers, accumulators and direct-mode stores as WGSL
//! snippets (thesis 4.1, 5.5–5.7).
//!
//! Each snippet is the *body* of a function whose signature the generator writes:
//!
//! | snippet | generated signature |
//! | --- | --- |
//! | [`Condenser::init`] | `fn condenser_init(state: ptr<function, CondenserState>, ray: RayInfo)` |
//! | [`Condenser::fetch`] | `fn condenser_fetch(sample: Sample) -> Fetched` |
//! | [`Condenser::digest`] | `fn condenser_digest(state: ptr<function, CondenserState>, sample: Sample, fetched: Fetched)` |
//! | [`Condenser::emit`] | `fn condenser_emit(state: ptr<function, CondenserState>, sample: Sample) -> SweepData` |
//! | [`Condenser::warm_up`] | `fn condenser_warm(state: ptr<function, CondenserState>, sample: Sample, fetched: Fetched)` |
//! | [`Condenser::scan`] | `fn condenser_scan(state: ptr<function, CondenserState>, sample: Sample)` |
//! | [`Accumulator::begin`] | `fn accumulator_begin(cell: u32, centre: Vec) -> AccumulatorState` |
//! | [`Accumulator::add`] | `fn accumulator_add(state: ptr<function, AccumulatorState>, data: SweepData, direction: u32)` |
//! | [`Accumulator::finish`] | `fn accumulator_finish(state: AccumulatorState, cell: u32) -> Output` |
//! | [`Accumulator::gathers`] | `fn accumulator_gathers(cell: u32) -> bool` |
//! | [`DirectStore::store`] | `fn direct_store(sample: Sample, data: SweepData)` |
//! | [`DirectFinish::finish`] | `fn direct_finish(cell: u32) -> FinishOutput` |
//!
//! `Sample` has `position: Vec` (cell units), `line_offset: Vec` (from `position` to the ray's
//! exact line, cell units), `cell: u32` (linear cell index, or `NO_CELL`), `step: u32`,
//! `direction: u32`, `step_length: f32` (cell units), `storage: u32` (direction-local storage
//! index), and the facts of its part that the GPU's snippets need at every sample, taken from
//! the walk's registers rather than the `parts` buffer: `part: u32` (index into `parts`),
//! `kind: u32` (`KIND_SNAP` or `KIND_UNIFORM`) and `major: u32` (the axis along which its ray
//! advances most per step: SnapToGrid's one layer per step, Uniform's largest direction
//! component).
//! `RayInfo` has `lattice_cell: u32`, `steps: u32` (the ray's samples), `direction: u32`,
//! `lane: u32`, the thread's index in its workgroup (`0..WORKGROUP_SIZE`), for a condenser that
//! keeps part of its state in workgroup memory, and `thread: u32`, the thread's index in the
//! dispatch (`0..params.thread_count`), for one that keeps part of it in a
//! [`ThreadScratch`] array (element k of the thread at `scratch_index(thread, k)`).
//! `Vec` is `vecN<f32>` for n in 2..=4, `f32` for n = 1 and `array<f32, n>` above 4.

use crate::types::{StructDef, WgslType};

/// A static parameter, pasted into the kernel as a WGSL `const` (thesis 5.5.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// WGSL identifier.
    pub name: String,
    /// Value.
    pub value: ParameterValue,
}

/// Value of a [`Parameter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParameterValue {
    /// `f32` constant.
    F32(f32),
    /// `u32` constant.
    U32(u32),
    /// `i32` constant.
    I32(i32),
    /// `bool` constant.
    Bool(bool),
}

impl Parameter {
    /// A parameter named `name`.
    pub fn new(name: impl Into<String>, value: ParameterValue) -> Self {
        Self { name: name.into(), value }
    }

    /// The WGSL `const` declaration.
    pub fn wgsl(&self) -> String {
        let (ty, v) = match self.value {
            ParameterValue::F32(x) => ("f32", format_f32(x)),
            ParameterValue::U32(x) => ("u32", format!("{x}u")),
            ParameterValue::I32(x) => ("i32", format!("{x}i")),
            ParameterValue::Bool(x) => ("bool", x.to_string()),
        };
        format!("const {}: {ty} = {v};\n", self.name)
    }
}

/// Exact WGSL spelling of a finite `f32` (WGSL has no literal for infinities or NaN; the
/// kernel builder rejects such parameters).
pub fn format_f32(x: f32) -> String {
    format!("{x:?}f")
}

/// How a dynamic binding is accessed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// `var<storage, read>`
    Read,
    /// `var<storage, read_write>`
    ReadWrite,
}

/// A dynamic parameter: a storage buffer in bind group 1 (thesis 5.5.2). Bindings are
/// numbered in the order condenser, accumulator or store declare them.
#[derive(Debug, Clone, PartialEq)]
pub struct Binding {
    /// WGSL identifier.
    pub name: String,
    /// WGSL type, e.g. `array<f32>`.
    pub ty: String,
    /// Access mode.
    pub access: Access,
    /// Set for an array split over several buffers (see [`Binding::read_chunked`]).
    pub chunking: Option<Chunking>,
}

/// How a read-only array larger than one binding is split over several.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunking {
    /// Element type.
    pub element: WgslType,
    /// Elements per buffer (every buffer but the last is full).
    pub elements_per_chunk: u32,
    /// Number of buffers.
    pub chunks: u32,
}

impl Binding {
    /// A read-only storage binding.
    pub fn read(name: impl Into<String>, ty: impl Into<String>) -> Self {
        Self { name: name.into(), ty: ty.into(), access: Access::Read, chunking: None }
    }

    /// A read-write storage binding.
    pub fn read_write(name: impl Into<String>, ty: impl Into<String>) -> Self {
        Self { name: name.into(), ty: ty.into(), access: Access::ReadWrite, chunking: None }
    }

    /// A read-only array of `element`s that may exceed one binding: it becomes the buffers
    /// `NAME_0 .. NAME_{chunks-1}` of `elements_per_chunk` elements each and the accessor
    /// `fn NAME_at(index: u32) -> T`, which kernels use instead of indexing. The host passes
    /// the whole array; the runtime splits it.
    pub fn read_chunked(
        name: impl Into<String>,
        element: WgslType,
        elements_per_chunk: u32,
        chunks: u32,
    ) -> Self {
        let ty = format!("array<{element}>");
        Self {
            name: name.into(),
            ty,
            access: Access::Read,
            chunking: Some(Chunking {
                element,
                elements_per_chunk: elements_per_chunk.max(1),
                chunks: chunks.max(1),
            }),
        }
    }

    /// How many buffers the binding takes.
    pub fn buffers(&self) -> u32 {
        self.chunking.as_ref().map_or(1, |c| c.chunks)
    }

    /// A chunked binding sized so that `elements` elements fit buffers of at most
    /// `max_binding_bytes` bytes.
    pub fn read_chunked_for(
        name: impl Into<String>,
        element: WgslType,
        elements: u64,
        max_binding_bytes: u64,
    ) -> Self {
        let stride = crate::types::stride_of(&element) as u64;
        let per_chunk = (max_binding_bytes / stride).clamp(1, u32::MAX as u64);
        let chunks = elements.div_ceil(per_chunk).max(1);
        Self::read_chunked(name, element, per_chunk as u32, chunks as u32)
    }
}

/// A per-thread array of a condenser's state in device memory: the storage buffer `name`
/// (`array<element>`, group 0, bindings from [`crate::kernel::THREAD_SCRATCH_BINDING`] on, in
/// declaration order) with `per_thread` elements for each thread of the dispatch, which the
/// runtime allocates. Element k of thread t is `name[scratch_index(t, k)]`, at
/// `k * params.thread_count + t`, so that a warp's lanes at one k touch neighbouring words.
/// Unlike a function-scope array it is not zeroed at each thread's start (WGSL zeroes every
/// variable, so a kilobyte-sized array in the state is that much memory written per thread
/// before its first sample): the condenser must write an element before it reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct ThreadScratch {
    /// WGSL identifier of the storage buffer.
    pub name: String,
    /// Element type (host-shareable).
    pub element: WgslType,
    /// Elements per thread.
    pub per_thread: u32,
}

impl ThreadScratch {
    /// The array `name` of `per_thread` `element`s per thread.
    pub fn new(name: impl Into<String>, element: WgslType, per_thread: u32) -> Self {
        Self { name: name.into(), element, per_thread }
    }

    /// Bytes per thread.
    pub fn bytes_per_thread(&self) -> u64 {
        crate::types::stride_of(&self.element) as u64 * self.per_thread as u64
    }
}

/// What a ray remembers as it walks (thesis "information condensation").
pub trait Condenser {
    /// Name used in error messages.
    fn name(&self) -> &str;
    /// Per-ray state; its WGSL name is replaced by `CondenserState`.
    fn state(&self) -> StructDef;
    /// Type of the sweep data emitted at each sample (alias `SweepData`). Two-pass mode keeps
    /// it in a storage buffer, so it must be host-shareable.
    fn sweep_data(&self) -> WgslType;
    /// Body of `condenser_init`: sets up the thread's state in place, before its first sample.
    /// `*state` arrives zeroed (WGSL zero-initialises every variable), so a state that starts
    /// at zero needs an empty body. The state is never returned or copied: a large one (the AO
    /// occluder stack is 5 KiB) would be copied once per thread.
    fn init(&self) -> String;
    /// Body of `condenser_digest`; `fetched` is what `condenser_fetch` loaded for the sample.
    fn digest(&self) -> String;
    /// Body of `condenser_emit`.
    fn emit(&self) -> String;
    /// Static parameters.
    fn parameters(&self) -> Vec<Parameter> {
        Vec::new()
    }
    /// Dynamic inputs (bind group 1).
    fn bindings(&self) -> Vec<Binding> {
        Vec::new()
    }
    /// Per-thread arrays of the state in device memory ([`ThreadScratch`]); none by default.
    fn thread_scratch(&self) -> Vec<ThreadScratch> {
        Vec::new()
    }
    /// Extra WGSL functions the snippets call.
    fn helpers(&self) -> String {
        String::new()
    }
    /// How far back along the ray the state remembers: a segment of a ray (see
    /// [`crate::KernelOptions::segment_steps`]) warms up over a bounded memory, or from the
    /// ray's start over an unbounded one.
    fn memory(&self) -> RayMemory {
        RayMemory::Unbounded
    }
    /// Body of `condenser_warm(state, sample, fetched)`, which digests a sample whose sweep
    /// data is not needed (the warm-up before a ray segment). It must leave the state as
    /// `digest` would for every later emit; the default calls `condenser_digest`.
    fn warm_up(&self) -> Option<String> {
        None
    }
    /// The memory a sample's digest reads, loaded ahead: the type `Fetched` and the body of
    /// `condenser_fetch(sample) -> Fetched`, which must not depend on the state. The kernel
    /// fetches each sample one step before it digests it, so that a GPU thread waits on the
    /// next sample's loads while it digests the current one rather than in turn; `None` (the
    /// default) fetches nothing (`Fetched` is a `u32` 0). The sample may be outside the grid
    /// (`cell == NO_CELL`).
    fn fetch(&self) -> Option<Fetch> {
        None
    }
    /// Body of `condenser_scan(state, sample)`, or `None` (the default) for none. With a
    /// body the kernel calls it, after `condenser_init`, for every sample the thread will
    /// digest (its ray, or its ray segment), in order, before the warm-up: a condenser can
    /// gather there a bound over exactly the receivers its state will serve.
    fn scan(&self) -> Option<String> {
        None
    }
    /// A second sweep over part of the thread's samples, or `None` (the default) for one
    /// sweep. With one, the kernel sweeps the thread's steps `[first, end)` as usual, then
    /// asks `condenser_second_range` for the steps to sweep again and sweeps those, warmed up
    /// over the memory before them as a segment is. Each sweep stores only the samples its
    /// `condenser_keeps` accepts, and each sample must be kept by exactly one of the two: a
    /// condenser can serve two kinds of receiver with two differently kept states.
    fn second_sweep(&self) -> Option<SecondSweep> {
        None
    }
}

/// A condenser's second sweep over part of each thread's samples ([`Condenser::second_sweep`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SecondSweep {
    /// Body of `fn condenser_second_range(state: ptr<function, CondenserState>, first: u32,
    /// end: u32) -> vec2<u32>`: called after the first sweep of steps `[first, end)` (the
    /// thread's ray or segment); sets the state up for the second sweep and returns its steps
    /// `[x, y)`, within `[first, end)` (`x >= y`: no second sweep).
    pub range: String,
    /// Body of `fn condenser_keeps(state: ptr<function, CondenserState>, sample: Sample) ->
    /// bool`: whether the current sweep stores the sweep data of `sample`.
    pub keeps: String,
}

/// A condenser's loads ahead of its digest ([`Condenser::fetch`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Fetch {
    /// What `condenser_fetch` returns (alias `Fetched`).
    pub fetched: WgslType,
    /// Body of `fn condenser_fetch(sample: Sample) -> Fetched`.
    pub body: String,
}

/// How much of a ray's past a condenser's state depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RayMemory {
    /// The state may depend on every earlier sample (e.g. a running maximum).
    Unbounded,
    /// What `emit` returns at a sample depends only on the samples at most this far before it
    /// along the ray, in cells (e.g. an occluder stack cut at a falloff distance), given the
    /// state at a ray step that is a multiple of `align_steps`. A segment that starts its walk
    /// this far before its first sample, moved back to such a step, gets exactly the whole
    /// ray's sweep data.
    Bounded {
        /// Distance along the ray in cells (finite, >= 0).
        cells: f32,
        /// The warm-up starts at a ray step that is a multiple of this (>= 1; 1 for a state
        /// that depends on nothing older than `cells`).
        align_steps: u32,
    },
}

/// How the sweep data of all directions becomes output in two-pass mode (thesis alg. 4).
pub trait Accumulator {
    /// Name used in error messages.
    fn name(&self) -> &str;
    /// Per-cell state kept in a storage buffer between batches (alias `AccumulatorState`).
    fn state(&self) -> WgslType;
    /// Output element type (alias `Output`), read back by the host.
    fn output(&self) -> WgslType;
    /// Body of `accumulator_begin`.
    fn begin(&self) -> String;
    /// Body of `accumulator_add`.
    fn add(&self) -> String;
    /// Body of `accumulator_finish`. `params.directions_swept` is the number of directions
    /// swept so far (all of them after the last batch; fewer after a progressive step), the
    /// count a normalised result divides by.
    fn finish(&self) -> String;
    /// Body of `fn accumulator_gathers(cell: u32) -> bool`: whether the gather reads any sweep
    /// data at `cell` (default: every cell). A cell it skips keeps the state `begin` gave it
    /// and still gets `finish`, so cells whose output does not depend on the sweep save the
    /// lookups of every direction.
    fn gathers(&self) -> String {
        "return true;".into()
    }
    /// How the states of runs over disjoint sets of directions combine, if they do: `Some`
    /// when the state is words that `add` only adds to, starting from the zeros `begin`
    /// returns, so that the states of several devices sum word by word to the state of one
    /// run (default `None`: the kernel runs on one device only).
    fn combine(&self) -> Option<WordSum> {
        None
    }
    /// Static parameters.
    fn parameters(&self) -> Vec<Parameter> {
        Vec::new()
    }
    /// Dynamic inputs (bind group 1, after the condenser's).
    fn bindings(&self) -> Vec<Binding> {
        Vec::new()
    }
    /// Extra WGSL functions the snippets call.
    fn helpers(&self) -> String {
        String::new()
    }
}

/// How per-cell accumulator words from several devices combine: summed word by word as
/// `u32` (wrapping, e.g. vote counters) or as `f32` (e.g. obscurance sums).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WordSum {
    /// Words are `u32`, summed.
    U32,
    /// Words are `f32` bits, summed as `f32`.
    F32,
}

/// The output buffer of a direct-mode kernel (`@group(0) @binding(4) var<storage, read_write> output`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DirectOutput {
    /// `array<atomic<u32>>`
    AtomicU32,
    /// `array<atomic<f32>>` (needs the `SHADER_FLOAT32_ATOMIC` feature).
    AtomicF32,
}

/// How sweep data is stored at once in direct mode (thesis alg. 2).
pub trait DirectStore {
    /// Name used in error messages.
    fn name(&self) -> &str;
    /// Element type of the output buffer.
    fn output(&self) -> DirectOutput;
    /// Output words per cell.
    fn words_per_cell(&self) -> u32 {
        1
    }
    /// Body of `direct_store`.
    fn store(&self) -> String;
    /// How the words of runs over disjoint sets of directions combine (see
    /// [`Accumulator::combine`]; default `None`).
    fn combine(&self) -> Option<WordSum> {
        None
    }
    /// Static parameters.
    fn parameters(&self) -> Vec<Parameter> {
        Vec::new()
    }
    /// Dynamic inputs (bind group 1, after the condenser's).
    fn bindings(&self) -> Vec<Binding> {
        Vec::new()
    }
    /// Extra WGSL functions the snippet calls.
    fn helpers(&self) -> String {
        String::new()
    }
}

/// Turns a direct-mode output into the final per-cell output after the last batch (for
/// example an average from a sum), so the result never needs a trip through the host.
pub trait DirectFinish {
    /// Name used in error messages.
    fn name(&self) -> &str;
    /// Element type of the final output (alias `FinishOutput`, `@group(0) @binding(5)`).
    fn output(&self) -> WgslType;
    /// Body of `direct_finish`; it reads the store's atomics (`atomicLoad(&output[i])`).
    /// `params.directions_swept` is the number of directions swept so far (see
    /// [`Accumulator::finish`]).
    fn finish(&self) -> String;
    /// Static parameters.
    fn parameters(&self) -> Vec<Parameter> {
        Vec::new()
    }
    /// Dynamic inputs (bind group 1, after the store's).
    fn bindings(&self) -> Vec<Binding> {
        Vec::new()
    }
}
