//! Line-sweep ambient obscurance from depth maps (thesis ch. 3; Timonen 2013).
//!
//! Height-field mode: the height is `H = -depth`. For pixel p and azimuth u the samples are
//! `q_j = p + j s u` at horizontal distance `d_j = j s S`, elevation
//! `phi_j = atan2(H(q_j) - H(p), d_j)`, where S is the world size of a pixel: fixed for the
//! orthographic camera, `z_p / F` at the receiver's own depth for the pinhole camera
//! ([`Camera`]). Starting at
//! `phi* = 0`, see [`Estimator`] for what each azimuth adds; the falloff is
//! `W(d) = R / (R + d^2)`. The obscurance is `AO(p) = clamp(1 - (1/k) sum_u A_u, 0, 1)`, so a
//! flat plane gives 1. Depth that is not finite or below `invalid_below` is "no geometry": it
//! occludes nothing and its own output is NaN.
//!
//! With a normal map ([`AoParams::normals`]) each pixel starts at its tangent elevation
//! instead of `phi* = 0` ([`normals`]).
//!
//! [`sweep()`] runs the line sweep on the GPU (each sweep direction `d` yields the azimuth
//! `u = -d`, since a ray meets the occluders of a pixel before the pixel); [`sweep_cpu`] is its
//! CPU twin; [`brute::brute`] and [`brute::brute_cpu`] march every pixel (the reference).

pub mod bench;
pub mod brute;
pub mod directional;
pub mod estimator;
pub mod frame_timing;
pub mod normals;
pub mod occluder;
pub mod renderer;
pub mod scene;
pub mod sweep;

use std::borrow::Cow;
use std::sync::Arc;

use linesweep_core::pattern::{PatternKind, StorageLayout, SweepPattern, build_patterns};
use linesweep_core::plan::{PlanLimits, SweepPlan};
use linesweep_core::{CellGrid, DirectionSet, SpreadOptions, SweepError};
use linesweep_wgsl::kernel::{self, KernelOptions};
use linesweep_wgsl::{CodegenError, DriftSegments, WorkgroupOrder};
use serde::Serialize;
use thiserror::Error;

use directional::{EnvMap, SkyAccumulator, pattern_azimuths_radians};
pub use estimator::{Camera, Estimator, Falloff};
pub use normals::{NormalMap, Tangents, normals_from_depth};
use sweep::{ObscuranceAccumulator, ObscuranceCondenser, ObscuranceFinish, ObscuranceStore};
pub use sweep::{StackMemory, WORKGROUP_STACK_LANES};

use crate::context::{AdapterSummary, GpuContext};
use crate::error::RuntimeError;
use crate::executor::{
    BindingInput, RunReport, SweepJob, UploadedBinding, dispatch_threads_bound, run, run_with, upload_binding,
};
use crate::prepared::SweepShape;

/// Largest occluder stack the kernels hold (entries per ray). On an NVIDIA H100 (driver
/// 580.159) kernels with 1024-entry stacks (16 KiB per thread) could not run: the sweep's
/// buffers came out invalid; 512 ran.
pub const MAX_STACK: u32 = 512;

/// Threads an automatic segment length aims at: fewer than an H100 holds (132 x 2048), but
/// with fewer warm-ups. At 1920x1080 with 16 directions on an H100, 507-sample segments (2^16
/// threads) took 9.2 ms against 14.8 ms for 127-sample ones (2^18); on an H200 with 16-entry
/// stacks, 512 samples took 2.7 ms, 256 3.0 ms and 128 3.6 ms.
pub const SEGMENT_THREADS: u64 = 1 << 16;
/// Shortest automatic ray segment in samples: shorter ones spend most of their time warming up.
pub const MIN_SEGMENT: u32 = 64;
/// Longest automatic ray segment on GPUs. On an H100 at 1920x1080 (commit c7678e3, fresh
/// processes), 64 directions took 28.6 ms with the 2025-sample segments that make 2^16
/// threads, 20.4-20.5 ms with 1024 and 18.0-21.2 ms with 256. With the stacks in storage
/// buffers and segments of one length per direction (an H200, fresh processes), 16 directions
/// took 1.50-1.54 ms (`largest`) and 1.72-1.93 ms (`integral`) with 384-sample segments
/// against 1.63 and 1.74-2.05 ms with the 507 that make 2^16 threads, and 32 directions
/// 3.07-3.17 / 3.23-3.39 ms against 3.33-3.50 / 3.21-3.38 ms with 512.
pub const MAX_SEGMENT: u32 = 384;
/// Longest automatic ray segment on GPUs for `largest`'s hull, whose warm-ups start at a
/// multiple of [`sweep::HULL_BLOCK_STEPS`] and so reach up to 63 steps further back. With the
/// longest walks first (an H200 at 1920x1080, 16 directions, fresh processes), 320-sample
/// segments took 1.26-1.31 ms against 1.43-1.54 ms with 384 and 1.43 ms with 416; `integral`
/// took 1.61 ms with 320 against 1.51-1.56 ms with 384, so it keeps [`MAX_SEGMENT`].
pub const MAX_HULL_SEGMENT: u32 = 320;

/// Stack entries a GPU segment walks beside one grid-parallel edge ([`DriftSegments`]) where
/// [`AoParams::drift_edge_visits`] is picked, for `integral` ([`HULL_DRIFT_EDGE_VISITS`] for
/// `largest`'s hull). Along such an edge the occluders interpolated onto a ray of drift `s`
/// rise over about `1 / s` samples, each a new maximum of `integral`'s walk, so a direction
/// that runs within a few degrees of an axis walks that many entries per step there. On an
/// H200 at 1920x1080 with 8 directions (seed 7: four of them 1.3 degrees off an axis, drift
/// 0.023), uniform segments of 254 samples (the ones that give about [`SEGMENT_THREADS`]
/// threads) took 2.48-2.72 ms (`integral`) and 1.60-1.63 ms (`largest`), against 1.60-1.66 ms
/// at 64-96 samples and 1.15-1.17 ms at 128; one of the near-axis directions alone took
/// 2.10-2.31 ms at 254 against 1.24-1.35 ms at 64-128, and a diagonal one 0.74-0.82 ms against
/// 0.60-0.62 ms at 128. At 16 directions (the nearest 10.3 degrees off, drift 0.18) the longest
/// segments were the fastest. At 32 (3.5 degrees, drift 0.061) `integral` took 2.64-2.78 ms
/// with the longest segments (384 samples, which 6,300 x 0.061 keeps) against 2.84-2.98 ms
/// with 324 (5,300 edge visits), five rounds alternating; at 8 directions 6,300 and 5,300
/// (147 and 123 samples) read the same, 1.60-1.84 ms.
pub const DRIFT_EDGE_VISITS: u32 = 6300;

/// [`DRIFT_EDGE_VISITS`] for `largest`'s hull, whose segments are at most [`MAX_HULL_SEGMENT`]
/// samples. On the same H200 at 8 directions its near-axis directions' 123-sample segments
/// (5,300 x 0.023) took 1.09-1.13 ms against 1.14-1.19 ms with 147 (6,300), three rounds
/// alternating; at 32 directions both keep 320.
pub const HULL_DRIFT_EDGE_VISITS: u32 = 5300;

/// Samples per ray segment where the reach is unbounded (`--falloff inf` or a zero cutoff) on a
/// device that ends long-running loops, for runs whose whole rays its loop limit cut. Each such
/// segment warms up from its ray's start, so no length is provably within the limit; the
/// kernel's loop-limit probe checks this one. On lavapipe at 1920x1080 with 16 directions,
/// where `--falloff inf` cuts whole rays, these took 12.0-13.2 s (two warm runs) against 2.1 s
/// for the default falloff's whole rays.
pub const UNBOUNDED_SEGMENT: u32 = 256;

/// Lanes of one llvmpipe SIMD group, at most (16 on 512-bit vectors), which share its loop
/// counter ([`crate::context::LLVMPIPE_LOOP_ITERATIONS`]): a loop runs as long as any lane
/// of the group still loops.
const LOOP_COUNTER_LANES: u64 = 16;

/// The longest ray segment whose thread, warmed up over `reach` pixels first, provably runs
/// fewer than `limit` loop iterations with a `capacity`-entry stack (at least 1), so that a
/// device that ends long-running loops ([`AdapterSummary::loop_iteration_limit`]) sweeps
/// every sample. Lavapipe's limit made whole rays of thousands of samples lose the tails of
/// their sweep data, and with normals (whose stacks fill) made rays of a few hundred differ
/// from the CPU twin. Per digested sample the walk visits at most `live` entries (those
/// within the reach), four (`WALK_SLOTS`) per iteration of its loop, plus one iteration that
/// ends it; the pops, the far entries dropped, the final test of each such loop,
/// the sweep step and the normals scan add one each, and the moves of the stack's compaction
/// `live / (capacity - live)` (amortised); the amortised terms may fall on different samples
/// in different lanes of a SIMD group, so they count once per lane. A warm-up sample has no
/// walk and no far drops; the warm-up starts at a multiple of `warm_up_align` ray steps
/// ([`sweep::StackKind::warm_up_align`]), up to `warm_up_align - 1` steps before the reach.
pub fn segment_within(limit: u64, reach: f64, capacity: u32, warm_up_align: u32) -> u32 {
    let (capacity, reach) = (capacity as u64, reach.max(0.0).ceil() as u64);
    let live = (reach + 1).min(capacity - 1);
    let moves = live.div_ceil(capacity - live);
    let per_sample = live.div_ceil(sweep::WALK_SLOTS) + 1 + LOOP_COUNTER_LANES * (moves + 3) + 2;
    let per_warm_up = LOOP_COUNTER_LANES * (moves + 2) + 1;
    let warm_up = reach + 2 + (warm_up_align.max(1) as u64 - 1);
    let left = limit.saturating_sub(warm_up * per_warm_up);
    (left / per_sample).clamp(1, u32::MAX as u64) as u32
}

/// A depth map: `width * height` depths in world units, row-major, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthMap {
    /// Pixels per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Depth per pixel.
    pub depth: Vec<f32>,
}

impl DepthMap {
    /// A depth map, checked for size.
    pub fn new(width: u32, height: u32, depth: Vec<f32>) -> Result<Self, AoError> {
        if width == 0 || height == 0 || depth.len() as u64 != width as u64 * height as u64 {
            return Err(AoError::Input(format!(
                "a {width}x{height} depth map needs {} values, got {}",
                width as u64 * height as u64,
                depth.len()
            )));
        }
        Ok(Self { width, height, depth })
    }

    /// Depth at pixel `(x, y)`.
    pub fn at(&self, x: u32, y: u32) -> f32 {
        self.depth[(y * self.width + x) as usize]
    }
}

/// Errors of the AO application.
#[derive(Debug, Error)]
pub enum AoError {
    /// Bad parameters or input.
    #[error("{0}")]
    Input(String),
    /// Pattern or plan error.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// Kernel generation error.
    #[error(transparent)]
    Codegen(#[from] CodegenError),
    /// Device error.
    #[error(transparent)]
    Runtime(#[from] RuntimeError),
    /// The device's loop limit cut the sweep short ([`RuntimeError::LoopLimit`]) and no
    /// automatic segment length can avoid it; the message says which parameter to change.
    #[error("{0}")]
    LoopLimit(String),
}

/// The sweep pattern AO uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum AoPattern {
    /// Samples on pixel centres, every `spacing`-th ray and pixel (default, spacing 1).
    SnapToGrid {
        /// Ray and step spacing in pixels (integer).
        spacing: u32,
    },
    /// The thesis's rotated lattice with ray spacing and step `grid` pixels.
    Uniform {
        /// Ray spacing and step in pixels.
        grid: f64,
    },
}

/// How the per-azimuth obscurance reaches each pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum AoAccumulation {
    /// Sweep data stored per sample, gathered per pixel (any pattern).
    TwoPass,
    /// Added to the pixel with float atomics as it is computed, no sweep-data memory and no
    /// gather pass (SnapToGrid spacing 1 only, where each pixel gets one sample per direction).
    Direct,
    /// Direct where it applies (SnapToGrid spacing 1 and the image fits one binding, since any
    /// ray may add to any pixel), two-pass otherwise.
    Auto,
}

/// Parameters of an AO run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AoParams {
    /// Number of sweep directions (azimuths) k.
    pub directions: usize,
    /// Estimator.
    pub estimator: Estimator,
    /// The camera: orthographic with a pixel size, or pinhole with a focal length.
    pub camera: Camera,
    /// Falloff R (world units squared; `None` = no falloff) and cutoff.
    #[serde(skip)]
    pub falloff: Falloff,
    /// Sweep pattern.
    pub pattern: AoPattern,
    /// Depth below this is "no geometry".
    pub invalid_below: f32,
    /// Seed of the direction set's rotation and jitter.
    pub seed: u64,
    /// Capacity of the occluder stack (a power of two, 2..=512); `None` picks the
    /// smallest power of two that holds every sample within the falloff cutoff (see
    /// [`AoParams::capacity`]).
    pub stack_capacity: Option<u32>,
    /// Accumulation mode.
    pub accumulation: AoAccumulation,
    /// Whether the snap pattern's occluders are moved onto the exact straight line through
    /// each receiver by linear interpolation across the ray (see [`occluder`]): exact for
    /// surfaces linear between pixel centres, at about twice the sweep's cost on lavapipe.
    /// Without it each sample keeps the depth of its pixel centre, up to a pixel beside the
    /// line (`--nearest`).
    pub interpolate: bool,
    /// Samples per ray segment on the GPU (`Some(0)`: one thread walks each whole ray).
    /// `None` picks by device (see [`AoParams::segments_on`]). Segments start their walk one
    /// falloff reach early, so they give exactly the whole ray's result when the stack holds
    /// that reach; they need a falloff with a cutoff.
    pub segment_steps: Option<u32>,
    /// With segments, the most stack entries a segment should walk beside one grid-parallel
    /// edge: a direction of drift `s` ([`SweepPattern::grid_drift`]) gets segments of at most
    /// this times `s` samples, at least [`MIN_SEGMENT`] ([`DriftSegments`]); `Some(0)`: none.
    /// `None` picks [`DRIFT_EDGE_VISITS`] ([`HULL_DRIFT_EDGE_VISITS`] for `largest`'s hull)
    /// where the segments are picked for a GPU (see
    /// [`AoParams::drift_segments_on`]) and none where a length is asked for.
    pub drift_edge_visits: Option<u32>,
    /// A normal map of the depth map's size: each pixel's obscurance then starts at its
    /// tangent elevation (see [`normals`] for the convention); `None` starts at the
    /// horizontal. Not with [`Estimator::Horizon`] nor directional occlusion. Reported as
    /// its size.
    #[serde(serialize_with = "serialize_normals")]
    pub normals: Option<Arc<NormalMap>>,
    /// Whether the GPU kernels also keep a column-major copy of the depth map (and of the
    /// direct output) for the directions whose neighbouring rays are rows, so that a warp's
    /// loads and atomics at one step are contiguous (see [`sweep::depth_planes`]). `None`:
    /// on GPUs, not on CPU devices such as lavapipe, where it only costs.
    pub column_plane: Option<bool>,
    /// Where the GPU kernels keep each thread's occluder stack. `None` picks by device (see
    /// [`AoParams::stack_memory_on`]).
    pub stack_memory: Option<StackMemory>,
    /// Whether `largest` with a falloff and without a normal map keeps Timonen's hull at the
    /// two ends of the receivers' offsets and walks it to the tangent
    /// ([`sweep::StackKind::EndsHull`], `--ends-hull`) rather than the hull that holds at every
    /// receiver offset ([`sweep::StackKind::OffsetHull`], the default). Faster: on an H100 at
    /// 1920x1080 with 16 directions the sweep takes 1.08 ms against 1.26-1.33 (3.44-3.47
    /// against 4.72-4.74 with 64 directions, 0.59 against 0.79-0.80 at 1024x436). Less
    /// accurate: on the built-in scene at 1080p the two differ by RMSE 0.00034 (at most 0.060,
    /// at the feet of walls), at 160x120 it is within 0.0028 of the brute force over the same
    /// samples (the offset hull 0.0013), but beside thin spikes its long chords pop near
    /// occluders the falloff favours (RMSE 0.0059 on `tests/ao_stability.rs`'s spiked scene,
    /// above the 0.005 the default keeps; chords limited in span or rise keep the bound but
    /// are slower than the default, `docs/ao_h100_history.md`). Its chords may also reach
    /// back past a segment's warm-up, so a result can depend on where a device cuts its rays,
    /// by RMSE about 1e-4, and its pops at near-ties on whether the driver fuses a multiply and
    /// add (NVIDIA's does: RMSE 5.6e-5 against the CPU twin on the test's scene; both in
    /// `ends_hull_segments_stay_near_whole_rays` in `tests/ao.rs`).
    pub ends_hull: bool,
    /// The order the sweep dispatch runs its workgroups in (by device unless set; the run
    /// report says which ran). Reported in kebab case.
    #[serde(serialize_with = "serialize_workgroup_order")]
    pub workgroup_order: WorkgroupOrder,
}

/// Writes a workgroup order as "auto", "thread" or "longest-first".
fn serialize_workgroup_order<S: serde::Serializer>(order: &WorkgroupOrder, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(order.name())
}

/// Writes a normal map as its `[width, height]` (or null): reports name the map, not its data.
fn serialize_normals<S: serde::Serializer>(
    normals: &Option<Arc<NormalMap>>,
    s: S,
) -> Result<S::Ok, S::Error> {
    normals.as_ref().map(|n| [n.width, n.height]).serialize(s)
}

impl Default for AoParams {
    fn default() -> Self {
        Self {
            directions: 16,
            estimator: Estimator::Integral,
            camera: Camera::Ortho { pixel_size: 1.0 },
            falloff: Falloff { radius_sq: Some(400.0), cutoff: 0.01 },
            pattern: AoPattern::SnapToGrid { spacing: 1 },
            invalid_below: f32::NEG_INFINITY,
            seed: 7,
            stack_capacity: None,
            accumulation: AoAccumulation::Auto,
            interpolate: true,
            segment_steps: None,
            drift_edge_visits: None,
            normals: None,
            column_plane: None,
            stack_memory: None,
            ends_hull: false,
            workgroup_order: WorkgroupOrder::Auto,
        }
    }
}

impl AoParams {
    /// Checks the parameters; the message says what to change.
    pub fn validate(&self) -> Result<(), AoError> {
        let bad = |m: String| Err(AoError::Input(m));
        if self.directions == 0 {
            return bad("at least one direction is needed".into());
        }
        match self.camera {
            Camera::Ortho { pixel_size: s } if !(s.is_finite() && s > 0.0) => {
                return bad(format!("pixel size {s} must be positive and finite"));
            }
            Camera::Pinhole { focal: f } if !(f.is_finite() && f > 0.0) => {
                return bad(format!("focal length {f} must be positive and finite (pixels)"));
            }
            _ => {}
        }
        if let Some(r) = self.falloff.radius_sq {
            if !(r.is_finite() && r > 0.0) {
                return bad(format!("falloff R {r} must be positive and finite (or `inf`)"));
            }
        }
        if !(self.falloff.cutoff.is_finite() && (0.0..1.0).contains(&self.falloff.cutoff)) {
            return bad(format!("cutoff {} must lie in [0, 1)", self.falloff.cutoff));
        }
        if let Some(c) = self.stack_capacity.filter(|c| !c.is_power_of_two() || !(2..=MAX_STACK).contains(c))
        {
            return bad(format!("stack capacity {c} must be a power of two in 2..={MAX_STACK}"));
        }
        if self.accumulation == AoAccumulation::Direct
            && self.pattern != (AoPattern::SnapToGrid { spacing: 1 })
        {
            return bad("direct accumulation needs the snap pattern with spacing 1 (one sample per pixel and direction)".into());
        }
        if self.invalid_below.is_nan() {
            return bad("invalid-below must be a number".into());
        }
        if self.normals.is_some() && self.estimator == Estimator::Horizon {
            return bad("the horizon estimator (directional occlusion) does not take a normal map".into());
        }
        Ok(())
    }

    /// Samples per ray segment on the adapter `summary` for a run over `depth` of `samples`
    /// samples in all: the one asked for; else, without a reach, [`UNBOUNDED_SEGMENT`] on a
    /// device that ends long-running loops (lavapipe) and whole rays (0) on others; else whole
    /// rays where the stack is shorter than [`Self::stack_samples`]; else on a device that
    /// ends long-running loops the longest segment within its limit ([`segment_within`]); else
    /// whole rays on other CPU devices; else segments of [`MIN_SEGMENT`] to [`MAX_SEGMENT`]
    /// ([`MAX_HULL_SEGMENT`] for `largest`'s hull) samples that give the GPU about
    /// [`SEGMENT_THREADS`] threads.
    pub fn segments_on(&self, summary: &AdapterSummary, depth: &DepthMap, samples: u64) -> u32 {
        if let Some(s) = self.segment_steps {
            return s;
        }
        let Some(reach) = self.reach_pixels(depth) else {
            return if summary.loop_iteration_limit.is_some() { UNBOUNDED_SEGMENT } else { 0 };
        };
        let needed = self.samples_for_reach(Some(reach), depth);
        let capacity = self.capacity_for(needed);
        if needed > capacity as f64 {
            return 0;
        }
        if self.picks_gpu_segments(summary, depth) {
            let most = if self.stack_kind().is_hull() { MAX_HULL_SEGMENT } else { MAX_SEGMENT };
            return samples.div_ceil(SEGMENT_THREADS).clamp(MIN_SEGMENT as u64, most as u64) as u32;
        }
        match summary.loop_iteration_limit {
            Some(limit) => segment_within(limit, reach, capacity, self.stack_kind().warm_up_align()),
            None => 0,
        }
    }

    /// Whether [`Self::segments_on`] sizes the segments for a GPU's threads on the adapter
    /// `summary` over `depth`: no length asked for, a bounded reach, no loop limit and not a
    /// CPU device.
    fn picks_gpu_segments(&self, summary: &AdapterSummary, depth: &DepthMap) -> bool {
        self.segment_steps.is_none()
            && self.reach_pixels(depth).is_some()
            && summary.loop_iteration_limit.is_none()
            && !summary.is_cpu()
    }

    /// Samples per ray segment a run on the adapter `summary` tries first: on a device that
    /// ends long-running loops (lavapipe), unless a length was asked for, whole rays (0),
    /// which the kernel's loop-limit probe ([`KernelOptions::loop_probe`]) finds within the
    /// limit on most depth maps and which need no warm-up (1.5x faster than
    /// [`segment_within`]'s provable bound at 1024x436); else [`Self::segments_on`]'s.
    pub fn first_segments_on(&self, summary: &AdapterSummary, depth: &DepthMap, samples: u64) -> u32 {
        match (self.segment_steps, summary.loop_iteration_limit) {
            (None, Some(_)) => 0,
            _ => self.segments_on(summary, depth, samples),
        }
    }

    /// The drift bound on the segments of a run on the adapter `summary` over `depth`
    /// ([`KernelOptions::drift_segments`]): from [`Self::drift_edge_visits`] where given
    /// (`Some(0)`: none), else [`DRIFT_EDGE_VISITS`] ([`HULL_DRIFT_EDGE_VISITS`] for
    /// `largest`'s hull) where [`Self::segments_on`] sizes the segments for a GPU's threads
    /// (no length asked for, a bounded reach, no loop limit, not a CPU device) over the
    /// SnapToGrid pattern with interpolated occluders, whose walks along grid-parallel edges it
    /// bounds; none otherwise.
    pub fn drift_segments_on(&self, summary: &AdapterSummary, depth: &DepthMap) -> Option<DriftSegments> {
        let visits = self.drift_edge_visits_on(summary, depth);
        (visits > 0).then_some(DriftSegments { edge_visits: visits, shortest: MIN_SEGMENT })
    }

    /// The edge visits of [`Self::drift_segments_on`] (0: no bound), to fix in
    /// [`Self::drift_edge_visits`] before a run fixes its segments.
    pub fn drift_edge_visits_on(&self, summary: &AdapterSummary, depth: &DepthMap) -> u32 {
        self.drift_edge_visits.unwrap_or_else(|| {
            let picked = self.picks_gpu_segments(summary, depth)
                && self.interpolate
                && matches!(self.pattern, AoPattern::SnapToGrid { .. });
            if !picked {
                0
            } else if self.stack_kind().is_hull() {
                HULL_DRIFT_EDGE_VISITS
            } else {
                DRIFT_EDGE_VISITS
            }
        })
    }

    /// What the sweep's occluder stack keeps ([`sweep::StackKind::of`]).
    pub fn stack_kind(&self) -> sweep::StackKind {
        sweep::StackKind::of(self.estimator, self.normals.is_some(), &self.falloff, self.ends_hull)
    }

    /// These parameters with the ray segments fixed at `segment_steps` samples and the drift
    /// bound of [`Self::drift_segments_on`] fixed with them, so that another run on the adapter
    /// `summary` over `depth` (a retry within the loop limit, a prepared renderer's frames)
    /// sweeps the segments this run settles on: a length asked for would otherwise turn the
    /// automatic bound off.
    pub fn settled_on(&self, summary: &AdapterSummary, depth: &DepthMap, segment_steps: u32) -> AoParams {
        AoParams {
            segment_steps: Some(segment_steps),
            drift_edge_visits: Some(self.drift_edge_visits_on(summary, depth)),
            ..self.clone()
        }
    }

    /// Whether kernels on the adapter `summary` keep the column-major plane: the one asked
    /// for, else on every device but CPU ones.
    pub fn column_plane_on(&self, summary: &AdapterSummary) -> bool {
        self.column_plane.unwrap_or(!summary.is_cpu())
    }

    /// Where the kernels on the adapter `summary` keep stacks of `capacity` entries for a
    /// dispatch of at most `threads` threads: the memory asked for; else workgroup memory on
    /// CPU devices (lavapipe, which compiles it in seconds rather than minutes) whose
    /// workgroup storage holds [`WORKGROUP_STACK_LANES`] of them; else storage buffers on GPUs
    /// where each array fits one binding and both together [`STORAGE_STACK_BUDGET`]; else the
    /// thread's own memory. A workgroup or storage stack asked for that does not fit is an
    /// error.
    pub fn stack_memory_on(
        &self,
        summary: &AdapterSummary,
        capacity: u32,
        threads: u64,
    ) -> Result<StackMemory, AoError> {
        let (bytes, storage) =
            (StackMemory::workgroup_bytes(capacity), summary.max_compute_workgroup_storage_size);
        let fits = bytes <= storage as u64;
        let binding = summary.max_storage_buffer_binding_size.min(summary.max_buffer_size);
        let entries = StackMemory::storage_entry_bytes(capacity, threads);
        let in_storage = entries <= binding;
        match self.stack_memory {
            Some(StackMemory::Workgroup) if !fits => Err(AoError::Input(format!(
                "stacks of {capacity} entries in workgroup memory need {bytes} bytes per workgroup, \
                 more than the {storage} of {}",
                summary.name
            ))),
            Some(StackMemory::Storage) if !in_storage => Err(AoError::Input(format!(
                "stacks of {capacity} entries in storage buffers need {entries} bytes for {threads} threads, \
                 more than the {binding} of one binding on {}",
                summary.name
            ))),
            Some(memory) => Ok(memory),
            None if summary.is_cpu() && fits => Ok(StackMemory::Workgroup),
            // 16 storage buffers per stage leave room for the kernel's others (at most 13, the
            // workgroup order among them).
            None if !summary.is_cpu()
                && summary.max_storage_buffers_per_shader_stage >= 16
                && in_storage
                && StackMemory::storage_bytes(capacity, threads) <= STORAGE_STACK_BUDGET =>
            {
                Ok(StackMemory::Storage)
            }
            None => Ok(StackMemory::Private),
        }
    }

    /// Depth below this is "no geometry": `invalid_below`, and under the pinhole camera every
    /// depth <= 0 too.
    pub fn no_geometry_below(&self) -> f32 {
        self.camera.invalid_below(self.invalid_below)
    }

    /// The falloff cutoff distance in pixels for the nearest receiver of `depth` (the one with
    /// the smallest pixel), or `None` without a cutoff.
    pub fn reach_pixels(&self, depth: &DepthMap) -> Option<f64> {
        let pixel = self.camera.smallest_pixel(&depth.depth, self.no_geometry_below());
        self.falloff.max_distance().map(|d| d / pixel)
    }

    /// The occluder stack's ring capacity over `depth`: the one asked for, or the smallest
    /// power of two above [`Self::stack_samples`], at most [`MAX_STACK`]. A stack holds as
    /// many entries as its capacity and drops its farthest occluder only on a push when full,
    /// so a ray never loses one to a stack that holds all its samples. Where the stack is
    /// smaller than the reach and the ray, the sweep is exact up to the cutoff only where no
    /// ray keeps that many occluders at once.
    pub fn capacity(&self, depth: &DepthMap) -> u32 {
        self.capacity_for(self.stack_samples(depth))
    }

    /// [`Self::capacity`] for stacks that need `samples` entries ([`Self::stack_samples`]):
    /// the one asked for, or [`capacity_holding`] them.
    fn capacity_for(&self, samples: f64) -> u32 {
        self.stack_capacity.unwrap_or_else(|| capacity_holding(samples))
    }

    /// The most entries a ray's stack may need over `depth`: the samples within the falloff
    /// cutoff distance `sqrt(R (1 / cutoff - 1))` ([`Self::reach_pixels`]), or where fewer (and
    /// without falloff or cutoff) those of the longest ray ([`Self::longest_ray_samples`]). A
    /// stack of that many entries keeps every occluder the sweep needs, so ray segments warmed
    /// up over the reach are exact.
    pub fn stack_samples(&self, depth: &DepthMap) -> f64 {
        self.samples_for_reach(self.reach_pixels(depth), depth)
    }

    /// [`Self::stack_samples`] for a reach of `reach` pixels ([`Self::reach_pixels`]), so that
    /// a caller that has the reach does not scan the depth map for it again.
    fn samples_for_reach(&self, reach: Option<f64>, depth: &DepthMap) -> f64 {
        (reach.unwrap_or(f64::INFINITY) + 2.0).min(self.longest_ray_samples(depth))
    }

    /// At least the number of samples on any ray of the run's patterns over `depth`: the
    /// longer side over the spacing for SnapToGrid (a step moves `spacing` pixels along the
    /// ray's major axis), the diagonal over the step, plus one, for Uniform.
    pub fn longest_ray_samples(&self, depth: &DepthMap) -> f64 {
        let (w, h) = (depth.width as f64, depth.height as f64);
        match self.pattern {
            AoPattern::SnapToGrid { spacing } => (w.max(h) / spacing.max(1) as f64).ceil(),
            AoPattern::Uniform { grid } => (w.hypot(h) / grid).ceil() + 1.0,
        }
    }

    fn pattern_kind(&self) -> PatternKind {
        match self.pattern {
            AoPattern::SnapToGrid { spacing } => PatternKind::SnapToGrid { spacing },
            AoPattern::Uniform { grid } => PatternKind::Uniform { grid },
        }
    }
}

/// The sweep patterns of an AO run over `depth`.
pub fn patterns(depth: &DepthMap, params: &AoParams) -> Result<(CellGrid, Vec<SweepPattern>), AoError> {
    params.validate()?;
    if depth.width.max(depth.height) >= occluder::MAX_RAY_STEPS {
        return Err(AoError::Input(format!(
            "a {}x{} depth map is too large: the AO kernel takes at most {} pixels per side",
            depth.width,
            depth.height,
            occluder::MAX_RAY_STEPS - 1
        )));
    }
    if let Some(n) = &params.normals {
        normals::check_size(n, depth)?;
    }
    let grid = CellGrid::new(vec![depth.width, depth.height])?;
    let directions = DirectionSet::spread(
        2,
        params.directions,
        &SpreadOptions { seed: params.seed, ..Default::default() },
    )?
    .ordered_for_batches();
    let patterns =
        build_patterns(&grid, &grid.space(), &directions, params.pattern_kind(), StorageLayout::Contiguous)?;
    Ok((grid, patterns))
}

/// The azimuths a set of patterns sweeps, as brute-force step vectors in pixels: the reverse
/// of each pattern's step (one sample step of the pattern per brute-force step).
pub fn pattern_azimuths(patterns: &[SweepPattern]) -> Vec<[f64; 2]> {
    patterns
        .iter()
        .map(|p| {
            let (d, len) = (p.direction(), p.step_length());
            [-d[0] * len, -d[1] * len]
        })
        .collect()
}

/// The result of a GPU sweep.
#[derive(Debug, Clone)]
pub struct AoOutput {
    /// Obscurance per pixel in [0, 1] (NaN where the depth is not geometry).
    pub ao: Vec<f32>,
    /// The run report.
    pub report: RunReport,
    /// Where the kernel kept its occluder stacks ([`AoParams::stack_memory_on`]).
    pub stack_memory: StackMemory,
}

fn parts<'a>(
    depth: &'a DepthMap,
    params: &AoParams,
    patterns: &[SweepPattern],
    tangents: Option<&'a Tangents>,
    capacity: u32,
    layout: DeviceLayout,
) -> (ObscuranceCondenser<'a>, ObscuranceAccumulator<'a>) {
    let snap_minor_axis = patterns.iter().map(|p| occluder::snap_minor_axis(p, params.interpolate)).collect();
    (
        ObscuranceCondenser {
            depth: &depth.depth,
            estimator: params.estimator,
            camera: params.camera,
            falloff: params.falloff,
            reach_cells: params.reach_pixels(depth),
            invalid_below: params.no_geometry_below(),
            capacity,
            dims: [depth.width, depth.height],
            interpolate: params.interpolate,
            snap_minor_axis,
            max_binding_bytes: layout.max_binding_bytes,
            column_plane: layout.column_plane,
            tangents,
            stack_memory: layout.stack_memory,
            stack: params.stack_kind(),
        },
        ObscuranceAccumulator {
            depth: &depth.depth,
            azimuths: params.directions,
            invalid_below: params.no_geometry_below(),
        },
    )
}

/// The most device memory the stacks take in storage buffers ([`StackMemory::Storage`]) where
/// the memory is not asked for: 1 GiB. A 1920x1080 sweep of 16 directions takes 685 MB
/// (133,802 threads); one of 64 directions would take 2.8 GB and keeps its stacks in the
/// threads' own memory.
pub const STORAGE_STACK_BUDGET: u64 = 1 << 30;

/// How an AO kernel lays its data out on a device.
#[derive(Debug, Clone, Copy)]
struct DeviceLayout {
    /// Largest buffer binding: the depth map is split into buffers of this size.
    max_binding_bytes: u64,
    /// Whether the depth binding has the column-major plane ([`AoParams::column_plane_on`]).
    column_plane: bool,
    /// Where the stacks live ([`AoParams::stack_memory_on`]).
    stack_memory: StackMemory,
}

impl DeviceLayout {
    /// The CPU twin's (which reads none of it).
    const CPU: Self =
        Self { max_binding_bytes: u64::MAX, column_plane: false, stack_memory: StackMemory::Private };

    /// The layout on `ctx` of `params`' kernel over `depth` and `patterns` with stacks of
    /// `capacity` entries.
    fn on(
        ctx: &GpuContext,
        params: &AoParams,
        depth: &DepthMap,
        patterns: &[SweepPattern],
        capacity: u32,
    ) -> Result<Self, AoError> {
        let threads = dispatch_threads(&ctx.summary, params, depth, patterns);
        Ok(Self {
            max_binding_bytes: ctx.plan_limits().max_binding_bytes,
            column_plane: params.column_plane_on(&ctx.summary),
            stack_memory: params.stack_memory_on(&ctx.summary, capacity, threads)?,
        })
    }
}

/// At least as many threads as a sweep dispatch of `params` over `depth` and `patterns` has on
/// the adapter `summary` (with the ray segments [`AoParams::segments_on`] picks).
fn dispatch_threads(
    summary: &AdapterSummary,
    params: &AoParams,
    depth: &DepthMap,
    patterns: &[SweepPattern],
) -> u64 {
    dispatch_threads_bound(patterns, &segment_options(summary, params, depth, patterns))
}

/// 2-D kernel options with the ray segments of [`AoParams::segments_on`] and the drift bound
/// of [`AoParams::drift_segments_on`] on the adapter `summary`.
fn segment_options(
    summary: &AdapterSummary,
    params: &AoParams,
    depth: &DepthMap,
    patterns: &[SweepPattern],
) -> KernelOptions {
    KernelOptions::new(2)
        .with_segments(segment_steps_on(summary, params, depth, patterns))
        .with_drift_segments(params.drift_segments_on(summary, depth))
}

/// The ray segments [`AoParams::segments_on`] picks on the adapter `summary` for `params` over
/// `depth` and the samples of `patterns`.
fn segment_steps_on(
    summary: &AdapterSummary,
    params: &AoParams,
    depth: &DepthMap,
    patterns: &[SweepPattern],
) -> u32 {
    let samples = patterns.iter().map(|p| p.samples()).sum();
    params.segments_on(summary, depth, samples)
}

/// The smallest power-of-two stack capacity (at least 2) that holds `samples` entries, at most
/// [`MAX_STACK`].
fn capacity_holding(samples: f64) -> u32 {
    if samples >= MAX_STACK as f64 { MAX_STACK } else { (samples.ceil() as u32).next_power_of_two().max(2) }
}

/// Runs `run` with the ray segments of [`AoParams::first_segments_on`] and, where that run
/// reached the device's loop limit ([`RuntimeError::LoopLimit`]) and [`AoParams::segments_on`]
/// picks others, again with those: on lavapipe, whole rays first, then segments provably
/// within the limit.
fn with_segments_within_loop_limit<T>(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    patterns: &[SweepPattern],
    run: impl Fn(&AoParams) -> Result<T, AoError>,
) -> Result<T, AoError> {
    let samples = patterns.iter().map(|p| p.samples()).sum();
    let first = params.first_segments_on(&ctx.summary, depth, samples);
    let safe = params.segments_on(&ctx.summary, depth, samples);
    let mut result = run(&params.settled_on(&ctx.summary, depth, first));
    let mut steps = first;
    if matches!(result, Err(AoError::Runtime(RuntimeError::LoopLimit))) && safe != first {
        result = run(&params.settled_on(&ctx.summary, depth, safe));
        steps = safe;
    }
    match result {
        Err(AoError::Runtime(RuntimeError::LoopLimit)) => Err(loop_limit_error(params.segment_steps, steps)),
        result => result,
    }
}

/// The error of a run whose `steps`-sample ray segments (0: whole rays; `asked` if a length
/// was asked for) the device's loop limit cut, saying what to change.
fn loop_limit_error(asked: Option<u32>, steps: u32) -> AoError {
    AoError::LoopLimit(match (asked, steps) {
        (Some(_), 0) => "the device's loop limit cut the whole rays asked for: let segments be picked".into(),
        (Some(s), _) => format!("the device's loop limit cut the sweep's {s}-sample ray segments: use shorter ones"),
        (None, 0) => concat!(
            "the device's loop limit cut the sweep's whole rays, and a reach longer than the stack allows no ",
            "segments: use a falloff cutoff whose reach fits the stack (--cutoff, --stack)"
        )
        .into(),
        (None, s) => format!(
            "the device's loop limit cut the sweep's whole rays and its {s}-sample ray segments: ask for shorter \
             ones (--segment)"
        ),
    })
}

/// Kernel options of a GPU run: 2-D, with the ray segments [`AoParams::segments_on`] picks,
/// in workgroups of [`WORKGROUP_STACK_LANES`] threads for stacks in workgroup memory, with the
/// loop-limit probe on devices that end long-running loops (every caller reads the probe's
/// word after the run).
fn kernel_options(
    ctx: &GpuContext,
    params: &AoParams,
    depth: &DepthMap,
    patterns: &[SweepPattern],
    stack_memory: StackMemory,
) -> KernelOptions {
    let options = segment_options(&ctx.summary, params, depth, patterns)
        .with_loop_probe(ctx.summary.loop_iteration_limit.is_some())
        .with_workgroup_order(params.workgroup_order);
    match stack_memory {
        StackMemory::Private | StackMemory::Storage => options,
        StackMemory::Workgroup => options.with_workgroup_size(WORKGROUP_STACK_LANES),
    }
}

/// The depth binding's contents for `depth`: the map, and with `column_plane` its
/// column-major plane after it ([`sweep::depth_planes`]).
fn planes_of(depth: &DepthMap, column_plane: bool) -> Cow<'_, [f32]> {
    match column_plane {
        true => Cow::Owned(sweep::depth_planes(&depth.depth, depth.width as usize, depth.height as usize)),
        false => Cow::Borrowed(&depth.depth),
    }
}

/// The condenser's inputs in binding order: the depth planes ([`planes_of`]), then with a
/// normal map the normals and the per-direction azimuths ([`Tangents`]).
fn condenser_inputs<'a>(planes: &'a [f32], tangents: Option<&'a Tangents>) -> Vec<&'a [u8]> {
    let mut inputs: Vec<&[u8]> = vec![bytemuck::cast_slice(planes)];
    if let Some(t) = tangents {
        inputs.extend([bytemuck::cast_slice(&t.normal_xy), bytemuck::cast_slice(&t.azimuths)]);
    }
    inputs
}

/// Line-sweep AO on the GPU.
pub fn sweep(ctx: &GpuContext, depth: &DepthMap, params: &AoParams) -> Result<AoOutput, AoError> {
    sweep_on(ctx, depth, None, params)
}

/// A depth map's copy on one device ([`upload_depth`]), for sweeps of the same depth map with
/// other parameters ([`sweep_uploaded`]) that skip the upload.
#[derive(Debug, Clone)]
pub struct DepthUpload {
    binding: UploadedBinding,
    size: (u32, u32),
    column_plane: bool,
}

/// Uploads `depth` to `ctx` as the sweep kernels read it, with the column-major plane where
/// [`AoParams::column_plane_on`] puts it by default.
pub fn upload_depth(ctx: &GpuContext, depth: &DepthMap) -> DepthUpload {
    let column_plane = AoParams::default().column_plane_on(&ctx.summary);
    let binding = sweep::depth_binding(depth.depth.len(), column_plane, ctx.plan_limits().max_binding_bytes);
    DepthUpload {
        binding: upload_binding(ctx, &binding, bytemuck::cast_slice(&planes_of(depth, column_plane))),
        size: (depth.width, depth.height),
        column_plane,
    }
}

/// [`sweep()`] of `depth` reading its copy `upload` on `ctx` (made by [`upload_depth`] from
/// this depth map on this device) instead of uploading it again.
pub fn sweep_uploaded(
    ctx: &GpuContext,
    depth: &DepthMap,
    upload: &DepthUpload,
    params: &AoParams,
) -> Result<AoOutput, AoError> {
    if upload.size != (depth.width, depth.height) {
        return Err(AoError::Input(format!(
            "the uploaded depth map is {}x{}, the depth map {}x{}",
            upload.size.0, upload.size.1, depth.width, depth.height
        )));
    }
    if params.column_plane.is_some_and(|c| c != upload.column_plane) {
        return Err(AoError::Input(format!(
            "the uploaded depth map {} the column-major plane the parameters ask {}",
            if upload.column_plane { "has" } else { "lacks" },
            if upload.column_plane { "not to have" } else { "for" }
        )));
    }
    let params = AoParams { column_plane: Some(upload.column_plane), ..params.clone() };
    sweep_on(ctx, depth, Some(upload), &params)
}

fn sweep_on(
    ctx: &GpuContext,
    depth: &DepthMap,
    upload: Option<&DepthUpload>,
    params: &AoParams,
) -> Result<AoOutput, AoError> {
    let (grid, patterns) = patterns(depth, params)?;
    let tangents = Tangents::for_patterns(depth, params, &patterns)?;
    // An uploaded depth map has its planes on the device already.
    let planes = match upload {
        Some(_) => Cow::Borrowed(&[][..]),
        None => planes_of(depth, params.column_plane_on(&ctx.summary)),
    };
    let bytes = condenser_inputs(&planes, tangents.as_ref());
    let mut inputs: Vec<BindingInput> = bytes.iter().map(|b| BindingInput::Bytes(b)).collect();
    if let Some(u) = upload {
        inputs[0] = BindingInput::Uploaded(&u.binding);
    }
    with_segments_within_loop_limit(ctx, depth, params, &patterns, |params| {
        let (k, stack_memory) = sweep_kernel(ctx, depth, params, &patterns, tangents.as_ref())?;
        let plan = SweepPlan::new(&patterns, k.sweep_data_bytes, ctx.plan_limits())?;
        let shape = SweepShape { grid: &grid, patterns: &patterns, plan: &plan };
        let out = run_with(ctx, &k, &shape, &inputs)?;
        Ok(AoOutput { ao: out.values_f32(), report: out.report, stack_memory })
    })
}

/// Line-sweep AO with the directions spread over several devices
/// ([`crate::spread::run_spread`]; see [`GpuContext::open_many`]). The kernel is built for
/// the first device, so the devices must agree on float atomics; the result equals
/// [`sweep()`] up to the order of float additions.
pub fn sweep_spread(
    contexts: &[GpuContext],
    depth: &DepthMap,
    params: &AoParams,
) -> Result<AoOutput, AoError> {
    let Some(first) = contexts.first() else {
        return Err(AoError::Input("no device to run on".into()));
    };
    if contexts.iter().any(|c| c.summary.float32_atomics != first.summary.float32_atomics) {
        return Err(AoError::Input(
            "the devices differ in float atomics; spread AO over alike devices".into(),
        ));
    }
    // One kernel runs on every device: its stacks stay in the threads' own memory unless every
    // device picks the same memory.
    let capacity = params.capacity(depth);
    let (grid, patterns) = patterns(depth, params)?;
    let memories: Vec<StackMemory> = contexts
        .iter()
        .map(|c| {
            let threads = dispatch_threads(&c.summary, params, depth, &patterns);
            params.stack_memory_on(&c.summary, capacity, threads)
        })
        .collect::<Result<_, _>>()?;
    let shared = if memories.iter().all(|&m| m == memories[0]) { memories[0] } else { StackMemory::Private };
    let params = &AoParams { stack_memory: Some(shared), ..params.clone() };
    let tangents = Tangents::for_patterns(depth, params, &patterns)?;
    let planes = planes_of(depth, params.column_plane_on(&first.summary));
    let inputs = condenser_inputs(&planes, tangents.as_ref());
    with_segments_within_loop_limit(first, depth, params, &patterns, |params| {
        let (k, stack_memory) = sweep_kernel(first, depth, params, &patterns, tangents.as_ref())?;
        // One progressive step per device: at least as many batches as devices.
        let plan =
            SweepPlan::progressive(&patterns, k.sweep_data_bytes, first.plan_limits(), contexts.len())?;
        let job = SweepJob { grid: &grid, patterns: &patterns, plan: &plan, inputs: &inputs };
        let out = crate::spread::run_spread(contexts, &k, &job)?;
        Ok(AoOutput { ao: out.values_f32(), report: out.report, stack_memory })
    })
}

/// The GPU kernel of an AO run over `depth` (its size, and its nearest depth under the
/// pinhole camera) with `patterns` and the normal map's `tangents`: direct accumulation where
/// [`AoAccumulation`] allows it; with the loop-limit probe on devices that end long-running
/// loops ([`kernel_options`]).
fn sweep_kernel(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    patterns: &[SweepPattern],
    tangents: Option<&Tangents>,
) -> Result<(linesweep_wgsl::Kernel, StackMemory), AoError> {
    let capacity = params.capacity(depth);
    let layout = DeviceLayout::on(ctx, params, depth, patterns, capacity)?;
    let (condenser, accumulator) = parts(depth, params, patterns, tangents, capacity, layout);
    // The direct output holds a plane of f32 sums per depth plane (see `ObscuranceStore`).
    let planes = if condenser.column_plane { 2 } else { 1 };
    let fits_one_binding = depth.depth.len() as u64 * 4 * planes <= ctx.plan_limits().max_binding_bytes;
    let direct = match params.accumulation {
        AoAccumulation::Direct => true,
        AoAccumulation::TwoPass => false,
        AoAccumulation::Auto => params.pattern == (AoPattern::SnapToGrid { spacing: 1 }) && fits_one_binding,
    };
    let options = kernel_options(ctx, params, depth, patterns, layout.stack_memory);
    let kernel = match direct {
        false => kernel::two_pass(options, &condenser, &accumulator)?,
        true => {
            let store =
                ObscuranceStore { float_add: ctx.atomic_add_f32(), column_plane: condenser.column_plane };
            let finish = ObscuranceFinish {
                azimuths: params.directions,
                native_float_atomics: store.float_add.native,
                column_plane: condenser.column_plane,
            };
            kernel::direct_finished(options, &condenser, &store, &finish)?
        }
    };
    Ok((kernel, layout.stack_memory))
}

/// What both directional-occlusion executors share: the horizon estimator, the patterns, the
/// pre-averaged map and the azimuth of every direction.
struct DirectionalSetup {
    params: AoParams,
    grid: CellGrid,
    patterns: Vec<SweepPattern>,
    env: EnvMap,
    azimuths: Vec<f32>,
}

impl DirectionalSetup {
    fn new(depth: &DepthMap, params: &AoParams, env: &EnvMap, pre_averaged: bool) -> Result<Self, AoError> {
        if params.normals.is_some() {
            return Err(AoError::Input(
                "directional occlusion does not take a normal map (its sky map has no texels below the horizon)"
                    .into(),
            ));
        }
        let params = AoParams {
            estimator: Estimator::Horizon,
            accumulation: AoAccumulation::TwoPass,
            ..params.clone()
        };
        let (grid, patterns) = patterns(depth, &params)?;
        let env = if pre_averaged { env.clone() } else { env.pre_average() };
        let azimuths = pattern_azimuths_radians(&patterns);
        Ok(Self { params, grid, patterns, env, azimuths })
    }
}

/// Directional occlusion (thesis 3.3.3) on the GPU: RGB per pixel (3 values, NaN where the
/// depth is not geometry) from the sky of `env` above each azimuth's horizon; `env` is
/// pre-averaged first unless `pre_averaged`. `params.estimator` is ignored (the horizon is
/// used) and accumulation is always two-pass.
pub fn directional_occlusion(
    ctx: &GpuContext,
    depth: &DepthMap,
    params: &AoParams,
    env: &EnvMap,
    pre_averaged: bool,
) -> Result<(Vec<f32>, RunReport), AoError> {
    let DirectionalSetup { params, grid, patterns, env, azimuths } =
        DirectionalSetup::new(depth, params, env, pre_averaged)?;
    let capacity = params.capacity(depth);
    let layout = DeviceLayout::on(ctx, &params, depth, &patterns, capacity)?;
    let (condenser, _) = parts(depth, &params, &patterns, None, capacity, layout);
    let sky = SkyAccumulator {
        depth: &depth.depth,
        env: &env,
        azimuths: &azimuths,
        invalid_below: params.no_geometry_below(),
    };
    let planes = planes_of(depth, condenser.column_plane);
    let inputs: [&[u8]; 3] =
        [bytemuck::cast_slice(&planes), bytemuck::cast_slice(&env.rgb), bytemuck::cast_slice(&azimuths)];
    with_segments_within_loop_limit(ctx, depth, &params, &patterns, |params| {
        let options = kernel_options(ctx, params, depth, &patterns, layout.stack_memory);
        let k = kernel::two_pass(options, &condenser, &sky)?;
        let plan = SweepPlan::new(&patterns, k.sweep_data_bytes, ctx.plan_limits())?;
        let out = run(ctx, &k, &SweepJob { grid: &grid, patterns: &patterns, plan: &plan, inputs: &inputs })?;
        let rgba = out.values_f32();
        Ok((rgba.chunks_exact(4).flat_map(|c| [c[0], c[1], c[2]]).collect(), out.report))
    })
}

/// [`directional_occlusion`] on the CPU reference executor.
pub fn directional_occlusion_cpu(
    depth: &DepthMap,
    params: &AoParams,
    env: &EnvMap,
    pre_averaged: bool,
) -> Result<Vec<f32>, AoError> {
    let DirectionalSetup { params, grid, patterns, env, azimuths } =
        DirectionalSetup::new(depth, params, env, pre_averaged)?;
    let (condenser, _) = parts(depth, &params, &patterns, None, params.capacity(depth), DeviceLayout::CPU);
    let sky = SkyAccumulator {
        depth: &depth.depth,
        env: &env,
        azimuths: &azimuths,
        invalid_below: params.no_geometry_below(),
    };
    let plan = SweepPlan::new(&patterns, 4, PlanLimits::binding(u64::MAX))?;
    let rgba = linesweep_core::cpu::run_two_pass(&grid, &patterns, &plan, &condenser, &sky);
    Ok(rgba.iter().flat_map(|c| [c[0], c[1], c[2]]).collect())
}

/// Line-sweep AO on the CPU reference executor (the GPU kernel's twin).
pub fn sweep_cpu(depth: &DepthMap, params: &AoParams) -> Result<Vec<f32>, AoError> {
    sweep_cpu_progressive(depth, params, 1, 0)
}

/// The CPU twin of progressive step `step` of `steps` ([`SweepPlan::progressive`], as
/// [`renderer::AoRenderer::record_step`] records it): AO over the directions the steps
/// `0..=step` sweep, normalised by their number.
pub fn sweep_cpu_progressive(
    depth: &DepthMap,
    params: &AoParams,
    steps: usize,
    step: usize,
) -> Result<Vec<f32>, AoError> {
    let (grid, patterns) = patterns(depth, params)?;
    let steps = steps.clamp(1, patterns.len());
    if step >= steps {
        return Err(AoError::Input(format!("step {step} of {steps} does not exist")));
    }
    let swept = &patterns[..(step + 1) * patterns.len() / steps];
    let tangents = Tangents::for_patterns(depth, params, &patterns)?;
    let (condenser, mut accumulator) =
        parts(depth, params, &patterns, tangents.as_ref(), params.capacity(depth), DeviceLayout::CPU);
    accumulator.azimuths = swept.len();
    let plan = SweepPlan::new(swept, 4, PlanLimits::binding(u64::MAX))?;
    Ok(linesweep_core::cpu::run_two_pass(&grid, swept, &plan, &condenser, &accumulator))
}
