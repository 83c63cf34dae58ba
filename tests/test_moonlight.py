"""moon/night: the Moon's position and phase against PyEphem, its light against Krisciunas and
Schaefer (1991), and through the renderer."""

import json
import math

import pytest

import abacus
from scenes.lights import author_light
from abacus.moonlight import (illuminated_fraction, moon_illuminance_lx, moon_position,
                              phase_angle_deg)
from abacus.solar_position import julian_day
from lightsim.cli import main
from lightsim.render import RenderSettings, render_xyz
from tests.test_abacus_render import _assert_refused_after
from tests.test_analytic import RHO, _plane_scene

TIVOLI = (41.963, 12.796)


@pytest.mark.parametrize("site, date, hours_ut, calendar", [
    (TIVOLI, (1572, 6, 15), 21.0, "julian"),
    ((51.4779, -0.0015), (1900, 1, 1), 0.0, "gregorian"),
    ((-33.86, 151.21), (2024, 3, 25), 12.0, "gregorian"),
    (TIVOLI, (2026, 12, 16), 20.0, "gregorian"),
])
def test_moon_position_and_phase_against_pyephem(site, date, hours_ut, calendar):
    """Topocentric, unrefracted, the README's figures within 15 %: elevation 0.06 deg,
    azimuth 0.1 deg, lit fraction 0.008, distance 0.07 % (measured at worst 0.061, 0.096,
    0.0079 and 0.074 %)."""
    ephem = pytest.importorskip("ephem")
    jd = julian_day(date[0], date[1], date[2] + hours_ut / 24.0, calendar)
    observer = ephem.Observer()
    observer.lat, observer.lon = str(site[0]), str(site[1])
    observer.pressure, observer.elevation = 0.0, 0.0
    observer.date = ephem.Date(jd - 2415020.0)  # Dublin Julian Day; Julian calendar before 1582
    moon = ephem.Moon(observer)
    elevation, azimuth, distance = moon_position(jd, *site, refraction=False)
    assert elevation == pytest.approx(math.degrees(moon.alt), abs=0.07)
    assert (azimuth - math.degrees(moon.az) + 180.0) % 360.0 - 180.0 == pytest.approx(0, abs=0.115)
    assert illuminated_fraction(phase_angle_deg(jd)) == pytest.approx(moon.moon_phase, abs=0.0092)
    assert distance == pytest.approx(moon.earth_distance * 149597870.7, rel=0.00085)


def test_moonlight_follows_krisciunas_and_schaefer():
    """Full moon outside the atmosphere 0.313 lx (the 0.32 lx ceiling); a quarter moon about a
    tenth of a full one; a full moon 30 deg high gives 0.05-0.15 lx on the ground."""
    assert moon_illuminance_lx(0.0, 90.0, extinction_mag=0.0) == pytest.approx(0.313, abs=0.001)
    quarter = moon_illuminance_lx(90.0, 90.0) / moon_illuminance_lx(0.0, 90.0)
    assert 1 / 12 < quarter < 1 / 9
    horizontal = moon_illuminance_lx(0.0, 30.0) * math.sin(math.radians(30.0))
    assert 0.05 < horizontal < 0.15
    assert moon_illuminance_lx(0.0, -1.0) == 0.0
    closer = moon_illuminance_lx(0.0, 90.0, distance_km=363300.0)
    assert closer / moon_illuminance_lx(0.0, 90.0) == pytest.approx((384400 / 363300) ** 2)


def test_moon_of_a_date_through_the_renderer(tmp_path):
    """Tivoli, 15 June 1572 (Julian), second hour of the night of the 16th: a crescent low in
    the west lights the ground with its computed horizontal illuminance; hours later, set, it
    is refused with the prim named."""
    from pxr import Sdf

    path = tmp_path / "moon.usda"
    stage, _ = _plane_scene(path, camera_height_m=0.3, view_m=0.05)
    prim = author_light(stage, "/World/Moon", abacus.get("moon/night"))
    assert prim.GetTypeName() == "DistantLight"
    for key, value in (("date", "1572-06-16"), ("time", "second hour of the night")):
        prim.CreateAttribute(f"abacus:{key}", Sdf.ValueTypeNames.String).Set(value)
    stage.Save()
    xyz, record = render_xyz(path, settings=RenderSettings(spp=16, resolution=(4, 4),
                                                           rfilter="box", max_depth=2))
    facts = record["lights"][0]
    assert 0.2 < facts["illuminated_fraction"] < 0.3 and 250 < facts["moon_azimuth_deg"] < 300
    measured = xyz[..., 1].mean() * math.pi / RHO
    assert measured == pytest.approx(facts["illuminance_horizontal_lx"], rel=0.02)
    assert 1e-4 < measured < 0.01
    _assert_refused_after(stage, path, prim, "time", "6 italian", "moon is below the horizon")


def test_cli_sun_reports_the_moon(capsys):
    assert main(["abacus", "sun", "--date", "1572-06-16", "--time", "second hour of the night",
                 "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["moon_elevation_deg"] > 0 and record["sun_elevation_deg"] < -10
    assert 0.2 < record["moon_illuminated_fraction"] < 0.3
