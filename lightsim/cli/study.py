"""``lightsim study``: a sweep of lighting hypotheses rendered on dask.distributed."""

from __future__ import annotations

import sys

from lightsim.cli.arguments import count
from lightsim.errors import EXIT_BAD_INPUT

__all__ = ["add_commands"]


def _study(args) -> int:
    from lightsim.study.run import run_study
    from lightsim.study.spec import load_study

    study = load_study(args.study)
    if args.dry_run:
        for job in study.jobs:
            print(job.id)
        print(f"{len(study.jobs)} jobs", file=sys.stderr)
        return 0
    summary = run_study(study, args.out, scheduler=args.scheduler, workers=args.workers,
                        force=args.force)
    print(f"{args.out}/index.html\n{args.out}/table.csv\n{args.out}/table.parquet")
    print(f"{summary['jobs']} jobs: {summary['ran']} rendered, {summary['skipped']} finished "
          f"before, {len(summary['failed'])} failed; {summary['seconds']:.0f} s")
    for job in summary["failed"]:
        print(f"failed: {job}: {summary['records'][job].get('error')}", file=sys.stderr)
    return EXIT_BAD_INPUT if summary["failed"] else 0


def add_commands(commands) -> None:
    study = commands.add_parser(
        "study", help="render every combination of a study's hypotheses on Dask; resumable")
    study.add_argument("study", help="study file (.yaml): scene, axes, baseline, render")
    study.add_argument("--out", required=True,
                       help="study folder (a rerun skips the jobs finished with the same inputs)")
    study.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running Dask scheduler, e.g. tcp://HOST:8786 (default: a local "
                            "cluster sized to this machine)")
    study.add_argument("--workers", type=count(1), help="workers of the local cluster")
    study.add_argument("--dry-run", action="store_true",
                       help="check the study file and list its jobs; render nothing")
    study.add_argument("--force", action="store_true", help="render every job again")
    study.set_defaults(func=_study)
