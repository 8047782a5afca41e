//! The inpainting kernel (thesis alg. 13–14): a condenser remembering the last known pixel
//! the ray passed, and an accumulator weighting those hits per direction or per line. WGSL
//! snippets and their Rust twins.
//!
//! Sweep data is one `u32` per sample: the region-linear index of the last known pixel seen
//! on the ray up to and including the sample ([`NO_HIT`] before the first). The index is both
//! the hit's colour (looked up in the gather) and its position, so the distance from a pixel
//! to its hit is the exact distance between the two pixel centres.
//!
//! Two-sided weights pair sweep directions: directions `2j` and `2j + 1` are `d` and `-d`
//! (see [`super::directions`]), so at a pixel p direction `2j` holds the known pixel behind p
//! along the line and `2j + 1` the one ahead. The gather adds the directions of a batch in
//! order, and the accumulator state persists across batches, so the state holds the hit of
//! `2j` until `2j + 1` arrives and then adds the line's linear interpolation.

use linesweep_core::cpu::{CpuAccumulator, CpuCondenser, Sample};
use linesweep_wgsl::{Accumulator, Binding, Condenser, Parameter, ParameterValue, StructDef, WgslType};

use super::Weight;

/// Sweep datum of a ray that has not passed a known pixel yet.
pub const NO_HIT: u32 = u32::MAX;

/// Condenser: the last known pixel seen on the ray.
#[derive(Debug, Clone)]
pub struct LastKnown<'a> {
    /// Known flags of the swept region, packed 32 per word (bit `cell % 32` of word
    /// `cell / 32`).
    pub known_bits: &'a [u32],
}

impl LastKnown<'_> {
    /// Whether region cell `cell` is known.
    pub fn is_known(&self, cell: usize) -> bool {
        (self.known_bits[cell / 32] >> (cell % 32)) & 1 != 0
    }
}

/// Accumulator: the weighted mean of the hits of all directions (or lines, for two-sided
/// weights); known pixels keep their colour and are not gathered at all; NaN where no
/// direction hit anything.
#[derive(Debug, Clone)]
pub struct HitMean<'a> {
    /// The weighting.
    pub weight: Weight,
    /// Region colours, 4 channels per cell (unused channels 0), row-major.
    pub colours: &'a [f32],
    /// Region width in cells (to turn indices into positions).
    pub width: usize,
    /// Known flags, as the condenser has them.
    pub known: LastKnown<'a>,
    /// Largest buffer binding of the device: the colours are split into buffers of this size.
    pub max_binding_bytes: u64,
}

const CONDENSER_HELPERS: &str = include_str!("../../../shaders/inpaint_condenser.wgsl");

impl Condenser for LastKnown<'_> {
    fn name(&self) -> &str {
        "LastKnown"
    }
    fn state(&self) -> StructDef {
        StructDef::new("State").field("hit", WgslType::U32)
    }
    fn sweep_data(&self) -> WgslType {
        WgslType::U32
    }
    fn init(&self) -> String {
        "(*state).hit = NO_HIT;".into()
    }
    fn digest(&self) -> String {
        "if (sample.cell != NO_CELL && is_known(sample.cell)) { (*state).hit = sample.cell; }".into()
    }
    fn emit(&self) -> String {
        "return (*state).hit;".into()
    }
    fn parameters(&self) -> Vec<Parameter> {
        vec![Parameter::new("NO_HIT", ParameterValue::U32(NO_HIT))]
    }
    fn bindings(&self) -> Vec<Binding> {
        vec![Binding::read("known_bits", "array<u32>")]
    }
    fn helpers(&self) -> String {
        CONDENSER_HELPERS.into()
    }
}

/// The accumulator state in WGSL (never read by the host).
fn state_struct() -> StructDef {
    StructDef::new("InpaintState")
        .field("sum", WgslType::VecF32(4))
        .field("weight", WgslType::F32)
        .field("cell", WgslType::U32)
        .field("pending", WgslType::U32)
        .field("pending_direction", WgslType::U32)
}

const ACCUMULATOR_HELPERS: &str = include_str!("../../../shaders/inpaint_accumulator.wgsl");

impl Accumulator for HitMean<'_> {
    fn name(&self) -> &str {
        "HitMean"
    }
    fn state(&self) -> WgslType {
        WgslType::Struct(state_struct())
    }
    fn output(&self) -> WgslType {
        WgslType::VecF32(4)
    }
    fn begin(&self) -> String {
        "return InpaintState(vec4<f32>(0.0), 0.0, cell, NO_HIT, NO_HIT);".into()
    }
    fn add(&self) -> String {
        "hit_mean_add(state, data, direction);".into()
    }
    fn finish(&self) -> String {
        "return hit_mean_finish(state, cell);".into()
    }
    fn gathers(&self) -> String {
        "return !is_known(cell);".into()
    }
    fn parameters(&self) -> Vec<Parameter> {
        vec![
            Parameter::new("WEIGHT", ParameterValue::U32(self.weight.tag())),
            Parameter::new("REGION_WIDTH", ParameterValue::U32(self.width as u32)),
        ]
    }
    fn bindings(&self) -> Vec<Binding> {
        vec![Binding::read_chunked_for(
            "colours",
            WgslType::VecF32(4),
            self.colours.len() as u64 / 4,
            self.max_binding_bytes,
        )]
    }
    fn helpers(&self) -> String {
        format!("{}{ACCUMULATOR_HELPERS}", state_struct().wgsl())
    }
}

impl CpuCondenser for LastKnown<'_> {
    type State = u32;
    type Data = u32;
    fn init(&self, _direction: usize) -> u32 {
        NO_HIT
    }
    fn digest(&self, state: &mut u32, sample: &Sample) {
        if let Some(cell) = sample.cell.filter(|&c| self.is_known(c)) {
            *state = cell as u32;
        }
    }
    fn emit(&self, state: &u32, _sample: &Sample) -> u32 {
        *state
    }
}

/// CPU twin of the WGSL `InpaintState`.
#[derive(Debug, Clone)]
pub struct HitMeanState {
    sum: [f64; 4],
    weight: f64,
    cell: usize,
    pending: Option<(usize, u32)>,
}

impl HitMean<'_> {
    fn colour(&self, hit: usize) -> [f64; 4] {
        std::array::from_fn(|k| self.colours[hit * 4 + k] as f64)
    }

    fn distance(&self, cell: usize, hit: usize) -> f64 {
        let dx = (hit % self.width) as f64 - (cell % self.width) as f64;
        let dy = (hit / self.width) as f64 - (cell / self.width) as f64;
        (dx * dx + dy * dy).sqrt()
    }

    fn add_weighted(state: &mut HitMeanState, c: [f64; 4], w: f64) {
        for (s, v) in state.sum.iter_mut().zip(c) {
            *s += w * v;
        }
        state.weight += w;
    }

    fn add_line(&self, state: &mut HitMeanState, behind: u32, ahead: u32) {
        let c = match (behind, ahead) {
            (NO_HIT, NO_HIT) => return,
            (NO_HIT, a) => self.colour(a as usize),
            (b, NO_HIT) => self.colour(b as usize),
            (b, a) => {
                let t = self.distance(state.cell, b as usize);
                let u = self.distance(state.cell, a as usize);
                let (cb, ca) = (self.colour(b as usize), self.colour(a as usize));
                std::array::from_fn(|k| (u * cb[k] + t * ca[k]) / (t + u))
            }
        };
        Self::add_weighted(state, c, 1.0);
    }
}

impl CpuAccumulator for HitMean<'_> {
    type Data = u32;
    type State = HitMeanState;
    type Output = [f32; 4];

    fn begin(&self, cell: usize) -> HitMeanState {
        HitMeanState { sum: [0.0; 4], weight: 0.0, cell, pending: None }
    }

    fn add(&self, state: &mut HitMeanState, data: &u32, direction: usize) {
        match self.weight {
            Weight::TwoSided if direction.is_multiple_of(2) => state.pending = Some((direction, *data)),
            Weight::TwoSided => {
                let behind = match state.pending.take() {
                    Some((d, hit)) if d + 1 == direction => hit,
                    _ => NO_HIT,
                };
                self.add_line(state, behind, *data);
            }
            _ if *data == NO_HIT => {}
            Weight::Uniform => Self::add_weighted(state, self.colour(*data as usize), 1.0),
            Weight::Inverse => {
                let w = 1.0 / self.distance(state.cell, *data as usize);
                Self::add_weighted(state, self.colour(*data as usize), w);
            }
        }
    }

    fn finish(&self, state: &HitMeanState, cell: usize) -> [f32; 4] {
        if self.known.is_known(cell) {
            self.colour(cell).map(|v| v as f32)
        } else if state.weight > 0.0 {
            state.sum.map(|s| (s / state.weight) as f32)
        } else {
            [f32::NAN; 4]
        }
    }

    fn gathers(&self, cell: usize) -> bool {
        !self.known.is_known(cell)
    }
}
