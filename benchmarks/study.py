"""A study on 1 and on 2 local Dask workers, and the scheduler's overhead per job.

The study: the camerino's room view under its eight lighting variants at 160x107, 32 spp
(``lightsim study``, each run into a fresh folder so nothing is skipped). With 1 worker the
renders get both cores (drjit's threads); with 2, one core each. Reported: wall seconds of the
whole study (cluster start, the renders, table, sheets and page), its ratio, the mean seconds a
job took on its worker, and the scheduler's overhead per job: the round trip of 200 empty
tasks through ``Client.submit`` / ``as_completed`` on the same kind of cluster.

Run: ``.venv/bin/python benchmarks/study.py [--spp 32] [--resolution 160x107]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIGHTINGS = ["day", "day_morning", "day_noon", "day_overcast", "museum_led", "night_candles",
             "night_oil_lamps", "night_torches"]


def _noop(x):
    return x


def scheduler_overhead(workers: int, tasks: int = 200) -> float:
    """Seconds per empty task, submitted and gathered one by one as a study does."""
    from distributed import Client, LocalCluster, as_completed

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        client.gather([client.submit(_noop, -1 - k, pure=False) for k in range(workers)])
        t0 = time.perf_counter()
        futures = [client.submit(_noop, k, pure=False) for k in range(tasks)]
        for future in as_completed(futures):
            future.result()
        return (time.perf_counter() - t0) / tasks


def study(folder: Path, workers: int, spp: int, resolution: str) -> dict:
    path = folder / "study.yaml"
    path.write_text(f"scene: {ROOT / 'scenes' / 'camerino.usda'}\naxes:\n"
                    f"  lighting: [{', '.join(LIGHTINGS)}]\n"
                    "  camera: [/Camerino/Cameras/Room]\n"
                    f"render: {{resolution: {resolution}, spp: {spp}, pass_spp: {spp}}}\n")
    out = folder / f"out{workers}"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "lightsim.cli", "study", str(path), "--out",
                    str(out), "--workers", str(workers)], check=True, capture_output=True)
    wall = time.perf_counter() - t0
    summary = json.loads((out / "study.json").read_text())
    seconds = [r["seconds"] for r in summary["records"].values()]
    return {"wall_s": wall, "job_s": sum(seconds) / len(seconds), "jobs": len(seconds)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--resolution", default="160x107")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = {n: study(Path(tmp), n, args.spp, args.resolution) for n in (1, 2)}
    overhead = {n: scheduler_overhead(n) for n in (1, 2)}
    print(f"{len(LIGHTINGS)} jobs, {args.resolution}, {args.spp} spp")
    print("workers | study wall s | mean job s on its worker | scheduler overhead per job")
    for n, row in rows.items():
        print(f"{n} | {row['wall_s']:.1f} | {row['job_s']:.1f} | {1000 * overhead[n]:.1f} ms")
    print(f"1 worker / 2 workers wall time: {rows[1]['wall_s'] / rows[2]['wall_s']:.2f}x; peak "
          f"RSS of this process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"
          " MiB")


if __name__ == "__main__":
    main()
