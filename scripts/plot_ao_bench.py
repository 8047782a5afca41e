#!/usr/bin/env python3
"""Error-vs-time chart of `cargo bench --bench ao` (target/bench/ao.json) or
`lscli bench ao` (bench-out/ao_bench.json), log time axis.

Usage: python3 scripts/plot_ao_bench.py [target/bench/ao.json] [docs/ao_error_vs_time.png]
Needs matplotlib (e.g. `python3 -m venv v && v/bin/pip install matplotlib`); it is a bench
helper, not a dependency of the crate.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main() -> None:
    source = sys.argv[1] if len(sys.argv) > 1 else "target/bench/ao.json"
    target = sys.argv[2] if len(sys.argv) > 2 else "docs/ao_error_vs_time.png"
    with open(source) as f:
        report = json.load(f)
    sizes = sorted({r["size"] for r in report["rows"]})
    fig, axes = plt.subplots(1, len(sizes), figsize=(6.5 * len(sizes), 7.0), squeeze=False)
    # More series than tab10 has colours: tab20, so that no two lines of a panel share one.
    colours = plt.get_cmap("tab20").colors
    for ax, size in zip(axes[0], sizes):
        rows = [r for r in report["rows"] if r["size"] == size]
        series = {}
        for r in rows:
            if r["method"] == "brute":
                key = "brute-force march"
            elif r.get("samples"):
                key = f'fixed-step (HBAO-style), {r["samples"]} samples'
            else:
                key = f'{r["method"]}, {r["accumulation"]}, spacing {r["spacing"]}'
            if r.get("segment_steps", 0) > 0:
                key += ", ray segments"
            if not r.get("interpolate", True):
                key += ", nearest"
            series.setdefault(key, []).append(r)
        for i, (key, points) in enumerate(sorted(series.items())):
            points.sort(key=lambda r: r["directions"])
            ax.plot([p["gpu_ms"] for p in points], [p["rmse"] for p in points], marker="o", label=key,
                    color=colours[i % len(colours)])
            for p in points:
                ax.annotate(str(p["directions"]), (p["gpu_ms"], p["rmse"]), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("GPU time per frame, ms (log)")
        ax.set_ylabel(f'RMSE vs {report["reference"]}')
        ax.set_title(f'{size} on {report["device"]}')
        ax.grid(True, which="both", alpha=0.3)
        # Below the panel, where it hides no point.
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.suptitle("Ambient obscurance: error vs time (numbers: directions or azimuths)")
    fig.tight_layout()
    fig.savefig(target, dpi=110)
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
