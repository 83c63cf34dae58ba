"""The UsdLux values every light prim carries for other USD clients (``scenes.lights``),
checked against the abacus entries' photometry and colour computed another way, and read back
by Blender (the ``bpy`` wheel)."""

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import abacus
from abacus.source import equivalent_sphere_radius_m
from scenes.lights import REC709_Y, author_light, usdlux_colour

SPHERES = ["candle/beeswax", "candle/tallow", "candle/paraffin", "torch/beeswax", "torch/pitch",
           "lamp/olive-oil", "hearth/wood-fire", "led/museum-spot-3000k"]
DISTANT = ["illuminant/D65", "illuminant/A", "moon/full"]
BLENDER = Path(__file__).resolve().parents[1] / ".venv" / "blender" / "bin" / "python"


def _stage(path, names, meters_per_unit=1.0):
    from pxr import Usd, UsdGeom

    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    UsdGeom.SetStageUpAxis(stage, "Y")
    prims = {name: author_light(stage, f"/World/L{k}", abacus.get(name), (0.0, 1.0, 0.0))
             for k, name in enumerate(names)}
    stage.Save()
    return stage, prims        # the stage must outlive its prims


def _values(prim):
    return (float(prim.GetAttribute("inputs:intensity").Get()),
            np.array(prim.GetAttribute("inputs:color").Get(), float))


@pytest.mark.parametrize("meters_per_unit", [1.0, 0.01])
def test_a_sphere_light_gives_the_entry_s_intensity_or_flux(tmp_path, meters_per_unit):
    """A Lambertian sphere of radiance L and radius r has intensity pi r^2 L from afar and
    flux 4 pi^2 r^2 L: UsdLux intensity x luminance(color) is that L, whatever the units."""
    _, prims = _stage(tmp_path / "s.usda", SPHERES, meters_per_unit)
    for name, prim in prims.items():
        source = abacus.get(name)
        intensity, colour = _values(prim)
        radius_m = float(prim.GetAttribute("inputs:radius").Get()) * meters_per_unit
        assert radius_m == pytest.approx(equivalent_sphere_radius_m(source.geometry), rel=1e-6)
        luminance = intensity * float(colour @ REC709_Y)
        if source.luminous_intensity_cd is not None:
            assert math.pi * radius_m**2 * luminance == pytest.approx(
                source.luminous_intensity_cd, rel=1e-5), name
        else:
            assert 4 * math.pi**2 * radius_m**2 * luminance == pytest.approx(
                source.luminous_flux_lm, rel=1e-5), name


def test_distant_lights_and_the_overcast_dome_give_their_illuminance(tmp_path):
    """A DistantLight's intensity is illuminance (lx); a uniform dome of luminance L lights a
    horizontal surface with pi L."""
    _, prims = _stage(tmp_path / "d.usda", DISTANT + ["daylight/overcast"])
    for name, prim in prims.items():
        intensity, colour = _values(prim)
        lux = intensity * float(colour @ REC709_Y) * (math.pi if name.startswith("day") else 1)
        assert lux == pytest.approx(abacus.get(name).illuminance_lx, rel=1e-5), name
    assert prim.GetTypeName() == "DomeLight"


@pytest.mark.parametrize("name", SPHERES + DISTANT)
def test_the_colour_is_the_entry_s_chromaticity(tmp_path, name):
    """colour-science's own route (``sd_to_XYZ``, then ``XYZ_to_sRGB`` without adaptation or
    encoding) gives the same linear Rec.709 colour, up to scale; where it has a negative
    component (a flame's blue, outside Rec.709) the colour has 0 there and the same ratio of
    the other two. The largest component is 1."""
    import colour

    stage, prims = _stage(tmp_path / "c.usda", [name])
    prim = prims[name]
    _, authored = _values(prim)
    source = abacus.get(name)
    shape = colour.SpectralShape(360, 830, 1)
    xyz = colour.sd_to_XYZ(source.spd.copy().align(shape), k=1.0, method="Integration",
                           cmfs=colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
                           .copy().align(shape))
    rgb = colour.XYZ_to_sRGB(xyz / xyz[1], apply_cctf_encoding=False,
                             chromatic_adaptation_transform=None)
    expected = np.clip(rgb, 0, None)
    expected /= expected.max()
    assert authored.max() == pytest.approx(1.0)
    np.testing.assert_allclose(authored, expected, atol=2e-3)


def _blender_lights(path, tmp_path) -> list:
    """[name, type, energy, r, g, b] of every light Blender 4.2's USD importer makes of
    ``path`` (as strings)."""
    script = tmp_path / "read.py"
    script.write_text(
        "import sys, bpy\n"
        "bpy.ops.wm.read_factory_settings(use_empty=True)\n"
        "bpy.ops.wm.usd_import(filepath=sys.argv[-1])\n"
        "for o in bpy.context.scene.objects:\n"
        "    if o.type == 'LIGHT':\n"
        "        print('LIGHT', o.name, o.data.type, o.data.energy, *o.data.color)\n")
    result = subprocess.run([str(BLENDER), str(script), str(path)], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return [line.split()[1:] for line in result.stdout.splitlines() if line.startswith("LIGHT ")]


@pytest.mark.skipif(not BLENDER.is_file(), reason="Blender (bpy wheel) is installed by make test")
def test_blender_imports_each_light_with_the_entry_s_candela_lux_and_colour(tmp_path):
    """Blender 4.2's USD importer makes a SphereLight a point light of power intensity x pi x
    (4 pi r^2) and a DistantLight a sun of strength 4 x intensity; in Blender's units a point
    light's luminous intensity is power x luminance(colour) / (4 pi). So each flame comes in
    with its entry's candela and colour (before: white, 3.14 W for every flame), each distant
    light with its lux; an entry given by its flux comes in with power x luminance = flux."""
    names = SPHERES + DISTANT
    _stage(tmp_path / "lights.usda", names)
    lights = {name: rest for name, *rest in _blender_lights(tmp_path / "lights.usda", tmp_path)}
    assert len(lights) == len(names)
    for k, name in enumerate(names):
        kind, energy, *rgb = lights[f"L{k}"]
        source, rgb = abacus.get(name), np.array(rgb, float)
        luminance = float(rgb @ REC709_Y)
        assert rgb.min() < 0.99 or name.startswith("illuminant/D65"), (name, rgb)
        if name in DISTANT:
            assert kind == "SUN"
            assert float(energy) * luminance / 4 == pytest.approx(source.illuminance_lx,
                                                                  rel=1e-4)
        elif source.luminous_intensity_cd is not None:
            assert kind == "POINT"
            assert float(energy) * luminance / (4 * math.pi) == pytest.approx(
                source.luminous_intensity_cd, rel=1e-4), name
        else:                               # a flux: the power is the flux in Blender's units
            assert kind == "POINT"
            assert float(energy) * luminance == pytest.approx(source.luminous_flux_lm,
                                                              rel=1e-4), name


@pytest.mark.skipif(not BLENDER.is_file(), reason="Blender (bpy wheel) is installed by make test")
def test_blender_lights_the_camerino_by_its_candles(tmp_path):
    """The bundled camerino by candlelight, imported into Blender 4.2 as it stands (a layer
    selecting ``lighting=night_candles`` over it): six point lights, each with the beeswax
    candle's luminous intensity and colour (the window's PortalLight, which Blender's importer
    also makes a point light, aside)."""
    from scenes.camerino import DEFAULT_SCENE

    wrapper = tmp_path / "night.usda"
    wrapper.write_text(
        '#usda 1.0\n(\n    defaultPrim = "Camerino"\n    metersPerUnit = 1\n    upAxis = "Y"\n'
        f'    subLayers = [@{DEFAULT_SCENE}@]\n)\n\n'
        'over "Camerino" (\n    variants = {\n        string lighting = "night_candles"\n    }\n)\n'
        '{\n}\n')
    lights = [light for light in _blender_lights(wrapper, tmp_path)
              if not light[0].startswith("Portal")]
    assert len(lights) == 6, lights
    candle = abacus.get("candle/beeswax")
    expected = np.array(usdlux_colour(candle))
    for name, kind, energy, *rgb in lights:
        rgb = np.array(rgb, float)
        assert kind == "POINT"
        assert float(energy) * float(rgb @ REC709_Y) / (4 * math.pi) == pytest.approx(
            candle.luminous_intensity_cd, rel=1e-4), name
        np.testing.assert_allclose(rgb, expected, atol=1e-4)
