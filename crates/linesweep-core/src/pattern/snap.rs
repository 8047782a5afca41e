//! The SnapToGrid pattern (Timonen 2013; thesis fig. 8.1): every sample is a cell centre.
//!
//! For direction d with major axis m the step is s = d / |d_m|, one layer of cells along m per
//! step, with the minor components rounded to multiples of 1/[`SNAP_DENOMINATOR`]. All rays are
//! integer translates `v` (in the minor axes) of one base line; at layer k ray v is in cell
//! `R(k) + v` with `R_j(k) = floor((k * p_j + q/2) / q)`, computed in integers on CPU and GPU
//! alike, so each cell is visited by exactly one ray per direction.

use super::{RayLattice, RayRecord, ceil_div, floor_div, major_axis};
use crate::error::{Result, SweepError};
use crate::space::CellGrid;
use crate::vector::normalized;

/// Common denominator q of the rational step components.
pub const SNAP_DENOMINATOR: i64 = 4096;

/// Frame of a SnapToGrid pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct SnapGeometry {
    /// Major axis m: one layer of cells along it per step.
    pub major: usize,
    /// Whether the sweep runs towards increasing coordinates along the major axis.
    pub forward: bool,
    /// Step numerators p_j per axis (the major axis entry is unused and 0); the step along
    /// minor axis j is p_j / q cells.
    pub numerators: Vec<i64>,
    /// Every `spacing`-th ray and layer is taken.
    pub spacing: i64,
    /// Lower corner of the swept cell box.
    pub box_lo: Vec<i64>,
    /// Cells of the swept box per axis.
    pub box_size: Vec<i64>,
    /// Number of sampled layers: `ceil(box_size[major] / spacing)`.
    pub layers: i64,
}

impl SnapGeometry {
    /// Minor axes in increasing order: the axes of the ray lattice.
    pub fn minor_axes(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.box_lo.len()).filter(move |&a| a != self.major)
    }

    /// Rounded base-line offset `R_j(k)` along minor axis `axis` at layer `k`.
    pub fn base_offset(&self, axis: usize, k: i64) -> i64 {
        floor_div(k * self.numerators[axis] + SNAP_DENOMINATOR / 2, SNAP_DENOMINATOR)
    }

    /// The unit direction actually swept.
    pub fn direction(&self) -> Vec<f64> {
        normalized(&self.step()).expect("the major component is +-1")
    }

    /// Step vector in cell units (major component +-1).
    pub fn step(&self) -> Vec<f64> {
        (0..self.box_lo.len())
            .map(|a| {
                if a == self.major {
                    if self.forward { 1.0 } else { -1.0 }
                } else {
                    self.numerators[a] as f64 / SNAP_DENOMINATOR as f64
                }
            })
            .collect()
    }

    /// Distance between consecutive samples in cell units.
    pub fn step_length(&self) -> f64 {
        self.step().iter().map(|x| x * x).sum::<f64>().sqrt() * self.spacing as f64
    }

    /// Offset from the centre of sample `t`'s cell to the ray's exact straight line at that
    /// layer, cell units: the rounding residual `k p_j / q - R_j(k)` in [-1/2, 1/2) on each
    /// minor axis, 0 on the major axis. The same for every ray of the pattern.
    pub fn line_offset(&self, t: i64) -> Vec<f64> {
        let k = self.spacing * t;
        (0..self.box_lo.len())
            .map(|a| match a == self.major {
                true => 0.0,
                false => {
                    let q = SNAP_DENOMINATOR;
                    (k * self.numerators[a] - q * self.base_offset(a, k)) as f64 / q as f64
                }
            })
            .collect()
    }

    /// Cell (integer coordinates) of sample `t` of the ray with lattice coordinates `w`.
    pub fn cell(&self, w: &[i64], t: i64) -> Vec<i64> {
        let k = self.spacing * t;
        let mut cell = self.box_lo.clone();
        let m = self.major;
        cell[m] += if self.forward { k } else { self.box_size[m] - 1 - k };
        for (i, axis) in self.minor_axes().enumerate() {
            cell[axis] += self.base_offset(axis, k) + self.spacing * w[i];
        }
        cell
    }

    /// Layer index along the sweep of integer coordinate `c` on the major axis.
    fn layer(&self, c: i64) -> i64 {
        let rel = c - self.box_lo[self.major];
        if self.forward { rel } else { self.box_size[self.major] - 1 - rel }
    }

    /// `(sample, lattice coordinates)` of the sample nearest to point `p`; `None` outside the box.
    pub fn nearest(&self, p: &[f64]) -> Option<(i64, Vec<i64>)> {
        let cell: Vec<i64> = p.iter().map(|x| x.floor() as i64).collect();
        for (axis, &c) in cell.iter().enumerate() {
            if c < self.box_lo[axis] || c >= self.box_lo[axis] + self.box_size[axis] {
                return None;
            }
        }
        let t = round_div(self.layer(cell[self.major]), self.spacing).clamp(0, self.layers - 1);
        let k = self.spacing * t;
        let w = self
            .minor_axes()
            .map(|axis| round_div(cell[axis] - self.box_lo[axis] - self.base_offset(axis, k), self.spacing))
            .collect();
        Some((t, w))
    }

    /// `[sample, lattice...]` coordinates of `p`, continuous (the base line unrounded).
    ///
    /// The base line is taken as `(k * p_j + 1/2) / q`, half a `1/q` past the exact one: at a
    /// cell centre `k * p_j` is an integer, so the minor coordinates then never tie at a half
    /// and rounding them (half up, half away from zero or half to even alike) gives exactly
    /// the integer offset [`Self::base_offset`], i.e. the cell's own sample for spacing 1.
    /// With the exact base line, `k * p_j / q` ending in `.5` (e.g. direction (2, 1) at odd
    /// layers) would round to the neighbouring ray.
    pub fn project(&self, p: &[f64]) -> Vec<f64> {
        let m = self.major;
        let rel = p[m] - 0.5 - self.box_lo[m] as f64;
        let k = if self.forward { rel } else { self.box_size[m] as f64 - 1.0 - rel };
        let mut out = vec![k / self.spacing as f64];
        for axis in self.minor_axes() {
            let base = (k * self.numerators[axis] as f64 + 0.5) / SNAP_DENOMINATOR as f64;
            out.push((p[axis] - 0.5 - self.box_lo[axis] as f64 - base) / self.spacing as f64);
        }
        out
    }
}

/// `round(a / b)` for b > 0, halves rounded up, in integers.
fn round_div(a: i64, b: i64) -> i64 {
    floor_div(2 * a + b, 2 * b)
}

pub(super) fn build(
    grid: &CellGrid,
    lo: &[u32],
    size: &[u32],
    dir: &[f64],
    spacing: u32,
) -> Result<(SnapGeometry, RayLattice, Vec<RayRecord>)> {
    let n = grid.dim();
    for (what, len) in [("box corner", lo.len()), ("box size", size.len()), ("direction", dir.len())] {
        if len != n {
            return Err(SweepError::DimensionMismatch { what, expected: n, found: len });
        }
    }
    if spacing == 0 {
        return Err(SweepError::InvalidGrid(0.0));
    }
    for axis in 0..n {
        if size[axis] == 0 || lo[axis] as u64 + size[axis] as u64 > grid.dims()[axis] as u64 {
            return Err(SweepError::DegenerateSpace(format!(
                "cell box axis {axis} [{}, {}) is empty or outside the grid of {} cells",
                lo[axis],
                lo[axis] as u64 + size[axis] as u64,
                grid.dims()[axis]
            )));
        }
    }
    let dir = normalized(dir)
        .ok_or_else(|| SweepError::InvalidDirection(format!("direction {dir:?} is zero or not finite")))?;
    let major = major_axis(&dir);
    if size[major] as i64 * SNAP_DENOMINATOR >= 1 << 30 {
        return Err(SweepError::TooLarge(format!(
            "{} cells along the major axis exceed the 2^18 that SnapToGrid's 32-bit arithmetic allows",
            size[major]
        )));
    }
    let numerators: Vec<i64> = (0..n)
        .map(|a| {
            if a == major { 0 } else { (dir[a] / dir[major].abs() * SNAP_DENOMINATOR as f64).round() as i64 }
        })
        .collect();
    let s = spacing as i64;
    let geometry = SnapGeometry {
        major,
        forward: dir[major] > 0.0,
        numerators,
        spacing: s,
        box_lo: lo.iter().map(|&x| x as i64).collect(),
        box_size: size.iter().map(|&x| x as i64).collect(),
        layers: ceil_div(size[major] as i64, s),
    };
    let k_last = s * (geometry.layers - 1);
    let minors: Vec<usize> = geometry.minor_axes().collect();
    let mut lattice = RayLattice { min: Vec::new(), dims: Vec::new() };
    for &axis in &minors {
        let r_last = geometry.base_offset(axis, k_last);
        let (r_min, r_max) = (r_last.min(0), r_last.max(0));
        let w_min = ceil_div(-r_max, s);
        let w_max = floor_div(geometry.box_size[axis] - 1 - r_min, s);
        lattice.min.push(w_min);
        lattice.dims.push((w_max - w_min + 1).max(0) as u32);
    }
    if lattice.len() as u64 >= u32::MAX as u64 {
        return Err(SweepError::TooLarge("ray lattice exceeds 32-bit indexing".into()));
    }
    let mut rays = Vec::new();
    let mut w = lattice.min.clone();
    for cell in 0..lattice.len() {
        if let Some((t_lo, t_hi)) = layer_range(&geometry, &minors, &w) {
            rays.push(RayRecord {
                lattice_cell: cell as u32,
                first_step: t_lo as i32,
                steps: (t_hi - t_lo + 1) as u32,
                offset: 0,
            });
        }
        for (i, c) in w.iter_mut().enumerate() {
            *c += 1;
            if *c < lattice.min[i] + lattice.dims[i] as i64 {
                break;
            }
            *c = lattice.min[i];
        }
    }
    Ok((geometry, lattice, rays))
}

/// Sampled layers `[t_lo, t_hi]` where ray `w` is inside the box, if any.
fn layer_range(g: &SnapGeometry, minors: &[usize], w: &[i64]) -> Option<(i64, i64)> {
    let (q, h, s) = (SNAP_DENOMINATOR, SNAP_DENOMINATOR / 2, g.spacing);
    let (mut k_lo, mut k_hi) = (0i64, s * (g.layers - 1));
    for (i, &axis) in minors.iter().enumerate() {
        let a = -s * w[i];
        let b = g.box_size[axis] - 1 - s * w[i];
        let p = g.numerators[axis];
        let (x1, x2) = (a * q - h, (b + 1) * q - 1 - h);
        match p.signum() {
            1 => {
                k_lo = k_lo.max(ceil_div(x1, p));
                k_hi = k_hi.min(floor_div(x2, p));
            }
            -1 => {
                k_hi = k_hi.min(floor_div(-x1, -p));
                k_lo = k_lo.max(ceil_div(-x2, -p));
            }
            _ if a > 0 || b < 0 => return None,
            _ => {}
        }
    }
    let (t_lo, t_hi) = (ceil_div(k_lo, s), floor_div(k_hi, s));
    (t_lo <= t_hi).then_some((t_lo, t_hi))
}
