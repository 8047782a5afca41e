//! Two-pass "running maximum along the ray" over a scalar field, accumulated as the maximum
//! over directions. The field is sampled by multilinear interpolation of cell-centred values
//! (clamped at the border), so GPU (f32) and CPU (f64) agree to rounding.

use linesweep_core::cpu::{CpuAccumulator, CpuCondenser, Sample};
use linesweep_core::space::CellGrid;
use linesweep_wgsl::{Accumulator, Binding, Condenser, StructDef, WgslType};

/// Condenser: the largest field value seen so far on the ray.
#[derive(Debug, Clone)]
pub struct RunningMax<'a> {
    /// The raster the field lives on.
    pub grid: &'a CellGrid,
    /// Field values, one per cell, `x` fastest.
    pub field: &'a [f32],
}

/// Accumulator: the maximum over directions of the running maxima.
#[derive(Debug, Clone, Copy, Default)]
pub struct MaxOverDirections;

// The field sampled between cell centres.
const INTERPOLATE: &str = include_str!("../../shaders/running_max_field.wgsl");

impl Condenser for RunningMax<'_> {
    fn name(&self) -> &str {
        "RunningMax"
    }
    fn state(&self) -> StructDef {
        StructDef::new("State").field("best", WgslType::F32)
    }
    fn sweep_data(&self) -> WgslType {
        WgslType::F32
    }
    fn init(&self) -> String {
        "(*state).best = -3.4e38;".into()
    }
    fn digest(&self) -> String {
        "(*state).best = max((*state).best, field_at(sample.position));".into()
    }
    fn emit(&self) -> String {
        "return state.best;".into()
    }
    fn bindings(&self) -> Vec<Binding> {
        vec![Binding::read("field", "array<f32>")]
    }
    fn helpers(&self) -> String {
        INTERPOLATE.into()
    }
}

impl Accumulator for MaxOverDirections {
    fn name(&self) -> &str {
        "MaxOverDirections"
    }
    fn state(&self) -> WgslType {
        WgslType::F32
    }
    fn output(&self) -> WgslType {
        WgslType::F32
    }
    fn begin(&self) -> String {
        "return -3.4e38;".into()
    }
    fn add(&self) -> String {
        "*state = max(*state, data);".into()
    }
    fn finish(&self) -> String {
        "return state;".into()
    }
}

impl RunningMax<'_> {
    /// Multilinear interpolation of the field at `p` (cell coordinates), clamped at the border.
    pub fn field_at(&self, p: &[f64]) -> f64 {
        let dims = self.grid.dims();
        let n = dims.len();
        let mut total = 0.0;
        for corner in 0..(1usize << n) {
            let mut weight = 1.0;
            let mut cell = vec![0i64; n];
            for a in 0..n {
                let u = p[a] - 0.5;
                let f = u.floor();
                let upper = (corner >> a) & 1;
                let frac = u - f;
                weight *= if upper == 1 { frac } else { 1.0 - frac };
                cell[a] = (f as i64 + upper as i64).clamp(0, dims[a] as i64 - 1);
            }
            total += weight * self.field[self.grid.linear(&cell)] as f64;
        }
        total
    }
}

impl CpuCondenser for RunningMax<'_> {
    type State = f64;
    type Data = f64;
    fn init(&self, _direction: usize) -> f64 {
        f64::NEG_INFINITY
    }
    fn digest(&self, state: &mut f64, sample: &Sample) {
        *state = state.max(self.field_at(&sample.position));
    }
    fn emit(&self, state: &f64, _sample: &Sample) -> f64 {
        *state
    }
}

impl CpuAccumulator for MaxOverDirections {
    type Data = f64;
    type State = f64;
    type Output = f64;
    fn begin(&self, _cell: usize) -> f64 {
        f64::NEG_INFINITY
    }
    fn add(&self, state: &mut f64, data: &f64, _direction: usize) {
        *state = state.max(*data);
    }
    fn finish(&self, state: &f64, _cell: usize) -> f64 {
        *state
    }
}
