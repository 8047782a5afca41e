//! Occluders on exact lines: SnapToGrid samples sit on pixel centres up to half a pixel beside
//! their ray's straight line, and a receiver sits up to half a pixel beside it too. An
//! occluder keeps its cell's height, the height steps to its two neighbours along the minor
//! axis and its offset from the line, so that its height on the exact straight line through
//! any receiver can be interpolated linearly (exact for surfaces that are linear between
//! pixel centres, such as a V-groove). A stack entry is 16 bytes: the three heights and one
//! word packing the ray step with the offset. The CPU twin of [`OCCLUDER_WGSL`].

use linesweep_core::pattern::{PatternGeometry, SweepPattern};

/// One occluder (all heights in world units, offsets in pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Occluder {
    /// Height `-depth` of the sample's cell.
    pub h: f32,
    /// `h(+1) - h` towards the next cell along the minor axis (0 where it is outside the
    /// image or no geometry).
    pub fwd: f32,
    /// `h - h(-1)` towards the previous cell along the minor axis (0 likewise).
    pub bwd: f32,
    /// Offset from the cell centre to the ray's exact line along the minor axis.
    pub res: f32,
}

impl Occluder {
    /// The occluder at `cell` (linear, row-major in a `dims[0] x dims[1]` image; its depth must
    /// be geometry), with line offset `res` along minor axis `axis` (0 = x, 1 = y); `None`
    /// for the axis makes a plain occluder that is never interpolated (the Uniform pattern,
    /// whose samples already lie on the line).
    pub fn at(
        depth: &[f32],
        dims: [u32; 2],
        cell: usize,
        line: Option<(usize, f32)>,
        valid: impl Fn(f32) -> bool,
    ) -> Self {
        let h = -depth[cell];
        let mut o = Occluder { h, fwd: 0.0, bwd: 0.0, res: 0.0 };
        let Some((axis, res)) = line else {
            return o;
        };
        let width = dims[0] as usize;
        let (coord, stride) = if axis == 0 { (cell % width, 1) } else { (cell / width, width) };
        if coord + 1 < dims[axis] as usize && valid(depth[cell + stride]) {
            o.fwd = -depth[cell + stride] - h;
        }
        if coord > 0 && valid(depth[cell - stride]) {
            o.bwd = h + depth[cell - stride];
        }
        o.res = res;
        o
    }

    /// Height on the exact line through a receiver whose own line offset is `rho`: the cell
    /// height moved by `e = res - rho` (|e| < 1) towards the neighbour on that side.
    pub fn height(&self, rho: f32) -> f32 {
        let e = self.res - rho;
        self.h + e * if e > 0.0 { self.fwd } else { self.bwd }
    }

    /// Whether `self` (older, farther) is nowhere higher than `newer` for any receiver offset
    /// in [-1/2, 1/2], so that `newer` shadows it for every later receiver. Both heights are
    /// piecewise linear in the offset with kinks at their own `res`, so checking the interval's
    /// ends and the two kinks decides it exactly.
    pub fn dominated_by(&self, newer: &Occluder) -> bool {
        [-0.5, 0.5, self.res, newer.res].iter().all(|&rho| self.height(rho) <= newer.height(rho))
    }

    /// Whether `self` lies on or under the chord from `newer` to `farther` for every receiver
    /// offset in [-1/2, 1/2], where `self` is `steps` and `farther` is `farther_steps` ray
    /// steps behind `newer` (`0 < steps < farther_steps`). From every receiver beyond `newer`
    /// its elevation is then at most the larger of theirs (the elevation along a straight
    /// chord is monotone). All three heights are piecewise linear in the offset with kinks at
    /// their own `res`, so the interval's ends and the three kinks decide it.
    pub fn under_chord(&self, newer: &Occluder, farther: &Occluder, steps: f32, farther_steps: f32) -> bool {
        [-0.5, 0.5, self.res, farther.res, newer.res].iter().all(|&rho| {
            let h = newer.height(rho);
            (self.height(rho) - h) * farther_steps <= (farther.height(rho) - h) * steps
        })
    }
}

/// The WGSL of [`Occluder`] (struct, constructor from a cell, line offset of a sample, height,
/// dominance and the chord test), in the AO condenser's helpers.
pub const OCCLUDER_WGSL: &str = include_str!("../../../shaders/ao_occluder.wgsl");

/// The axis along which a 2-D pattern's occluders are interpolated onto the exact line: the
/// minor axis of a SnapToGrid pattern when `interpolate`; `None` for Uniform, whose samples
/// lie on the line, and without interpolation.
pub fn snap_minor_axis(pattern: &SweepPattern, interpolate: bool) -> Option<usize> {
    match pattern.geometry() {
        PatternGeometry::Snap(g) if interpolate => Some(1 - g.major),
        _ => None,
    }
}

/// Line offsets are multiples of 1/4096 (the snap denominator) in [-1/2, 1/2): 12 bits.
const OFFSET_BITS: u32 = 12;
/// Ray steps a stack entry can hold beside its offset: 20 bits.
pub const MAX_RAY_STEPS: u32 = 1 << (32 - OFFSET_BITS);

/// A stack entry's second word: ray step (low 20 bits) and line offset (high 12 bits), as
/// the kernel's `pack_entry`.
pub fn pack_entry(step: u32, res: f32) -> u32 {
    let q = (res * 4096.0) as i32 + 2048;
    step | ((q as u32) << (32 - OFFSET_BITS))
}

/// The ray step and line offset of [`pack_entry`]'s word.
pub fn unpack_entry(word: u32) -> (u32, f32) {
    let step = word & (MAX_RAY_STEPS - 1);
    let q = (word >> (32 - OFFSET_BITS)) as i32 - 2048;
    (step, q as f32 / 4096.0)
}

#[cfg(test)]
mod tests {
    use super::Occluder;

    fn flat(h: f32) -> Occluder {
        Occluder { h, fwd: 0.0, bwd: 0.0, res: 0.0 }
    }

    /// The chord test against hand-made heights: on the chord, under it, and above it at one
    /// receiver offset only (a kink the interval's ends alone would miss).
    #[test]
    fn under_chord_checks_every_receiver_offset() {
        // Newer at height 0, the entry 2 steps back, the farther one 4 steps back at height 4.
        let (newer, farther) = (flat(0.0), flat(4.0));
        assert!(flat(2.0).under_chord(&newer, &farther, 2.0, 4.0), "on the chord");
        assert!(flat(1.0).under_chord(&newer, &farther, 2.0, 4.0));
        assert!(!flat(2.5).under_chord(&newer, &farther, 2.0, 4.0));
        // Peaked at its own line offset 0.3, falling off by 2 per pixel on both sides: under the
        // chord (height 2) everywhere when the peak is 1.5 high; when it is 2.2 high only the
        // kink rises above it, which the interval's ends alone would miss.
        let peaked = Occluder { h: 1.5, fwd: -2.0, bwd: 2.0, res: 0.3 };
        assert!(peaked.height(0.3) < 2.0 && peaked.height(-0.5) < 2.0 && peaked.height(0.5) < 2.0);
        assert!(peaked.under_chord(&newer, &farther, 2.0, 4.0));
        let high_kink = Occluder { h: 2.2, fwd: -2.0, bwd: 2.0, res: 0.3 };
        assert!(high_kink.height(-0.5) < 2.0 && high_kink.height(0.5) < 2.0 && high_kink.height(0.3) > 2.0);
        assert!(!high_kink.under_chord(&newer, &farther, 2.0, 4.0));
    }
}
