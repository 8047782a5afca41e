//! The Uniform pattern: a rotated cubic lattice of spacing `grid` (thesis `default_rays`).

use super::{RayLattice, RayRecord, major_axis};
use crate::error::{Result, SweepError};
use crate::space::ProblemSpace;
use crate::vector::{dot, length, orthonormal_basis};

/// Frame of a Uniform pattern: sample `(k, u)` sits at `anchor + grid * (k * d + sum u_i e_i)`.
#[derive(Debug, Clone, PartialEq)]
pub struct UniformGeometry {
    /// Lattice origin: the centre of the space's bounds.
    pub anchor: Vec<f64>,
    /// Orthonormal basis `(d, e_1, .., e_(n-1))`.
    pub basis: Vec<Vec<f64>>,
    /// Ray spacing and step in cell units.
    pub grid: f64,
}

impl UniformGeometry {
    /// The axis along which the rays advance most per step ([`major_axis`] of the direction
    /// `basis[0]`).
    pub fn major(&self) -> usize {
        major_axis(&self.basis[0])
    }

    /// Position of lattice point `(step, coords)`.
    pub fn position(&self, coords: &[i64], step: i64) -> Vec<f64> {
        let mut p = self.anchor.clone();
        for (axis, x) in p.iter_mut().enumerate() {
            *x += self.grid * step as f64 * self.basis[0][axis];
            for (i, &u) in coords.iter().enumerate() {
                *x += self.grid * u as f64 * self.basis[i + 1][axis];
            }
        }
        p
    }

    /// `[step, lattice...]` coordinates of `p` in lattice units.
    pub fn project(&self, p: &[f64]) -> Vec<f64> {
        let q: Vec<f64> = p.iter().zip(&self.anchor).map(|(a, b)| a - b).collect();
        self.basis.iter().map(|b| dot(&q, b) / self.grid).collect()
    }
}

pub(super) fn build(
    space: &dyn ProblemSpace,
    dir: &[f64],
    grid: f64,
) -> Result<(UniformGeometry, RayLattice, Vec<RayRecord>)> {
    let n = space.dim();
    if dir.len() != n {
        return Err(SweepError::DimensionMismatch { what: "direction", expected: n, found: dir.len() });
    }
    if !(grid.is_finite() && grid > 0.0) {
        return Err(SweepError::InvalidGrid(grid));
    }
    let l = length(dir);
    if !(l.is_finite() && (l - 1.0).abs() < 1e-6) {
        return Err(SweepError::InvalidDirection(format!("direction {dir:?} is not a unit vector")));
    }
    let bounds = space.bounds();
    let radius = bounds.half_diagonal();
    if !radius.is_finite() || radius <= 0.0 {
        return Err(SweepError::DegenerateSpace("bounds have no extent".into()));
    }
    // `side` lattice lines per axis and at most `side` samples per ray. Sized in f64 first so
    // that a tiny grid (even one making them infinite) is an error, not an integer overflow.
    let reach = (radius / grid).ceil();
    let side = 2.0 * reach + 1.0;
    let cells = side.powi(n as i32 - 1);
    if side.max(cells) >= u32::MAX as f64 {
        return Err(SweepError::TooLarge(format!(
            "a ray lattice of {cells:.3e} cells with rays of up to {side:.3e} samples for grid {grid}; use a coarser grid"
        )));
    }
    let (reach, side) = (reach as i64, side as u32);
    let geometry = UniformGeometry { anchor: bounds.centre(), basis: orthonormal_basis(dir), grid };
    let lattice = RayLattice { min: vec![-reach; n - 1], dims: vec![side; n - 1] };
    let mut rays = Vec::new();
    let mut origin = vec![0.0; n];
    // Lattice coordinates of `cell`, advanced in place like an odometer (`x` fastest).
    let mut coords = lattice.min.clone();
    for cell in 0..lattice.len() {
        if cell > 0 {
            for (c, (&min, &dim)) in coords.iter_mut().zip(lattice.min.iter().zip(&lattice.dims)) {
                *c += 1;
                if *c < min + dim as i64 {
                    break;
                }
                *c = min;
            }
        }
        for (axis, o) in origin.iter_mut().enumerate() {
            *o = geometry.anchor[axis];
            for (i, &u) in coords.iter().enumerate() {
                *o += grid * u as f64 * geometry.basis[i + 1][axis];
            }
        }
        let Some((t_in, t_out)) = space.intersect(&origin, dir) else {
            continue;
        };
        let first = (t_in / grid).ceil() as i64;
        let last = (t_out / grid).floor() as i64;
        if last >= first {
            rays.push(RayRecord {
                lattice_cell: cell as u32,
                first_step: first as i32,
                steps: (last - first + 1) as u32,
                offset: 0,
            });
        }
    }
    Ok((geometry, lattice, rays))
}
