//! What reusing a prepared mesh saves across voxelisations of one mesh (what `lscli batch`
//! does for jobs that repeat a mesh): four jobs on the 56,000-triangle torus knot at
//! resolutions and direction counts `LINESWEEP_REUSE_JOBS` (default `128x16,128x32,160x16,192x16`,
//! `RESOLUTIONxDIRECTIONS`), on one GPU context, run
//! - `fresh`: each job by [`voxelise`] (cleans the mesh, builds the BVH, uploads the triangles);
//! - `reused`: [`PreparedMesh::new`] once, then each job by [`voxelise_prepared`] (jobs that
//!   repeat the last grid also keep its cell BVH and triangle buffer).
//!
//! Host wall time per job and per pass over the jobs (preparation included), median of
//! `LINESWEEP_BENCH_RUNS` (default 3; the modes alternate run by run) after one untimed pass of
//! each mode;
//! the votes of the two modes are checked to be identical. Writes
//! `target/bench/inside_reuse.json`, and in `target/bench/inside_reuse/` the mesh as OBJ, four
//! copies of it, and two manifests of the same jobs for `lscli batch`: `reuse.json` (one OBJ)
//! and `copies.json` (a copy per job, so nothing is reused). Run with
//! `cargo bench --bench inside_reuse`.

use std::path::Path;
use std::time::Instant;

use linesweep::GpuContext;
use linesweep::apps::inside::shapes::Builtin;
use linesweep::apps::inside::{
    InsideError, InsideParams, Mesh, MeshReuse, PreparedMesh, Resolution, Voxelisation, voxelise,
    voxelise_prepared,
};
use serde::Serialize;
use serde_json::json;

/// One job's figures in one mode.
#[derive(Debug, Serialize)]
struct JobFigures {
    resolution: u32,
    directions: usize,
    /// Median host wall time of the job, ms.
    wall_ms: f64,
    /// GPU time of its passes (last timed run), ms.
    gpu_ms: Option<f64>,
    /// BVH build time this job paid, ms (0 when it reused the prepared mesh).
    bvh_build_ms_paid: f64,
    /// Cleaning, components and BVH this job paid, ms (0 when reused).
    prepare_ms_paid: f64,
    /// Mapping the BVH into the grid's cells, ms (0 when the grid repeated).
    bvh_map_ms: f64,
    reused: MeshReuse,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The jobs: (voxels along the longest axis, directions).
fn jobs() -> Vec<(u32, usize)> {
    let text = std::env::var("LINESWEEP_REUSE_JOBS").unwrap_or_else(|_| "128x16,128x32,160x16,192x16".into());
    let parse = |job: &str| -> Option<(u32, usize)> {
        let (n, d) = job.trim().split_once('x')?;
        Some((n.parse().ok()?, d.parse().ok()?))
    };
    text.split(',').map(parse).collect::<Option<Vec<_>>>().unwrap_or_else(|| {
        eprintln!("LINESWEEP_REUSE_JOBS must list RESOLUTIONxDIRECTIONS, got {text:?}");
        std::process::exit(2);
    })
}

/// One pass over the jobs: per job (wall ms, result), and the pass's wall ms.
fn pass(
    ctx: &GpuContext,
    mesh: &Mesh,
    jobs: &[InsideParams],
    reuse: bool,
) -> Result<(Vec<(f64, Voxelisation)>, f64), InsideError> {
    let start = Instant::now();
    let prepared = if reuse { Some(PreparedMesh::new(mesh)?) } else { None };
    let mut out = Vec::new();
    for (i, params) in jobs.iter().enumerate() {
        // The first reused job pays for the preparation, as the first job of a batch does.
        let t = if i == 0 { start } else { Instant::now() };
        let v = match &prepared {
            Some(p) => voxelise_prepared(ctx, p, params)?,
            None => voxelise(ctx, mesh, params)?,
        };
        out.push((t.elapsed().as_secs_f64() * 1e3, v));
    }
    Ok((out, start.elapsed().as_secs_f64() * 1e3))
}

fn write_batch_inputs(dir: &Path, mesh: &Mesh, jobs: &[(u32, usize)]) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut text = String::new();
    for p in &mesh.positions {
        text += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in &mesh.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    let manifest = |input: &dyn Fn(usize) -> String| {
        let jobs: Vec<_> = jobs
            .iter()
            .enumerate()
            .map(|(i, (n, directions))| {
                json!({ "name": format!("job{i}"), "app": "inside", "inputs": { "input": input(i) },
                        "params": { "resolution": n, "directions": directions },
                        "out": format!("out/job{i}.npy") })
            })
            .collect();
        serde_json::to_string_pretty(&jobs).expect("json")
    };
    std::fs::write(dir.join("torus_knot.obj"), &text)?;
    for i in 0..jobs.len() {
        std::fs::write(dir.join(format!("torus_knot_{i}.obj")), &text)?;
    }
    std::fs::write(dir.join("reuse.json"), manifest(&|_| "torus_knot.obj".into()))?;
    std::fs::write(dir.join("copies.json"), manifest(&|i| format!("torus_knot_{i}.obj")))
}

fn main() {
    if !std::env::args().any(|a| a == "--bench") {
        println!("inside_reuse bench: run with `cargo bench --bench inside_reuse`");
        return;
    }
    let ctx = GpuContext::new().unwrap_or_else(|e| {
        eprintln!("inside_reuse bench needs a GPU adapter: {e}");
        std::process::exit(1);
    });
    let runs =
        std::env::var("LINESWEEP_BENCH_RUNS").ok().and_then(|r| r.parse().ok()).unwrap_or(3usize).max(1);
    let shapes = jobs();
    let jobs: Vec<InsideParams> = shapes
        .iter()
        .map(|&(n, directions)| InsideParams {
            resolution: Resolution::Longest(n),
            directions,
            ..Default::default()
        })
        .collect();
    let mesh = Builtin::TorusKnot.mesh();
    println!("device: {} ({}), {} triangles", ctx.summary.name, ctx.summary.backend, mesh.triangles.len());
    let fail = |e: InsideError| -> ! {
        eprintln!("inside_reuse bench failed: {e}");
        std::process::exit(1);
    };
    let mut report = serde_json::Map::new();
    let mut votes: Vec<Vec<Vec<u32>>> = Vec::new();
    let modes = [("fresh", false), ("reused", true)];
    for (_, reuse) in modes {
        pass(&ctx, &mesh, &jobs, reuse).unwrap_or_else(|e| fail(e));
    }
    // The modes alternate run by run, so that a change in load hits both alike.
    let mut timed: [Vec<_>; 2] = [Vec::new(), Vec::new()];
    for _ in 0..runs {
        for (m, (_, reuse)) in modes.iter().enumerate() {
            timed[m].push(pass(&ctx, &mesh, &jobs, *reuse).unwrap_or_else(|e| fail(e)));
        }
    }
    for ((mode, reuse), timed) in modes.into_iter().zip(timed) {
        let last = &timed[timed.len() - 1].0;
        votes.push(last.iter().map(|(_, v)| v.votes.packed.clone()).collect());
        let figures: Vec<JobFigures> = shapes
            .iter()
            .enumerate()
            .map(|(i, &(resolution, directions))| {
                let r = &last[i].1.report;
                let paid = |ms: f64| if reuse && i > 0 { 0.0 } else { ms };
                JobFigures {
                    resolution,
                    directions,
                    wall_ms: median(timed.iter().map(|(jobs, _)| jobs[i].0).collect()),
                    gpu_ms: r.gpu_ms,
                    bvh_build_ms_paid: paid(r.bvh_build_ms),
                    prepare_ms_paid: paid(r.prepare_ms),
                    bvh_map_ms: r.bvh_map_ms,
                    reused: r.reused,
                }
            })
            .collect();
        let total = median(timed.iter().map(|(_, total)| *total).collect());
        for f in &figures {
            println!(
                "{mode:<7} {:>4}^3 {:>3} dirs  {:>8.1} ms wall  GPU {:>8.1} ms  BVH paid {:>6.1} ms  prepare paid {:>6.1} ms  map {:>5.2} ms  {:?}",
                f.resolution,
                f.directions,
                f.wall_ms,
                f.gpu_ms.unwrap_or(f64::NAN),
                f.bvh_build_ms_paid,
                f.prepare_ms_paid,
                f.bvh_map_ms,
                f.reused
            );
        }
        println!("{mode:<7} all {} jobs: {total:.1} ms wall (median of {runs})", jobs.len());
        report.insert(mode.into(), json!({ "total_wall_ms": total, "jobs": figures }));
    }
    if votes[0] != votes[1] {
        eprintln!("inside_reuse bench: the reused prepared mesh gave other votes than fresh runs");
        std::process::exit(1);
    }
    let out = Path::new("target/bench");
    let batch_dir = out.join("inside_reuse");
    write_batch_inputs(&batch_dir, &mesh, &shapes).expect("write the batch inputs");
    report.insert("device".into(), json!(format!("{} ({})", ctx.summary.name, ctx.summary.backend)));
    report.insert("triangles".into(), json!(mesh.triangles.len()));
    report.insert("runs".into(), json!(runs));
    report.insert("votes_identical".into(), json!(true));
    let path = out.join("inside_reuse.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report).expect("json"))
        .expect("write inside_reuse.json");
    println!("wrote {} and the batch manifests in {}", path.display(), batch_dir.display());
}
