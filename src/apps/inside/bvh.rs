//! The mesh's BVH2, built on the CPU by `obvhs` (PLOC) and laid out for the GPU: obvhs's
//! 32-byte `small_bvh2_node` (`min`, `prim_count`, `max`, `first_index`) maps 1:1 to the WGSL
//! struct `BvhNode` of `shaders/inside_bvh.wgsl`, and the triangles are reordered to BVH order
//! so that a leaf's `first_index` indexes them directly.

use std::time::{Duration, Instant};

use obvhs::BvhBuildParams;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::node::Bvh2Node;
use obvhs::triangle::Triangle;

use super::InsideError;

/// Node boxes are grown by this many cell units (plus a relative share of their coordinates)
/// so that rounding in the slab test never drops a triangle the exact line meets.
pub const BOX_MARGIN: f32 = 1.0e-3;

/// A BVH over triangles in cell coordinates, ready for upload.
#[derive(Debug, Clone)]
pub struct MeshBvh {
    /// Nodes; node 0 is the root, an inner node's children are `first_index` and `first_index + 1`.
    pub nodes: Vec<Bvh2Node>,
    /// Three corners per triangle in BVH order, `[x, y, z, w]`; the first corner's `w` holds the
    /// triangle's component bit (as `u32` bits), the others 0.
    pub triangles: Vec<[f32; 4]>,
    /// Longest root-to-leaf path in nodes (the traversal stack needs one entry less).
    pub depth: u32,
    /// Wall time of the build (obvhs plus reordering), ms; for a [`Self::mapped`] BVH, that of
    /// the BVH it was mapped from.
    pub build_ms: f64,
}

impl MeshBvh {
    /// Builds the BVH of `corners` (one triangle each, cell coordinates) whose component bits
    /// are `bits` (0..=31), its node boxes grown by [`BOX_MARGIN`].
    pub fn build(corners: &[[[f32; 3]; 3]], bits: &[u32]) -> Result<Self, InsideError> {
        let start = Instant::now();
        let mut bvh = Self::build_tight(corners, bits)?;
        bvh.grow_boxes();
        bvh.build_ms = start.elapsed().as_secs_f64() * 1e3;
        Ok(bvh)
    }

    /// Builds the BVH of `corners` (any units) with component bits `bits` (0..=31), each node
    /// box exactly the bounds of its triangles' corners: a BVH to be [`Self::mapped`] into the
    /// cells of a grid later.
    pub fn build_tight(corners: &[[[f32; 3]; 3]], bits: &[u32]) -> Result<Self, InsideError> {
        if corners.is_empty() {
            return Err(InsideError::Input("the mesh has no faces".into()));
        }
        let start = Instant::now();
        let tris: Vec<Triangle> =
            corners.iter().map(|c| Triangle { v0: c[0].into(), v1: c[1].into(), v2: c[2].into() }).collect();
        let bvh = build_bvh2_from_tris(&tris, BvhBuildParams::medium_build(), &mut Duration::default());
        let mut triangles = Vec::with_capacity(3 * bvh.primitive_indices.len());
        for &p in &bvh.primitive_indices {
            let c = corners[p as usize];
            triangles.push([c[0][0], c[0][1], c[0][2], f32::from_bits(bits[p as usize])]);
            triangles.push([c[1][0], c[1][1], c[1][2], 0.0]);
            triangles.push([c[2][0], c[2][1], c[2][2], 0.0]);
        }
        let depth = tree_depth(&bvh.nodes);
        Ok(Self { nodes: bvh.nodes, triangles, depth, build_ms: start.elapsed().as_secs_f64() * 1e3 })
    }

    /// This tight BVH (see [`Self::build_tight`]) with every corner and node box mapped by
    /// `to_cells`, which must map each axis on its own and be non-decreasing on it (a positive
    /// scale and a shift, rounded, as [`super::VoxelGrid::to_cells`]): a node's mapped box is
    /// then exactly the bounds of its mapped triangles, so the tree needs no rebuild. The node
    /// boxes are grown by [`BOX_MARGIN`] after mapping; `build_ms` stays that of the build.
    pub fn mapped(&self, to_cells: impl Fn([f32; 3]) -> [f32; 3]) -> Self {
        let mut nodes = self.nodes.clone();
        for n in &mut nodes {
            n.min = to_cells(n.min.to_array()).into();
            n.max = to_cells(n.max.to_array()).into();
        }
        let triangles = self
            .triangles
            .iter()
            .map(|v| {
                let [x, y, z] = to_cells([v[0], v[1], v[2]]);
                [x, y, z, v[3]]
            })
            .collect();
        let mut bvh = Self { nodes, triangles, depth: self.depth, build_ms: self.build_ms };
        bvh.grow_boxes();
        bvh
    }

    /// Grows every node box by [`BOX_MARGIN`] plus a share of its coordinates.
    pub(super) fn grow_boxes(&mut self) {
        for n in &mut self.nodes {
            let scale = n.min.abs().max(n.max.abs()).max_element();
            let margin = BOX_MARGIN + scale * 4.0e-6;
            n.min -= margin;
            n.max += margin;
        }
    }

    /// Corners of triangle `i` (BVH order).
    pub fn corners(&self, i: usize) -> [[f32; 3]; 3] {
        std::array::from_fn(|k| {
            let v = self.triangles[3 * i + k];
            [v[0], v[1], v[2]]
        })
    }

    /// Component bit of triangle `i` (BVH order).
    pub fn bit(&self, i: usize) -> u32 {
        1 << (self.triangles[3 * i][3].to_bits() & 31)
    }

    /// Number of triangles.
    pub fn len(&self) -> usize {
        self.triangles.len() / 3
    }

    /// Always false: a BVH holds at least one triangle.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Bytes of the node buffer.
    pub fn node_bytes(&self) -> &[u8] {
        bytemuck::cast_slice(&self.nodes)
    }

    /// Bytes of the triangle buffer.
    pub fn triangle_bytes(&self) -> &[u8] {
        bytemuck::cast_slice(&self.triangles)
    }
}

fn tree_depth(nodes: &[Bvh2Node]) -> u32 {
    let mut deepest = 0;
    let mut stack = vec![(0usize, 1u32)];
    while let Some((i, d)) = stack.pop() {
        deepest = deepest.max(d);
        let n = &nodes[i];
        if n.prim_count == 0 {
            stack.push((n.first_index as usize, d + 1));
            stack.push((n.first_index as usize + 1, d + 1));
        }
    }
    deepest
}
