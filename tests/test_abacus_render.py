"""abacus entries through the renderer: photometric round trips and the overcast sky."""

import math

import numpy as np
import pytest

import abacus
from lightsim.mitsuba import spectra
from lightsim.mitsuba.sources import source_emitter
from lightsim.mitsuba.variant import mitsuba
from lightsim.render import RenderSettings, render_xyz
from scenes.lights import author_light
from tests.test_analytic import RHO, _plane_scene


def _illuminance_below(emitter: dict, distance: float, spp: int = 256) -> float:
    """Illuminance (lx) at the centre of a white Lambertian plane ``distance`` below an
    emitter dict placed at the origin, measured by rendering the plane's luminance."""
    mi, _ = mitsuba()
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 2},
        "source": emitter,
        "plane": {"type": "rectangle", "bsdf": {"type": "diffuse", "reflectance": 1.0},
                  # 20 m square, normal +Y, at y = -distance (columns: images of x, y, z, origin)
                  "to_world": mi.ScalarTransform4f(np.array([
                      [10.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, -distance],
                      [0.0, -10.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]))},
        "sensor": {"type": "orthographic",
                   "to_world": mi.ScalarTransform4f().look_at(
                       origin=[0, -distance + 0.2, 0], target=[0, -distance, 0], up=[0, 0, 1])
                   @ mi.ScalarTransform4f().scale([0.002, 0.002, 1]),
                   "film": {"type": "hdrfilm", "width": 4, "height": 4, "pixel_format": "xyz",
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}}})
    luminance = np.array(mi.render(scene))[..., 1].mean() * spectra.LUMINANCE_PER_FILM_Y
    return math.pi * luminance  # albedo 1


def _assert_refused_after(stage, path, prim, attribute: str, value: str, match: str):
    """Set ``abacus:<attribute>`` on ``prim``, save, and check the render stops with a
    SceneError matching ``match`` that names the prim."""
    from lightsim.errors import SceneError

    prim.GetAttribute(f"abacus:{attribute}").Set(value)
    stage.Save()
    with pytest.raises(SceneError, match=match) as error:
        render_xyz(path, settings=RenderSettings(spp=4, resolution=(4, 4)))
    assert str(prim.GetPath()) in str(error.value)


@pytest.mark.parametrize("name", ["candle/beeswax", "torch/pitch", "lamp/olive-oil"])
def test_luminous_intensity_round_trip(name):
    """E d^2 measured below the flame sphere equals the entry's cd within 2%."""
    source = abacus.get(name)
    distance = 1.5
    measured = _illuminance_below(source_emitter(source), distance) * distance**2
    assert measured == pytest.approx(source.luminous_intensity_cd, rel=0.02)
    point = _illuminance_below(source_emitter(source, point=True), distance, spp=64) * distance**2
    assert point == pytest.approx(source.luminous_intensity_cd, rel=0.01)


@pytest.mark.parametrize("name, distance", [("hearth/wood-fire", 3.0),
                                            ("led/relio-4000k", 1.0)])
def test_luminous_flux_round_trip(name, distance):
    """An isotropic emitter of flux F: E d^2 = F / (4 pi).

    Mitsuba samples a sphere light through the cone it subtends, in single precision: when
    (r/d)^2 falls near 1e-6 (a 5 mm source at 3 m), 1 - cos(theta_max) loses a few per cent.
    The distances here keep (r/d)^2 above 1e-4."""
    source = abacus.get(name)
    measured = _illuminance_below(source_emitter(source), distance) * distance**2 * 4 * math.pi
    assert measured == pytest.approx(source.luminous_flux_lm, rel=0.02)


@pytest.mark.parametrize("name, lux", [("moon/full", 0.1), ("illuminant/D@4500", 1000.0)])
def test_distant_entry_round_trip(name, lux):
    source = abacus.get(name)
    assert _illuminance_below(source_emitter(source), 1.0, spp=64) == pytest.approx(lux, rel=0.01)


def test_usd_helper_authors_a_light_the_translator_renders_exactly(tmp_path):
    """author_light puts the flame centre above the wick; E d^2 below it is the entry's cd."""
    from pxr import Usd, UsdGeom

    path = tmp_path / "candle.usda"
    stage, scale = _plane_scene(path, meters_per_unit=0.01, camera_height_m=0.3, view_m=0.005)
    source = abacus.get("candle/beeswax")
    wick_height_m = 0.6
    prim = author_light(stage, "/World/Candle", source, (0.0, wick_height_m * scale, 0.0))
    stage.Save()
    centre = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(
        Usd.TimeCode.Default()).ExtractTranslation()
    flame_height_m = wick_height_m + source.geometry["centre_above_wick_mm"] / 1000.0
    assert centre[1] / scale == pytest.approx(flame_height_m)
    xyz, record = render_xyz(path, settings=RenderSettings(spp=128, resolution=(8, 8),
                                                           rfilter="box"))
    assert record["lights"][0]["abacus_source"] == "candle/beeswax"
    illuminance = xyz[..., 1].mean() * math.pi / RHO
    assert illuminance * flame_height_m**2 == pytest.approx(source.luminous_intensity_cd,
                                                            rel=0.02)


def test_cie_overcast_sky_horizontal_illuminance(tmp_path):
    """A DomeLight carrying daylight/overcast gives the asked E_h = 7 pi L_z / 9 on the ground."""
    from pxr import Sdf, UsdLux

    from abacus.overcast import overcast_luminance_map, zenith_luminance_cd_m2

    path = tmp_path / "overcast.usda"
    stage, _ = _plane_scene(path, camera_height_m=0.5, view_m=0.1)
    sky = UsdLux.DomeLight.Define(stage, "/World/Sky").GetPrim()
    sky.CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set("daylight/overcast")
    sky.CreateAttribute("abacus:illuminance_lx", Sdf.ValueTypeNames.Float).Set(8000.0)
    stage.Save()
    xyz, record = render_xyz(path, settings=RenderSettings(spp=512, resolution=(8, 8),
                                                           rfilter="box", max_depth=2))
    assert xyz[..., 1].mean() * math.pi / RHO == pytest.approx(8000.0, rel=0.02)
    # Zenith three times brighter than the horizon (Moon and Spencer 1942).
    profile = overcast_luminance_map(64)[:, 0]
    assert profile[0] / profile[31] == pytest.approx(3.0, rel=0.05)
    assert record["lights"][0]["zenith_luminance_cd_m2"] == pytest.approx(
        zenith_luminance_cd_m2(8000.0))
    assert zenith_luminance_cd_m2(8000.0) * 7 * math.pi / 9 == pytest.approx(8000.0)


def test_overcast_sky_at_an_hour_takes_the_ies_cloudy_sky_illuminance(tmp_path):
    """Without abacus:illuminance_lx but with a time, E_h = 0.3 + 21 sin h klx (IES 1984) at
    the sun's elevation; a night hour is refused with the prim named."""
    from pxr import Sdf, UsdLux

    path = tmp_path / "overcast_noon.usda"
    stage, _ = _plane_scene(path, camera_height_m=0.5, view_m=0.1)
    sky = UsdLux.DomeLight.Define(stage, "/World/Sky").GetPrim()
    sky.CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set("daylight/overcast")
    sky.CreateAttribute("abacus:time", Sdf.ValueTypeNames.String).Set("12:00")
    stage.Save()
    xyz, record = render_xyz(path, settings=RenderSettings(spp=256, resolution=(4, 4),
                                                           rfilter="box", max_depth=2))
    facts = record["lights"][0]
    assert 70.0 < facts["sun_elevation_deg"] < 72.5  # Tivoli, June, local noon
    expected = 300.0 + 21000.0 * math.sin(math.radians(facts["sun_elevation_deg"]))
    assert xyz[..., 1].mean() * math.pi / RHO == pytest.approx(expected, rel=0.02)
    _assert_refused_after(stage, path, sky, "time", "second hour of the night",
                          "below the horizon")


def test_vision_channels_carry_the_source_s_p_ratio(tmp_path):
    """Rendered scotopic / photopic luminance of a candle-lit plane equals the candle's S/P."""
    from lightsim.render import render_channels

    path = tmp_path / "candle_sp.usda"
    stage, _ = _plane_scene(path, camera_height_m=0.2, view_m=0.01)
    author_light(stage, "/World/Candle", abacus.get("candle/beeswax"), (0.0, 0.5, 0.0))
    stage.Save()
    channels, _ = render_channels(path, settings=RenderSettings(spp=256, resolution=(8, 8),
                                                                rfilter="box"))
    expected = abacus.get("candle/beeswax").colorimetry()["sp_ratio"]
    assert channels[..., 3].mean() / channels[..., 1].mean() == pytest.approx(expected, rel=0.02)


def test_parametric_name_on_a_usd_light_renders_or_names_the_prim(tmp_path):
    """``abacus:source = "illuminant/D@5500"`` lights the plane with its 1000 lx; an
    out-of-range value stops with the prim path and the valid range."""
    from pxr import Sdf, UsdLux

    path = tmp_path / "daylight.usda"
    stage, _ = _plane_scene(path, camera_height_m=0.3, view_m=0.05)
    light = UsdLux.DistantLight.Define(stage, "/World/Sun")
    light.GetPrim().CreateAttribute("abacus:source", Sdf.ValueTypeNames.String).Set(
        "illuminant/D@5500")
    light.AddRotateXOp().Set(-90.0)
    stage.Save()
    xyz, record = render_xyz(path, settings=RenderSettings(spp=16, resolution=(4, 4),
                                                           rfilter="box"))
    assert xyz[..., 1].mean() * math.pi / RHO == pytest.approx(1000.0, rel=0.01)
    _assert_refused_after(stage, path, light.GetPrim(), "source", "illuminant/D@3000",
                          "4000-25000")


def _ies_clear_sky_horizontal_lx(elevation_deg: float, day_of_year: int) -> float:
    """Mean clear-sky global horizontal illuminance of IES RP-21 (1984): direct normal
    E_xt exp(-0.21 m), E_xt = 127.5 klx x (1 + 0.034 cos(2 pi (J - 2) / 365)), m = 1 / sin h,
    plus sky 0.8 + 15.5 sin(h)^0.5 klx."""
    h = math.radians(elevation_deg)
    extraterrestrial = 127.5e3 * (1 + 0.034 * math.cos(2 * math.pi * (day_of_year - 2) / 365))
    return extraterrestrial * math.exp(-0.21 / math.sin(h)) * math.sin(h) + (
        0.8e3 + 15.5e3 * math.sin(h) ** 0.5)


@pytest.mark.parametrize("time", ["07:00", "08:00", "10:00", "12:00"])
def test_clear_sun_and_sky_against_ies_daylight_availability(tmp_path, time):
    """Tivoli, 15 June 1572 (Julian; day 176 of the Gregorian year), turbidity 3: Mitsuba's
    Hosek-Wilkie sun and sky through our translator give the IES clear-sky design illuminance
    on the ground within 10 % for sun elevations 26-72 deg (measured +4.4, -0.3, -4.9, -5.8 %;
    at 15 deg, 06:00, the Hosek-Wilkie sky is brighter: +14 %)."""
    from pxr import Sdf, UsdLux

    path = tmp_path / "ground.usda"
    stage, _ = _plane_scene(path, camera_height_m=0.3, view_m=0.05)
    sky = UsdLux.DomeLight.Define(stage, "/World/SunSky").GetPrim()
    for key, value in (("source", "daylight/sun-sky"), ("time", time), ("date", "1572-06-15")):
        sky.CreateAttribute(f"abacus:{key}", Sdf.ValueTypeNames.String).Set(value)
    stage.Save()
    xyz, record = render_xyz(path, settings=RenderSettings(spp=256, resolution=(4, 4),
                                                           rfilter="box", max_depth=2))
    elevation = record["lights"][0]["sun_elevation_deg"]
    measured = xyz[..., 1].mean() * math.pi / RHO
    expected = _ies_clear_sky_horizontal_lx(elevation, day_of_year=176)
    assert measured == pytest.approx(expected, rel=0.10), (elevation, measured, expected)
