//! Inside-outside voxelisation speed and accuracy on the current adapter: the line sweep on the
//! 56,000-triangle torus knot (closed) at 128^3 and 256^3 with 16 and 64 directions, and on
//! the holed sphere (open, 5% of its triangles removed) at 128^3, each timed by GPU timestamps
//! (median of `LINESWEEP_BENCH_RUNS`, default 3) and compared voxel by voxel with the
//! generalised winding number (inside where w >= 0.5). Each row also has the line kernel's
//! pass times of the last run (`collect_ms`, `vote_ms`, `finish_ms`) and its hits.
//!
//! Writes `target/bench/inside.json`, and for `scripts/inside_peers.py` (which times libigl,
//! Open3D and trimesh on the same meshes and grids) each mesh as OBJ and each reference
//! occupancy as NPY in `target/bench/`. Sizes: `LINESWEEP_BENCH_SIZES` (default `128,256`),
//! directions: `LINESWEEP_BENCH_DIRECTIONS` (default `16,64`). Run with
//! `cargo bench --bench inside`.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use linesweep::GpuContext;
use linesweep::apps::inside::shapes::Builtin;
use linesweep::apps::inside::winding;
use linesweep::apps::inside::{InsideParams, Mesh, Resolution, VoxelGrid, agreement, voxelise};
use linesweep::io::{NpyData, write_npy};
use serde_json::json;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn list(var: &str, default: &str) -> Vec<u64> {
    std::env::var(var)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().parse().unwrap_or_else(|_| panic!("{var}: bad entry {s:?}")))
        .collect()
}

fn write_obj(path: &Path, mesh: &Mesh) {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path).expect("create OBJ"));
    for p in &mesh.positions {
        writeln!(f, "v {} {} {}", p[0], p[1], p[2]).expect("write OBJ");
    }
    for t in &mesh.triangles {
        writeln!(f, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).expect("write OBJ");
    }
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("inside bench: run with `cargo bench --bench inside`");
        return;
    }
    let ctx = match GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("inside bench needs a GPU adapter: {e}");
            std::process::exit(1);
        }
    };
    let runs = list("LINESWEEP_BENCH_RUNS", "3")[0].max(1) as usize;
    let sizes = list("LINESWEEP_BENCH_SIZES", "128,256");
    let direction_counts = list("LINESWEEP_BENCH_DIRECTIONS", "16,64");
    let out = Path::new("target/bench");
    std::fs::create_dir_all(out).expect("create target/bench");
    println!("device: {} ({})", ctx.summary.name, ctx.summary.backend);
    println!(
        "{:<14} {:>5} {:>5} {:>11} {:>9} {:>10} {:>10}",
        "mesh", "size", "dirs", "GPU ms", "BVH ms", "agreement", "differ"
    );
    let mut cases: Vec<(Builtin, u64)> = sizes.iter().map(|&n| (Builtin::TorusKnot, n)).collect();
    cases.push((Builtin::HoledSphere, 128));
    let mut rows = Vec::new();
    let mut grids = Vec::new();
    for (shape, n) in cases {
        let mesh = shape.mesh();
        write_obj(&out.join(format!("{}.obj", shape.name())), &mesh);
        let (lo, hi) = mesh.cleaned().expect("built-in meshes are valid").0.bounds();
        let grid = VoxelGrid::around(lo, hi, Resolution::Longest(n as u32), 1).expect("grid");
        let t = Instant::now();
        let (w, method) = winding::reference(&mesh, &grid).expect("reference");
        let reference_ms = t.elapsed().as_secs_f64() * 1e3;
        let reference = winding::occupancy(&w);
        let ref_path = out.join(format!("inside_ref_{}_{n}.npy", shape.name()));
        let shape_zyx = [grid.dims[2] as u64, grid.dims[1] as u64, grid.dims[0] as u64];
        write_npy(&ref_path, &shape_zyx, NpyData::U8(&reference)).expect("write reference");
        grids.push(json!({
            "mesh": shape.name(), "obj": out.join(format!("{}.obj", shape.name())), "resolution": n,
            "triangles": mesh.triangles.len(), "dims": grid.dims, "origin": grid.origin, "voxel_size": grid.voxel,
            "reference": ref_path, "reference_method": method, "reference_ms": reference_ms,
        }));
        for &d in &direction_counts {
            let params = InsideParams {
                resolution: Resolution::Longest(n as u32),
                directions: d as usize,
                ..Default::default()
            };
            let mut times = Vec::new();
            let mut last = None;
            for _ in 0..runs {
                let v = voxelise(&ctx, &mesh, &params).expect("voxelise");
                times.push(v.report.gpu_ms.unwrap_or(v.report.wall_ms));
                last = Some(v);
            }
            let v = last.expect("at least one run");
            let ours = v.votes.occupancy();
            let differ = ours.iter().zip(&reference).filter(|(a, b)| a != b).count();
            let a = agreement(&ours, &reference);
            let ms = median(times.clone());
            let passes = &v.report.line_passes;
            let pass_ms = |f: fn(&linesweep::apps::inside::line_gpu::LinePassTimes) -> Option<f64>| {
                passes.iter().map(f).sum::<Option<f64>>()
            };
            println!(
                "{:<14} {:>5} {:>5} {:>11.1} {:>9.1} {:>10.6} {:>10}",
                shape.name(),
                n,
                d,
                ms,
                v.report.bvh_build_ms,
                a,
                differ
            );
            rows.push(json!({
                "method": "linesweep", "mesh": shape.name(), "triangles": mesh.triangles.len(), "resolution": n,
                "dims": grid.dims, "directions": d, "denominator": v.report.denominator,
                "gpu_ms": ms, "gpu_ms_runs": times, "wall_ms": v.report.wall_ms,
                "bvh_build_ms": v.report.bvh_build_ms, "rays": v.report.rays, "samples": v.report.samples,
                "slabs": v.report.slabs, "agreement": a, "differing_voxels": differ,
                "hits": passes.iter().map(|p| p.hits).sum::<u64>(),
                "collect_ms": pass_ms(|p| p.collect_ms), "vote_ms": pass_ms(|p| p.vote_ms),
                "finish_ms": pass_ms(|p| p.finish_ms),
            }));
        }
    }
    let report = json!({
        "device": ctx.summary.name, "backend": ctx.summary.backend, "runs": runs,
        "reference": "generalised winding number >= 0.5", "grids": grids, "rows": rows,
    });
    let path = out.join("inside.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report).expect("json")).expect("write json");
    println!("wrote {}", path.display());
}
