//! Problem spaces: the region a sweep covers (thesis 5.3).
//!
//! Coordinates are in cell units: cell `i` of a raster spans `[i, i + 1)` along each axis and
//! its centre is `i + 0.5`.

use crate::error::{Result, SweepError};

/// A region of R^n that rays are clipped to (thesis alg. 6).
///
/// `intersect` must return the single parameter interval in which the line
/// `origin + t * dir` lies inside the space, so spaces are convex along every line.
pub trait ProblemSpace: Send + Sync {
    /// Dimension n of the space.
    fn dim(&self) -> usize;
    /// An axis-aligned box containing the space.
    fn bounds(&self) -> BoxSpace;
    /// The interval `(t_in, t_out)` of the line `origin + t * dir` inside the space, if any.
    fn intersect(&self, origin: &[f64], dir: &[f64]) -> Option<(f64, f64)>;
    /// Whether point `p` lies in the (closed) space.
    fn contains(&self, p: &[f64]) -> bool;
}

/// An axis-aligned hyper-rectangle `[min, max]` in any dimension n >= 1.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSpace {
    min: Vec<f64>,
    max: Vec<f64>,
}

impl BoxSpace {
    /// The box `[min, max]`; every extent must be finite and positive.
    pub fn new(min: Vec<f64>, max: Vec<f64>) -> Result<Self> {
        if min.len() != max.len() {
            return Err(SweepError::DimensionMismatch {
                what: "box maximum",
                expected: min.len(),
                found: max.len(),
            });
        }
        if min.is_empty() {
            return Err(SweepError::DegenerateSpace("a box needs at least one dimension".into()));
        }
        for (axis, (lo, hi)) in min.iter().zip(&max).enumerate() {
            if !lo.is_finite() || !hi.is_finite() || hi <= lo {
                return Err(SweepError::DegenerateSpace(format!(
                    "axis {axis} spans [{lo}, {hi}]; each axis needs finite bounds with min < max"
                )));
            }
        }
        Ok(Self { min, max })
    }

    /// The box `[0, dims]` covering a raster of `dims` cells.
    pub fn cells(dims: &[u32]) -> Result<Self> {
        Self::new(vec![0.0; dims.len()], dims.iter().map(|&d| d as f64).collect())
    }

    /// Lower corner.
    pub fn min(&self) -> &[f64] {
        &self.min
    }

    /// Upper corner.
    pub fn max(&self) -> &[f64] {
        &self.max
    }

    /// Centre point.
    pub fn centre(&self) -> Vec<f64> {
        self.min.iter().zip(&self.max).map(|(a, b)| 0.5 * (a + b)).collect()
    }

    /// Half the length of the diagonal: the radius of the smallest ball around the centre
    /// that holds the box.
    pub fn half_diagonal(&self) -> f64 {
        0.5 * self.min.iter().zip(&self.max).map(|(a, b)| (b - a) * (b - a)).sum::<f64>().sqrt()
    }
}

impl ProblemSpace for BoxSpace {
    fn dim(&self) -> usize {
        self.min.len()
    }

    fn bounds(&self) -> BoxSpace {
        self.clone()
    }

    fn intersect(&self, origin: &[f64], dir: &[f64]) -> Option<(f64, f64)> {
        let mut t_in = f64::NEG_INFINITY;
        let mut t_out = f64::INFINITY;
        for axis in 0..self.dim() {
            let (o, d) = (origin[axis], dir[axis]);
            if d == 0.0 {
                if o < self.min[axis] || o > self.max[axis] {
                    return None;
                }
                continue;
            }
            let a = (self.min[axis] - o) / d;
            let b = (self.max[axis] - o) / d;
            t_in = t_in.max(a.min(b));
            t_out = t_out.min(a.max(b));
        }
        (t_in <= t_out).then_some((t_in, t_out))
    }

    fn contains(&self, p: &[f64]) -> bool {
        p.iter().zip(self.min.iter().zip(&self.max)).all(|(x, (lo, hi))| *x >= *lo && *x <= *hi)
    }
}

/// A ball in any dimension: an irregular (non-rectangular) space, and an example of how
/// users define their own.
#[derive(Debug, Clone, PartialEq)]
pub struct BallSpace {
    centre: Vec<f64>,
    radius: f64,
}

impl BallSpace {
    /// The closed ball of `radius` (> 0) around `centre`.
    pub fn new(centre: Vec<f64>, radius: f64) -> Result<Self> {
        if centre.is_empty() || centre.iter().any(|c| !c.is_finite()) {
            return Err(SweepError::DegenerateSpace("ball centre must be finite".into()));
        }
        if !(radius.is_finite() && radius > 0.0) {
            return Err(SweepError::DegenerateSpace(format!(
                "ball radius {radius} must be positive and finite"
            )));
        }
        Ok(Self { centre, radius })
    }
}

impl ProblemSpace for BallSpace {
    fn dim(&self) -> usize {
        self.centre.len()
    }

    fn bounds(&self) -> BoxSpace {
        BoxSpace {
            min: self.centre.iter().map(|c| c - self.radius).collect(),
            max: self.centre.iter().map(|c| c + self.radius).collect(),
        }
    }

    fn intersect(&self, origin: &[f64], dir: &[f64]) -> Option<(f64, f64)> {
        let oc: Vec<f64> = origin.iter().zip(&self.centre).map(|(o, c)| o - c).collect();
        let a = crate::vector::dot(dir, dir);
        let b = crate::vector::dot(&oc, dir);
        let c = crate::vector::dot(&oc, &oc) - self.radius * self.radius;
        let disc = b * b - a * c;
        if a == 0.0 || disc < 0.0 {
            return None;
        }
        let s = disc.sqrt();
        Some(((-b - s) / a, (-b + s) / a))
    }

    fn contains(&self, p: &[f64]) -> bool {
        let d2: f64 = p.iter().zip(&self.centre).map(|(a, b)| (a - b) * (a - b)).sum();
        d2 <= self.radius * self.radius * (1.0 + 1e-12)
    }
}

/// The raster of cells the inputs and outputs live on, `x` fastest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CellGrid {
    dims: Vec<u32>,
}

impl CellGrid {
    /// A raster with `dims[i]` cells along axis i (each >= 1; at most 2^32 - 1 cells in all).
    pub fn new(dims: Vec<u32>) -> Result<Self> {
        if dims.is_empty() {
            return Err(SweepError::DegenerateSpace("a grid needs at least one axis".into()));
        }
        if let Some(axis) = dims.iter().position(|&d| d == 0) {
            return Err(SweepError::DegenerateSpace(format!("grid axis {axis} has no cells")));
        }
        let total: u128 = dims.iter().map(|&d| d as u128).product();
        if total >= u32::MAX as u128 {
            return Err(SweepError::TooLarge(format!(
                "{total} cells exceed the 2^32 - 1 that 32-bit GPU indexing addresses"
            )));
        }
        Ok(Self { dims })
    }

    /// Cells along each axis.
    pub fn dims(&self) -> &[u32] {
        &self.dims
    }

    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.dims.len()
    }

    /// Total number of cells.
    pub fn len(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }

    /// Always false: a grid has at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Linear index of integer cell coordinates (`x` fastest).
    pub fn linear(&self, cell: &[i64]) -> usize {
        let mut index = 0usize;
        for axis in (0..self.dims.len()).rev() {
            index = index * self.dims[axis] as usize + cell[axis] as usize;
        }
        index
    }

    /// Integer coordinates of linear cell `index`.
    pub fn coords(&self, mut index: usize) -> Vec<i64> {
        self.dims
            .iter()
            .map(|&d| {
                let c = index % d as usize;
                index /= d as usize;
                c as i64
            })
            .collect()
    }

    /// The cell containing point `p`, if any.
    pub fn cell_of(&self, p: &[f64]) -> Option<Vec<i64>> {
        p.iter()
            .zip(&self.dims)
            .map(|(&x, &d)| {
                let c = x.floor();
                (c >= 0.0 && c < d as f64).then_some(c as i64)
            })
            .collect()
    }

    /// The whole raster as a problem space `[0, dims]`.
    pub fn space(&self) -> BoxSpace {
        BoxSpace::cells(&self.dims).expect("grid dims are validated non-zero")
    }
}
