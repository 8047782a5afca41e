//! The line-sweep AO kernel: a condenser holding a monotone occluder stack, and an
//! accumulator averaging the azimuths. Its whole WGSL functions live in `shaders/ao_*.wgsl`, the
//! condenser's function bodies here, each beside its Rust twin.
//!
//! The stack holds the samples already passed on the ray that can still occlude a later
//! pixel: with tangent elevation 0, an older sample no higher than a newer one never can (the
//! newer one is nearer and at least as high, so it shadows it for every later pixel), so it
//! is popped when the newer one is pushed. Heights thus increase from the top (nearest) to
//! the bottom (farthest). Each pixel walks the stack from the top, which meets occluders in
//! the order of the outward walk, and stops at the first one whose falloff weight is below
//! the cutoff, dropping it and everything beyond for good. The stack holds at most
//! `capacity` entries; when it is full the farthest entry is dropped.
//!
//! The walk also stops early, which the CPU twin does not need to: each entry keeps a bound
//! on how steeply the entries below it rise, so the elevation of every farther occluder is
//! bounded by that of the entry or of its bound's rise at the falloff reach; once it cannot
//! beat the elevation (or weighted value) found so far, nothing farther adds. On the far side
//! of a dome or down a slope the stack holds every sample within reach while only the nearest
//! few can add.
//!
//! `largest` also pops an entry that lies on or under the chord from the new sample to the
//! entry below it, for every receiver offset (Timonen's hull, after Timonen and Westerholm
//! 2010): from every later receiver its elevation is at most the larger of the chord's ends
//! (the elevation along a straight chord is monotone), so it can never be the horizon, and it
//! is the largest weighted occluder only where the falloff favours it over both. Every entry is
//! popped once, so the walks that found a deep maximum again at every step on the far side of
//! a dome end at the hull's few entries. The walk is still exact over what the stack holds, and
//! with `--falloff inf` the result is the exact horizon; with falloff it is an approximation of
//! the exact `largest` (RMSE 0.0010, at most 0.025, on the built-in scene at 1920x1080 with 16
//! directions). A chord's far end must lie in the same block of [`HULL_BLOCK_STEPS`] ray steps
//! as the entry and within the reach of the new sample, so that the stack from a block's first
//! step on depends on no earlier sample: a segment that warms up from a block boundary
//! ([`StackKind::warm_up_align`]) holds exactly what the whole ray holds. The integral needs every new
//! maximum, so it pops by dominance only, and so does `largest` with a normal map
//! ([`StackKind::of`]): a downhill tangent counts occluders below the horizontal, where the near
//! low ones a chord would drop weigh the most (on `tests/ao_normals.rs`'s scene the hull made
//! the RMSE 0.0042-0.0050 against the exact maximum, at the issue's bound).
//!
//! That hull is [`StackKind::OffsetHull`]. Where asked for, `largest` with a falloff keeps
//! [`StackKind::EndsHull`] instead, faster and less exact:
//! the pops test an entry at the two ends of the receivers' offsets only (two heights, not the
//! kinks between), a chord may reach anywhere within the new sample's reach (no blocks, so
//! warm-ups start at the reach, not a block boundary), and the walk needs no slope bounds: on a
//! hull the elevation from a receiver rises to the tangent and falls beyond it, where every
//! entry is also farther and weighs less, so the walk stops where the elevation falls. On the
//! built-in scene at 1920x1080 with 16 directions it differs from the offset hull by RMSE
//! 0.00034; at 160x120 it is within 0.0028 of the brute force over the same samples (the
//! offset hull 0.0013), but its long chords pop near occluders the falloff favours beside thin
//! spikes (RMSE 0.0059 on `tests/ao_stability.rs`'s spiked scene, above the issue's 0.005 for
//! `largest`, which the offset hull keeps). Both its pops and its stop are approximations of
//! the exact maximum; the CPU twin makes the same ones. On an H100 it takes `largest` at 1080p
//! with 16 directions 1.08 ms against 1.26-1.33, and with 64 directions 3.44-3.47 against
//! 4.72-4.74.
//!
//! On the GPU the stack is a plain array of 16-byte entries (one load per entry) whose live
//! entries are `bottom..top`: dropped far entries only raise `bottom`, an emptied stack starts
//! again at slot 0, and a push onto the last slot first moves the live entries down to slot 0.
//! So a ray touches only as many slots as its stack ever held at once (one on flat ground),
//! where a ring buffer drifts through all of its slots: on an H100, whole rays at 1920x1080
//! with 16 directions and 256-entry stacks took 11.4 ms this way against 18.3 ms with a ring
//! of four separate arrays. The top entry lives in the state itself (`head`), not in its slot,
//! and the state keeps a copy of the entry below it (`second`, which a push knows without a
//! load: it is the entry its pops stop at): on flat ground a push pops the head and makes the
//! new one without touching the array, and a sample's walk and push read the array only from
//! their third visit on. Those first two visits, and the push's first two dominance tests,
//! are computed side by side before either is applied, so that a GPU, whose warps run a
//! sample's work as one chain of dependent latencies, waits once for both; only a third visit
//! or pop on enters a loop.
//!
//! With a normal map each pixel starts at its tangent elevation (the WGSL hook `tangent_sin`),
//! and each thread sweeps its samples twice (the framework's second sweep). The first serves
//! the receivers whose tangent does not fall along the ray, with the plain stack. The second
//! serves those with a downhill tangent, over the steps from the first to the last of them
//! (warmed up before them as a segment is). Its stack pops an older sample only when it is
//! lower than the newer one by a margin per pixel of distance (the hook `tangent_drop`): the
//! largest its receivers need, which the condenser's scan gathers over the ray or segment
//! before the walk. Each receiver's result comes from the sweep that serves it; the other
//! sweep only pushes it. See [`super::normals`] for why that keeps the stack exact, and why
//! one stack for both kinds cost more.

use std::collections::VecDeque;
use std::ops::Range;

use linesweep_core::cpu::{CpuAccumulator, CpuCondenser, Sample};
use linesweep_wgsl::{
    Accumulator, AtomicAddF32, Binding, Condenser, DirectFinish, DirectOutput, DirectStore, Fetch, Parameter,
    ParameterValue, RayMemory, SecondSweep, StructDef, ThreadScratch, WgslType, WordSum,
};

use super::estimator::{Camera, Estimator, Falloff, Walk, depth_valid, distance_f32, obscurance};
use super::normals::{Tangents, tangent_wgsl};
use super::occluder::{OCCLUDER_WGSL, Occluder, pack_entry, unpack_entry};

/// The AO condenser over a depth map of `width * height` pixels.
#[derive(Debug, Clone)]
pub struct ObscuranceCondenser<'a> {
    /// Depth per pixel, row-major.
    pub depth: &'a [f32],
    /// Estimator.
    pub estimator: Estimator,
    /// The camera (world units per pixel, per receiver in pinhole mode).
    pub camera: Camera,
    /// Falloff and cutoff.
    pub falloff: Falloff,
    /// The falloff cutoff distance in pixels for the nearest receiver
    /// ([`super::AoParams::reach_pixels`]); `None` without a cutoff.
    pub reach_cells: Option<f64>,
    /// Depth below this is "no geometry".
    pub invalid_below: f32,
    /// Capacity of the occluder stack (a power of two).
    pub capacity: u32,
    /// Image width and height in pixels.
    pub dims: [u32; 2],
    /// Whether occluders are interpolated onto the exact line (else each sample keeps its
    /// pixel centre's depth).
    pub interpolate: bool,
    /// Per direction, the minor axis of its SnapToGrid pattern (`None` for Uniform or without
    /// interpolation), along which occluders are interpolated onto the exact line. The CPU twin reads it here; the
    /// kernel reads the same from its part records.
    pub snap_minor_axis: Vec<Option<usize>>,
    /// Largest buffer binding of the device: the depth map is split into buffers of this size.
    pub max_binding_bytes: u64,
    /// Whether the depth binding holds the column-major plane after the row-major one
    /// ([`depth_planes`]), read by the parts whose neighbouring rays are rows.
    pub column_plane: bool,
    /// The normal map's tangents (bindings `normal` and `normal_azimuth`); `None` starts every
    /// pixel at the horizontal.
    pub tangents: Option<&'a Tangents>,
    /// Where the kernel keeps each thread's stack entries.
    pub stack_memory: StackMemory,
    /// What the stack keeps ([`StackKind::of`]).
    pub stack: StackKind,
}

/// Where the AO kernel keeps each thread's occluder stack array (the head and the entry below
/// it are always in the thread's state).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StackMemory {
    /// In the thread's state, function-scope arrays: registers and the driver's local memory.
    /// WGSL zeroes them at every thread's start (5 KiB for a 256-entry stack), which costs a
    /// GPU that much memory traffic per thread before its first sample.
    Private,
    /// The entries and their slope bounds in two storage buffers of every thread's
    /// `capacity` slots ([`linesweep_wgsl::ThreadScratch`]: slot s of dispatch thread t at
    /// `s * threads + t`, so that a warp's lanes at one slot touch neighbouring entries), which
    /// no thread zeroes: only the slots a stack reaches are ever written. On an H100 at
    /// 1920x1080 with 16 directions `largest` takes 1.61 ms against 1.76 ms with
    /// [`StackMemory::Private`], and at 1024x436 both estimators are 12-14% faster; the
    /// buffers take `20 * capacity` bytes per thread (685 MB at 1080p with 16 directions).
    Storage,
    /// The entries in workgroup memory, for workgroups of [`WORKGROUP_STACK_LANES`] threads,
    /// slot-major (slot s of lane l at `s * WORKGROUP_SIZE + l`); their slope bounds stay in
    /// the state. llvmpipe compiles this kernel in seconds where the function-scope entries of
    /// a 256-entry stack take it over a minute. It runs shallow stacks (the built-in scene) as
    /// fast or faster, but deep ones (a slope in the height field, as in `examples/ao_frames.rs`)
    /// 2-3x slower. A GPU's workgroup memory holds too few such stacks.
    Workgroup,
}

/// Threads per workgroup of a kernel with [`StackMemory::Workgroup`]: llvmpipe's SIMD width
/// (8 f32 lanes of AVX2), so that a workgroup is one SIMD group (smaller workgroups come out
/// wrong on lavapipe 22.3, with either stack memory: a driver bug, see
/// [`linesweep_wgsl::KernelOptions::with_workgroup_size`]).
pub const WORKGROUP_STACK_LANES: u32 = 8;

impl StackMemory {
    /// The thread-scratch arrays of [`StackMemory::Storage`] for stacks of `capacity` entries:
    /// the entries, then their slope bounds.
    fn storage_arrays(capacity: u32) -> [ThreadScratch; 2] {
        [
            ThreadScratch::new("stack_entries", WgslType::VecU32(4), capacity),
            ThreadScratch::new("stack_slopes", WgslType::F32, capacity),
        ]
    }

    /// Bytes of the entries' storage buffer that [`StackMemory::Storage`] takes for stacks of
    /// `capacity` entries and `threads` threads (16 per entry).
    pub fn storage_entry_bytes(capacity: u32, threads: u64) -> u64 {
        let [entries, _] = Self::storage_arrays(capacity);
        entries.bytes_per_thread() * threads
    }

    /// Bytes of device memory that [`StackMemory::Storage`] takes for stacks of `capacity`
    /// entries and `threads` threads: the entries and their 4-byte slope bounds.
    pub fn storage_bytes(capacity: u32, threads: u64) -> u64 {
        Self::storage_arrays(capacity).iter().map(|a| a.bytes_per_thread() * threads).sum()
    }

    /// Bytes of workgroup memory that [`StackMemory::Workgroup`] takes for stacks of
    /// `capacity` entries (16 per entry and lane).
    pub fn workgroup_bytes(capacity: u32) -> u64 {
        16 * capacity as u64 * WORKGROUP_STACK_LANES as u64
    }

    /// The WGSL of the workgroup's entries and the accessors `stack_slot(state, slot) ->
    /// StackEntry` and `stack_set(state, slot, entry)`, for stacks of `capacity` entries.
    fn wgsl(self, capacity: u32) -> String {
        let (decl, entry, slope) = match self {
            StackMemory::Private => (String::new(), "(*state).entries[slot]", "(*state).slope[slot]"),
            StackMemory::Workgroup => (
                format!(
                    "// The stack entries of the workgroup's threads, slot-major: slot s of lane l at s * WORKGROUP_SIZE + l.\n\
                     var<workgroup> stack_entries: array<vec4<u32>, {n}>;\n\
                     \n",
                    n = capacity * WORKGROUP_STACK_LANES
                ),
                "stack_entries[slot * WORKGROUP_SIZE + (*state).lane]",
                "(*state).slope[slot]",
            ),
            // The thread-scratch arrays `stack_entries` and `stack_slopes` (declared by the
            // generator).
            StackMemory::Storage => (
                String::new(),
                "stack_entries[scratch_index((*state).thread, slot)]",
                "stack_slopes[scratch_index((*state).thread, slot)]",
            ),
        };
        format!(
            "{decl}// Slot `slot` of the thread's stack array.\n\
             fn stack_slot(state: ptr<function, CondenserState>, slot: u32) -> StackEntry {{\n    \
                 return StackEntry({entry}, {slope});\n\
             }}\n\n\
             fn stack_set(state: ptr<function, CondenserState>, slot: u32, e: StackEntry) {{\n    \
                 {entry} = e.entry;\n    \
                 {slope} = e.slope;\n\
             }}\n"
        )
    }
}

impl ObscuranceCondenser<'_> {
    /// The reach in pixels as the kernels compare it (`f32::MAX` without a cutoff).
    fn reach_cells_f32(&self) -> f32 {
        self.reach_cells.map_or(f32::MAX, |r| r as f32)
    }

    /// Whether the stack is the hull that holds at every receiver offset (chord pops of the
    /// kernel's `HULL`).
    fn hull(&self) -> bool {
        self.stack == StackKind::OffsetHull
    }
}

/// What a sweep's occluder stack keeps and how a receiver walks it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StackKind {
    /// Every occluder that no newer one is at least as high as at every receiver offset (by
    /// the tangent margin with a normal map), walked with slope bounds: exact over the stack.
    /// The integral's, and `largest`'s with a normal map, where a downhill tangent counts the
    /// near low occluders a chord would drop.
    Dominance,
    /// Timonen's hull that holds at every receiver offset (chords within blocks of
    /// [`HULL_BLOCK_STEPS`] steps), walked with slope bounds: exact over the stack, and with
    /// `--falloff inf` the exact horizon. `largest`'s without a normal map, by default.
    OffsetHull,
    /// Timonen's hull that holds at the two ends of the receivers' offsets, -1/2 and 1/2 (a
    /// dominance and a chord test at both per pop, a chord's far end anywhere within the new
    /// sample's reach), walked from the nearest entry outwards at the receiver's own offset
    /// until the elevation falls (past the tangent every farther hull entry is lower and, being
    /// farther, weighs less), the weight cannot beat the best, or the reach ends. `largest`'s
    /// with a falloff and without a normal map where asked for ([`super::AoParams::ends_hull`]).
    EndsHull,
}

impl StackKind {
    /// The stack of a sweep with `estimator`, with or without a normal map (`normals`), under
    /// `falloff`, where `ends_hull` ([`super::AoParams::ends_hull`]) allows [`Self::EndsHull`].
    pub fn of(estimator: Estimator, normals: bool, falloff: &Falloff, ends_hull: bool) -> Self {
        if estimator != Estimator::Largest || normals {
            StackKind::Dominance
        } else if ends_hull && falloff.radius_sq.is_some() {
            StackKind::EndsHull
        } else {
            StackKind::OffsetHull
        }
    }

    /// Whether the stack is one of Timonen's hulls (chord pops).
    pub fn is_hull(self) -> bool {
        self != StackKind::Dominance
    }

    /// The ray steps a segment's warm-up start is a multiple of: the blocks of
    /// [`HULL_BLOCK_STEPS`] for [`Self::OffsetHull`], whose entries depend on the samples of
    /// their block before the reach; 1 otherwise, where the stack within the reach depends on
    /// nothing older ([`Self::EndsHull`] up to its chords that reach back past a warm-up, see
    /// [`super::AoParams::ends_hull`]).
    pub fn warm_up_align(self) -> u32 {
        if self == StackKind::OffsetHull { HULL_BLOCK_STEPS } else { 1 }
    }
}

/// Averages the per-azimuth obscurance into `clamp(1 - sum / k, 0, 1)`; NaN where the
/// pixel's own depth is not geometry.
#[derive(Debug, Clone)]
pub struct ObscuranceAccumulator<'a> {
    /// Depth per pixel, row-major (to mark invalid pixels).
    pub depth: &'a [f32],
    /// Number of azimuths k.
    pub azimuths: usize,
    /// Depth below this is "no geometry".
    pub invalid_below: f32,
}

/// Direct accumulation's finish: `clamp(1 - sum / k, 0, 1)` from the atomically summed
/// obscurance, NaN where the pixel's own depth is not geometry (SnapToGrid spacing 1 only,
/// where every pixel receives exactly one sample per direction).
#[derive(Debug, Clone, Copy)]
pub struct ObscuranceFinish {
    /// Number of azimuths k (the CPU twin's divisor; the kernel divides by the directions
    /// swept so far, k after the last batch).
    pub azimuths: usize,
    /// Whether the sums are native `atomic<f32>` (else `atomic<u32>` holding f32 bits).
    pub native_float_atomics: bool,
    /// Whether the sums have a column-major plane after the row-major one
    /// ([`ObscuranceStore`]).
    pub column_plane: bool,
}

impl DirectFinish for ObscuranceFinish {
    fn name(&self) -> &str {
        "ObscuranceFinish"
    }
    fn output(&self) -> WgslType {
        WgslType::F32
    }
    fn finish(&self) -> String {
        let load = |index: &str| match self.native_float_atomics {
            true => format!("atomicLoad(&output[{index}])"),
            false => format!("bitcast<f32>(atomicLoad(&output[{index}]))"),
        };
        let sum = match self.column_plane {
            true => format!(
                "let column = column_plane_index(cell % params.dims[0], cell / params.dims[0]);\n\
                 let sum = {} + {};",
                load("cell"),
                load("column")
            ),
            false => format!("let sum = {};", load("cell")),
        };
        format!(
            "if (!depth_valid(depth_at(cell))) {{ return bitcast<f32>(0x7fc00000u); }}\n\
             {sum}\n\
             return clamp(1.0 - sum / f32(params.directions_swept), 0.0, 1.0);"
        )
    }
}

/// The direct-mode store of the AO kernel: adds each sample's obscurance to its cell in the
/// output plane its part reads depth from (`lane_index`: row-major, or column-major for parts
/// whose neighbouring rays are neighbouring rows), so that a warp's atomics at one step hit
/// neighbouring words. [`ObscuranceFinish`] adds the two planes.
#[derive(Debug, Clone, Copy)]
pub struct ObscuranceStore {
    /// Native `atomic<f32>` (else a compare-exchange loop on `atomic<u32>` bits).
    pub float_add: AtomicAddF32,
    /// Whether the output has the column-major plane (as the condenser's depth binding does).
    pub column_plane: bool,
}

impl DirectStore for ObscuranceStore {
    fn name(&self) -> &str {
        "ObscuranceStore"
    }
    fn output(&self) -> DirectOutput {
        self.float_add.output()
    }
    fn words_per_cell(&self) -> u32 {
        if self.column_plane { 2 } else { 1 }
    }
    fn store(&self) -> String {
        match self.float_add.native {
            true => "if (sample.cell != NO_CELL) { atomicAdd(&output[lane_index(sample)], data); }".into(),
            false => "if (sample.cell != NO_CELL) { atomic_add_f32_cas(lane_index(sample), data); }".into(),
        }
    }
    fn combine(&self) -> Option<WordSum> {
        self.float_add.combine()
    }
    fn helpers(&self) -> String {
        self.float_add.helpers()
    }
}

const HELPERS: &str = include_str!("../../../shaders/ao_stack_helpers.wgsl");

// The push and walk of the stacks that hold at every receiver offset (`StackKind::Dominance` and
// `StackKind::OffsetHull`).
const OFFSET_STACK: &str = include_str!("../../../shaders/ao_offset_stack.wgsl");

// The state before its scan with a normal map: no receiver of the second sweep yet.
const INIT_AGAIN: &str = "(*state).again_first = 0xffffffffu;";

// With a normal map, whether the current sweep keeps the sample (`kept`; one that is no
// geometry is the first sweep's), and the digest of a receiver it does not serve: a push.
const DIGEST_KEPT: &str = "(*state).kept = select(0u, 1u, (*state).sweep == 0u);\n";
const DIGEST_UNSERVED: &str =
    "if (!keep_served(state, sample)) {\n    stack_push(state, sample, fetched);\n    return;\n}\n";

const WARM_UP: &str = r#"if (!depth_valid(fetched.x)) { return; }
stack_push(state, sample, fetched);"#;

// The digest up to the far-end drop, which every sample needs; then (after `DIGEST_UNSERVED`
// with a normal map) `DIGEST_WALK`.
const DIGEST_DROP: &str = r#"(*state).occlusion = 0.0;
let z = fetched.x;
if (!depth_valid(z)) { return; }
drop_far_end(state, sample);
"#;

// The receiver's walk of the stack (`stack_walk` of the stack kind's piece), then the push.
const DIGEST_WALK: &str = r#"(*state).occlusion = stack_walk(state, sample, z);
stack_push(state, sample, fetched);"#;

/// Ray steps per block of `largest`'s hull: an entry is popped as lying under a chord only
/// when the chord's far end is in the same block of steps (and within the reach of the new
/// sample), so that the stack from a block's first step on does not depend on the samples
/// before it, and a segment warmed up from a block boundary holds what the whole ray holds.
pub const HULL_BLOCK_STEPS: u32 = 64;

/// Stack slots the walk's loop reads per iteration (`e0`-`e3` of `stack_walk` in
/// `shaders/ao_offset_stack.wgsl`).
pub(crate) const WALK_SLOTS: u64 = 4;

// The push and walk of `StackKind::EndsHull`.
const ENDS_HULL: &str = include_str!("../../../shaders/ao_ends_hull.wgsl");

/// The depth map's binding of the AO kernels: `pixels` f32 depths, or with `column_plane`
/// the two planes of [`depth_planes`], in buffers of at most `max_binding_bytes`.
pub fn depth_binding(pixels: usize, column_plane: bool, max_binding_bytes: u64) -> Binding {
    let planes = if column_plane { 2 } else { 1 };
    Binding::read_chunked_for("depth", WgslType::F32, planes * pixels as u64, max_binding_bytes)
}

/// The contents of [`depth_binding`] for a `width x height` row-major depth map: the map
/// itself, then its transpose (column-major: index `x * height + y`). Parts whose
/// neighbouring rays are neighbouring rows read the second plane, where neighbouring rays
/// are neighbouring words, so that a warp's depth loads at one step are contiguous.
pub fn depth_planes(depth: &[f32], width: usize, height: usize) -> Vec<f32> {
    const TILE: usize = 32;
    let pixels = width * height;
    let mut planes = vec![0.0; 2 * pixels];
    planes[..pixels].copy_from_slice(depth);
    let column = &mut planes[pixels..];
    for y0 in (0..height).step_by(TILE) {
        for x0 in (0..width).step_by(TILE) {
            for y in y0..(y0 + TILE).min(height) {
                for x in x0..(x0 + TILE).min(width) {
                    column[x * height + y] = depth[y * width + x];
                }
            }
        }
    }
    planes
}

impl Condenser for ObscuranceCondenser<'_> {
    fn name(&self) -> &str {
        "ObscuranceCondenser"
    }
    fn state(&self) -> StructDef {
        // Each entry: the occluder's h, fwd and bwd as f32 bits and its `pack_entry` word, and
        // its slope bound (see `stack_push`); the top one is `head` and `head_slope`, not its
        // slot, and the one below it is also copied in `second` and `second_slope`; `head_lo`,
        // `head_hi`, `second_lo` and `second_hi` are their occluders' heights at the receiver
        // offsets -1/2 and 1/2 (`Spanned`). `far_step` is the ray step of the bottom entry.
        let state = match self.stack_memory {
            StackMemory::Private => StructDef::new("State")
                .field("entries", WgslType::Array(Box::new(WgslType::VecU32(4)), self.capacity))
                .field("slope", WgslType::Array(Box::new(WgslType::F32), self.capacity)),
            // The thread's index in its workgroup, its lane of the workgroup's stack entries.
            StackMemory::Workgroup => StructDef::new("State")
                .field("slope", WgslType::Array(Box::new(WgslType::F32), self.capacity))
                .field("lane", WgslType::U32),
            // The thread's index in the dispatch, its column of the thread-scratch arrays.
            StackMemory::Storage => StructDef::new("State").field("thread", WgslType::U32),
        };
        let state = state
            .field("head", WgslType::VecU32(4))
            .field("head_slope", WgslType::F32)
            .field("head_lo", WgslType::F32)
            .field("head_hi", WgslType::F32)
            .field("second", WgslType::VecU32(4))
            .field("second_slope", WgslType::F32)
            .field("second_lo", WgslType::F32)
            .field("second_hi", WgslType::F32)
            .field("bottom", WgslType::U32)
            .field("far_step", WgslType::U32)
            .field("top", WgslType::U32)
            .field("occlusion", WgslType::F32)
            .field("drop", WgslType::F32);
        // With a normal map: the current sweep (0 or 1), whether it keeps the sample just
        // digested, and the steps [again_first, again_end) of the receivers the second sweep
        // serves.
        match self.tangents {
            Some(_) => state
                .field("sweep", WgslType::U32)
                .field("kept", WgslType::U32)
                .field("again_first", WgslType::U32)
                .field("again_end", WgslType::U32),
            None => state,
        }
    }
    fn sweep_data(&self) -> WgslType {
        WgslType::F32
    }
    fn init(&self) -> String {
        let lane = match self.stack_memory {
            StackMemory::Private => "",
            StackMemory::Workgroup => "(*state).lane = ray.lane;\n",
            StackMemory::Storage => "(*state).thread = ray.thread;\n",
        };
        let again = if self.tangents.is_some() { INIT_AGAIN } else { "" };
        format!("{lane}{again}")
    }
    fn digest(&self) -> String {
        let (kept, unserved) = match self.tangents {
            Some(_) => (DIGEST_KEPT, DIGEST_UNSERVED),
            None => ("", ""),
        };
        format!("{kept}{DIGEST_DROP}{unserved}{DIGEST_WALK}")
    }
    fn emit(&self) -> String {
        "return (*state).occlusion;".into()
    }
    fn parameters(&self) -> Vec<Parameter> {
        vec![
            Parameter::new("ESTIMATOR", ParameterValue::U32(self.estimator.tag())),
            Parameter::new("PIXEL_SIZE", ParameterValue::F32(self.camera.pixel_size_at(0.0))),
            Parameter::new("FOCAL", ParameterValue::F32(self.camera.focal() as f32)),
            Parameter::new("MAX_REACH_CELLS", ParameterValue::F32(self.reach_cells_f32())),
            Parameter::new("FALLOFF_R", ParameterValue::F32(self.falloff.radius_sq.unwrap_or(0.0) as f32)),
            Parameter::new("MAX_DISTANCE", ParameterValue::F32(self.falloff.max_distance_f32())),
            // WGSL constants are finite; f32::MIN accepts every finite depth just as -inf does.
            Parameter::new("INVALID_BELOW", ParameterValue::F32(self.invalid_below.max(f32::MIN))),
            Parameter::new("STACK_CAPACITY", ParameterValue::U32(self.capacity)),
            Parameter::new("HULL", ParameterValue::Bool(self.hull())),
            Parameter::new("HULL_BLOCK_STEPS", ParameterValue::U32(HULL_BLOCK_STEPS)),
            Parameter::new("INTERPOLATE", ParameterValue::Bool(self.interpolate)),
            Parameter::new("COLUMN_PLANE", ParameterValue::Bool(self.column_plane)),
        ]
    }
    fn bindings(&self) -> Vec<Binding> {
        let mut bindings = vec![depth_binding(self.depth.len(), self.column_plane, self.max_binding_bytes)];
        if self.tangents.is_some() {
            let pixels = self.depth.len() as u64;
            bindings.push(Binding::read_chunked_for(
                "normal",
                WgslType::VecF32(2),
                pixels,
                self.max_binding_bytes,
            ));
            bindings.push(Binding::read("normal_azimuth", "array<vec4<f32>>"));
        }
        bindings
    }
    fn thread_scratch(&self) -> Vec<ThreadScratch> {
        match self.stack_memory {
            StackMemory::Storage => StackMemory::storage_arrays(self.capacity).into(),
            StackMemory::Private | StackMemory::Workgroup => Vec::new(),
        }
    }
    fn helpers(&self) -> String {
        let stack = if self.stack == StackKind::EndsHull { ENDS_HULL } else { OFFSET_STACK };
        format!(
            "{HELPERS}\n{stack}\n{}\n{OCCLUDER_WGSL}\n{}",
            self.stack_memory.wgsl(self.capacity),
            tangent_wgsl(self.tangents.is_some())
        )
    }
    fn memory(&self) -> RayMemory {
        // Entries beyond the falloff cutoff are dropped by the next digest's walk, so a pixel's
        // obscurance depends only on the samples within the cutoff distance (one pixel of
        // margin absorbs the f32 rounding of the step count).
        match self.reach_cells {
            Some(r) => {
                RayMemory::Bounded { cells: (r + 1.0) as f32, align_steps: self.stack.warm_up_align() }
            }
            None => RayMemory::Unbounded,
        }
    }
    fn warm_up(&self) -> Option<String> {
        Some(WARM_UP.into())
    }
    fn fetch(&self) -> Option<Fetch> {
        // The sample's depth and its neighbours' (NaN, no geometry, outside the grid).
        Some(Fetch { fetched: WgslType::VecF32(3), body: "return occluder_depths(sample);".into() })
    }
    fn scan(&self) -> Option<String> {
        // With a normal map the stack's margin is the largest its receivers need.
        self.tangents.is_some().then(|| "scan_receiver(state, sample);".into())
    }
    fn second_sweep(&self) -> Option<SecondSweep> {
        self.tangents.is_some().then(|| SecondSweep {
            range: "return second_sweep_range(state);".into(),
            keeps: "return (*state).kept == 1u;".into(),
        })
    }
}

impl Accumulator for ObscuranceAccumulator<'_> {
    fn name(&self) -> &str {
        "ObscuranceAccumulator"
    }
    fn state(&self) -> WgslType {
        WgslType::F32
    }
    fn output(&self) -> WgslType {
        WgslType::F32
    }
    fn begin(&self) -> String {
        "return 0.0;".into()
    }
    fn combine(&self) -> Option<WordSum> {
        // A sum from zero: the states of disjoint direction sets add up.
        Some(WordSum::F32)
    }
    fn add(&self) -> String {
        "*state += data;".into()
    }
    fn finish(&self) -> String {
        "if (!depth_valid(depth_at(cell))) { return bitcast<f32>(0x7fc00000u); }\n\
         return clamp(1.0 - state / f32(params.directions_swept), 0.0, 1.0);"
            .into()
    }
}

/// CPU state of the condenser: the occluder stack (front = farthest; each entry the occluder
/// and the word of ray step and line offset, as the kernel keeps them) and the last result.
#[derive(Debug, Clone)]
pub struct StackState {
    stack: VecDeque<(Occluder, u32)>,
    occlusion: f64,
    /// The largest [`Tangents::drop_at`] of the ray's receivers: the pop margin of the
    /// second sweep.
    drop: f32,
    /// The current sweep: 0, the first, serves the receivers whose margin is 0 (popping by
    /// none); 1 the others.
    sweep: u32,
    /// The steps from the first to one past the last receiver the second sweep serves.
    again: Option<Range<u32>>,
}

impl ObscuranceCondenser<'_> {
    /// The kernel's `occluder_at` for direction `direction`.
    fn occluder(&self, direction: usize, cell: usize, res: f32) -> Occluder {
        let line = self.snap_minor_axis[direction].map(|a| (a, res));
        Occluder::at(self.depth, self.dims, cell, line, |z| depth_valid(z, self.invalid_below))
    }

    /// The kernel's `line_offset_of`.
    fn line_offset_of(&self, sample: &Sample) -> f32 {
        self.snap_minor_axis[sample.direction].map_or(0.0, |a| sample.line_offset[a] as f32)
    }

    /// The kernel's `stack_push` (its `StackKind::EndsHull` one for that stack).
    fn push(&self, state: &mut StackState, sample: &Sample, cell: usize) {
        let o = self.occluder(sample.direction, cell, self.line_offset_of(sample));
        let drop = if state.sweep == 1 { state.drop } else { 0.0 };
        let back = |word: u32| (sample.step - unpack_entry(word).0) as f32;
        let within_reach = |word: u32| back(word) * sample.step_length as f32 <= self.reach_cells_f32();
        // Whether the top entry pops, with the entry below it where there is one.
        let pops = |(x, word): &(Occluder, u32), below: Option<&(Occluder, u32)>| match self.stack {
            StackKind::EndsHull => {
                END_OFFSETS.iter().all(|&rho| x.height(rho) <= o.height(rho))
                    || below.is_some_and(|(f, far_word)| {
                        within_reach(*far_word)
                            && END_OFFSETS.iter().all(|&rho| {
                                let h = o.height(rho);
                                (x.height(rho) - h) * back(*far_word) <= (f.height(rho) - h) * back(*word)
                            })
                    })
            }
            kind => {
                let lifted = Occluder { h: x.h + drop * back(*word) * sample.step_length as f32, ..*x };
                lifted.dominated_by(&o)
                    || kind == StackKind::OffsetHull
                        && below.is_some_and(|(f, far_word)| {
                            unpack_entry(*word).0 / HULL_BLOCK_STEPS
                                == unpack_entry(*far_word).0 / HULL_BLOCK_STEPS
                                && within_reach(*far_word)
                                && x.under_chord(&o, f, back(*word), back(*far_word))
                        })
            }
        };
        while let Some(entry) = state.stack.back() {
            let n = state.stack.len();
            if !pops(entry, (n >= 2).then(|| &state.stack[n - 2])) {
                break;
            }
            state.stack.pop_back();
        }
        if state.stack.len() == self.capacity as usize {
            state.stack.pop_front();
        }
        state.stack.push_back((o, pack_entry(sample.step, o.res)));
    }

    /// The kernel's walk of [`StackKind::EndsHull`] for a receiver at height `hp` and line
    /// offset `rho`, `pixel` world units per pixel: its largest weighted elevation sine.
    fn walk_ends_hull(&self, state: &StackState, sample: &Sample, hp: f32, rho: f32, pixel: f64) -> f64 {
        let mut best = 0.0f32;
        let mut prev = -2.0f32;
        for (o, word) in state.stack.iter().rev() {
            let d = distance_f32(sample.step - unpack_entry(*word).0, sample.step_length, pixel);
            if self.falloff.beyond(d) {
                break;
            }
            let sn = elevation_sin_f32(o.height(rho) - hp, d * d);
            if sn < prev {
                break;
            }
            let w = self.falloff.weight(d as f64) as f32;
            if w <= best {
                break;
            }
            best = best.max(sn * w);
            prev = sn;
        }
        best as f64
    }

    /// The kernel's `receiver_drop`: the margin the receiver at `cell` needs (0 without
    /// normals).
    fn receiver_drop(&self, cell: usize, direction: usize) -> f32 {
        self.tangents.map_or(0.0, |t| t.drop_at(cell, direction))
    }

    /// The kernel's `receiver_served`.
    fn served(&self, state: &StackState, sample: &Sample) -> bool {
        let downhill = sample.cell.is_some_and(|cell| self.receiver_drop(cell, sample.direction) > 0.0);
        downhill == (state.sweep == 1)
    }
}

impl CpuCondenser for ObscuranceCondenser<'_> {
    type State = StackState;
    type Data = f64;

    fn init(&self, _direction: usize) -> StackState {
        StackState {
            stack: VecDeque::with_capacity(self.capacity as usize),
            occlusion: 0.0,
            drop: 0.0,
            sweep: 0,
            again: None,
        }
    }

    fn digest(&self, state: &mut StackState, sample: &Sample) {
        state.occlusion = 0.0;
        let Some(cell) = sample.cell else {
            return;
        };
        let z = self.depth[cell];
        if !depth_valid(z, self.invalid_below) {
            return;
        }
        let back = |word: u32| sample.step - unpack_entry(word).0;
        while state
            .stack
            .front()
            .is_some_and(|(_, word)| back(*word) as f32 * sample.step_length as f32 > self.reach_cells_f32())
        {
            state.stack.pop_front();
        }
        if !self.served(state, sample) {
            self.push(state, sample, cell);
            return;
        }
        let hp = -z;
        let rho = self.line_offset_of(sample);
        let pixel = self.camera.pixel_size_at(z) as f64;
        if self.stack == StackKind::EndsHull {
            state.occlusion = self.walk_ends_hull(state, sample, hp, rho, pixel);
            self.push(state, sample, cell);
            return;
        }
        let sin_t = self.tangents.map_or(0.0, |t| t.sin_at(cell, sample.direction));
        let mut walk = Walk::from_tangent(self.estimator, sin_t as f64);
        for (o, word) in state.stack.iter().rev() {
            let d = distance_f32(back(*word), sample.step_length, pixel);
            if self.falloff.beyond(d) {
                break;
            }
            let d = d as f64;
            walk.visit((o.height(rho) - hp) as f64, d, self.falloff.weight(d));
        }
        state.occlusion = walk.occlusion();
        self.push(state, sample, cell);
    }

    fn emit(&self, state: &StackState, _sample: &Sample) -> f64 {
        state.occlusion
    }

    fn scans(&self) -> bool {
        self.tangents.is_some()
    }

    fn scan(&self, state: &mut StackState, sample: &Sample) {
        // A pixel that is no geometry has a zero normal, whose margin is 0.
        let Some(cell) = sample.cell else {
            return;
        };
        let drop = self.receiver_drop(cell, sample.direction);
        state.drop = state.drop.max(drop);
        if drop > 0.0 {
            let first = state.again.as_ref().map_or(sample.step, |a| a.start);
            state.again = Some(first..sample.step + 1);
        }
    }

    fn second_range(&self, state: &mut StackState) -> Option<Range<u32>> {
        // The kernel's `condenser_second_range`; without a receiver to serve, no sweep.
        state.again.as_ref()?;
        state.sweep = 1;
        state.stack.clear();
        state.again.clone()
    }

    fn keeps(&self, state: &StackState, sample: &Sample) -> bool {
        self.served(state, sample)
    }
}

/// The receiver offsets at which [`StackKind::EndsHull`] tests its pops: the ends of the
/// interval every receiver's offset lies in.
const END_OFFSETS: [f32; 2] = [-0.5, 0.5];

/// The kernels' `elevation_sin` in f32: the sine of the elevation of `rise` over a run whose
/// square is `run_sq`, the rise clamped to +-1e15.
fn elevation_sin_f32(rise: f32, run_sq: f32) -> f32 {
    let r = rise.clamp(-1e15, 1e15);
    r / (r * r + run_sq).sqrt()
}

impl CpuAccumulator for ObscuranceAccumulator<'_> {
    type Data = f64;
    type State = f64;
    type Output = f32;

    fn begin(&self, _cell: usize) -> f64 {
        0.0
    }

    fn add(&self, state: &mut f64, data: &f64, _direction: usize) {
        *state += data;
    }

    fn finish(&self, state: &f64, cell: usize) -> f32 {
        if depth_valid(self.depth[cell], self.invalid_below) {
            obscurance(*state, self.azimuths) as f32
        } else {
            f32::NAN
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{StackMemory, depth_planes};

    /// The stack's accessors in each memory (the rest of the AO kernel is validated by naga
    /// whenever a test builds it, in each memory).
    #[test]
    fn stack_accessor_snapshots() {
        insta::assert_snapshot!("private_stack_accessors", StackMemory::Private.wgsl(256));
        insta::assert_snapshot!("workgroup_stack_accessors", StackMemory::Workgroup.wgsl(256));
        insta::assert_snapshot!("storage_stack_accessors", StackMemory::Storage.wgsl(256));
    }

    #[test]
    fn the_second_plane_is_the_transpose() {
        let (width, height) = (37, 70);
        let depth: Vec<f32> = (0..width * height).map(|i| i as f32).collect();
        let planes = depth_planes(&depth, width, height);
        assert_eq!(&planes[..depth.len()], &depth[..]);
        for y in 0..height {
            for x in 0..width {
                assert_eq!(planes[depth.len() + x * height + y], depth[y * width + x]);
            }
        }
    }
}
