"""A study's table: per job and per painting the luminance, the illuminance on the painting, its
contrast, the visitor's adaptation and vision, and CIEDE2000 against the baseline hypothesis.

CIEDE2000 compares what a visitor adapted to the *baseline* would see in the two renders (one
common adaptation, as on the comparison sheet), so that it measures the light and not the
visitor's adaptation to it; it is computed from the renders as they are, not denoised
(CIE 2001 colour difference via :func:`lightsim.validate.metrics.delta_e2000_map`; 1 is about
a just-noticeable difference). Rows with ``painting`` ``(view)`` summarise the whole image.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

__all__ = ["COLUMNS", "study_rows", "write_table"]

COLUMNS = {
    "job": "job",
    "painting": "painting (or the whole view)",
    "luminance_mean_cd_m2": "mean luminance (cd/m²)",
    "contrast_p95_p05": "contrast: 95th / 5th percentile of luminance",
    "illuminance_mean_lx": "mean illuminance on the painting (lx)",
    "adaptation_cd_m2": "visitor's adapting luminance (cd/m²)",
    "vision": "vision (photopic, mesopic or scotopic)",
    "mesopic_m": "CIE 191 mesopic coefficient m (1 photopic, 0 scotopic)",
    "baseline": "baseline job",
    "de2000_mean": "mean CIEDE2000 against the baseline",
    "de2000_p95": "95th-percentile CIEDE2000 against the baseline",
    "flicker_lux_min": "least illuminance on the painting as the flames flicker (lx)",
    "flicker_lux_max": "most illuminance on the painting as the flames flicker (lx)",
}
"""Column: what it means (the page's headings). Each axis of the study adds a column."""


def _de_map(job, base) -> np.ndarray:
    from lightsim.compare.sheet import _rgb
    from lightsim.perception.models import estimate_adaptation, perceive
    from lightsim.validate.metrics import delta_e2000_map

    common = estimate_adaptation(base.xyz, base.scotopic, white_xy=base.white_xy)
    seen = [perceive(h.xyz, h.scotopic, "auto", common, h.cones)[0] for h in (job, base)]
    return delta_e2000_map(_rgb(seen[0]), _rgb(seen[1]), 1.0)


def _row(job_id, values, painting, mask, h, record, base_id, de) -> dict:
    y = h.xyz[..., 1][mask]
    p05, p95 = np.percentile(y, [5, 95])
    lux = h.painting_lux[mask] if h.painting_lux is not None and painting != "(view)" else None
    return {"job": job_id, **values, "painting": painting,
            "luminance_mean_cd_m2": float(y.mean()),
            "contrast_p95_p05": float(p95 / max(p05, 1e-12)),
            "illuminance_mean_lx": float(lux.mean()) if lux is not None else None,
            "adaptation_cd_m2": record.get("adaptation_cd_m2"), "vision": record.get("vision"),
            "mesopic_m": record.get("mesopic_m"),
            "baseline": base_id,
            "de2000_mean": float(de[mask].mean()) if de is not None else None,
            "de2000_p95": float(np.percentile(de[mask], 95)) if de is not None else None,
            **_flicker_range(record, painting)}


def _flicker_range(record: dict, painting: str) -> dict:
    """Least and most lux on ``painting`` over the job's flicker frames (None without)."""
    values = [row.get(painting) for row in record.get("flicker", {}).get("lux", [])]
    values = [v for v in values if v is not None]
    return {"flicker_lux_min": min(values) if values else None,
            "flicker_lux_max": max(values) if values else None}


def study_rows(study, out: Path, records: dict, de_pngs: Path | None = None) -> list[dict]:
    """Rows of the finished jobs (``records``: job id -> its ``job.json``); with ``de_pngs``,
    each job's CIEDE2000 map against its baseline is saved there as ``ID.png``."""
    from lightsim.compare.sheet import load_hypothesis

    axes = list(study.axes)
    loaded: dict = {}

    def hypothesis(job):
        if job.id not in loaded:
            folder = out / "jobs" / job.id
            loaded[job.id] = load_hypothesis(folder / records[job.id]["outputs"]["exr"], job.id)
        return loaded[job.id]

    rows = []
    for job in study.jobs:
        if job.id not in records:
            continue
        h = hypothesis(job)
        base = study.baseline_of(job)
        de = None
        if base is not None and base.id in records:
            de = _de_map(h, hypothesis(base))
            if de_pngs is not None:
                _save_de_png(de, de_pngs / f"{job.id}.png")
        values = {axis: job.values.get(axis) for axis in axes}
        record = records[job.id]
        base_id = base.id if de is not None else None
        rows.append(_row(job.id, values, "(view)", np.ones(h.xyz.shape[:2], bool), h, record,
                         base_id, de))
        if h.painting_id is not None:
            names = {p["id"]: p.get("title", p["prim"]) for p in h.record.get("paintings", [])}
            for number in sorted(int(v) for v in np.unique(h.painting_id) if v > 0):
                rows.append(_row(job.id, values, names.get(number, f"painting {number}"),
                                 h.painting_id == number, h, record, base_id, de))
    return rows


def _save_de_png(de: np.ndarray, path: Path) -> None:
    import matplotlib

    from lightsim.atomic import atomic_path

    path.parent.mkdir(parents=True, exist_ok=True)
    rgba = matplotlib.colormaps["magma"](np.clip(de / 20.0, 0, 1))
    from PIL import Image

    with atomic_path(path, suffix=".png") as tmp:
        Image.fromarray((rgba[..., :3] * 255).astype(np.uint8)).save(tmp, format="PNG")


def write_table(rows: list[dict], csv_path: Path, parquet_path: Path) -> None:
    """The rows as CSV and as Parquet (pyarrow), each written atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from lightsim.atomic import atomic_path, write_text_atomic

    columns = list(rows[0]) if rows else list(COLUMNS)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns)
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(csv_path, buffer.getvalue())
    table = pa.Table.from_pylist(rows) if rows else pa.table({c: [] for c in columns})
    with atomic_path(parquet_path, suffix=".parquet") as tmp:
        pq.write_table(table, tmp)
