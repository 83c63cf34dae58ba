"""Benchmark: aligning (relief phase correlation, then point-to-plane ICP) a painting mesh of
about a million points against a photogrammetry mesh of it in its frame
(capture_pipeline.align), from a start 5 deg and 20 mm off with the scale unknown; seconds (k-d
tree, iterations), error against the true pose and peak RSS, in a child process.

    .venv/bin/python benchmarks/align.py [--size-mm 500x375] [--pitch-mm 0.43] [--sample 60000]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = r"""
import json, resource, sys, time
import numpy as np
import trimesh
from capture_pipeline.align import (align_painting, apply_similarity, rotation_matrix,
                                    similarity_matrix)
from capture_pipeline.synthetic import framed_painting
width, height, pitch, sample = (float(v) for v in sys.argv[1:5])
scene = framed_painting(width, height, pitch, scan_pitch_mm=pitch * 1.2)
axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
truth = similarity_matrix(rotation_matrix(np.radians(30) * axis), [120.0, -40.0, 310.0], 1.004)
source = scene["painting"].vertices / 1.004
target = apply_similarity(truth, scene["scan"].vertices / 1.004) * 1.0
normals = trimesh.Trimesh(target, scene["scan"].faces, process=False).vertex_normals
source_normals = trimesh.Trimesh(source, scene["painting"].faces, process=False).vertex_normals
turn = rotation_matrix(np.radians(5) * np.array([0.6, -0.48, 0.64]))
centre = apply_similarity(truth, source).mean(axis=0)
start = truth.copy()
start[:3, :3] = turn @ truth[:3, :3] / 1.004
start[:3, 3] = turn @ (truth[:3, 3] - centre) + centre + [12.0, -16.0, 0.0]
t0 = time.perf_counter()
found = align_painting(source, target, normals, start, estimate_scale=True,
                       source_normals=source_normals, sample=int(sample))
result = found["result"]
seconds = time.perf_counter() - t0
error = apply_similarity(result.matrix, source) - apply_similarity(truth, source)
print(json.dumps({"points": len(source), "scan_points": len(target), "seconds": seconds,
                  "relief_used": found["relief_used"], "iterations": result.iterations,
                  "error_mm": float(np.sqrt(np.mean(np.sum(error ** 2, axis=1)))),
                  "rms_mm": result.rms_mm, "scale": result.scale,
                  "peak_rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size-mm", default="500x375")
    parser.add_argument("--pitch-mm", type=float, default=0.43)
    parser.add_argument("--sample", type=int, default=60000)
    args = parser.parse_args()
    width, height = args.size_mm.split("x")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    result = subprocess.run([sys.executable, "-c", _CHILD, width, height, str(args.pitch_mm),
                             str(args.sample)], capture_output=True, text=True, env=env,
                            check=True)
    r = json.loads(result.stdout.strip().splitlines()[-1])
    print(f"{'points':>9} {'scan':>9} {'sample':>7} {'seconds':>8} {'iterations':>10} "
          f"{'error mm':>9} {'RMS mm':>7} {'scale':>8} {'peak RSS GiB':>13}")
    print(f"{r['points']:>9} {r['scan_points']:>9} {args.sample:>7} {r['seconds']:>8.1f} "
          f"{r['iterations']:>10} {r['error_mm']:>9.4f} {r['rms_mm']:>7.4f} {r['scale']:>8.5f} "
          f"{r['peak_rss_gib']:>13.2f}")


if __name__ == "__main__":
    main()
