//! Line-sweep directional occlusion (thesis 3.3.3): per azimuth the sky above the horizon
//! lights the pixel, looked up in a hemisphere environment map.
//!
//! The map is `width x height` RGB: column `x` is the azimuth `2 pi (x + 0.5) / width`
//! (radians from the image's +x axis towards +y, the same pixel frame as the sweep
//! directions); row 0 is the zenith (elevation pi/2) and the last row the horizon
//! (elevation 0). A pre-averaged map holds at each texel the mean of its column from that
//! elevation up to the zenith, so one lookup gives the light of everything above a horizon;
//! [`EnvMap::pre_average`] computes it. Per azimuth the horizon elevation `h` is the
//! [`Estimator::Horizon`](super::Estimator::Horizon) of the sweep (within the falloff reach),
//! and the pixel's colour is `(1/k) sum_u E(u, h_u) (1 - sin h_u)`: the mean sky colour above
//! the horizon (the pre-averaged map at the nearest texel) times the cosine-weighted part of
//! the elevation range left open, `integral from h to pi/2 of cos e de = 1 - sin h`. A flat
//! plane sees the mean sky colour; with a constant sky of colour c the result is c times the
//! [`Estimator::Horizon`](super::Estimator::Horizon) obscurance.

use linesweep_core::cpu::CpuAccumulator;
use linesweep_core::pattern::SweepPattern;
use linesweep_wgsl::{Accumulator, Binding, Parameter, ParameterValue, WgslType, WordSum};

use super::AoError;
use super::estimator::depth_valid;

// The sky's `sky_add`.
const SKY_WGSL: &str = include_str!("../../../shaders/ao_directional.wgsl");

/// A hemisphere environment map of RGB values (see the module docs for its layout).
#[derive(Debug, Clone, PartialEq)]
pub struct EnvMap {
    /// Azimuth samples (columns).
    pub width: u32,
    /// Elevation samples (rows), zenith first.
    pub height: u32,
    /// RGB per texel, row-major.
    pub rgb: Vec<f32>,
}

impl EnvMap {
    /// A map checked for size and finite values.
    pub fn new(width: u32, height: u32, rgb: Vec<f32>) -> Result<Self, AoError> {
        if width == 0 || height == 0 || rgb.len() as u64 != 3 * width as u64 * height as u64 {
            return Err(AoError::Input(format!(
                "a {width}x{height} environment map needs {} RGB values, got {}",
                3 * width as u64 * height as u64,
                rgb.len()
            )));
        }
        if rgb.iter().any(|v| !v.is_finite()) {
            return Err(AoError::Input("the environment map has non-finite values".into()));
        }
        Ok(Self { width, height, rgb })
    }

    /// The pre-averaged map: each texel becomes the mean of its column from its row up to
    /// the zenith (row 0).
    pub fn pre_average(&self) -> Self {
        let (w, h) = (self.width as usize, self.height as usize);
        let mut out = self.rgb.clone();
        for x in 0..w {
            let mut sum = [0.0f64; 3];
            for y in 0..h {
                for (c, s) in sum.iter_mut().enumerate() {
                    *s += self.rgb[3 * (y * w + x) + c] as f64;
                    out[3 * (y * w + x) + c] = (*s / (y + 1) as f64) as f32;
                }
            }
        }
        Self { width: self.width, height: self.height, rgb: out }
    }

    /// The texel `(column, row)` of azimuth `azimuth` (radians) and elevation sine `sin_h`.
    pub fn texel(&self, azimuth: f64, sin_h: f64) -> (usize, usize) {
        let turns = (azimuth / std::f64::consts::TAU).rem_euclid(1.0);
        let x = ((turns * self.width as f64) as usize).min(self.width as usize - 1);
        let elevation = sin_h.clamp(0.0, 1.0).asin();
        let y = (((1.0 - elevation / std::f64::consts::FRAC_PI_2) * self.height as f64) as usize)
            .min(self.height as usize - 1);
        (x, y)
    }
}

/// The azimuth (radians, pixel frame) each pattern's sweep lights: the reverse of its
/// direction.
pub fn pattern_azimuths_radians(patterns: &[SweepPattern]) -> Vec<f32> {
    patterns
        .iter()
        .map(|p| {
            let d = p.direction();
            (-d[1]).atan2(-d[0]).rem_euclid(std::f64::consts::TAU) as f32
        })
        .collect()
}

/// Accumulates the pre-averaged sky above each azimuth's horizon into the pixel's colour.
#[derive(Debug, Clone)]
pub struct SkyAccumulator<'a> {
    /// Depth per pixel (to mark invalid pixels NaN).
    pub depth: &'a [f32],
    /// The pre-averaged environment map.
    pub env: &'a EnvMap,
    /// Azimuth of each direction, radians.
    pub azimuths: &'a [f32],
    /// Depth below this is "no geometry".
    pub invalid_below: f32,
}

impl Accumulator for SkyAccumulator<'_> {
    fn name(&self) -> &str {
        "SkyAccumulator"
    }
    fn state(&self) -> WgslType {
        WgslType::VecF32(4)
    }
    fn output(&self) -> WgslType {
        WgslType::VecF32(4)
    }
    fn begin(&self) -> String {
        "return vec4<f32>(0.0);".into()
    }
    fn combine(&self) -> Option<WordSum> {
        // A sum from zero: the states of disjoint direction sets add up.
        Some(WordSum::F32)
    }
    fn add(&self) -> String {
        "sky_add(state, data, direction);".into()
    }
    fn helpers(&self) -> String {
        SKY_WGSL.into()
    }
    fn finish(&self) -> String {
        "if (!depth_valid(depth_at(cell))) { return vec4<f32>(bitcast<f32>(0x7fc00000u)); }\n\
         return vec4<f32>(state.xyz / f32(params.directions_swept), 1.0);"
            .into()
    }
    fn parameters(&self) -> Vec<Parameter> {
        vec![
            Parameter::new("ENV_WIDTH", ParameterValue::U32(self.env.width)),
            Parameter::new("ENV_HEIGHT", ParameterValue::U32(self.env.height)),
        ]
    }
    fn bindings(&self) -> Vec<Binding> {
        vec![Binding::read("env", "array<f32>"), Binding::read("azimuth", "array<f32>")]
    }
}

impl CpuAccumulator for SkyAccumulator<'_> {
    type Data = f64;
    type State = [f64; 3];
    type Output = [f32; 4];

    fn begin(&self, _cell: usize) -> [f64; 3] {
        [0.0; 3]
    }

    fn add(&self, state: &mut [f64; 3], data: &f64, direction: usize) {
        let (x, y) = self.env.texel(self.azimuths[direction] as f64, *data);
        let t = 3 * (y * self.env.width as usize + x);
        let open = 1.0 - data.clamp(0.0, 1.0);
        for (c, s) in state.iter_mut().enumerate() {
            *s += self.env.rgb[t + c] as f64 * open;
        }
    }

    fn finish(&self, state: &[f64; 3], cell: usize) -> [f32; 4] {
        if !depth_valid(self.depth[cell], self.invalid_below) {
            return [f32::NAN; 4];
        }
        let k = self.azimuths.len() as f64;
        [(state[0] / k) as f32, (state[1] / k) as f32, (state[2] / k) as f32, 1.0]
    }
}
