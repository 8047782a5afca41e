#!/usr/bin/env python3
"""Error-vs-time chart of the inpainting bench: `cargo bench --bench inpaint`
(target/bench/inpaint.json) and, where present, the peers of scripts/inpaint_peers.py
(target/bench/inpaint_peers.json). Log axes; one panel per size.

Sweeps are timed by GPU timestamps, the Laplace solvers and OpenCV by CPU wall time on the
machine that ran them; the solvers' error is 0 by definition (they are the reference), so
they are drawn as vertical lines at their time.

With the bench's NPY files of a size present, it also draws `SIZE` input (unknown pixels
as a checkerboard), two-sided sweep and Laplace solution side by side into the same folder as
the chart, named inpaint_builtin_scene.png.

Usage: python3 scripts/plot_inpaint_bench.py [target/bench] [docs/inpaint_error_vs_time.png] [1155x866]
Needs matplotlib and numpy (bench helpers, not dependencies of the crate).
"""
import json
import os
import sys

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    root = sys.argv[1] if len(sys.argv) > 1 else "target/bench"
    target = sys.argv[2] if len(sys.argv) > 2 else "docs/inpaint_error_vs_time.png"
    with open(os.path.join(root, "inpaint.json")) as f:
        report = json.load(f)
    peers = {"rows": []}
    peers_path = os.path.join(root, "inpaint_peers.json")
    if os.path.exists(peers_path):
        with open(peers_path) as f:
            peers = json.load(f)
    sizes = sorted({r["size"] for r in report["rows"]}, reverse=True)
    fig, axes = plt.subplots(1, len(sizes), figsize=(7 * len(sizes), 5.2), squeeze=False)
    for ax, size in zip(axes[0], sizes):
        rows = [r for r in report["rows"] if r["size"] == size]
        series = {}
        for r in rows:
            if r["method"] != "sweep":
                continue
            layout = f', interleave {r["interleave"]}' if r.get("interleave") else ""
            key = f'sweep {r["weight"]}, {r["spacing"]} px{layout}'
            series.setdefault(key, []).append(r)
        for key, points in sorted(series.items()):
            points.sort(key=lambda r: r["directions"])
            ax.plot([p["gpu_ms"] for p in points], [p["rmse"] for p in points], marker="o", label=key)
            for p in points:
                ax.annotate(str(p["directions"]), (p["gpu_ms"], p["rmse"]), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        for r in peers["rows"]:
            if r["size"] != size:
                continue
            if r["method"].startswith("opencv"):
                ax.scatter([r["wall_ms"]], [r["rmse"]], marker="s",
                           label=f'{r["method"]} r={r["radius"]} (CPU)')
            else:
                ax.axvline(r["wall_ms"], color="grey", linestyle=":", label=f'{r["method"]} solve (CPU)')
        for r in rows:
            if r["method"] == "laplace":
                ax.axvline(r["wall_ms"], color="black", linestyle="--", label="Rust Laplace solve (CPU, reference)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("time per image, ms (sweep: GPU timestamps; solvers, OpenCV: CPU wall)")
        ax.set_ylabel("RMSE vs exact Laplace, unknown pixels")
        ax.set_title(f'{size} on {report["device"]}')
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Diffusion inpainting: error vs time (numbers: sweep directions)")
    fig.tight_layout()
    fig.savefig(target, dpi=110)
    print(f"wrote {target}")
    figure_size = sys.argv[3] if len(sys.argv) > 3 else "1155x866"
    scene_figure(root, figure_size, os.path.join(os.path.dirname(target) or ".", "inpaint_builtin_scene.png"),
                 [r for r in report["rows"] if r["size"] == figure_size])


def scene_figure(root, size, target, rows):
    """Input with checkered holes | two-sided sweep | Laplace, from the bench's NPY files."""
    files = [os.path.join(root, "inpaint", f"{size}_{k}.npy") for k in ("image", "mask", "sweep", "laplace")]
    if not all(os.path.exists(f) for f in files):
        return
    image, mask, sweep, laplace = (np.load(f) for f in files)
    h, w = mask.shape
    yy, xx = np.mgrid[0:h, 0:w]
    checker = np.where(((yy // 8 + xx // 8) % 2)[..., None] == 0, 0.8, 0.55)
    shown = np.where(mask[..., None] != 0, checker, image)
    best = [r for r in rows if r["method"] == "sweep" and r["weight"] == "two-sided" and r["spacing"] == 1
            and not r.get("interleave")]
    best = max(best, key=lambda r: r["directions"]) if best else None
    label = f'two-sided sweep, {best["directions"]} directions (RMSE {best["rmse"]:.4f})' if best else "sweep"
    fig, axes = plt.subplots(1, 3, figsize=(15, 15 * h / w / 3 + 0.6))
    for ax, img, title in zip(axes, (shown, sweep, laplace),
                              (f"built-in scene {size}, unknown pixels checkered", label, "exact Laplace solution")):
        ax.imshow(np.clip(img, 0, 1))
        ax.set_title(title, fontsize=10)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(target, dpi=90)
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
