"""A study's job on disk: its USD layer, its digest, and the function a Dask worker runs.

Each job lives in ``OUT/jobs/ID/``: ``job.usda`` (a layer that sublayers the study's scene and
carries the job's overrides as ``over`` opinions, which beat the scene's variants), the render's
EXR, PNG and JSON (``lightsim render``'s set, written atomically), the visitor's image
(``visitor.png``, ``lightsim tonemap``'s) and, written last, ``job.json``: the job's digest, its
outcome and its outputs. A job is finished when its ``job.json`` says ``ok`` with the digest its
inputs have now (the layer, every layer and asset the scene uses, the render settings), so a
rerun skips it, and redoes it once any input changed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from pathlib import Path

__all__ = ["JOB_RECORD", "write_job_layer", "job_digest", "finished", "run_job"]

JOB_RECORD = "job.json"


def write_job_layer(job, scene: Path, folder: Path) -> Path:
    """Write ``folder/job.usda`` (only when its text changes) and return its path."""
    from pxr import Sdf

    from lightsim.atomic import write_text_atomic
    from lightsim.usd.stage import layer_over

    layer = layer_over(scene)
    for prim_path, attributes in sorted(job.overrides.items()):
        spec = Sdf.CreatePrimInLayer(layer, prim_path)
        spec.specifier = Sdf.SpecifierOver
        for name, value in sorted(attributes.items()):
            if name.endswith(":file"):      # a luminaire file: an asset path
                Sdf.AttributeSpec(spec, name, Sdf.ValueTypeNames.Asset).default = \
                    Sdf.AssetPath(value)
            else:
                Sdf.AttributeSpec(spec, name, Sdf.ValueTypeNames.String).default = value
    text = layer.ExportToString()
    path = folder / "job.usda"
    folder.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_text() != text:
        write_text_atomic(path, text)
    return path


def job_digest(layer: Path, job, settings: dict) -> str:
    """sha256 of the job's layer, every layer and asset its scene uses, its variants, camera
    and render settings."""
    from lightsim.render import input_digest
    from lightsim.usd.stage import open_stage

    info = open_stage(layer, job.variants)
    return hashlib.sha256(json.dumps(
        [input_digest(layer, info), job.variants, job.camera, settings],
        sort_keys=True, default=str).encode()).hexdigest()


def finished(folder: Path, digest: str) -> dict | None:
    """The job's record when it finished with this digest and its outputs are all there."""
    path = folder / JOB_RECORD
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if record.get("status") != "ok" or record.get("digest") != digest:
        return None
    if not all((folder / name).is_file() for name in record.get("outputs", {}).values()):
        return None
    return record


def _flicker(task: dict, folder: Path) -> dict | None:
    """The job's flicker frames (``folder/flicker/``) when the study has a time axis and the
    job's scene has flames; None otherwise."""
    if not task.get("time"):
        return None
    from lightsim.flicker import flickering_lights, render_flicker
    from lightsim.render import RenderSettings, output_name

    if not flickering_lights(task["layer"], task["variants"], task["camera"])[0]:
        return None
    frames = task["time"]
    summary = render_flicker(task["layer"], folder / "flicker", task["variants"], task["camera"],
                             RenderSettings(**task["settings"]), frames["duration_s"],
                             frames["fps"], frames["seed"], force=True)
    return {**summary, "name": output_name(task["layer"], task["variants"])}


class _Warnings(logging.Handler):
    """The warnings lightsim logs during a job, kept for its record (a study's terminal shows
    one line a job, not every render's)."""

    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def run_job(task: dict) -> dict:
    """Render one job (on a Dask worker): ``task`` has ``id``, ``folder``, ``layer``,
    ``variants``, ``camera``, ``settings`` (RenderSettings fields), ``digest``, ``threads``,
    ``values`` and ``time`` (the study's flicker frames, or None). Returns the job's record; an invalid input is a record with ``status``
    ``failed`` and the error, not an exception, so that the other jobs carry on."""
    import socket

    from lightsim.atomic import write_text_atomic
    from lightsim.errors import InputError
    from lightsim.perception.display import tonemap_exr
    from lightsim.render import RenderSettings, render_scene

    if task.get("threads"):
        import drjit as dr

        dr.set_thread_count(int(task["threads"]))
    folder = Path(task["folder"])
    record = {"id": task["id"], "values": task["values"], "digest": task["digest"],
              "worker": f"{socket.gethostname()}:{os.getpid()}"}
    t0 = time.perf_counter()
    logger, collected = logging.getLogger("lightsim"), _Warnings()
    logger.addHandler(collected)
    propagate, logger.propagate = logger.propagate, False
    try:
        result = render_scene(task["layer"], folder, task["variants"], task["camera"],
                              RenderSettings(**task["settings"]), force=True)
        perception = tonemap_exr(result.exr, folder / "visitor.png", force=True)
        flicker = _flicker(task, folder)
    except InputError as error:
        record.update(status="failed", error=str(error), seconds=time.perf_counter() - t0,
                      warnings=collected.messages)
        write_text_atomic(folder / JOB_RECORD, json.dumps(record, indent=2) + "\n")
        return record
    finally:
        logger.removeHandler(collected)
        logger.propagate = propagate
    record.update(status="ok", seconds=round(time.perf_counter() - t0, 3),
                  outputs={"exr": result.exr.name, "png": result.png.name,
                           "json": result.json.name, "visitor": "visitor.png"},
                  spp=result.record["spp"], noise=result.record["sampling"]["noise"],
                  vision=perception["model"],
                  adaptation_cd_m2=perception["adaptation"]["photopic_cd_m2"],
                  mesopic_m=perception.get("m", {"photopic": 1.0, "scotopic": 0.0}.get(
                      perception["model"])))
    record["warnings"] = collected.messages
    if flicker is not None:
        record["outputs"]["animation"] = f"flicker/{flicker['name']}.webp"
        record["flicker"] = {"frames": flicker["frames"], "fps": flicker["fps"],
                             "renders": flicker["renders"], "lux": flicker["lux"]}
    write_text_atomic(folder / JOB_RECORD, json.dumps(record, indent=2) + "\n")
    return record
