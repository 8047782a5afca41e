#!/usr/bin/env python3
"""Peers of `lscli inside` on the grids of `cargo bench --bench inside`, and the chart.

Reads target/bench/inside.json (the line sweep's timings and, per grid, the mesh as OBJ and the
winding-number reference occupancy as NPY), times libigl `fast_winding_number` (inside where
w >= 0.5), Open3D `RaycastingScene.compute_occupancy` and trimesh `Trimesh.contains` on the
same voxel centres (median of LINESWEEP_BENCH_RUNS, default 3; trimesh once, it is slow),
measures each one's agreement with the reference, writes target/bench/inside_peers.json and
plots agreement against time (log axes) into docs/inside_agreement_vs_time_<device>.png.

Setup (peers live in a venv, never as crate dependencies):
    python3 -m venv /tmp/venv-inside
    /tmp/venv-inside/bin/pip install numpy trimesh rtree open3d libigl matplotlib
    (Open3D needs libusb-1.0-0 from apt.)
Run: /tmp/venv-inside/bin/python scripts/inside_peers.py [--device-label lavapipe]
"""

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np


def centres(grid):
    nx, ny, nz = grid["dims"]
    o, h = grid["origin"], grid["voxel_size"]
    z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    pts = np.stack([o[0] + (x + 0.5) * h[0], o[1] + (y + 0.5) * h[1], o[2] + (z + 0.5) * h[2]], axis=-1)
    return pts.reshape(-1, 3)


def load_obj(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                verts.append([float(c) for c in line.split()[1:4]])
            elif line.startswith("f "):
                faces.append([int(c.split("/")[0]) - 1 for c in line.split()[1:4]])
    return np.array(verts, dtype=np.float64), np.array(faces, dtype=np.int64)


def timed(fn, runs):
    times, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times), times, out


def peers(grid, runs):
    import igl
    import open3d as o3d
    import trimesh

    V, F = load_obj(grid["obj"])
    Q = centres(grid)
    reference = np.load(grid["reference"]).reshape(-1)
    rows = []

    def row(name, ms, ms_runs, occ, note, pick=None):
        occ = occ.astype(np.uint8).reshape(-1)
        ref = reference if pick is None else reference[pick]
        differ = int(np.count_nonzero(occ != ref))
        rows.append({
            "method": name, "mesh": grid["mesh"], "triangles": int(len(F)), "resolution": grid["resolution"],
            "dims": grid["dims"], "ms": ms, "ms_runs": ms_runs, "agreement": 1.0 - differ / occ.size,
            "differing_voxels": differ, "points": int(occ.size), "note": note,
        })
        print(f"{name:<28} {grid['mesh']:<14} {grid['resolution']:>5} {ms:>11.1f} {rows[-1]['agreement']:>10.6f} {differ:>10}")

    ms, ms_runs, w = timed(lambda: igl.fast_winding_number(V, F, Q), runs)
    row("libigl fast_winding_number", ms, ms_runs, w >= 0.5, "CPU, all cores; inside where w >= 0.5")

    def open3d_occupancy():
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(V.astype(np.float32)), o3d.core.Tensor(F.astype(np.uint32)))
        return scene.compute_occupancy(o3d.core.Tensor(Q.astype(np.float32))).numpy()

    ms, ms_runs, occ = timed(open3d_occupancy, runs)
    row("Open3D compute_occupancy", ms, ms_runs, occ > 0.5, "CPU (Embree), scene build included")

    mesh = trimesh.Trimesh(vertices=V, faces=F, process=False)
    # trimesh is far slower: it gets a seeded random subset of the voxels (in chunks, since
    # one call on many points runs out of memory); its time is for that subset only.
    limit = int(os.environ.get("LINESWEEP_TRIMESH_POINTS", "65536"))
    pick = np.sort(np.random.default_rng(5).choice(len(Q), size=min(limit, len(Q)), replace=False))
    sub = Q[pick]
    contains = lambda: np.concatenate([mesh.contains(sub[i:i + 8192]) for i in range(0, len(sub), 8192)])
    ms, ms_runs, occ = timed(contains, 1)
    row("trimesh contains", ms, ms_runs, occ, f"CPU, rtree ray backend, {len(sub)} of {len(Q)} voxels (seeded subset), one run", pick)
    return rows


def plot(ours, theirs, device, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, mesh in zip(axes, ["torus-knot", "holed-sphere"]):
        for r in [r for r in ours if r["mesh"] == mesh]:
            ax.scatter(r["gpu_ms"], 1 - r["agreement"] + 1e-7, marker="o", color="C0")
            ax.annotate(f"sweep {r['resolution']}³ {r['directions']}d", (r["gpu_ms"], 1 - r["agreement"] + 1e-7), fontsize=7)
        for i, name in enumerate(sorted({r["method"] for r in theirs})):
            pts = [r for r in theirs if r["mesh"] == mesh and r["method"] == name]
            for r in pts:
                ax.scatter(r["ms"], 1 - r["agreement"] + 1e-7, marker="s", color=f"C{i + 1}", label=name if r is pts[0] else None)
                ax.annotate(f"{r['resolution']}³", (r["ms"], 1 - r["agreement"] + 1e-7), fontsize=7)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("time, ms (sweep: GPU timestamps; peers: wall, CPU)")
        ax.set_ylabel("1 - agreement with the winding number (+1e-7)")
        ax.set_title(f"{mesh} on {device}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bench", default="target/bench/inside.json")
    ap.add_argument("--device-label", default="lavapipe")
    args = ap.parse_args()
    bench = json.loads(Path(args.bench).read_text())
    runs = int(os.environ.get("LINESWEEP_BENCH_RUNS", "3"))
    print(f"{'method':<28} {'mesh':<14} {'size':>5} {'ms':>11} {'agreement':>10} {'differ':>10}")
    for r in bench["rows"]:
        print(f"{'linesweep ' + str(r['directions']) + ' dirs':<28} {r['mesh']:<14} {r['resolution']:>5} {r['gpu_ms']:>11.1f} {r['agreement']:>10.6f} {r['differing_voxels']:>10}")
    theirs = [row for grid in bench["grids"] for row in peers(grid, runs)]
    out = {"device": bench["device"], "peers_host": "this machine's CPU", "rows": theirs}
    Path("target/bench/inside_peers.json").write_text(json.dumps(out, indent=2))
    Path("docs").mkdir(exist_ok=True)
    plot(bench["rows"], theirs, args.device_label, f"docs/inside_agreement_vs_time_{args.device_label}.png")


if __name__ == "__main__":
    main()
