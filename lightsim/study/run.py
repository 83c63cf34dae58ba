"""Running a study on dask.distributed: a ``LocalCluster`` sized to the machine by default, or a
running scheduler (``tcp://HOST:8786``).

The client writes every job's layer, computes its digest and submits only the jobs that are not
finished with that digest (:func:`lightsim.study.jobs.finished`); workers render and write each
job's outputs atomically into its own folder, ``job.json`` last. A worker that dies mid-job
loses nothing but that job's pass in progress: the scheduler hands the job to another worker,
which resumes from the render's checkpoint. A job with bad input is reported with its error
and the others finish. When all have run, the client writes the table (CSV, Parquet), the
comparison sheets (one per camera, and per date and hour when a camera has more than
``SHEET_MAX`` jobs) and the page (``index.html``).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from pathlib import Path

from lightsim.errors import InputError

__all__ = ["SHEET_MAX", "cluster_size", "plan_jobs", "run_study"]

LOGGER = logging.getLogger(__name__)

SHEET_MAX = 6
"""Most renders on one comparison sheet."""

RENDER_MEMORY_GB = 1.5
"""Memory one render worker is given room for when sizing a local cluster (a 640 px render of
the camerino peaks near 0.6 GB; the margin covers the denoiser and larger images)."""


def cluster_size(workers: int | None = None) -> tuple[int, int]:
    """(workers, render threads per worker) of a local cluster: one worker per core unless
    memory allows fewer (``RENDER_MEMORY_GB`` each), all cores shared among them."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    memory_gb = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    n = workers or max(1, min(cores, int(memory_gb // RENDER_MEMORY_GB)))
    return n, max(1, cores // n)


def _refused(scheduler: str) -> None:
    """Raise OSError at once where nothing listens at a ``tcp://HOST:PORT`` address (the
    client would retry for its whole timeout); other schemes are left to the client."""
    import socket
    from urllib.parse import urlsplit

    address = urlsplit(scheduler)
    if address.scheme == "tcp" and address.hostname and address.port:
        socket.create_connection((address.hostname, address.port), timeout=10).close()


def _client(scheduler: str | None, workers: int | None):
    from distributed import Client, LocalCluster

    for name in ("distributed", "bokeh", "tornado"):
        logging.getLogger(name).setLevel(logging.ERROR)
    if scheduler:
        try:
            _refused(scheduler)
            return Client(scheduler, timeout="10s"), None, None
        except (OSError, TimeoutError, ValueError) as error:
            raise InputError(f"cannot reach the Dask scheduler ({error}); start one with "
                             "`dask scheduler` and workers with `dask worker ADDRESS`, or "
                             "leave out --scheduler to run on this machine",
                             parameter=f"--scheduler {scheduler}") from None
    n, threads = cluster_size(workers)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster, threads


class _Progress:
    """Jobs done of the study: a bar on a terminal, a line per job elsewhere."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.enabled = total, 0, enabled
        self.tty = enabled and sys.stderr.isatty()
        self._bar = None

    def __enter__(self):
        if self.tty:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeElapsedColumn, TimeRemainingColumn)

            self._bar = Progress(TextColumn("study"), BarColumn(), MofNCompleteColumn(),
                                 TimeElapsedColumn(), TimeRemainingColumn())
            self._bar.__enter__()
            self._task = self._bar.add_task("jobs", total=self.total)
        return self

    def job_done(self, record: dict):
        self.done += 1
        warnings = len(record.get("warnings", []))
        text = (f"{record['id']}: {record['status']}"
                + (f" ({record['error']})" if record.get("error") else
                   f" in {record.get('seconds', 0):.1f} s")
                + (f", {warnings} warning(s) in its job.json" if warnings else ""))
        if self._bar is not None:
            self._bar.update(self._task, completed=self.done)
            self._bar.console.print(text)
        elif self.enabled:
            print(f"[{self.done}/{self.total}] {text}", file=sys.stderr, flush=True)

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.__exit__(*exc)
        return False


def _settings(study) -> dict:
    from lightsim.render import RenderSettings

    fields = RenderSettings.__dataclass_fields__
    mapped = {"time_budget": "time_budget_s"}
    settings = {mapped.get(k, k): v for k, v in study.render.items()}
    return {k: v for k, v in settings.items() if k in fields}


def plan_jobs(study, out_dir, force: bool = False) -> tuple[list, dict]:
    """(tasks to render, records of the jobs finished with their current digest) of ``study``
    in ``out_dir``: each job's layer written, its digest computed and compared with its
    ``job.json`` (:func:`lightsim.study.jobs.finished`), a stale ``job.json`` removed;
    ``force`` renders every job."""
    from lightsim.study.jobs import finished, job_digest, write_job_layer

    settings = _settings(study)
    tasks, records = [], {}
    for job in study.jobs:
        folder = Path(out_dir) / "jobs" / job.id
        layer = write_job_layer(job, study.scene, folder)
        digest = job_digest(layer, job, {**settings, "time": study.time})
        done = None if force else finished(folder, digest)
        if done is not None:
            records[job.id] = done
            continue
        (folder / "job.json").unlink(missing_ok=True)
        tasks.append({"id": job.id, "folder": str(folder), "layer": str(layer),
                      "variants": job.variants, "camera": job.camera, "settings": settings,
                      "digest": digest, "values": job.values, "time": study.time})
    return tasks, records


def run_study(study, out_dir, scheduler: str | None = None, workers: int | None = None,
              force: bool = False, progress: bool = True) -> dict:
    """Run every unfinished job of ``study``, then write its table, sheets and page.

    Parameters
    ----------
    study : lightsim.study.spec.Study
    out_dir : path-like
        The study's folder; ``jobs/ID/`` holds each job. Rerunning resumes.
    scheduler : str, optional
        Address of a running Dask scheduler; a ``LocalCluster`` by default.
    workers : int, optional
        Workers of the local cluster (default :func:`cluster_size`).
    force : bool
        Render every job again.

    Returns
    -------
    dict
        The study's record (``study.json``): jobs run, skipped and failed, their records, the
        dashboard address and the seconds taken.
    """
    from distributed import as_completed

    from lightsim.output import OutputSet
    from lightsim.study.jobs import run_job

    out = Path(out_dir)
    products = ["table.csv", "table.parquet", "index.html", "study.json"]
    t0 = time.perf_counter()
    with OutputSet(out, products, force=True) as stage:
        tasks, records = plan_jobs(study, out, force)
        skipped = len(records)
        dashboard = None
        if tasks:
            client, cluster, threads = _client(scheduler, workers)
            try:
                dashboard = client.dashboard_link
                if progress:
                    print(f"{len(tasks)} jobs to render ({skipped} finished already); Dask "
                          f"dashboard: {dashboard}", file=sys.stderr, flush=True)
                futures = [client.submit(run_job, {**task, "threads": threads},
                                         key=f"lightsim-{task['id']}-{task['digest'][:12]}",
                                         pure=False) for task in tasks]
                by_key = {f.key: task for f, task in zip(futures, tasks)}
                with _Progress(len(tasks), progress) as bar:
                    for future in as_completed(futures):
                        try:
                            record = future.result()
                        except Exception as error:    # a worker lost too often, a bug
                            task = by_key[future.key]
                            record = {"id": task["id"], "values": task["values"],
                                      "status": "failed",
                                      "error": f"{type(error).__name__}: {error}"}
                        records[record["id"]] = record
                        bar.job_done(record)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
        result = _summarise(study, out, stage, records, skipped, len(tasks), dashboard,
                            time.perf_counter() - t0)
    return result


def _summarise(study, out, stage, records, skipped, ran, dashboard, seconds) -> dict:
    from lightsim.atomic import write_text_atomic
    from lightsim.study.page import write_study_page, write_study_sheets
    from lightsim.study.table import study_rows, write_table

    ok = {k: r for k, r in records.items() if r.get("status") == "ok"}
    failed = {k: r for k, r in records.items() if r.get("status") != "ok"}
    rows = study_rows(study, out, ok, de_pngs=out / "de2000")
    write_table(rows, stage / "table.csv", stage / "table.parquet")
    sheets = write_study_sheets(study, out, ok)
    summary = {"study": str(study.path), "scene": str(study.scene), "axes": study.axes,
               "time": study.time,
               "baseline": study.baseline, "render": study.render,
               "jobs": len(study.jobs), "ran": ran, "skipped": skipped,
               "failed": sorted(failed), "records": records, "sheets": sheets,
               "dashboard": dashboard, "seconds": round(seconds, 1)}
    write_study_page(stage / "index.html", study, out, ok, rows, sheets, failed)
    write_text_atomic(stage / "study.json", json.dumps(summary, indent=2, default=str) + "\n")
    return summary
