//! A mesh prepared once for voxelisations at any grid ([`PreparedMesh`]): cleaned, its
//! components' bits assigned and its BVH built in world units. Per grid, the BVH mapped into
//! the grid's cells ([`GridMesh`]) and, per GPU device, its triangles uploaded once.
//!
//! Voxelisations of one mesh at several resolutions, direction counts or patterns (e.g. the
//! jobs of `lscli batch`) clean the mesh and build its BVH once; those that repeat a grid also
//! share the mapped triangles and their device buffer (the line kernel reads them for every
//! slab). The map into cells is a positive scale and a shift per axis, rounded monotonically,
//! so a node's mapped box is exactly the bounds of its mapped triangles and the tree stays
//! valid at every grid (see [`MeshBvh::mapped`]).
//!
//! ```no_run
//! use linesweep::GpuContext;
//! use linesweep::apps::inside::shapes::Builtin;
//! use linesweep::apps::inside::{InsideParams, PreparedMesh, Resolution, voxelise_prepared};
//!
//! let ctx = GpuContext::new()?;
//! let prepared = PreparedMesh::new(&Builtin::TorusKnot.mesh())?; // cleaned, BVH built: once
//! for n in [64, 128, 256] {
//!     let params = InsideParams { resolution: Resolution::Longest(n), ..Default::default() };
//!     let v = voxelise_prepared(&ctx, &prepared, &params)?;
//!     let inside = v.votes.occupancy().iter().filter(|&&o| o == 1).count();
//!     println!("{n}: {inside} voxels inside, reused {:?}", v.report.reused);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use serde::Serialize;

use super::bvh::MeshBvh;
use super::line_gpu::LineKernel;
use super::lines::LineSweep;
use super::{InsideError, InsideParams, Mesh, MeshFacts, VoxelGrid};
use crate::context::GpuContext;
use crate::gpu::storage_buffer;

/// A cleaned mesh and its BVH in world units, ready to be voxelised at any grid.
#[derive(Debug)]
pub struct PreparedMesh {
    facts: MeshFacts,
    bounds: ([f32; 3], [f32; 3]),
    world: MeshBvh,
    prepare_ms: f64,
    last_grid: Mutex<Option<Arc<GridMesh>>>,
}

/// What a voxelisation took from earlier ones instead of redoing it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct MeshReuse {
    /// The BVH mapped into this grid's cells came from an earlier voxelisation at this grid.
    pub grid_bvh: bool,
    /// The triangle buffer on the device came from an earlier voxelisation at this grid on
    /// this device (snap pattern on the GPU; the Uniform pattern's executor uploads its own).
    pub device_triangles: bool,
    /// The line kernel's pipelines came from an earlier voxelisation at this grid on this
    /// device with the same `trust_normals` (snap pattern on the GPU).
    pub line_kernel: bool,
}

impl PreparedMesh {
    /// Cleans `mesh` (see [`Mesh::cleaned`]), gives each closed component its bit and builds
    /// the BVH. Fails where the cleaned mesh has no faces.
    pub fn new(mesh: &Mesh) -> Result<Self, InsideError> {
        let start = Instant::now();
        let (mesh, facts) = mesh.cleaned()?;
        let bounds = mesh.bounds();
        let (component, components) = mesh.components();
        let closed = mesh.closed_components(&component, components);
        // Closed components get bits 1..=31 of their own (wrapping), open parts share bit 0.
        let mut next_bit = 0u32;
        let mut bit_of = vec![0u32; components];
        for (c, &is_closed) in closed.iter().enumerate() {
            if is_closed {
                bit_of[c] = 1 + next_bit % 31;
                next_bit += 1;
            }
        }
        let corners: Vec<[[f32; 3]; 3]> = (0..mesh.triangles.len()).map(|i| mesh.corners(i)).collect();
        let bits: Vec<u32> = component.iter().map(|&c| bit_of[c as usize]).collect();
        let world = MeshBvh::build_tight(&corners, &bits)?;
        Ok(Self {
            facts,
            bounds,
            world,
            prepare_ms: start.elapsed().as_secs_f64() * 1e3,
            last_grid: Mutex::new(None),
        })
    }

    /// What cleaning found.
    pub fn facts(&self) -> MeshFacts {
        self.facts
    }

    /// Bounds `(min, max)` of the cleaned mesh, world units.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        self.bounds
    }

    /// Wall time of the BVH build, ms.
    pub fn bvh_build_ms(&self) -> f64 {
        self.world.build_ms
    }

    /// Wall time of the whole preparation (cleaning, components, BVH), ms.
    pub fn prepare_ms(&self) -> f64 {
        self.prepare_ms
    }

    /// BVH nodes.
    pub fn bvh_nodes(&self) -> usize {
        self.world.nodes.len()
    }

    /// The grid `params` ask for around this mesh (before checking the other parameters).
    pub fn grid(&self, params: &InsideParams) -> Result<VoxelGrid, InsideError> {
        VoxelGrid::around(self.bounds.0, self.bounds.1, params.resolution, params.padding)
    }

    /// The mesh in the cells of `grid`: kept from the last call when that was for the same
    /// grid (`true`), else mapped now and kept in its place (`false`).
    pub fn at_grid(&self, grid: &VoxelGrid) -> (Arc<GridMesh>, bool) {
        let mut last = self.last_grid.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(kept) = last.as_ref().filter(|g| g.grid == *grid) {
            return (Arc::clone(kept), true);
        }
        let start = Instant::now();
        let bvh = self.world.mapped(|p| grid.to_cells(p));
        let mapped = Arc::new(GridMesh {
            grid: *grid,
            bvh,
            map_ms: start.elapsed().as_secs_f64() * 1e3,
            device: Mutex::new(None),
            kernels: Mutex::new(Vec::new()),
        });
        *last = Some(Arc::clone(&mapped));
        (mapped, false)
    }
}

/// Line kernels a [`GridMesh`] keeps (one per `trust_normals` setting).
const KEPT_KERNELS: usize = 2;

/// A prepared mesh in the cells of one grid, its triangles on the device last used and the
/// line kernels compiled for the grid.
#[derive(Debug)]
pub struct GridMesh {
    /// The grid.
    pub grid: VoxelGrid,
    /// The BVH in the grid's cell units, node boxes grown by [`super::bvh::BOX_MARGIN`].
    pub bvh: MeshBvh,
    /// Wall time of mapping the BVH into the grid's cells, ms.
    pub map_ms: f64,
    device: Mutex<Option<(wgpu::Device, wgpu::Buffer)>>,
    kernels: Mutex<Vec<Arc<LineKernel>>>,
}

impl GridMesh {
    /// The BVH's triangle buffer on `ctx`'s device: kept from the last call on that device
    /// (`true`), else uploaded now and kept (`false`).
    pub fn triangle_buffer(&self, ctx: &GpuContext) -> (wgpu::Buffer, bool) {
        let mut kept = self.device.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((_, buffer)) = kept.as_ref().filter(|(device, _)| *device == ctx.device) {
            return (buffer.clone(), true);
        }
        let buffer = storage_buffer(ctx, "triangles", self.bvh.triangle_bytes());
        *kept = Some((ctx.device.clone(), buffer.clone()));
        (buffer, false)
    }

    /// The line kernel of `sweep` (a slab of this grid) on `ctx`: kept from an earlier call
    /// (`true`), else compiled now and kept in place of the older of the two kept kernels
    /// (`KEPT_KERNELS`; `false`). Its source depends only on the grid and `trust_normals`, so
    /// every slab and direction count shares it.
    pub fn line_kernel(
        &self,
        ctx: &GpuContext,
        sweep: &LineSweep<'_>,
    ) -> Result<(Arc<LineKernel>, bool), InsideError> {
        let mut kept = self.kernels.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(kernel) = kept.iter().find(|k| k.serves(ctx, sweep)) {
            return Ok((Arc::clone(kernel), true));
        }
        let kernel = Arc::new(LineKernel::new(ctx, sweep)?);
        if kept.len() == KEPT_KERNELS {
            kept.remove(0);
        }
        kept.push(Arc::clone(&kernel));
        Ok((kernel, false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::apps::inside::Resolution;
    use crate::apps::inside::shapes::Builtin;

    /// The mapped BVH holds the mapped corners bit for bit, and each node box is exactly its
    /// mapped triangles' bounds grown by the margin (what a build in cells would give the tree).
    #[test]
    fn mapped_node_boxes_are_the_bounds_of_their_mapped_triangles() {
        let prepared = PreparedMesh::new(&Builtin::OverlappingShapes.mesh()).unwrap();
        for resolution in [Resolution::Longest(37), Resolution::Dims([20, 33, 9])] {
            let params = InsideParams { resolution, padding: 2, ..Default::default() };
            let grid = prepared.grid(&params).unwrap();
            let (mesh, reused) = prepared.at_grid(&grid);
            assert!(!reused);
            let bvh = &mesh.bvh;
            for i in 0..prepared.world.len() {
                let world = prepared.world.corners(i);
                assert_eq!(bvh.corners(i), world.map(|p| grid.to_cells(p)));
            }
            // Bounds of each subtree's triangles, computed from the mapped corners.
            fn bounds(bvh: &MeshBvh, node: usize) -> ([f32; 3], [f32; 3]) {
                let n = &bvh.nodes[node];
                if n.prim_count == 0 {
                    let (a, b) =
                        (bounds(bvh, n.first_index as usize), bounds(bvh, n.first_index as usize + 1));
                    return (
                        std::array::from_fn(|k| a.0[k].min(b.0[k])),
                        std::array::from_fn(|k| a.1[k].max(b.1[k])),
                    );
                }
                let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
                for t in n.first_index..n.first_index + n.prim_count {
                    for c in bvh.corners(t as usize) {
                        for k in 0..3 {
                            lo[k] = lo[k].min(c[k]);
                            hi[k] = hi[k].max(c[k]);
                        }
                    }
                }
                (lo, hi)
            }
            let mut regrown = bvh.clone();
            for (i, n) in regrown.nodes.iter_mut().enumerate() {
                let (lo, hi) = bounds(bvh, i);
                n.min = lo.into();
                n.max = hi.into();
            }
            regrown.grow_boxes();
            for (a, b) in regrown.nodes.iter().zip(&bvh.nodes) {
                assert_eq!((a.min, a.max), (b.min, b.max));
            }
        }
    }

    #[test]
    fn the_last_grid_is_kept_and_replaced_by_the_next() {
        let prepared = PreparedMesh::new(&Builtin::BoxWithHole.mesh()).unwrap();
        let grid =
            |n| prepared.grid(&InsideParams { resolution: Resolution::Longest(n), ..Default::default() });
        let (a, b) = (grid(16).unwrap(), grid(24).unwrap());
        assert!(!prepared.at_grid(&a).1);
        assert!(prepared.at_grid(&a).1);
        assert!(!prepared.at_grid(&b).1);
        assert!(!prepared.at_grid(&a).1);
    }
}
