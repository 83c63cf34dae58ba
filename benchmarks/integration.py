"""Benchmark: DCT Poisson integration of an 11656 x 8742 map (102 MP), the same fused with a
plane prior, and masked least squares of a 4 MP map; seconds and peak RSS, each in its own
process.

    .venv/bin/python benchmarks/integration.py [--dct-size 11656x8742] [--lsq-size 2048x2048]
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
from capture_pipeline.integration import integrate_gradients
from capture_pipeline.integration.prior_fusion import fit_plane, fuse_with_prior
method, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
y, x = np.mgrid[0:h, 0:w].astype(np.float32)
z = (np.sin(x / 97.0) * np.cos(y / 61.0) * 40 + 1e-4 * (x - w / 2) ** 2).astype(np.float32)
g = np.stack([np.gradient(z, axis=1), np.gradient(z, axis=0)], axis=2).astype(np.float32)
del x, y
mask = None
if method == "least squares":
    yy, xx = np.mgrid[0:h, 0:w]
    mask = (xx - w / 2) ** 2 / (0.45 * w) ** 2 + (yy - h / 2) ** 2 / (0.45 * h) ** 2 < 1
t0 = time.perf_counter()
fused = method.endswith("+ plane prior")
out = integrate_gradients(g, mask, method.removesuffix(" + plane prior"))
if fused:
    del g
    out = fuse_with_prior(out, fit_plane(out), None, 2048.0)
seconds = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
if fused:  # the reference is the same fusion applied to the true surface
    z = fuse_with_prior(z, fit_plane(z), None, 2048.0)
region = np.ones(z.shape, bool) if mask is None else mask
error = (out - z)[region]
rmse = float(np.sqrt(np.mean((error - error.mean()) ** 2)))
print(json.dumps({"method": method, "megapixels": w * h / 1e6, "seconds": seconds,
                  "rmse": rmse, "relief": float(np.ptp(z)),
                  "peak_rss_gib": peak}))
"""


def run(method: str, size: str) -> dict:
    w, h = (int(v) for v in size.split("x"))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    result = subprocess.run([sys.executable, "-c", _CHILD, method, str(w), str(h)],
                            capture_output=True, text=True, env=env, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dct-size", default="11656x8742")
    parser.add_argument("--lsq-size", default="2048x2048")
    args = parser.parse_args()
    print(f"{'method':<28} {'MP':>7} {'seconds':>8} {'peak RSS GiB':>13} {'RMSE':>9} {'relief':>8}")
    for method, size in (("DCT Poisson", args.dct_size),
                         ("DCT Poisson + plane prior", args.dct_size),
                         ("least squares", args.lsq_size)):
        r = run(method, size)
        print(f"{r['method']:<28} {r['megapixels']:>7.1f} {r['seconds']:>8.1f} "
              f"{r['peak_rss_gib']:>13.2f} {r['rmse']:>9.4f} {r['relief']:>8.1f}")


if __name__ == "__main__":
    main()
