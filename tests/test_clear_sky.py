"""The clear sun and sky map other USD clients read (``abacus.clear_sky``): its illuminance
against IES RP-21's closed forms, its luminance against a second, differently written
evaluation of the CIE standard clear sky (zenith and azimuth angles, the spherical law of
cosines), the sun where the solar position puts it, and Blender importing the camerino's day
sky as its world."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from abacus.clear_sky import clear_sky_map, ies_clear_sky_lx, latlong_directions

BLENDER = Path(__file__).resolve().parents[1] / ".venv" / "blender" / "bin" / "python"


def _solid_angles(height):
    d = latlong_directions(height)
    return d, (math.pi / height) ** 2 * np.sqrt(np.clip(1 - d[..., 1] ** 2, 0, 1))


@pytest.mark.parametrize("elevation, azimuth", [(20.0, 80.0), (45.0, 100.0), (70.0, 180.0)])
def test_the_map_gives_the_ies_clear_sky_illuminance(elevation, azimuth):
    """On a horizontal surface the map gives 0.8 + 15.5 sin(h)^0.5 klx of sky and
    127.5 exp(-0.21 / sin h) klx x sin h of sun (the sun's pixel seen from its centre)."""
    height = 128
    sky = clear_sky_map(elevation, azimuth, height)
    d, omega = _solid_angles(height)
    s = math.sin(math.radians(elevation))
    diffuse = 800.0 + 15500.0 * s**0.5
    direct = 127500.0 * math.exp(-0.21 / s)
    assert ies_clear_sky_lx(elevation) == pytest.approx((diffuse, direct))
    sun = np.unravel_index(np.argmax(sky), sky.shape)
    horizontal = np.where(d[..., 1] > 0, sky * d[..., 1] * omega, 0.0)
    sun_part = horizontal[sun]
    assert horizontal.sum() - sun_part == pytest.approx(diffuse, rel=1e-3)
    # the sun's pixel: its direct normal illuminance, on the ground by the pixel's elevation
    sky_there = np.delete(sky.ravel(), np.ravel_multi_index(sun, sky.shape)).max()
    assert (sky[sun] - sky_there) * omega[sun] == pytest.approx(direct, rel=0.05)
    assert sun_part == pytest.approx(direct * s, rel=0.05)


def test_the_sky_is_the_cie_clear_sky_and_the_sun_where_it_stands():
    """Every sky pixel against the CIE S 011 type 12 formula written with zenith and
    azimuth angles (cos chi = cos Z cos Zs + sin Z sin Zs cos(alpha - alpha_s)), up to the
    zenith luminance; the sun's pixel in the direction of its elevation and azimuth (north
    -Z, east +X, up +Y), within a pixel."""
    elevation, azimuth, height = 38.0, 110.0, 96
    sky = clear_sky_map(elevation, azimuth, height)
    d = latlong_directions(height)
    zenith = np.arccos(np.clip(d[..., 1], -1, 1))
    alpha = np.arctan2(d[..., 0], -d[..., 2])                     # from north towards east
    zs, alpha_s = math.radians(90 - elevation), math.radians(azimuth)
    cos_chi = np.cos(zenith) * math.cos(zs) + np.sin(zenith) * math.sin(zs) * np.cos(
        alpha - alpha_s)
    chi = np.arccos(np.clip(cos_chi, -1, 1))

    def f(x):
        return 1 + 10 * (np.exp(-3 * x) - math.exp(-3 * math.pi / 2)) + 0.45 * np.cos(x) ** 2

    def phi(z):
        return 1 - np.exp(-0.32 / np.cos(z))

    above = zenith < math.pi / 2 - 0.05
    sun = np.unravel_index(np.argmax(sky), sky.shape)
    above[sun] = False
    expected = f(chi[above]) * phi(zenith[above]) / (f(zs) * phi(0.0))
    ratio = sky[above] / expected
    np.testing.assert_allclose(ratio, ratio.mean(), rtol=1e-9)
    assert (sky[d[..., 1] < 0] == 0).all()
    towards = np.array([math.cos(math.radians(elevation)) * math.sin(alpha_s),
                        math.sin(math.radians(elevation)),
                        -math.cos(math.radians(elevation)) * math.cos(alpha_s)])
    assert math.degrees(math.acos(float(d[sun] @ towards))) < 180.0 / height


@pytest.mark.skipif(not BLENDER.is_file(), reason="Blender (bpy wheel) is installed by make test")
def test_blender_takes_the_camerinos_day_sky_as_its_world(tmp_path):
    """Blender 4.2 imports the sun-sky DomeLight of the camerino's ``day`` variant as its
    world: an environment texture of the 09:00 sky map at strength 1 (the map is in nits)."""
    from scenes.camerino import DEFAULT_SCENE

    script = tmp_path / "world.py"
    script.write_text(
        "import sys, bpy\n"
        "bpy.ops.wm.read_factory_settings()\n"
        "bpy.ops.wm.usd_import(filepath=sys.argv[-1])\n"
        "tree = bpy.context.scene.world.node_tree\n"
        "for n in tree.nodes:\n"
        "    if n.type == 'TEX_ENVIRONMENT':\n"
        "        print('TEXTURE', n.image.filepath)\n"
        "    if n.type == 'BACKGROUND':\n"
        "        print('STRENGTH', n.inputs['Strength'].default_value)\n")
    result = subprocess.run([str(BLENDER), str(script), str(DEFAULT_SCENE)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    lines = dict(line.split(" ", 1) for line in result.stdout.splitlines()
                 if line.startswith(("TEXTURE ", "STRENGTH ")))
    assert lines["TEXTURE"].endswith("textures/sky_0900.exr")
    assert float(lines["STRENGTH"]) == pytest.approx(1.0)
