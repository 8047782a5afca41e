#!/usr/bin/env python3
"""Peers of the inpainting bench, run on the inputs `cargo bench --bench inpaint` writes.

For every `SIZE_image.npy` / `SIZE_mask.npy` / `SIZE_laplace.npy` in target/bench/inpaint/:
OpenCV's Telea and Navier-Stokes inpainting (8-bit RGB, as cv2.inpaint needs, radius 3 and
9) and pyamg's smoothed-aggregation solver (conjugate gradients) on the same 5-point Laplace
system the Rust reference solves (known pixels fixed, zero gradient at the image border,
relative residual 1e-6). Each is timed (wall, median of --runs) and scored by RMSE and max
error over the unknown pixels against the Rust Laplace solution; pyamg's own error against it
checks the reference. Writes target/bench/inpaint_peers.json.

Usage: python3 scripts/inpaint_peers.py [target/bench] [--runs 3]
Needs numpy, scipy, pyamg, opencv-python-headless in a venv (bench helpers, not crate
dependencies): python3 -m venv /tmp/v && /tmp/v/bin/pip install numpy scipy pyamg opencv-python-headless
"""
import argparse
import glob
import json
import os
import time

import cv2
import numpy as np
import pyamg
import scipy.sparse as sp


def errors(result, reference, unknown):
    d = (result.astype(np.float64) - reference.astype(np.float64))[unknown]
    return float(np.sqrt(np.mean(d * d))), float(np.abs(d).max())


def timed(runs, f):
    times, out = [], None
    for _ in range(runs):
        start = time.perf_counter()
        out = f()
        times.append((time.perf_counter() - start) * 1e3)
    return float(np.median(times)), out


def laplace_system(unknown):
    """The 5-point system on the unknown pixels: A (CSR) and, per known neighbour, the
    (row, pixel) pairs whose values form the right-hand side."""
    h, w = unknown.shape
    index = -np.ones((h, w), dtype=np.int64)
    ys, xs = np.nonzero(unknown)
    index[ys, xs] = np.arange(len(ys))
    rows, cols, vals, rhs_rows, rhs_pixels = [], [], [], [], []
    diag = np.zeros(len(ys))
    for dy, dx in ((0, -1), (0, 1), (-1, 0), (1, 0)):
        ny, nx = ys + dy, xs + dx
        inside = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
        diag += inside
        r, ny, nx = np.nonzero(inside)[0], ny[inside], nx[inside]
        j = index[ny, nx]
        free = j >= 0
        rows.append(r[free])
        cols.append(j[free])
        vals.append(-np.ones(free.sum()))
        rhs_rows.append(r[~free])
        rhs_pixels.append(ny[~free] * w + nx[~free])
    n = len(ys)
    a = sp.csr_matrix(
        (np.concatenate(vals + [diag]), (np.concatenate(rows + [np.arange(n)]), np.concatenate(cols + [np.arange(n)]))),
        shape=(n, n),
    )
    return a, np.concatenate(rhs_rows), np.concatenate(rhs_pixels), (ys, xs)


def pyamg_solve(image, unknown):
    a, rhs_rows, rhs_pixels, (ys, xs) = laplace_system(unknown)
    ml = pyamg.smoothed_aggregation_solver(a)
    out = image.astype(np.float64).copy()
    flat = image.reshape(-1, image.shape[2]).astype(np.float64)
    for c in range(image.shape[2]):
        b = np.bincount(rhs_rows, weights=flat[rhs_pixels, c], minlength=a.shape[0])
        x = ml.solve(b, tol=1e-6, accel="cg", maxiter=500)
        out[ys, xs, c] = x
    return out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("root", nargs="?", default="target/bench")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    rows = []
    for image_path in sorted(glob.glob(os.path.join(args.root, "inpaint", "*_image.npy"))):
        size = os.path.basename(image_path)[: -len("_image.npy")]
        image = np.load(image_path)
        unknown = np.load(image_path.replace("_image", "_mask")) != 0
        reference = np.load(image_path.replace("_image", "_laplace"))
        image8 = np.clip(np.rint(image * 255), 0, 255).astype(np.uint8)
        mask8 = unknown.astype(np.uint8) * 255
        for name, flag in (("opencv-telea", cv2.INPAINT_TELEA), ("opencv-ns", cv2.INPAINT_NS)):
            for radius in (3, 9):
                ms, out = timed(args.runs, lambda: cv2.inpaint(image8, mask8, radius, flag))
                rmse, worst = errors(out.astype(np.float64) / 255.0, reference, unknown)
                rows.append({"size": size, "method": name, "radius": radius, "wall_ms": ms, "rmse": rmse, "max_error": worst})
                print(f"{size:<9} {name:<13} r={radius:<2} {ms:>10.1f} ms  RMSE {rmse:.5f}  max {worst:.5f}")
        ms, out = timed(args.runs, lambda: pyamg_solve(image, unknown))
        rmse, worst = errors(out, reference, unknown)
        rows.append({"size": size, "method": "pyamg-laplace", "wall_ms": ms, "rmse": rmse, "max_error": worst})
        print(f"{size:<9} {'pyamg-laplace':<13}      {ms:>10.1f} ms  RMSE {rmse:.2e} (vs the Rust Laplace solution)")
    report = {
        "opencv": cv2.__version__,
        "pyamg": pyamg.__version__,
        "threads": cv2.getNumThreads(),
        "reference": "the Rust Laplace solution written by the bench",
        "rows": rows,
    }
    path = os.path.join(args.root, "inpaint_peers.json")
    with open(path, "w") as f:
        json.dump(report, f, indent=2)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
