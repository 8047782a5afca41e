//! Inside-outside voxelisation: accuracy against the generalised winding number, rays through
//! edges and vertices, GPU against the CPU reference executor, and a prepared mesh reused
//! across grids voting as fresh runs.

mod common;

use linesweep::apps::inside::shapes::{Builtin, axis_box};
use linesweep::apps::inside::winding::{self, WindingMethod};
use linesweep::apps::inside::{
    InsideParams, InsidePattern, Mesh, MeshReuse, PreparedMesh, Resolution, VoxelGrid, agreement, voxelise,
    voxelise_cpu, voxelise_cpu_prepared, voxelise_prepared, voxelise_prepared_within,
};
use linesweep::core::PlanLimits;

fn params(n: u32, directions: usize) -> InsideParams {
    InsideParams { resolution: Resolution::Longest(n), directions, ..Default::default() }
}

/// Agreement of the GPU voxelisation with the winding-number reference, and the mismatches.
fn gpu_agreement(ctx: &linesweep::GpuContext, mesh: &Mesh, p: &InsideParams) -> (f64, usize, WindingMethod) {
    let out = voxelise(ctx, mesh, p).unwrap();
    let (w, method) = winding::reference(mesh, &out.votes.grid).unwrap();
    let reference = winding::occupancy(&w);
    let ours = out.votes.occupancy();
    let wrong = ours.iter().zip(&reference).filter(|(a, b)| a != b).count();
    (agreement(&ours, &reference), wrong, method)
}

#[test]
fn closed_meshes_agree_with_the_winding_number() {
    let Some(ctx) = common::gpu() else { return };
    for shape in [Builtin::BoxWithHole, Builtin::Torus, Builtin::OverlappingShapes] {
        let (a, wrong, method) = gpu_agreement(&ctx, &shape.mesh(), &params(40, 12));
        assert_eq!(method, WindingMethod::Crossings, "{shape:?} is closed and oriented");
        assert!(a >= 0.9999, "{shape:?}: agreement {a} ({wrong} voxels differ)");
    }
}

#[test]
fn the_large_closed_mesh_agrees_with_the_winding_number() {
    let Some(ctx) = common::gpu() else { return };
    let mesh = Builtin::TorusKnot.mesh();
    assert!(mesh.triangles.len() >= 50_000);
    let (a, wrong, _) = gpu_agreement(&ctx, &mesh, &params(64, 8));
    assert!(a >= 0.9999, "torus knot: agreement {a} ({wrong} voxels differ)");
}

#[test]
fn open_meshes_agree_on_at_least_99_5_percent() {
    let Some(ctx) = common::gpu() else { return };
    for shape in [Builtin::OpenOctahedron, Builtin::HoledSphere] {
        let (a, wrong, method) = gpu_agreement(&ctx, &shape.mesh(), &params(40, 32));
        assert_eq!(method, WindingMethod::SolidAngles, "{shape:?} is open");
        assert!(a >= 0.995, "{shape:?}: agreement {a} ({wrong} voxels differ)");
    }
}

#[test]
fn rays_along_edges_and_through_vertices_of_an_axis_aligned_box_are_exact() {
    let Some(ctx) = common::gpu() else { return };
    // Corners on voxel corners: axis rays through voxel centres hit the face diagonals, the
    // (1, 1, 0) rays cross the box's edges and the (1, 1, 1) rays pass through its corners.
    let mesh = axis_box([0.0; 3], [10.0, 8.0, 6.0]);
    let p = InsideParams {
        resolution: Resolution::Dims([12, 10, 8]),
        padding: 1,
        directions: 26,
        pattern: InsidePattern::Snap { denominator: Some(1) },
        ..Default::default()
    };
    let out = voxelise(&ctx, &mesh, &p).unwrap();
    let grid = out.votes.grid;
    assert_eq!(grid.voxel, [1.0; 3]);
    for (i, w) in out.votes.packed.iter().enumerate() {
        let c = [i as u32 % 12, i as u32 / 12 % 10, i as u32 / 120];
        let inside = (1..11).contains(&c[0]) && (1..9).contains(&c[1]) && (1..7).contains(&c[2]);
        let expected = if inside { (26 << 16) | 26 } else { 26 << 16 };
        assert_eq!(*w, expected, "voxel {c:?}: {} of {} inside votes", w & 0xffff, w >> 16);
    }
}

#[test]
fn gpu_equals_the_cpu_reference_executor() {
    let Some(ctx) = common::gpu() else { return };
    let cases = [
        (Builtin::BoxWithHole, InsideParams { trust_normals: false, ..params(24, 12) }),
        (Builtin::OpenOctahedron, InsideParams { trust_normals: true, ..params(24, 16) }),
        (
            Builtin::HoledSphere,
            InsideParams { pattern: InsidePattern::Snap { denominator: Some(4) }, ..params(20, 8) },
        ),
        (Builtin::Torus, InsideParams { pattern: InsidePattern::Uniform { grid: 1.0 }, ..params(20, 6) }),
    ];
    for (shape, p) in cases {
        let mesh = shape.mesh();
        let gpu = voxelise(&ctx, &mesh, &p).unwrap();
        let cpu = voxelise_cpu(&mesh, &p).unwrap();
        assert_eq!(gpu.votes.grid, cpu.votes.grid);
        let differ = gpu.votes.packed.iter().zip(&cpu.votes.packed).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "{shape:?} {p:?}: {differ} voxels differ");
    }
}

#[test]
fn large_triangles_at_high_resolution_equal_the_cpu_reference_executor() {
    // Each face of the box spans ~9,000 lines at 96^3: with one thread per triangle, lavapipe's
    // loop limit ended its footprint loop early and 15,507 voxels differed (4 directions).
    let Some(ctx) = common::gpu() else { return };
    let (mesh, p) = (Builtin::BoxWithHole.mesh(), params(96, 4));
    let gpu = voxelise(&ctx, &mesh, &p).unwrap();
    let cpu = voxelise_cpu(&mesh, &p).unwrap();
    let differ = gpu.votes.packed.iter().zip(&cpu.votes.packed).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} voxels differ");
}

#[test]
fn crossings_and_solid_angles_give_the_same_winding_numbers() {
    for shape in [Builtin::Torus, Builtin::OverlappingShapes] {
        let mesh = shape.mesh();
        let (lo, hi) = mesh.bounds();
        let grid = VoxelGrid::around(lo, hi, Resolution::Longest(20), 2).unwrap();
        let a = winding::winding_numbers(&mesh, &grid);
        let b = winding::winding_numbers_by_crossings(&mesh, &grid).unwrap();
        let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-3, "{shape:?}: largest difference {worst}");
        assert!(b.contains(&1.0) && b.contains(&0.0));
    }
}

#[test]
fn built_in_closed_meshes_face_outward() {
    for shape in [Builtin::BoxWithHole, Builtin::Torus, Builtin::OverlappingShapes, Builtin::TorusKnot] {
        let mesh = shape.mesh();
        let volume: f64 = (0..mesh.triangles.len())
            .map(|i| {
                let [a, b, c] = mesh.corners(i).map(|p| p.map(f64::from));
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum();
        assert!(volume > 0.0, "{shape:?} has signed volume {volume}");
        assert!(mesh.cleaned().unwrap().1.oriented_closed, "{shape:?}");
    }
}

#[test]
fn trusted_normals_withhold_votes_only_behind_holes() {
    let Some(ctx) = common::gpu() else { return };
    let trusted = |shape: Builtin| {
        let p = InsideParams { trust_normals: true, ..params(32, 16) };
        voxelise(&ctx, &shape.mesh(), &p).unwrap()
    };
    // A closed, outward mesh never contradicts its normals: every voxel gets all 16 votes.
    let closed = trusted(Builtin::Torus);
    assert!(closed.votes.packed.iter().all(|w| w >> 16 == 16));
    let plain = voxelise(&ctx, &Builtin::Torus.mesh(), &params(32, 16)).unwrap();
    assert_eq!(closed.votes.occupancy(), plain.votes.occupancy());
    // Through a hole of the sphere a ray contradicts its next hit and stops voting there.
    let open = trusted(Builtin::HoledSphere);
    let withheld = open.votes.packed.iter().filter(|w| *w >> 16 < 16).count();
    assert!(withheld > 0 && withheld < open.votes.packed.len() / 2, "{withheld} voxels lack votes");
    let (w, _) = winding::reference(&Builtin::HoledSphere.mesh(), &open.votes.grid).unwrap();
    let a = agreement(&open.votes.occupancy(), &winding::occupancy(&w));
    assert!(a >= 0.995, "agreement {a}");
}

/// One prepared mesh voxelised at grids A, B, B (other directions and pattern), A (in slabs):
/// the votes of fresh runs every time, and each report says what it reused.
#[test]
fn a_prepared_mesh_reused_across_grids_votes_as_fresh_runs() {
    let Some(ctx) = common::gpu() else { return };
    let mesh = Builtin::OverlappingShapes.mesh();
    let prepared = PreparedMesh::new(&mesh).unwrap();
    let a = params(20, 12);
    let b = InsideParams { trust_normals: true, ..params(26, 16) };
    let b_uniform = InsideParams { pattern: InsidePattern::Uniform { grid: 1.0 }, ..params(26, 6) };
    let reuse =
        |grid_bvh, device_triangles, line_kernel| MeshReuse { grid_bvh, device_triangles, line_kernel };
    let fresh = |p: &InsideParams| voxelise(&ctx, &mesh, p).unwrap().votes;
    let first = voxelise_prepared(&ctx, &prepared, &a).unwrap();
    assert_eq!((first.votes.clone(), first.report.reused), (fresh(&a), reuse(false, false, false)));
    let second = voxelise_prepared(&ctx, &prepared, &b).unwrap();
    assert_eq!((second.votes, second.report.reused), (fresh(&b), reuse(false, false, false)));
    let again = voxelise_prepared(&ctx, &prepared, &InsideParams { directions: 8, ..b.clone() }).unwrap();
    assert_eq!(again.report.reused, reuse(true, true, true), "the same grid keeps its triangles and kernel");
    assert_eq!(again.votes, fresh(&InsideParams { directions: 8, ..b.clone() }));
    let uniform = voxelise_prepared(&ctx, &prepared, &b_uniform).unwrap();
    assert_eq!(uniform.report.reused, reuse(true, false, false), "the executor uploads its own inputs");
    let untrusted = InsideParams { trust_normals: false, ..b.clone() };
    let other_kernel = voxelise_prepared(&ctx, &prepared, &untrusted).unwrap();
    assert_eq!(other_kernel.report.reused, reuse(true, true, false), "trust_normals is in the source");
    assert_eq!(other_kernel.votes, fresh(&untrusted));
    assert_eq!(uniform.votes, voxelise_cpu_prepared(&prepared, &b_uniform).unwrap().votes);
    let [nx, ny, nz] = first.votes.grid.dims.map(u64::from);
    let thirds = PlanLimits::binding(nx * ny * 4 * nz.div_ceil(3));
    let slabbed = voxelise_prepared_within(&ctx, &prepared, &a, thirds).unwrap();
    assert!(slabbed.report.slabs > 1);
    assert_eq!(slabbed.report.reused, reuse(false, false, false), "its slabs share one kernel");
    assert_eq!(slabbed.votes, first.votes);
    assert_eq!(first.report.bvh_build_ms, slabbed.report.bvh_build_ms, "one build served every run");
}
