//! Inside-outside voxelisation: mesh loading and cleaning, bad input, slabs.

mod common;

use linesweep::apps::inside::mesh::load_obj;
use linesweep::apps::inside::shapes::{Builtin, axis_box};
use linesweep::apps::inside::{
    InsideError, InsideParams, InsidePattern, Mesh, Resolution, VoxelGrid, voxelise, voxelise_cpu,
    voxelise_within,
};
use linesweep::core::PlanLimits;

fn input_error(r: Result<impl std::fmt::Debug, InsideError>) -> String {
    match r {
        Err(InsideError::Input(m)) => m,
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn obj_groups_and_polygons_are_loaded_and_triangulated() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.obj");
    // A quad in group a, a pentagon in group b, a point and a line that are ignored.
    std::fs::write(
        &path,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 3 1 0\nv 2.5 2 0\nv 2 1 0\n\
         g a\nf 1 2 3 4\ng b\nf 5 6 7 8 9\np 1\nl 1 2\n",
    )
    .unwrap();
    let mesh = load_obj(&path).unwrap();
    assert_eq!(mesh.triangles.len(), 2 + 3);
    assert_eq!(mesh.bounds(), ([0.0, 0.0, 0.0], [3.0, 2.0, 0.0]));
}

#[test]
fn unreadable_empty_and_non_finite_meshes_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = input_error(load_obj(&dir.path().join("missing.obj")));
    assert!(missing.contains("missing.obj"), "{missing}");
    let empty = dir.path().join("empty.obj");
    std::fs::write(&empty, "v 0 0 0\nv 1 0 0\n").unwrap();
    assert!(input_error(load_obj(&empty)).contains("no faces"));
    let nan = dir.path().join("nan.obj");
    std::fs::write(&nan, "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    assert!(input_error(load_obj(&nan)).contains("not finite"));
    let bad_index = Mesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 5]]);
    assert!(input_error(bad_index).contains("refers past"));
    let flat_only = Mesh::new(vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], vec![[0, 1, 2]]).unwrap();
    assert!(input_error(voxelise_cpu(&flat_only, &InsideParams::default())).contains("degenerate"));
}

#[test]
fn bad_parameters_are_refused_before_the_gpu() {
    let mesh = Builtin::Torus.mesh();
    let p = |f: fn(&mut InsideParams)| {
        let mut p = InsideParams { resolution: Resolution::Longest(16), ..Default::default() };
        f(&mut p);
        p
    };
    assert!(input_error(voxelise_cpu(&mesh, &p(|p| p.directions = 0))).contains("direction"));
    assert!(
        input_error(voxelise_cpu(&mesh, &p(|p| p.resolution = Resolution::Longest(2)))).contains("padding")
    );
    let votes = voxelise_cpu(
        &mesh,
        &p(|p| {
            p.directions = 4000;
            p.pattern = InsidePattern::Uniform { grid: 0.5 };
        }),
    );
    assert!(input_error(votes).contains("16-bit"));
    let q = voxelise_cpu(&mesh, &p(|p| p.pattern = InsidePattern::Snap { denominator: Some(3) }));
    assert!(input_error(q).contains("power of two"));
    assert!(Resolution::parse("12,0,3").is_err() && Resolution::parse("x").is_err());
    assert_eq!(Resolution::parse("8, 9,10").unwrap(), Resolution::Dims([8, 9, 10]));
}

#[test]
fn degenerate_and_duplicate_faces_are_tolerated() {
    let clean = axis_box([0.0; 3], [1.0, 2.0, 3.0]);
    let mut messy = clean.clone();
    messy.triangles.push(messy.triangles[3]);
    messy.triangles.push([messy.triangles[5][2], messy.triangles[5][1], messy.triangles[5][0]]);
    messy.triangles.push([0, 0, 1]);
    messy.positions.push([0.5, 0.5, 0.5]);
    messy.positions.push([0.5, 0.5, 0.5]);
    let n = messy.positions.len() as u32;
    messy.triangles.push([n - 2, n - 1, 0]);
    let (_, facts) = messy.cleaned().unwrap();
    assert_eq!((facts.degenerate_removed, facts.duplicates_removed, facts.triangles), (2, 2, 12));
    assert!(facts.oriented_closed && facts.closed_components == 1);
    let p = InsideParams { resolution: Resolution::Longest(12), directions: 6, ..Default::default() };
    assert_eq!(voxelise_cpu(&messy, &p).unwrap().votes, voxelise_cpu(&clean, &p).unwrap().votes);
}

#[test]
fn the_grid_is_the_padded_box() {
    let g = VoxelGrid::around([0.0, 0.0, 0.0], [4.0, 2.0, 1.0], Resolution::Longest(10), 1).unwrap();
    assert_eq!(g.dims, [10, 6, 4]);
    assert_eq!(g.voxel, [0.5; 3]);
    assert_eq!(g.centre([1, 1, 1]), [0.25, 0.25, 0.25]);
    let d = VoxelGrid::around([0.0; 3], [4.0, 2.0, 1.0], Resolution::Dims([6, 6, 6]), 1).unwrap();
    assert_eq!(d.voxel, [1.0, 0.5, 0.25]);
    assert_eq!(d.origin, [-1.0, -0.5, -0.25]);
}

#[test]
fn slabs_give_the_votes_of_one_piece() {
    let Some(ctx) = common::gpu() else { return };
    let mesh = Builtin::HoledSphere.mesh();
    let p = InsideParams { resolution: Resolution::Longest(24), directions: 8, ..Default::default() };
    let whole = voxelise(&ctx, &mesh, &p).unwrap();
    let slabbed = voxelise_within(&ctx, &mesh, &p, PlanLimits::binding(24 * 24 * 4 * 5)).unwrap();
    assert_eq!(whole.report.slabs, 1);
    assert_eq!(slabbed.report.slabs, 5, "24 layers, 5 a slab");
    assert_eq!(whole.votes, slabbed.votes);
}

#[test]
fn hit_lists_larger_than_a_binding_are_split_into_batches_with_the_same_votes() {
    let Some(ctx) = common::gpu() else { return };
    let mesh = Builtin::TorusKnot.mesh();
    let p = InsideParams { resolution: Resolution::Longest(32), directions: 6, ..Default::default() };
    let cpu = voxelise_cpu(&mesh, &p).unwrap();
    // 31 x 32 x 15 voxels in one slab of 59,520 bytes, which holds the hit nodes (12 bytes
    // each) of about two directions.
    let small = voxelise_within(&ctx, &mesh, &p, PlanLimits::binding(59_520)).unwrap();
    assert_eq!(small.report.slabs, 1);
    assert!(small.report.runs[0].batches.len() >= 3, "{:?}", small.report.runs[0].batches);
    let whole = voxelise(&ctx, &mesh, &p).unwrap();
    assert_eq!(whole.report.runs[0].batches.len(), 1);
    assert_eq!(small.report.line_passes[0].hits, whole.report.line_passes[0].hits);
    assert_eq!(small.votes, cpu.votes);
    assert_eq!(whole.votes, cpu.votes);
}
