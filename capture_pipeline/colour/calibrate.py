"""``lightsim capture colour calibrate``: a chart capture to ``profile.json`` and a report.

The report states each model's CIEDE2000 statistics and leave-one-out mean, the chosen model,
per-patch reference and corrected Lab, and a verdict against heritage-imaging tolerances (as
quoted in the project's notes; check the current documents before relying on them):

* FADGI 4-star (paintings): mean CIEDE2000 <= 2.0 and 90th percentile <= 4.0;
* Metamorfoze "Full": mean <= 3 and max <= 7, in CIEDE2000 with S_L = 1 (lightness errors
  unweighted, ``ciede2000.delta_E_CIE2000(..., unit_lightness_weight=True)``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["TOLERANCES", "calibrate_chart", "read_frames"]

TOLERANCES = {
    "FADGI 4-star": {"metric": "CIEDE2000", "mean": 2.0, "p90": 4.0},
    "Metamorfoze Full": {"metric": "CIEDE2000 with S_L = 1", "mean": 3.0, "max": 7.0},
}
"""Guideline -> the metric it uses and its limits on the chart's patches."""


def _verdicts(patches: list) -> dict:
    from capture_pipeline.colour.ciede2000 import delta_E_CIE2000

    reference = np.array([p["reference_lab"] for p in patches])
    corrected = np.array([p["corrected_lab"] for p in patches])
    verdicts = {}
    for name, limits in TOLERANCES.items():
        errors = delta_E_CIE2000(reference, corrected,
                                 unit_lightness_weight="S_L = 1" in limits["metric"])
        stats = {"mean": float(errors.mean()), "p90": float(np.percentile(errors, 90)),
                 "max": float(errors.max())}
        verdicts[name] = {"tolerances": limits, "measured": stats,
                          "pass": all(stats[key] <= value for key, value in limits.items()
                                      if key != "metric")}
    return verdicts


def _report_png(path: Path, report: dict) -> None:
    import colour
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lightsim.atomic import atomic_path

    patches = report["patches"]
    fig, (swatches, bars) = plt.subplots(2, 1, figsize=(9, 6), dpi=100,
                                         gridspec_kw={"height_ratios": [1.2, 1]})
    for p in patches:
        row, column = divmod(p["index"], 6)
        for half, key in ((0, "reference_lab"), (0.5, "corrected_lab")):
            xyz = colour.Lab_to_XYZ(p[key], [0.3457, 0.3585])
            rgb = np.clip(colour.XYZ_to_sRGB(xyz, [0.3457, 0.3585]), 0, 1)
            swatches.add_patch(plt.Rectangle((column + half * 0.9, -row), 0.45, 0.9, color=rgb))
    swatches.set_xlim(0, 6)
    swatches.set_ylim(-3.1, 1)
    swatches.set_axis_off()
    swatches.set_title("reference (left half) and corrected (right half)", fontsize=9)
    bars.bar([p["index"] + 1 for p in patches], [p["delta_e2000"] for p in patches], color="0.3")
    bars.set_xlabel("patch")
    bars.set_ylabel("CIEDE2000")
    bars.set_title(f"{report['chosen']}", fontsize=9)
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def read_frames(dark, flat, resolution: str = "half", transfer=None) -> list:
    """[dark, flat] images read like the captures (None where not given)."""
    from capture_pipeline.colour.images import read_linear

    return [None if path is None else read_linear(path, resolution, transfer)[0]
            for path in (dark, flat)]


def calibrate_chart(image_path, profile_path, report_dir, corners=None, reference=None,
                    dark=None, flat=None, transfer=None, force: bool = False) -> dict:
    """Fit and write the profile; returns the report (also ``report_dir/report.json``).

    The profile and the report are output sets (:class:`lightsim.output.OutputSet`): existing
    ones are replaced only with ``force``, and nothing is written when the fit fails.

    ``corners`` (4, 2) in the half-resolution image's pixels, or None to detect the chart;
    ``reference`` a CGATS/CSV path or a (24, 3) XYZ array (default: BabelColor Average spectra
    under D50); ``dark``/``flat`` frame paths; ``transfer`` overrides a TIFF/PNG's curve.
    """
    from capture_pipeline.colour.chart import sample_chart
    from capture_pipeline.colour.characterisation import fit_profile
    from capture_pipeline.colour.detection import detect_chart
    from capture_pipeline.colour.images import dark_flat, read_camera_model, read_linear
    from capture_pipeline.colour.reference import read_reference
    from capture_pipeline.colour.simulation import reference_xyz
    from lightsim.atomic import write_text_atomic
    from lightsim.output import OutputSet

    profile_output = OutputSet.for_files([profile_path], force)
    report_output = OutputSet(report_dir, ["report.json", "report.png"], force, "--report")
    image, saturated, info = read_linear(image_path, "half", transfer)
    dark_frame, flat_frame = read_frames(dark, flat, "half", transfer)
    image = dark_flat(image, dark_frame, flat_frame, (image_path, dark, flat))
    detected = corners is None
    if detected:
        corners = detect_chart(image, str(image_path))
    values, flags = sample_chart(image, corners, saturated)
    if flags.any():
        raise ValueError(f"{image_path}: patches {list(np.nonzero(flags)[0] + 1)} are saturated;"
                         " expose less and shoot the chart again")
    if reference is None:
        target, reference_name = reference_xyz(), "BabelColor Average spectra under D50"
    elif isinstance(reference, (str, Path)):
        target, reference_name = read_reference(reference), str(reference)
    else:
        target, reference_name = np.asarray(reference, dtype=np.float64), "given values"
    profile, report = fit_profile(values, target)
    camera = read_camera_model(image_path)
    profile.update({"camera_image": str(image_path), "camera": camera,
                    "image_size": list(image.shape[1::-1]), "input": info,
                    "dark": str(dark) if dark else None, "flat": str(flat) if flat else None})
    report.update({"image": str(image_path), "camera": camera, "input": info,
                   "corners": np.asarray(corners).tolist(),
                   "corners_from": "detected (OpenCV mcc)" if detected else "--chart-corners",
                   "reference": reference_name, "verdicts": _verdicts(report["patches"])})
    with profile_output as stage:
        write_text_atomic(stage / Path(profile_path).name, json.dumps(profile, indent=2) + "\n")
        with report_output as report_stage:
            write_text_atomic(report_stage / "report.json", json.dumps(report, indent=2) + "\n")
            _report_png(report_stage / "report.png", report)
    return report
