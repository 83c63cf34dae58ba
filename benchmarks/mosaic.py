"""Benchmark: an out-of-core mosaic (capture_pipeline.mosaic.large) of tiles of the reference
stand's size (11656 x 8742 px, 50 % overlap): seconds per tile (conversion, registration on
reduced copies, composition streamed to TIFF, the depth integrated out of core, Deep Zoom)
and peak RSS, the tiles written
first by another process (procedural paint texture and relief, through the map contract).

    .venv/bin/python benchmarks/mosaic.py [--grid 2x2] [--tile-size 11656x8742] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_WRITE = r"""
import sys
import cv2
import numpy as np
from capture_pipeline.maps import write_map
folder, rows, cols, w, h = sys.argv[1], *map(int, sys.argv[2:6])
step_w, step_h = w // 2, h // 2
total_w, total_h = w + (cols - 1) * step_w, h + (rows - 1) * step_h
pitch = 0.043

def octave(seed, cell, top, left):
    lattice = np.random.default_rng(seed).random((total_h // cell + 4, total_w // cell + 4),
                                                 dtype=np.float32)
    inverse = np.float32([[1 / cell, 0, left / cell], [0, 1 / cell, top / cell]])
    return cv2.warpAffine(lattice, inverse, (w, h), flags=cv2.INTER_CUBIC | cv2.WARP_INVERSE_MAP)

for r in range(rows):
    for c in range(cols):
        top, left = r * step_h, c * step_w
        albedo = np.empty((h, w, 3), np.float32)
        for k in range(3):
            noise = sum(octave(10 * k + i, cell, top, left) - 0.5
                        for i, cell in enumerate((4, 16, 64)))
            albedo[..., k] = 0.35 * np.exp(0.8 * noise)
        write_map(f"{folder}/tile_{r}{c}", "albedo", albedo, pitch_mm=pitch)
        del albedo
        height = 0.02 * octave(99, 16, top, left) + 0.1 * octave(98, 64, top, left)
        gy, gx = np.gradient(height)
        normal = np.dstack([-gx / pitch, gy / pitch, np.ones_like(height)])
        del height, gx, gy
        normal /= np.linalg.norm(normal, axis=2, keepdims=True)
        write_map(f"{folder}/tile_{r}{c}", "normal", normal, pitch_mm=pitch)
        del normal
        print(f"tile_{r}{c}", flush=True)
"""

_COMPOSE = r"""
import json, resource, sys, time
from capture_pipeline.mosaic.large import compose_large
folder, rows, cols, w, h = sys.argv[1], *map(int, sys.argv[2:6])
tiles = [f"{folder}/tile_{r}{c}" for r in range(rows) for c in range(cols)]
offsets = [[c * (w // 2), r * (h // 2)] for r in range(rows) for c in range(cols)]
marks = {}
t0 = time.perf_counter()
def progress(k, n, what):
    marks[what] = time.perf_counter() - t0
report = compose_large(tiles, offsets, f"{folder}/mosaic", progress=progress)
print(json.dumps({"marks": marks, "size_px": report["size_px"],
                  "registration_rms_px": report["registration_rms_px"],
                  "registration_scale": report["registration_scale"],
                  "depth": report["depth"],
                  "peak_rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", default="2x2")
    parser.add_argument("--tile-size", default="11656x8742")
    parser.add_argument("--keep", help="write the tiles and mosaic here and keep them")
    args = parser.parse_args()
    rows, cols = (int(v) for v in args.grid.split("x"))
    w, h = (int(v) for v in args.tile_size.split("x"))
    folder = Path(args.keep or tempfile.mkdtemp(prefix="mosaic-bench-"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    sizes = [str(folder), str(rows), str(cols), str(w), str(h)]
    try:
        if not (folder / f"tile_{rows - 1}{cols - 1}" / "normal.exr").is_file():
            subprocess.run([sys.executable, "-c", _WRITE, *sizes], env=env, check=True)
        result = subprocess.run([sys.executable, "-c", _COMPOSE, *sizes], capture_output=True,
                                text=True, env=env, check=True)
        r = json.loads(result.stdout.strip().splitlines()[-1])
    finally:
        if not args.keep:
            shutil.rmtree(folder, ignore_errors=True)
    n = rows * cols
    marks = r["marks"]
    converted = marks[f"tile {n - 1} converted"]
    registered = marks["registered"] - converted
    composed = marks["normals written"] - marks["registered"]
    depth = marks["depth integrated"] - marks["normals written"]
    pyramids = marks["done"] - marks["depth integrated"]
    print(f"{n} tiles of {w} x {h} px -> {r['size_px'][0]} x {r['size_px'][1]} px "
          f"({r['size_px'][0] * r['size_px'][1] / 1e6:.0f} MP), registered at 1/"
          f"{r['registration_scale']:.2f} (RMS {r['registration_rms_px']:.2f} full-size px)")
    print(f"depth: reduced {r['depth']['coarse_factor']}x for the coarse level, "
          f"{r['depth']['blocks']} blocks of {r['depth']['block_px']} px, margin "
          f"{r['depth']['margin_px']} px")
    print(f"{'per tile, s':<14} {'convert':>8} {'register':>9} {'compose':>8} {'depth':>6} "
          f"{'deep zoom':>10} {'total':>7} {'peak RSS GiB':>13}")
    print(f"{'':<14} {converted / n:>8.1f} {registered / n:>9.1f} {composed / n:>8.1f} "
          f"{depth / n:>6.1f} {pyramids / n:>10.1f} {marks['done'] / n:>7.1f} "
          f"{r['peak_rss_gib']:>13.2f}")


if __name__ == "__main__":
    main()
