//! The voxel grid over a mesh: its bounding box grown by a padding, at a resolution.

use serde::Serialize;

use super::InsideError;

/// How many voxels the grid has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Resolution {
    /// N voxels along the longest axis of the box (padding included), cubic voxels.
    Longest(u32),
    /// Voxels per axis (x, y, z), padding included; voxels may be boxes.
    Dims([u32; 3]),
}

impl Resolution {
    /// Parses `N` or `NX,NY,NZ`.
    pub fn parse(s: &str) -> Result<Self, InsideError> {
        let bad =
            || InsideError::Input(format!("resolution must be N or NX,NY,NZ (positive integers), got {s:?}"));
        let parts: Vec<u32> =
            s.split(',').map(|p| p.trim().parse::<u32>().map_err(|_| bad())).collect::<Result<_, _>>()?;
        match parts[..] {
            [n] if n > 0 => Ok(Self::Longest(n)),
            [x, y, z] if x > 0 && y > 0 && z > 0 => Ok(Self::Dims([x, y, z])),
            _ => Err(bad()),
        }
    }
}

/// A regular grid of voxels in world space; voxel `(i, j, k)` has its centre at
/// `origin + (i + 0.5, j + 0.5, k + 0.5) * voxel`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct VoxelGrid {
    /// Voxels along x, y, z.
    pub dims: [u32; 3],
    /// World position of the grid's lower corner.
    pub origin: [f64; 3],
    /// Voxel size per axis, world units.
    pub voxel: [f64; 3],
}

/// Largest voxels per axis accepted (the snap pattern's integer arithmetic allows 2^18).
pub const MAX_AXIS: u32 = 8192;

impl VoxelGrid {
    /// The grid over the box `[lo, hi]` grown by `padding` voxels on every side.
    ///
    /// With [`Resolution::Longest`] the longest axis gets N voxels (N - 2 padding over the
    /// box), the others as many of the same size as cover the box plus the padding, the box
    /// centred. With [`Resolution::Dims`] each axis spans the box plus the padding exactly.
    pub fn around(
        lo: [f32; 3],
        hi: [f32; 3],
        resolution: Resolution,
        padding: u32,
    ) -> Result<Self, InsideError> {
        let extent: [f64; 3] = std::array::from_fn(|a| hi[a] as f64 - lo[a] as f64);
        let centre: [f64; 3] = std::array::from_fn(|a| 0.5 * (hi[a] as f64 + lo[a] as f64));
        if extent.iter().any(|e| !e.is_finite() || *e < 0.0) {
            return Err(InsideError::Input(format!("mesh bounds {lo:?}..{hi:?} are not a box")));
        }
        let longest = extent.iter().cloned().fold(0.0, f64::max);
        if longest <= 0.0 {
            return Err(InsideError::Input("the mesh has no extent (a single point)".into()));
        }
        let inner = |n: u32, axis: &str| {
            if n <= 2 * padding {
                Err(InsideError::Input(format!(
                    "{n} voxels along {axis} leave nothing inside the padding of {padding} on each side"
                )))
            } else {
                Ok((n - 2 * padding) as f64)
            }
        };
        let (dims, voxel) = match resolution {
            Resolution::Longest(n) => {
                let h = longest / inner(n, "the longest axis")?;
                let dims: [u32; 3] = std::array::from_fn(|a| {
                    let cover = ((extent[a] / h) * (1.0 - 1e-12)).ceil().max(1.0);
                    cover as u32 + 2 * padding
                });
                (dims, [h; 3])
            }
            Resolution::Dims(d) => {
                let mut voxel = [0.0; 3];
                for a in 0..3 {
                    let e = if extent[a] > 0.0 { extent[a] } else { longest / inner(d[a], "an axis")? };
                    voxel[a] = e / inner(d[a], ["x", "y", "z"][a])?;
                }
                (d, voxel)
            }
        };
        if let Some(a) = (0..3).find(|&a| dims[a] > MAX_AXIS) {
            return Err(InsideError::Input(format!(
                "{} voxels along axis {a} exceed the {MAX_AXIS} supported",
                dims[a]
            )));
        }
        let origin = std::array::from_fn(|a| centre[a] - 0.5 * dims[a] as f64 * voxel[a]);
        Ok(Self { dims, origin, voxel })
    }

    /// Number of voxels.
    pub fn len(&self) -> usize {
        self.dims.iter().map(|&d| d as usize).product()
    }

    /// Always false: a grid has voxels.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// World position of the centre of voxel `(i, j, k)`.
    pub fn centre(&self, cell: [u32; 3]) -> [f64; 3] {
        std::array::from_fn(|a| self.origin[a] + (cell[a] as f64 + 0.5) * self.voxel[a])
    }

    /// A world point in cell coordinates (voxel `(i, j, k)` spans `[i, i + 1)` on each axis).
    pub fn to_cells(&self, p: [f32; 3]) -> [f32; 3] {
        std::array::from_fn(|a| ((p[a] as f64 - self.origin[a]) / self.voxel[a]) as f32)
    }

    /// Linear index of voxel `(i, j, k)`, x fastest.
    pub fn linear(&self, cell: [u32; 3]) -> usize {
        (cell[2] as usize * self.dims[1] as usize + cell[1] as usize) * self.dims[0] as usize
            + cell[0] as usize
    }
}
