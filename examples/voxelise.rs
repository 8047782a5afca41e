//! Inside-outside voxelisation of a mesh from Rust: an OBJ file given as the first argument
//! (or the built-in box with a hole), 64^3 voxels, 16 directions, written to `occupancy.npy`
//! (uint8, shape (NZ, NY, NX)).

use linesweep::GpuContext;
use linesweep::apps::inside::mesh::load_obj;
use linesweep::apps::inside::shapes::Builtin;
use linesweep::apps::inside::{InsideParams, Mesh, Resolution, VoxelGrid, voxelise};
use linesweep::io::{NpyData, write_npy};

/// Occupancy (1 inside, 0 outside; x fastest) of `mesh` on a grid of `n` voxels along its
/// longest axis, and the grid.
pub(crate) fn occupancy(
    ctx: &GpuContext,
    mesh: &Mesh,
    n: u32,
) -> Result<(Vec<u8>, VoxelGrid), Box<dyn std::error::Error>> {
    let params = InsideParams { resolution: Resolution::Longest(n), directions: 16, ..Default::default() };
    let out = voxelise(ctx, mesh, &params)?;
    println!(
        "{} triangles, {:?} voxels: BVH {:.1} ms, sweep {:.1} ms GPU",
        mesh.triangles.len(),
        out.votes.grid.dims,
        out.report.bvh_build_ms,
        out.report.gpu_ms.unwrap_or(f64::NAN)
    );
    Ok((out.votes.occupancy(), out.votes.grid))
}

#[allow(dead_code, reason = "the test includes this file as a module and calls occupancy")]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mesh = match std::env::args().nth(1) {
        Some(path) => load_obj(path.as_ref())?,
        None => Builtin::BoxWithHole.mesh(),
    };
    let (occ, grid) = occupancy(&GpuContext::new()?, &mesh, 64)?;
    let [nx, ny, nz] = grid.dims.map(u64::from);
    write_npy("occupancy.npy", &[nz, ny, nx], NpyData::U8(&occ))?;
    println!("wrote occupancy.npy ({} voxels inside)", occ.iter().filter(|&&o| o == 1).count());
    Ok(())
}
