"""Measured luminaires: IES LM-63 and EULUMDAT files (written here from the formats'
specifications) read and expanded by their symmetry, and rendered: the illuminance under a
luminaire against the file's candela table, ``E = I(gamma, C) cos^3(gamma) / h^2`` (a point
source over a plane), within 2 %."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

GAMMAS = np.arange(0.0, 90.1, 5.0)


def full_function(gamma_deg, c_deg):
    """A luminaire with no symmetry: 800 cd down, tilted towards C = 0 and C = 90; the same
    at the nadir for every C, zero from the horizontal up."""
    g, c = np.radians(gamma_deg), np.radians(c_deg)
    return np.where(g <= math.pi / 2 + 1e-9, 800 * np.cos(g) + 300 * np.sin(2 * g)
                    * (0.4 * np.cos(c) + 0.2 * np.sin(c)), 0.0)


SYMMETRIC = {   # horizontal angles of the file: a function with that symmetry
    "none": (np.arange(0.0, 360.1, 22.5), full_function),
    "axis": (np.array([0.0]), lambda g, c: 800 * np.cos(np.radians(g))),
    "quadrants": (np.arange(0.0, 90.1, 22.5), lambda g, c: 800 * np.cos(np.radians(g))
                  + 120 * np.sin(2 * np.radians(g)) * np.cos(2 * np.radians(c))),
    "C0-C180": (np.arange(0.0, 180.1, 22.5), lambda g, c: 800 * np.cos(np.radians(g))
                + 120 * np.sin(2 * np.radians(g)) * np.cos(np.radians(c))),
    "C90-C270": (np.arange(90.0, 270.1, 22.5), lambda g, c: 800 * np.cos(np.radians(g))
                 + 120 * np.sin(2 * np.radians(g)) * np.sin(np.radians(c))),
}


def write_ies(path: Path, c_deg, function, lumens=1000.0, kind=1, multiplier=1.0) -> Path:
    """An LM-63-2002 file: keywords, TILT=NONE, the header, angles and candela (one
    horizontal angle after another), wrapped at 10 numbers a line as the format allows."""
    values = np.array([[function(g, c) for g in GAMMAS] for c in c_deg]) / multiplier
    numbers = [*GAMMAS, *c_deg, *values.ravel()]
    body = "\n".join(" ".join(f"{v:.6g}" for v in numbers[i:i + 10])
                     for i in range(0, len(numbers), 10))
    path.write_text("IESNA:LM-63-2002\n[TEST] lightsim\n[MANUFAC] lightsim tests\n"
                    "[LUMINAIRE] test luminaire\nTILT=NONE\n"
                    f"1 {lumens:g} {multiplier:g} {len(GAMMAS)} {len(c_deg)} {kind} 2 0.1 0.1 0.05\n"
                    f"1.0 1.0 20\n{body}\n")
    return path


EULUMDAT_ISYM = {"none": 0, "axis": 1, "C0-C180": 2, "C90-C270": 3, "quadrants": 4}


def write_eulumdat(path: Path, symmetry: str, flux_lm=2000.0) -> Path:
    """An EULUMDAT file (Stockmar 1990): 16 C planes of 22.5 deg, gammas 0 ... 90 by 5, the
    planes its symmetry stores, intensities in cd per 1000 lm of the lamps."""
    isym, mc, function = EULUMDAT_ISYM[symmetry], 16, SYMMETRIC[symmetry][1]
    c = np.arange(mc) * 22.5
    first, count = {0: (0, mc), 1: (0, 1), 2: (0, 9), 3: (12, 9), 4: (0, 5)}[isym]
    stored = [c[(first + i) % mc] for i in range(count)]
    values = [function(g, s) * 1000.0 / flux_lm for s in stored for g in GAMMAS]
    lines = ["lightsim tests", "1", str(isym), str(mc), "22.5", str(len(GAMMAS)), "5",
             "report 1", "test luminaire", "T-1", "test.ldt", "2026-12-18", "100", "100", "50",
             "80", "80", "0", "0", "0", "0", "100", "80", "1.0", "0", "1", "1", "LED",
             f"{flux_lm:g}", "3000", "90", "20", *(["0.5"] * 10),
             *[f"{v:g}" for v in c], *[f"{g:g}" for g in GAMMAS],
             *[f"{v:.6g}" for v in values]]
    path.write_text("\n".join(lines) + "\n")
    return path


def _on_file_angles(distribution, c_deg, function):
    grid_g, grid_c = np.meshgrid(GAMMAS, np.mod(c_deg, 360.0))
    return distribution.intensity(grid_g, grid_c), function(grid_g, grid_c)


@pytest.mark.parametrize("symmetry", list(SYMMETRIC))
def test_ies_and_eulumdat_expand_their_symmetry_to_the_whole_sphere(tmp_path, symmetry):
    """Both formats, every symmetry: the intensity at every table angle of the full sphere is
    the function the file was written from (a plane the file does not store included)."""
    from abacus.luminaires import read_eulumdat, read_ies

    planes, function = SYMMETRIC[symmetry]
    every_c = np.arange(0.0, 360.0, 22.5)
    for distribution in (read_ies(write_ies(tmp_path / "a.ies", planes, function)),
                         read_eulumdat(write_eulumdat(tmp_path / "a.ldt", symmetry))):
        got, expected = _on_file_angles(distribution, every_c, function)
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-3)
        # between the file's angles: bilinear, never outside the neighbours' range
        between = distribution.intensity(np.full(16, 42.5), every_c + 11.25)
        assert np.all(between >= -1e-6)
        assert np.all(distribution.intensity(np.array([120.0]), np.array([10.0])) == 0)


def test_the_flux_is_the_integral_of_the_distribution(tmp_path):
    """800 cos(gamma) down (the C terms integrate to 0): 800 pi = 2513 lm."""
    from abacus.luminaires import read_ies

    distribution = read_ies(write_ies(tmp_path / "a.ies", *SYMMETRIC["none"]))
    assert distribution.flux_lm() == pytest.approx(800 * math.pi, rel=0.005)
    summary = distribution.summary()
    assert summary["lamp_lumens"] == 1000.0 and summary["peak_cd"] >= 800


def test_candela_multiplier_and_refusals(tmp_path):
    from abacus.luminaires import read_ies, read_luminaire

    scaled = read_ies(write_ies(tmp_path / "m.ies", *SYMMETRIC["axis"], multiplier=2.5))
    assert scaled.intensity(np.array([0.0]), np.array([0.0]))[0] == pytest.approx(800, rel=1e-5)
    with pytest.raises(ValueError, match="photometric type 2"):
        read_ies(write_ies(tmp_path / "b.ies", *SYMMETRIC["axis"], kind=2))
    text = (tmp_path / "m.ies").read_text()
    (tmp_path / "cut.ies").write_text(text[:-40])
    with pytest.raises(ValueError, match="ends before its candela values"):
        read_ies(tmp_path / "cut.ies")
    with pytest.raises(ValueError, match="not a luminaire file"):
        read_luminaire(tmp_path / "a.txt")


def _spd_files(folder: Path):
    wavelengths = np.arange(380, 781, 5)
    values = np.exp(-0.5 * ((wavelengths - 600) / 60.0) ** 2) + 0.05
    csv = folder / "spd.csv"
    csv.write_text("wavelength_nm,relative\n" + "".join(
        f"{w},{v:.6f}\n" for w, v in zip(wavelengths, values)))
    xml = folder / "spd.xml"
    xml.write_text('<?xml version="1.0"?>\n<IESTM2714 xmlns="iestm2714" version="1.0">'
                   "<Header><Manufacturer>lightsim tests</Manufacturer></Header>"
                   "<SpectralDistribution><SpectralQuantity>relative</SpectralQuantity>"
                   + "".join(f'<SpectralData wavelength="{w}">{v:.6f}</SpectralData>'
                             for w, v in zip(wavelengths, values))
                   + "</SpectralDistribution></IESTM2714>\n")
    return csv, xml


def test_csv_and_tm27_spectra_read_alike(tmp_path):
    import colour

    from abacus.luminaires import read_spd

    csv, xml = _spd_files(tmp_path)
    a, b = read_spd(csv), read_spd(xml)
    np.testing.assert_allclose(a.values, b.values)
    xy = colour.XYZ_to_xy(colour.sd_to_XYZ(a))
    assert 0.45 < xy[0] < 0.6          # an orange-red source
    (tmp_path / "bad.csv").write_text("wavelength,value\n400,1\n410,x\n")
    with pytest.raises(ValueError, match="bad.csv:3"):
        read_spd(tmp_path / "bad.csv")


HEIGHT = 1.2
TURN_DEG = 30.0


def _luminaire_stage(folder: Path, ies: Path, spd: Path | None, pixels: int):
    """A grey floor (rho 0.5) under the luminaire at 1.2 m, nadir down, turned 30 deg about
    the vertical; an orthographic camera looking down over 4 m x 4 m."""
    from pxr import Sdf, UsdGeom, UsdLux

    from tests.usd_builders import look_down_camera, new_stage, plane, preview_material

    stage = new_stage(folder / "luminaire.usda")
    material, _ = preview_material(stage, "/World/Looks/Grey", diffuse=(0.5, 0.5, 0.5))
    plane(stage, "/World/Floor", 4.0, material=material)
    look_down_camera(stage, 3.0, 40.0)  # apertures are in tenths of a scene unit
    light = UsdLux.SphereLight.Define(stage, "/World/Luminaire")
    light.CreateRadiusAttr(0.01)
    light.CreateTreatAsPointAttr(True)
    UsdLux.ShapingAPI.Apply(light.GetPrim())
    light.GetPrim().GetAttribute("inputs:shaping:ies:file").Set(Sdf.AssetPath(ies.name))
    if spd is not None:
        light.GetPrim().CreateAttribute("abacus:spd", Sdf.ValueTypeNames.Asset).Set(
            Sdf.AssetPath(spd.name))
    api = UsdGeom.XformCommonAPI(light)
    api.SetTranslate((0.0, HEIGHT, 0.0))
    api.SetRotate((-90.0, TURN_DEG, 0.0), UsdGeom.XformCommonAPI.RotationOrderXYZ)
    stage.Save()
    return folder / "luminaire.usda"


def _floor_point_pixel(gamma_deg, c_deg, pixels):
    """Pixel (row, col) seeing the floor where the luminaire's (gamma, C) ray lands: the
    light's local frame is rotate X -90 then Y 30 (XYZ order: R = Ry Rx on columns)."""
    g, c = math.radians(gamma_deg), math.radians(c_deg)
    local = np.array([math.sin(g) * math.cos(c), math.sin(g) * math.sin(c), -math.cos(g)])
    ax, ay = math.radians(-90.0), math.radians(TURN_DEG)
    rx = np.array([[1, 0, 0], [0, math.cos(ax), -math.sin(ax)], [0, math.sin(ax), math.cos(ax)]])
    ry = np.array([[math.cos(ay), 0, math.sin(ay)], [0, 1, 0], [-math.sin(ay), 0, math.cos(ay)]])
    world = ry @ rx @ local
    t = HEIGHT / -world[1]
    x, z = world[0] * t, world[2] * t
    # look-down camera: image x along world +X, image rows along world +Z, 4 m wide
    return int((z + 2.0) / 4.0 * pixels), int((x + 2.0) / 4.0 * pixels), t


def test_rendered_illuminance_under_the_luminaire_is_the_files_candela(tmp_path):
    """E = pi L / rho on the floor at the table's own angles (C planes 0 ... 337.5, gamma 0 ...
    45) against I(gamma, C) cos^3(gamma) / h^2: within 2 % everywhere; the turn of the
    luminaire about its axis is kept (the C = 0 and C = 180 sides differ by 1.5x at 45 deg)."""
    from lightsim.render import RenderSettings, render_channels

    ies = write_ies(tmp_path / "spot.ies", *SYMMETRIC["none"])
    pixels = 400
    scene = _luminaire_stage(tmp_path, ies, None, pixels)
    channels, record = render_channels(scene, settings=RenderSettings(
        spp=64, pass_spp=64, resolution=(pixels, pixels), max_depth=2), vision=False)
    (light,) = record["lights"]
    assert light["mitsuba"] == "goniometric"
    assert light["flux_lm"] == pytest.approx(800 * math.pi, rel=0.005)
    y = channels[..., 1].astype(np.float64)
    errors = []
    for c_deg in np.arange(0.0, 360.0, 22.5):
        for gamma_deg in (0.0, 15.0, 30.0, 45.0):
            row, col, distance = _floor_point_pixel(gamma_deg, c_deg, pixels)
            patch = y[row - 1:row + 2, col - 1:col + 2].mean()
            expected = full_function(gamma_deg, c_deg) * math.cos(math.radians(gamma_deg)) ** 3 \
                / HEIGHT**2
            errors.append(math.pi * patch / 0.5 / expected - 1)
    errors = np.array(errors)
    assert np.max(np.abs(errors)) < 0.02, errors.round(4)
    ratio = full_function(45.0, 0.0) / full_function(45.0, 180.0)
    assert ratio > 1.5       # a test that a mirrored or unturned frame would fail


def test_the_spectrum_changes_the_colour_not_the_candela(tmp_path):
    """With an orange SPD (CSV) the floor's chromaticity is the SPD's, its luminance the
    same as with the default spectrum."""
    import colour

    from abacus.luminaires import read_spd
    from lightsim.render import RenderSettings, render_channels

    ies = write_ies(tmp_path / "spot.ies", *SYMMETRIC["axis"])
    csv, _ = _spd_files(tmp_path)
    settings = RenderSettings(spp=64, pass_spp=64, resolution=(64, 64), max_depth=2)
    plain = render_channels(_luminaire_stage(tmp_path, ies, None, 64), settings=settings,
                            vision=False)[0]
    orange = render_channels(_luminaire_stage(tmp_path, ies, csv, 64), settings=settings,
                             vision=False)[0]
    centre = (slice(24, 40), slice(24, 40))
    assert orange[centre][..., 1].mean() == pytest.approx(plain[centre][..., 1].mean(),
                                                           rel=0.01)
    xyz = orange[centre][..., :3].reshape(-1, 3).mean(axis=0)
    expected = colour.XYZ_to_xy(colour.sd_to_XYZ(read_spd(csv)))
    np.testing.assert_allclose(colour.XYZ_to_xy(xyz), expected, atol=0.003)


def test_a_bad_luminaire_file_names_the_prim(tmp_path):
    from lightsim.errors import SceneError
    from lightsim.render import RenderSettings, render_channels

    ies = write_ies(tmp_path / "spot.ies", *SYMMETRIC["axis"], kind=2)
    scene = _luminaire_stage(tmp_path, ies, None, 16)
    with pytest.raises(SceneError) as caught:
        render_channels(scene, settings=RenderSettings(spp=1, resolution=(16, 16)),
                        vision=False)
    assert "/World/Luminaire" in str(caught.value) and "photometric type 2" in str(caught.value)
