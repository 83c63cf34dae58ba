"""Flicker over time (``lightsim flicker``): two candles over a painting, the lux on it frame by
frame against the closed form of two point sources, ``E = sum_k s_k(t) I_k h_k / r_k^3``, with
the abacus's seeded flicker series; a frame against a render of the scene with the flames at
that frame's intensities (linearity); the animation and the frames as files."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CANDLES = {"/World/CandleA": (-0.2, 0.5, 0.0), "/World/CandleB": (0.3, 0.8, 0.1)}
PIXELS = 48


def _stage(folder: Path, flames: bool = True) -> Path:
    """A horizontal canvas (1 m square, a painting) seen from above, two beeswax candles."""
    from pxr import Sdf, UsdGeom, UsdLux

    from tests.usd_builders import look_down_camera, new_stage, plane, preview_material

    stage = new_stage(folder / "candles.usda")
    painting = UsdGeom.Xform.Define(stage, "/World/Painting")
    painting.GetPrim().CreateAttribute("lightsim:support", Sdf.ValueTypeNames.String).Set(
        "canvas")
    material, _ = preview_material(stage, "/World/Looks/Paint", diffuse=(0.4, 0.3, 0.2))
    plane(stage, "/World/Painting/Canvas", 0.5, material=material)
    look_down_camera(stage, 2.0, 10.0)        # apertures in tenths of a unit: 1 m wide
    for path, position in CANDLES.items():
        light = UsdLux.SphereLight.Define(stage, path)
        light.CreateRadiusAttr(0.005)
        light.CreateTreatAsPointAttr(True)
        if flames:
            light.GetPrim().CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set(
                "candle/beeswax")
        UsdGeom.XformCommonAPI(light).SetTranslate(position)
    stage.Save()
    return folder / "candles.usda"


def _closed_form_lux(weights) -> float:
    """Mean over the pixel centres of the canvas of sum_k w_k I h_k / r_k^3 (I = 1 cd)."""
    centres = (np.arange(PIXELS) + 0.5) / PIXELS - 0.5
    x, z = np.meshgrid(centres, centres)
    total = np.zeros_like(x)
    for w, (cx, cy, cz) in zip(weights, CANDLES.values()):
        r = np.sqrt((x - cx) ** 2 + cy**2 + (z - cz) ** 2)
        total += w * 1.0 * cy / r**3
    return float(total.mean())


@pytest.fixture(scope="module")
def flicker_run(tmp_path_factory):
    from lightsim.flicker import render_flicker
    from lightsim.render import RenderSettings

    folder = tmp_path_factory.mktemp("flicker")
    scene = _stage(folder)
    summary = render_flicker(scene, folder / "out", settings=RenderSettings(
        spp=16, pass_spp=8, resolution=(PIXELS, PIXELS)), duration_s=1.0, fps=10.0, seed=3)
    return {"scene": scene, "out": folder / "out", "summary": summary}


def test_the_lux_on_the_painting_follows_the_flames_flicker(flicker_run):
    import abacus
    from lightsim.flicker import SERIES_RATE_HZ

    summary = flicker_run["summary"]
    assert summary["frames"] == 10 and summary["renders"] == 2     # one render a flame
    beeswax = abacus.get("candle/beeswax")
    lux = [row["painting"] if "painting" in row else row[next(
        k for k in row if k not in ("frame", "time_s"))] for row in summary["lux"]]
    errors = []
    for f, value in enumerate(lux):
        weights = []
        for rank in range(2):               # the documented seeds: study seed x 1000 + rank
            series = beeswax.flicker(1.0, SERIES_RATE_HZ, seed=3 * 1000 + rank)
            weights.append(series[f * 24:(f + 1) * 24].mean())
        assert weights == pytest.approx(
            [light["relative_intensity"][f] for light in summary["lights"]], rel=1e-9)
        errors.append(value / _closed_form_lux(weights) - 1)
    # measured: -0.03 % in every frame; the lux swings by 1.8 % over the second, so frames
    # that ignored the flicker (or took another seed) would be off by up to 1 %
    assert np.max(np.abs(errors)) < 0.002, np.round(errors, 5)
    swing = np.ptp(lux) / np.mean(lux)
    assert swing > 0.01, swing


def test_a_frame_is_the_render_of_the_flames_at_its_intensities(flicker_run):
    from lightsim.exr import read_vision_exr
    from lightsim.render import RenderSettings, render_channels

    summary = flicker_run["summary"]
    f = int(np.argmax(summary["lights"][0]["relative_intensity"]))
    scales = {light["prim"]: light["relative_intensity"][f] for light in summary["lights"]}
    direct, _ = render_channels(flicker_run["scene"], settings=RenderSettings(
        spp=16, pass_spp=8, resolution=(PIXELS, PIXELS), emitter_scales=scales), vision=True)
    frame, _ = read_vision_exr(next(flicker_run["out"].glob(f"*_t{f:04d}.exr")))
    for k, channel in enumerate(("X", "Y", "Z", "scotopic.Y")):
        assert frame[channel].mean() == pytest.approx(direct[..., k].mean(), rel=0.01), channel


def test_the_frames_animation_and_table_are_written(flicker_run):
    from PIL import Image

    out = flicker_run["out"]
    assert len(list(out.glob("candles_t*.exr"))) == 10
    with Image.open(out / "candles.webp") as animation:
        assert animation.n_frames == 10 and animation.size == (PIXELS, PIXELS)
    with open(out / "candles_lux.csv") as handle:
        assert len(list(csv.DictReader(handle))) == 10
    assert (out / "candles_lux.png").stat().st_size > 10_000
    assert not list(out.glob(".*basis*"))       # the bases' cache is gone once done


def test_a_scene_without_flames_is_refused(tmp_path):
    scene = _stage(tmp_path, flames=False)
    result = subprocess.run([sys.executable, "-m", "lightsim.cli", "flicker", str(scene),
                             "--out", str(tmp_path / "out"), "--spp", "1"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 2, result.stderr
    assert "no light of the scene flickers" in result.stderr
    assert not (tmp_path / "out").exists()
