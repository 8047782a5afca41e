//! The inside-outside kernel: thesis alg. 15 (next-hit condenser) and alg. 16 (packed 16/16-bit
//! vote counters), WGSL snippets with their Rust twins.
//!
//! Each ray is split into its straight sub-lines (see [`super::directions`]); a sub-line starts
//! with the query for its first hit from far before the box (so it begins outside the mesh,
//! wherever its first sample is), and at each sample it crosses every hit before the sample:
//! the hit's component bit is flipped (parity), or with trusted normals set or cleared by the
//! hit's facing. Inside means any bit set: closed components have bits of their own, so the
//! overlap of two closed shapes stays inside; open parts share bit 0, so a ray entering through
//! one open face and leaving through another is outside again. With trusted normals a segment
//! whose next hit contradicts the state (entering where inside, leaving where outside, or
//! inside at the far end) does not vote (thesis 7.4).
//!
//! A vote adds `(1 << 16) | inside` to the voxel's word: total votes in the high half, inside
//! votes in the low half. [`super::max_votes_per_voxel`] bounds the votes any voxel receives
//! and runs refuse parameters that could reach 65536, so the halves never overflow.

use linesweep_core::cpu::{CpuCondenser, CpuDirectStore, Sample};
use linesweep_wgsl::{
    Binding, Condenser, DirectOutput, DirectStore, Parameter, ParameterValue, StructDef, WgslType,
};

use super::bvh::MeshBvh;
use super::intersect::{NO_HIT, RayFrame, T_END, hit_enters, segment_agrees};

/// WGSL of the watertight triangle test, hit facing and component bits.
pub const TRIANGLE_WGSL: &str = include_str!("../../../shaders/inside_triangle.wgsl");
/// WGSL of the BVH next-hit traversal (after [`TRIANGLE_WGSL`]).
pub const TRAVERSAL_WGSL: &str = include_str!("../../../shaders/inside_bvh.wgsl");

/// WGSL of the condenser's init and digest (after [`TRAVERSAL_WGSL`]).
const CONDENSER_WGSL: &str = include_str!("../../../shaders/inside_condenser.wgsl");

/// Vote of a sample that is outside.
pub const VOTE_OUTSIDE: u32 = 1 << 16;
/// Vote of a sample that is inside.
pub const VOTE_INSIDE: u32 = (1 << 16) | 1;

/// The sweep of one direction as the condenser sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectionFrame {
    /// Position change from one sample to the next, cell units.
    pub step: [f32; 3],
    /// Straight sub-lines the ray's samples lie on (a power of two; 1 for Uniform rays).
    pub lines: u32,
}

/// The inside-outside condenser over a mesh BVH in cell coordinates of the full grid.
#[derive(Debug, Clone)]
pub struct InsideCondenser<'a> {
    /// The BVH.
    pub bvh: &'a MeshBvh,
    /// Per direction: step and sub-lines.
    pub frames: &'a [DirectionFrame],
    /// Added to sample positions: the corner of the swept slab in the full grid, cells.
    pub offset: [f32; 3],
    /// Largest sub-line count of any direction (the state's array length).
    pub max_lines: u32,
    /// Ray parameter far before the box where every sub-line starts.
    pub t_start: f32,
    /// Whether hits set the state by their facing and contradictions stop the vote.
    pub trust_normals: bool,
}

impl InsideCondenser<'_> {
    /// Contents of the `sweep_frames` binding: the offset, then `(step, lines)` per direction.
    pub fn frame_words(&self) -> Vec<[f32; 4]> {
        let mut out = vec![[self.offset[0], self.offset[1], self.offset[2], 0.0]];
        out.extend(self.frames.iter().map(|f| [f.step[0], f.step[1], f.step[2], f32::from_bits(f.lines)]));
        out
    }
}

impl Condenser for InsideCondenser<'_> {
    fn name(&self) -> &str {
        "InsideCondenser"
    }
    fn state(&self) -> StructDef {
        let lines = self.max_lines;
        StructDef::new("State")
            .field("line", WgslType::Array(Box::new(WgslType::VecF32(4)), lines))
            .field("next", WgslType::Array(Box::new(WgslType::U32), lines))
            .field("bits", WgslType::Array(Box::new(WgslType::U32), lines))
            .field("votes", WgslType::Array(Box::new(WgslType::U32), lines))
            .field("dir", WgslType::VecF32(3))
            .field("line_mask", WgslType::U32)
            .field("vote", WgslType::U32)
    }
    fn sweep_data(&self) -> WgslType {
        WgslType::U32
    }
    fn init(&self) -> String {
        "line_votes_init(state, ray);".into()
    }
    fn digest(&self) -> String {
        "line_votes_digest(state, sample);".into()
    }
    fn emit(&self) -> String {
        "return (*state).vote;".into()
    }
    fn parameters(&self) -> Vec<Parameter> {
        vec![
            Parameter::new("MAX_LINES", ParameterValue::U32(self.max_lines)),
            Parameter::new("BVH_STACK", ParameterValue::U32(self.bvh.depth.max(1) + 1)),
            Parameter::new("T_START", ParameterValue::F32(self.t_start)),
            Parameter::new("T_END", ParameterValue::F32(T_END)),
            Parameter::new("MISS_T", ParameterValue::F32(super::intersect::MISS_T)),
            Parameter::new("TRUST_NORMALS", ParameterValue::Bool(self.trust_normals)),
            Parameter::new("VOTE_OUTSIDE", ParameterValue::U32(VOTE_OUTSIDE)),
            Parameter::new("VOTE_INSIDE", ParameterValue::U32(VOTE_INSIDE)),
        ]
    }
    fn bindings(&self) -> Vec<Binding> {
        vec![
            Binding::read("bvh_nodes", "array<BvhNode>"),
            Binding::read("bvh_tris", "array<vec4<f32>>"),
            Binding::read("sweep_frames", "array<vec4<f32>>"),
        ]
    }
    fn helpers(&self) -> String {
        format!("{TRIANGLE_WGSL}\n{TRAVERSAL_WGSL}\n{CONDENSER_WGSL}")
    }
}

/// The packed vote store of thesis alg. 16: `atomicAdd` of the vote into the voxel's word;
/// abstentions (vote 0) and samples outside the grid store nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct VoteStore;

impl DirectStore for VoteStore {
    fn name(&self) -> &str {
        "VoteStore"
    }
    fn output(&self) -> DirectOutput {
        DirectOutput::AtomicU32
    }
    fn store(&self) -> String {
        "if (data != 0u && sample.cell != NO_CELL) { atomicAdd(&output[sample.cell], data); }".into()
    }
}

/// CPU state of one sub-line.
#[derive(Debug, Clone, Copy, Default)]
struct LineState {
    origin: [f32; 3],
    next_t: f32,
    next: u32,
    bits: u32,
    votes: bool,
}

/// CPU state of the condenser: the sub-lines and the last vote.
#[derive(Debug, Clone, Default)]
pub struct InsideState {
    lines: Vec<LineState>,
    vote: u32,
}

impl InsideCondenser<'_> {
    fn enters(&self, id: u32, dir: [f32; 3]) -> bool {
        hit_enters(self.bvh, id, dir)
    }

    fn segment_votes(&self, bits: u32, id: u32, dir: [f32; 3]) -> bool {
        !self.trust_normals || segment_agrees(self.bvh, bits, id, dir)
    }
}

impl CpuCondenser for InsideCondenser<'_> {
    type State = InsideState;
    type Data = u32;

    fn init(&self, _direction: usize) -> InsideState {
        InsideState { lines: vec![LineState::default(); self.max_lines as usize], vote: 0 }
    }

    fn digest(&self, state: &mut InsideState, sample: &Sample) {
        let frame = self.frames[sample.direction];
        let dir = frame.step;
        let r = (sample.step & (frame.lines - 1)) as usize;
        let t_here = (sample.step - r as u32) as f32;
        if sample.step < frame.lines {
            let pos: [f32; 3] = std::array::from_fn(|a| sample.position[a] as f32 + self.offset[a]);
            let h = RayFrame::new(pos, dir).next_hit(self.bvh, self.t_start, NO_HIT);
            state.lines[r] = LineState {
                origin: pos,
                next_t: h.t,
                next: h.id,
                bits: 0,
                votes: self.segment_votes(0, h.id, dir),
            };
        }
        let line = &mut state.lines[r];
        if line.next_t < t_here {
            let f = RayFrame::new(line.origin, dir);
            while line.next_t < t_here {
                let id = line.next;
                let bit = self.bvh.bit(id as usize);
                let bits = if self.trust_normals {
                    if self.enters(id, dir) { line.bits | bit } else { line.bits & !bit }
                } else {
                    line.bits ^ bit
                };
                let h = f.next_hit(self.bvh, line.next_t, id);
                line.next_t = h.t;
                line.next = h.id;
                line.bits = bits;
                line.votes = self.segment_votes(bits, h.id, dir);
            }
        }
        state.vote = match (line.votes, line.bits != 0) {
            (false, _) => 0,
            (true, true) => VOTE_INSIDE,
            (true, false) => VOTE_OUTSIDE,
        };
    }

    fn emit(&self, state: &InsideState, _sample: &Sample) -> u32 {
        state.vote
    }
}

impl CpuDirectStore for VoteStore {
    type Data = u32;
    type Output = u32;

    fn store(&self, output: &mut [u32], sample: &Sample, data: &u32) {
        if let Some(cell) = sample.cell.filter(|_| *data != 0) {
            output[cell] = output[cell].wrapping_add(*data);
        }
    }
}
