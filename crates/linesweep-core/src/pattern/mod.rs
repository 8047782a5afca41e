//! Sweep patterns: for one direction, the lattice of parallel rays, their samples and the
//! storage layout of the sweep data (thesis 5.4, 5.7.2, 8.1).

mod snap;
mod uniform;

pub use snap::{SNAP_DENOMINATOR, SnapGeometry};
pub use uniform::UniformGeometry;

use rayon::prelude::*;

use crate::directions::DirectionSet;
use crate::error::{Result, SweepError};
use crate::space::{CellGrid, ProblemSpace};

/// Marker in [`SweepPattern::cell_ray`] for a lattice cell whose ray misses the space.
pub const NO_RAY: u32 = u32::MAX;

/// Which family of ray lattice to build.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PatternKind {
    /// The thesis's `default_rays`: a rotated cubic lattice of spacing `grid` (cell units),
    /// anchored at the centre of the space's bounds; any dimension, any [`ProblemSpace`].
    Uniform {
        /// Ray spacing and step length in cell units.
        grid: f64,
    },
    /// Timonen 2013 (thesis fig. 8.1): rational directions stepping one layer of cells along
    /// the major axis per step, so every sample is a cell centre. Box spaces of cells only.
    SnapToGrid {
        /// Take every `spacing`-th ray and layer (1 = every cell is sampled exactly once).
        spacing: u32,
    },
}

impl PatternKind {
    /// Validates the parameters.
    pub fn validate(&self) -> Result<()> {
        match *self {
            PatternKind::Uniform { grid } if !(grid.is_finite() && grid > 0.0) => {
                Err(SweepError::InvalidGrid(grid))
            }
            PatternKind::SnapToGrid { spacing: 0 } => Err(SweepError::InvalidGrid(0.0)),
            _ => Ok(()),
        }
    }
}

/// How sweep data of the rays of one direction is laid out in memory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StorageLayout {
    /// Each ray owns a contiguous run of words (prefix sum of ray lengths: exact memory).
    #[default]
    Contiguous,
    /// Rays are grouped `width` at a time and sample j of lane l sits at `base + j * width + l`,
    /// so neighbouring threads write neighbouring words (thesis 8.1 "sequential writing").
    /// A group reserves `width` times its longest ray.
    Interleaved {
        /// Rays per group, e.g. 32.
        width: u32,
    },
}

/// One ray of a pattern, as the GPU reads it (16 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RayRecord {
    /// Linear index of the ray's cell in the pattern's ray lattice.
    pub lattice_cell: u32,
    /// Index of the ray's first sample along the direction (lattice step units).
    pub first_step: i32,
    /// Number of samples on the ray (>= 1).
    pub steps: u32,
    /// Storage index of the first sample, relative to the direction's storage.
    pub offset: u32,
}

/// The (n-1)-dimensional integer lattice of ray origins, `x` fastest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RayLattice {
    /// Smallest lattice coordinate per axis.
    pub min: Vec<i64>,
    /// Lattice cells per axis.
    pub dims: Vec<u32>,
}

impl RayLattice {
    /// Number of lattice cells.
    pub fn len(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }

    /// Whether the lattice has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Linear index of lattice coordinates, or `None` outside the lattice.
    pub fn index(&self, coords: &[i64]) -> Option<usize> {
        let mut index = 0usize;
        for axis in (0..self.dims.len()).rev() {
            let c = coords[axis] - self.min[axis];
            if c < 0 || c >= self.dims[axis] as i64 {
                return None;
            }
            index = index * self.dims[axis] as usize + c as usize;
        }
        Some(index)
    }

    /// Lattice coordinates of linear index `index`.
    pub fn coords(&self, mut index: usize) -> Vec<i64> {
        self.dims
            .iter()
            .zip(&self.min)
            .map(|(&d, &m)| {
                let c = index % d as usize;
                index /= d as usize;
                m + c as i64
            })
            .collect()
    }
}

/// Geometry of a pattern: how lattice coordinates and steps map to points.
#[derive(Debug, Clone, PartialEq)]
pub enum PatternGeometry {
    /// See [`PatternKind::Uniform`].
    Uniform(UniformGeometry),
    /// See [`PatternKind::SnapToGrid`].
    Snap(SnapGeometry),
}

/// The sweep pattern of one direction: ray lattice, rays, lookup table and storage layout.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPattern {
    geometry: PatternGeometry,
    lattice: RayLattice,
    rays: Vec<RayRecord>,
    cell_ray: Vec<u32>,
    stride: u32,
    storage_len: u64,
    samples: u64,
}

impl SweepPattern {
    /// The Uniform pattern of unit direction `dir` over `space` (thesis `default_rays`).
    pub fn uniform(space: &dyn ProblemSpace, dir: &[f64], grid: f64, layout: StorageLayout) -> Result<Self> {
        let (geometry, lattice, rays) = uniform::build(space, dir, grid)?;
        Self::assemble(PatternGeometry::Uniform(geometry), lattice, rays, layout)
    }

    /// The SnapToGrid pattern of direction `dir` over the cell box `[lo, lo + size)` of `grid`.
    pub fn snap_to_grid(
        grid: &CellGrid,
        lo: &[u32],
        size: &[u32],
        dir: &[f64],
        spacing: u32,
        layout: StorageLayout,
    ) -> Result<Self> {
        let (geometry, lattice, rays) = snap::build(grid, lo, size, dir, spacing)?;
        Self::assemble(PatternGeometry::Snap(geometry), lattice, rays, layout)
    }

    fn assemble(
        geometry: PatternGeometry,
        lattice: RayLattice,
        mut rays: Vec<RayRecord>,
        layout: StorageLayout,
    ) -> Result<Self> {
        if lattice.len() >= NO_RAY as usize {
            return Err(SweepError::TooLarge(format!(
                "{} ray lattice cells exceed 32-bit indexing; use a coarser grid",
                lattice.len()
            )));
        }
        let mut cell_ray = vec![NO_RAY; lattice.len()];
        for (i, r) in rays.iter().enumerate() {
            cell_ray[r.lattice_cell as usize] = i as u32;
        }
        fill_from_neighbours(&lattice, &mut cell_ray);
        let samples: u64 = rays.iter().map(|r| r.steps as u64).sum();
        let (stride, storage_len) = match layout {
            StorageLayout::Contiguous => {
                let mut offset = 0u64;
                for r in &mut rays {
                    r.offset = offset as u32;
                    offset += r.steps as u64;
                }
                (1, offset)
            }
            StorageLayout::Interleaved { width } => {
                let width = width.max(1);
                let mut base = 0u64;
                for group in rays.chunks_mut(width as usize) {
                    let longest = group.iter().map(|r| r.steps).max().unwrap_or(0) as u64;
                    for (lane, r) in group.iter_mut().enumerate() {
                        r.offset = (base + lane as u64) as u32;
                    }
                    base += longest * width as u64;
                }
                (width, base)
            }
        };
        if storage_len > u32::MAX as u64 {
            return Err(SweepError::TooLarge(format!(
                "{storage_len} samples in one direction exceed 32-bit indexing; use a coarser grid"
            )));
        }
        Ok(Self { geometry, lattice, rays, cell_ray, stride, storage_len, samples })
    }

    /// Dimension n.
    pub fn dim(&self) -> usize {
        match &self.geometry {
            PatternGeometry::Uniform(g) => g.anchor.len(),
            PatternGeometry::Snap(g) => g.box_lo.len(),
        }
    }

    /// The geometry.
    pub fn geometry(&self) -> &PatternGeometry {
        &self.geometry
    }

    /// The unit direction the rays actually travel (SnapToGrid rounds to a rational direction).
    pub fn direction(&self) -> Vec<f64> {
        match &self.geometry {
            PatternGeometry::Uniform(g) => g.basis[0].clone(),
            PatternGeometry::Snap(g) => g.direction(),
        }
    }

    /// How slowly the rays drift across the grid: the smallest `|d_a| / |d_m|` of the
    /// direction `d` over its minor axes `a` (`m` the major axis), 0 to 1 (1 in 1-D, which has
    /// no minor axis). A ray of drift `s` crosses one cell of a minor axis every `1 / s` steps,
    /// so it runs beside a feature parallel to that axis for about that many samples.
    pub fn grid_drift(&self) -> f64 {
        grid_drift(&self.direction())
    }

    /// Distance between consecutive samples of a ray, in cell units.
    pub fn step_length(&self) -> f64 {
        match &self.geometry {
            PatternGeometry::Uniform(g) => g.grid,
            PatternGeometry::Snap(g) => g.step_length(),
        }
    }

    /// The ray lattice.
    pub fn lattice(&self) -> &RayLattice {
        &self.lattice
    }

    /// The rays that meet the space, in lattice order.
    pub fn rays(&self) -> &[RayRecord] {
        &self.rays
    }

    /// Lattice cell -> ray index, or [`NO_RAY`].
    pub fn cell_ray(&self) -> &[u32] {
        &self.cell_ray
    }

    /// Storage index step between consecutive samples of one ray (1, or the interleave width).
    pub fn stride(&self) -> u32 {
        self.stride
    }

    /// Words of sweep-data storage the direction needs (samples plus interleave padding).
    pub fn storage_len(&self) -> u64 {
        self.storage_len
    }

    /// Number of samples over all rays.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Storage words used by rays `[start, end)`: `(first, one past last)`.
    pub fn storage_range(&self, start: usize, end: usize) -> (u64, u64) {
        if start >= end {
            return (0, 0);
        }
        let first = self.rays[start..end].iter().map(|r| r.offset as u64).min().unwrap_or(0);
        let last = self.rays[start..end]
            .iter()
            .map(|r| r.offset as u64 + (r.steps.max(1) as u64 - 1) * self.stride as u64 + 1)
            .max()
            .unwrap_or(0);
        (first, last)
    }

    /// Storage index of sample `step` (0-based) of ray `ray`.
    pub fn storage_of(&self, ray: usize, step: u32) -> u64 {
        self.rays[ray].offset as u64 + step as u64 * self.stride as u64
    }

    /// Position of sample `step` of ray `ray` in cell coordinates.
    pub fn sample_position(&self, ray: usize, step: u32) -> Vec<f64> {
        let r = &self.rays[ray];
        let coords = self.lattice.coords(r.lattice_cell as usize);
        match &self.geometry {
            PatternGeometry::Uniform(g) => g.position(&coords, r.first_step as i64 + step as i64),
            PatternGeometry::Snap(g) => {
                g.cell(&coords, r.first_step as i64 + step as i64).iter().map(|&c| c as f64 + 0.5).collect()
            }
        }
    }

    /// Offset from [`Self::sample_position`] to the ray's exact straight line, cell units:
    /// SnapToGrid's rounding residual on the minor axes (see
    /// [`SnapGeometry::line_offset`]), zero for Uniform, whose samples lie on the line.
    pub fn line_offset(&self, ray: usize, step: u32) -> Vec<f64> {
        match &self.geometry {
            PatternGeometry::Uniform(_) => vec![0.0; self.dim()],
            PatternGeometry::Snap(g) => g.line_offset(self.rays[ray].first_step as i64 + step as i64),
        }
    }

    /// Projects point `p` (cell coordinates) into the pattern's frame: `[step, lattice...]`
    /// in lattice units, continuous. Rounding each coordinate gives the nearest sample;
    /// floor/ceil give its neighbours for interpolation.
    pub fn project(&self, p: &[f64]) -> Vec<f64> {
        match &self.geometry {
            PatternGeometry::Uniform(g) => g.project(p),
            PatternGeometry::Snap(g) => g.project(p),
        }
    }

    /// Storage index of the sample nearest to point `p`, or `None` where no ray of this
    /// direction passes (thesis `get_intermediate_storage`). For SnapToGrid with spacing 1
    /// and `p` in a cell of the box, this is exactly the sample at that cell's centre.
    pub fn storage_index(&self, p: &[f64]) -> Option<u64> {
        self.nearest_sample(p).map(|(ray, step)| self.storage_of(ray, step))
    }

    /// `(ray, step)` of the sample [`Self::storage_index`] returns for point `p`.
    pub fn nearest_sample(&self, p: &[f64]) -> Option<(usize, u32)> {
        match &self.geometry {
            PatternGeometry::Uniform(g) => self.lookup_projected(&g.project(p)),
            PatternGeometry::Snap(g) => {
                let (step, lattice) = g.nearest(p)?;
                self.lookup(&lattice, step)
            }
        }
    }

    /// Storage index for a point already projected by [`Self::project`], rounded to the
    /// nearest lattice point and clamped to the ray's samples (thesis
    /// `get_storage_preprojected`).
    pub fn storage_index_preprojected(&self, projected: &[f64]) -> Option<u64> {
        self.lookup_projected(projected).map(|(ray, step)| self.storage_of(ray, step))
    }

    fn lookup_projected(&self, projected: &[f64]) -> Option<(usize, u32)> {
        let step = round_half_up(projected[0]);
        let lattice: Vec<i64> = projected[1..].iter().map(|&x| round_half_up(x)).collect();
        self.lookup(&lattice, step)
    }

    fn lookup(&self, lattice: &[i64], step: i64) -> Option<(usize, u32)> {
        let cell = self.lattice.index(lattice)?;
        let ray = self.cell_ray[cell];
        if ray == NO_RAY {
            return None;
        }
        let r = &self.rays[ray as usize];
        let j = (step - r.first_step as i64).clamp(0, r.steps as i64 - 1);
        Some((ray as usize, j as u32))
    }
}

/// The pattern of every direction in `directions` over `space` on `grid`, built in parallel.
///
/// `Uniform` clips rays to `space` itself; `SnapToGrid` sweeps the cell box of the space's
/// bounds, which must have integer corners inside the grid.
pub fn build_patterns(
    grid: &CellGrid,
    space: &dyn ProblemSpace,
    directions: &DirectionSet,
    kind: PatternKind,
    layout: StorageLayout,
) -> Result<Vec<SweepPattern>> {
    kind.validate()?;
    if space.dim() != grid.dim() || directions.dim() != grid.dim() {
        return Err(SweepError::DimensionMismatch {
            what: if space.dim() != grid.dim() { "problem space" } else { "direction set" },
            expected: grid.dim(),
            found: if space.dim() != grid.dim() { space.dim() } else { directions.dim() },
        });
    }
    let dirs: Vec<&[f64]> = directions.iter().collect();
    match kind {
        PatternKind::Uniform { grid: spacing } => {
            dirs.par_iter().map(|d| SweepPattern::uniform(space, d, spacing, layout)).collect()
        }
        PatternKind::SnapToGrid { spacing } => {
            let (lo, size) = cell_box(grid, space)?;
            dirs.par_iter()
                .map(|d| SweepPattern::snap_to_grid(grid, &lo, &size, d, spacing, layout))
                .collect()
        }
    }
}

/// Points each lattice cell whose own line misses the space at the nearest ray among its
/// 3^(n-1) neighbouring lattice cells (smallest lattice distance, then lowest index), so that a
/// point near the boundary of the space, whose nearest lattice line just misses it, still
/// finds a nearby sample of the direction. Cells with no ray around them keep [`NO_RAY`].
fn fill_from_neighbours(lattice: &RayLattice, cell_ray: &mut [u32]) {
    let dims: Vec<i64> = lattice.dims.iter().map(|&d| d as i64).collect();
    let mut offsets: Vec<Vec<i64>> = (0..3usize.pow(dims.len() as u32))
        .map(|mut code| {
            dims.iter()
                .map(|_| {
                    let o = (code % 3) as i64 - 1;
                    code /= 3;
                    o
                })
                .collect()
        })
        .filter(|o: &Vec<i64>| o.iter().any(|&x| x != 0))
        .collect();
    offsets.sort_by_key(|o| o.iter().map(|x| x * x).sum::<i64>());
    let own = cell_ray.to_vec();
    let mut coords = vec![0i64; dims.len()];
    for (cell, slot) in cell_ray.iter_mut().enumerate() {
        if own[cell] == NO_RAY {
            *slot = offsets
                .iter()
                .find_map(|o| {
                    let mut index = 0i64;
                    for axis in (0..dims.len()).rev() {
                        let c = coords[axis] + o[axis];
                        if c < 0 || c >= dims[axis] {
                            return None;
                        }
                        index = index * dims[axis] + c;
                    }
                    Some(own[index as usize]).filter(|&r| r != NO_RAY)
                })
                .unwrap_or(NO_RAY);
        }
        for (axis, c) in coords.iter_mut().enumerate() {
            *c += 1;
            if *c < dims[axis] {
                break;
            }
            *c = 0;
        }
    }
}

/// Integer cell box `(lo, size)` of the space's bounds.
fn cell_box(grid: &CellGrid, space: &dyn ProblemSpace) -> Result<(Vec<u32>, Vec<u32>)> {
    let b = space.bounds();
    let mut lo = Vec::new();
    let mut size = Vec::new();
    for axis in 0..grid.dim() {
        let (a, z) = (b.min()[axis], b.max()[axis]);
        if a.fract() != 0.0 || z.fract() != 0.0 || a < 0.0 || z > grid.dims()[axis] as f64 {
            return Err(SweepError::DegenerateSpace(format!(
                "SnapToGrid needs a space whose bounds are whole cells inside the grid; axis {axis} spans [{a}, {z}]"
            )));
        }
        lo.push(a as u32);
        size.push((z - a) as u32);
    }
    Ok((lo, size))
}

/// `floor(x + 0.5)`: the rounding the WGSL prelude uses too (WGSL's `round` rounds half to even).
pub fn round_half_up(x: f64) -> i64 {
    (x + 0.5).floor() as i64
}

/// The axis of the largest component of direction `dir` (the smaller axis of equal ones): the
/// axis along which its rays advance most per step.
pub fn major_axis(dir: &[f64]) -> usize {
    (0..dir.len()).max_by(|&a, &b| dir[a].abs().total_cmp(&dir[b].abs()).then(b.cmp(&a))).unwrap_or(0)
}

/// [`SweepPattern::grid_drift`] of direction `dir`.
pub fn grid_drift(dir: &[f64]) -> f64 {
    let major = major_axis(dir);
    let along = dir[major].abs();
    (0..dir.len()).filter(|&a| a != major).map(|a| dir[a].abs() / along).fold(1.0, f64::min)
}

/// Floor division for a positive divisor.
pub(crate) fn floor_div(a: i64, b: i64) -> i64 {
    a.div_euclid(b)
}

/// Ceiling division for a positive divisor.
pub(crate) fn ceil_div(a: i64, b: i64) -> i64 {
    -(-a).div_euclid(b)
}

#[cfg(test)]
mod tests {
    use super::grid_drift;

    #[test]
    fn grid_drift_is_the_slowest_minor_axis_over_the_major_one() {
        assert_eq!(grid_drift(&[1.0]), 1.0);
        assert_eq!(grid_drift(&[0.0, -1.0]), 0.0);
        assert!((grid_drift(&[0.6, -0.8]) - 0.75).abs() < 1e-12);
        assert!((grid_drift(&[0.2, 0.9, -0.4]) - 0.2 / 0.9).abs() < 1e-12);
        assert_eq!(grid_drift(&[0.5f64.sqrt(), 0.5f64.sqrt()]), 1.0);
    }
}
