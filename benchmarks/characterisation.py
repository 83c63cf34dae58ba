"""Colour characterisation figures for the README: three cameras x two 4000 K LEDs, through a
real DNG (pidng -> rawpy -> the calibrate command's code), the patch-level simulation with noise,
and the noise-free floor of the best model.

    .venv/bin/python benchmarks/characterisation.py
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from capture_pipeline.colour.calibrate import calibrate_chart
from capture_pipeline.colour.characterisation import fit_profile
from capture_pipeline.colour.simulation import (CAMERAS, reference_xyz, simulate_patch_rgb,
                                                write_chart_dng)

ILLUMINANTS = ("LED-B3", "LED-V2")


def _figures(report: dict) -> str:
    chosen = report["delta_e2000"][report["chosen"]]
    return f"{chosen['mean']:.2f} / {chosen['loo_mean']:.2f}"


def main() -> None:
    print("| camera | LED | DNG route: mean / LOO | patches, noisy | noise-free floor | model |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for camera in CAMERAS:
            for illuminant in ILLUMINANTS:
                dng = Path(folder) / "chart.dng"
                corners = write_chart_dng(dng, camera, illuminant)
                via_dng = calibrate_chart(dng, Path(folder) / "p.json", Path(folder) / "r",
                                          corners)
                _, noisy = fit_profile(simulate_patch_rgb(camera, illuminant), reference_xyz())
                _, clean = fit_profile(simulate_patch_rgb(camera, illuminant,
                                                          photons_at_white=1e12, read_noise=0),
                                       reference_xyz())
                print(f"| {camera} | {illuminant} | {_figures(via_dng)} | {_figures(noisy)} | "
                      f"{_figures(clean)} | {via_dng['chosen']} |")


if __name__ == "__main__":
    main()
