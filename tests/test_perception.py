"""Perception: CIE 191 mesopic system, CAT16, and images that dim as the scene dims."""

import json

import numpy as np
import pytest

from lightsim.perception.cat16 import adapt_CAT16, degree_of_adaptation
from lightsim.perception.mesopic import (LOWER_LIMIT_CD_M2, UPPER_LIMIT_CD_M2, mesopic_adaptation_CIE191, mesopic_luminance_from_m)
from lightsim.perception.models import estimate_adaptation, perceive
from tests import usd_builders as ub


# -- CIE 191:2010 ------------------------------------------------------------------------------

@pytest.mark.parametrize("lp", [0.01, 0.1, 1.0, 3.0])
@pytest.mark.parametrize("sp", [0.6, 1.0, 1.5, 2.5])
def test_mes2_solution_satisfies_both_equations(lp, sp):
    """The returned pair is a fixed point of the system: L_mes(m) and m = a + b log10 L_mes."""
    lmes, m = mesopic_adaptation_CIE191(lp, lp * sp)
    assert float(lmes) == pytest.approx(float(mesopic_luminance_from_m(m, lp, lp * sp)))
    assert float(m) == pytest.approx(float(np.clip(0.767 + 0.3334 * np.log10(lmes), 0, 1)),
                                     abs=1e-9)
    if sp == 1.0:
        assert float(lmes) == pytest.approx(lp, rel=1e-3)  # V and V' agree for S/P = 1
    elif sp > 1.0:
        assert float(lmes) > lp  # rod-rich light looks brighter at night
    else:
        assert float(lmes) < lp


def _mes2_fixed_point(lp, ls):
    """CIE 191:2010's own algorithm, written out independently: start from m = 0.5, alternate
    L_mes = (m L_p + (1 - m) L_s V'(555)) / (m + (1 - m) V'(555)) and m = a + b log10 L_mes,
    with V'(555) read from the CIE 1951 scotopic table (colour-science), not the module's 683 /
    1699."""
    import colour

    v_prime = colour.colorimetry.SDS_LEFS_SCOTOPIC["CIE 1951 Scotopic Standard Observer"][555]
    m = 0.5
    for _ in range(500):
        lmes = (m * lp + (1 - m) * ls * v_prime) / (m + (1 - m) * v_prime)
        m = min(max(0.7670 + 0.3334 * np.log10(lmes), 0.0), 1.0)
    return lmes, m


@pytest.mark.parametrize("lp", [0.005, 0.02, 0.1, 0.5, 1.0, 2.0, 5.0])
@pytest.mark.parametrize("sp", [0.5, 0.8, 1.3, 2.0, 2.5])
def test_mes2_agrees_with_the_standards_fixed_point_iteration(lp, sp):
    lmes, m = mesopic_adaptation_CIE191(lp, lp * sp)
    expected_lmes, expected_m = _mes2_fixed_point(lp, lp * sp)
    assert float(lmes) == pytest.approx(expected_lmes, rel=1e-3)
    assert float(m) == pytest.approx(expected_m, abs=1e-3)


def test_mes2_range_limits():
    assert float(mesopic_adaptation_CIE191(10.0, 25.0)[1]) == 1.0
    assert float(mesopic_adaptation_CIE191(10.0, 25.0)[0]) == pytest.approx(10.0)
    lmes, m = mesopic_adaptation_CIE191(0.001, 0.0025)
    assert float(m) == pytest.approx(0.0, abs=1e-12)
    assert float(lmes) == pytest.approx(0.0025, rel=1e-9)
    # m = a + b log10 L reaches 1 at 5 cd/m^2 and 0 at 0.005 cd/m^2 (the system's range).
    assert 0.767 + 0.3334 * np.log10(UPPER_LIMIT_CD_M2) == pytest.approx(1.0, abs=2e-3)
    assert 0.767 + 0.3334 * np.log10(LOWER_LIMIT_CD_M2) == pytest.approx(0.0, abs=2e-3)


# -- CAT16 ------------------------------------------------------------------------------------

def test_cat16_complete_adaptation_matches_colour_science():
    import colour

    xyz = np.array([[0.3, 0.25, 0.1], [0.2, 0.4, 0.5]])
    white_a = colour.xy_to_XYZ(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["A"])
    white_d65 = colour.xy_to_XYZ([0.3127, 0.3290])
    ours = adapt_CAT16(xyz, white_a, 1.0, white_d65)
    theirs = colour.adaptation.chromatic_adaptation_VonKries(xyz, white_a, white_d65,
                                                             transform="CAT16")
    np.testing.assert_allclose(ours, theirs, rtol=1e-4)
    np.testing.assert_allclose(adapt_CAT16(xyz, white_a, 0.0, white_d65), xyz)


def test_degree_of_adaptation_ciecam_worked_value():
    """CIECAM02/16 worked example: L_A = 318.31 cd/m^2, F = 1 gives D = 0.9945."""
    assert degree_of_adaptation(318.31) == pytest.approx(0.9945, abs=1e-4)
    assert degree_of_adaptation(0.5) < degree_of_adaptation(50.0) < 1.0


# -- images that dim -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def candle_render(tmp_path_factory):
    """Red, green and blue paint patches under a beeswax candle, rendered with vision channels."""
    from pxr import UsdGeom, UsdShade

    import abacus
    from lightsim.render import RenderSettings, render_scene
    from scenes.lights import author_light

    folder = tmp_path_factory.mktemp("patches")
    path = folder / "patches.usda"
    stage = ub.new_stage(path)
    for i, colour in enumerate([(0.6, 0.08, 0.06), (0.1, 0.45, 0.12), (0.08, 0.12, 0.55),
                                (0.7, 0.7, 0.7)]):
        material, _ = ub.preview_material(stage, f"/World/Looks/P{i}", diffuse=colour, ior=1.0)
        mesh = UsdGeom.Mesh.Define(stage, f"/World/Patch{i}")
        x0 = -0.4 + 0.2 * i
        mesh.CreatePointsAttr([(x0, -0.1, 0), (x0 + 0.2, -0.1, 0), (x0 + 0.2, 0.1, 0),
                               (x0, 0.1, 0)])
        mesh.CreateFaceVertexCountsAttr([4])
        mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
        mesh.CreateSubdivisionSchemeAttr("none")
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    author_light(stage, "/World/Candle", abacus.get("candle/beeswax"), (0.0, -0.2, 0.3))
    ub.camera(stage, "/World/Camera", (0, 0, 1.0), focal=50.0)
    stage.Save()
    result = render_scene(path, folder / "out", settings=RenderSettings(
        spp=64, resolution=(64, 32)))
    return result.exr


def _channels(exr):
    from lightsim.exr import cone_excitations, read_render_exr

    channels, _ = read_render_exr(exr)
    return (np.stack([channels[c] for c in "XYZ"], axis=2), channels["scotopic.Y"],
            cone_excitations(channels))


def _mean_lab_chroma_and_hue(display_xyz):
    import colour

    from lightsim.perception.display import shoulder

    lab = colour.XYZ_to_Lab(np.clip(shoulder(display_xyz), 0, None), np.array([0.3127, 0.3290]))
    lit = display_xyz[..., 1] > 0
    chroma = np.hypot(lab[..., 1], lab[..., 2])[lit]
    a, b = lab[..., 1][lit].mean(), lab[..., 2][lit].mean()
    return float(chroma.mean()), float(np.degrees(np.arctan2(b, a)) % 360)


def test_dimmer_scenes_look_dimmer_less_colourful_and_stay_warm(candle_render):
    """The same render scaled by 1, 1/10, 1/100, 1/1000: chroma falls, the image darkens, and
    the mean colour keeps the candle's warm hue (or is grey) down to scotopic vision, never
    turning blue (Shin et al. 2004: every match approaches neutral grey); the normalising
    exposure model keeps the chroma (it would hide all of this)."""
    xyz, scotopic, cones = _channels(candle_render)
    results, exposure = [], []
    for factor in (1.0, 0.1, 0.01, 0.001):
        display, parameters = perceive(xyz * factor, scotopic * factor, "auto",
                                       cones=cones * factor)
        chroma, hue = _mean_lab_chroma_and_hue(display)
        results.append((chroma, hue, float(display[..., 1].mean()), parameters["model"]))
        exposure.append(_mean_lab_chroma_and_hue(perceive(xyz * factor, scotopic * factor,
                                                          "exposure")[0])[0])
    chromas = [r[0] for r in results]
    assert all(a > b for a, b in zip(chromas, chromas[1:])), results
    brightness = [r[2] for r in results]
    assert all(a > b for a, b in zip(brightness, brightness[1:]))
    assert results[0][3] in ("mesopic", "photopic") and results[-1][3] == "scotopic"
    assert results[-1][0] < 0.05 * results[0][0]
    for chroma, hue, _, _ in results[:-1]:
        assert 0.0 < hue < 100.0 or hue > 340.0 or chroma < 2.0, results
    assert max(exposure) - min(exposure) < 0.05 * max(exposure)


def test_purkinje_shift_red_darkens_against_blue(candle_render):
    """At low light the blue patch gains brightness relative to the red one."""
    xyz, scotopic, cones = _channels(candle_render)
    ratios = []
    for factor in (1.0, 0.01):
        display, _ = perceive(xyz * factor, scotopic * factor, "auto", cones=cones * factor)
        red, blue = display[8:24, 4:12, 1].mean(), display[8:24, 36:44, 1].mean()
        ratios.append(blue / red)
    assert ratios[1] > 1.2 * ratios[0]


def test_tonemap_cli_writes_png_metadata_and_sidecar(candle_render, tmp_path, capsys):
    from PIL import Image

    from lightsim.cli import main

    out = tmp_path / "visitor.png"
    assert main(["tonemap", str(candle_render), "--out", str(out), "--display", "p3"]) == 0
    sidecar = json.loads(out.with_suffix(".json").read_text())
    assert sidecar["model"] in ("mesopic", "photopic") and sidecar["display"] == "p3"
    with Image.open(out) as png:
        assert json.loads(png.text["lightsim:perception"])["model"] == sidecar["model"]
    assert main(["tonemap", str(candle_render), "--out", str(out), "--model", "scotopic",
                 "--adaptation", "0.001"]) == 2           # no --force: the first is kept
    assert "--force" in capsys.readouterr().err
    assert main(["tonemap", str(candle_render), "--out", str(out), "--model", "scotopic",
                 "--adaptation", "0.001", "--force"]) == 0
    assert json.loads(out.with_suffix(".json").read_text())["adaptation"]["region"] == "given"


def test_tonemap_refuses_an_exr_without_the_scotopic_channel(tmp_path, capsys):
    from lightsim.cli import main
    from lightsim.exr import write_render_exr

    plain = tmp_path / "plain.exr"
    write_render_exr(plain, np.ones((4, 4, 3)), {"scene": "none"})
    assert main(["tonemap", str(plain), "--out", str(tmp_path / "x.png")]) == 2
    assert "scotopic.Y" in capsys.readouterr().err


def test_scotopic_vision_is_achromatic_and_auto_picks_by_luminance(candle_render):
    xyz, scotopic, _ = _channels(candle_render)
    display, parameters = perceive(xyz, scotopic, "scotopic")
    lit = display[..., 1] > 1e-6
    xy = display[lit][:, :2] / display[lit].sum(axis=1, keepdims=True)
    assert np.ptp(xy, axis=0).max() < 1e-6  # one colour: the rods' tint
    assert estimate_adaptation(xyz, scotopic, "view").photopic_cd_m2 > 0
    with pytest.raises(ValueError):
        estimate_adaptation(xyz, scotopic, "nowhere")


def test_acuity_falls_with_light_and_blurs_more():
    from lightsim.perception.acuity import acuity_blur, resolvable_frequency_cpd

    day, dusk, night = (resolvable_frequency_cpd(v) for v in (100.0, 0.1, 0.001))
    assert 40 < day < 60 and night < dusk < day  # ~50 cpd in daylight (Shaler 1937)
    edge = np.zeros((32, 64, 3))
    edge[:, 32:] = 1.0
    sharp, sigma_day = acuity_blur(edge, 100.0, pixels_per_degree=60.0)
    blurred, sigma_night = acuity_blur(edge, 0.001, pixels_per_degree=60.0)
    assert sigma_night > 3 * sigma_day
    assert np.abs(np.diff(blurred[16, :, 0])).max() < np.abs(np.diff(sharp[16, :, 0])).max()


def test_tonemap_acuity_option(candle_render, tmp_path):
    from lightsim.cli import main

    out = tmp_path / "acuity.png"
    assert main(["tonemap", str(candle_render), "--out", str(out), "--acuity"]) == 0
    acuity = json.loads(out.with_suffix(".json").read_text())["acuity"]
    assert acuity["pixels_per_degree"] > 0 and acuity["resolvable_cpd"] > 0


def test_adaptation_over_the_painting_pixels():
    """``region="painting"`` log-averages exactly the pixels whose painting.id is set: a dim
    painting (0.2 cd/m^2) on a bright wall (20 cd/m^2) adapts the visitor to 0.2, not to the
    view's 2.0; without painting pixels it is a clear error."""
    h, w = 40, 60
    ids = np.zeros((h, w))
    ids[10:30, 20:40] = 1
    luminance = np.where(ids > 0, 0.2, 20.0)
    xyz = np.stack([0.95 * luminance, luminance, 1.05 * luminance], axis=2)
    scotopic = 0.9 * luminance
    painting = estimate_adaptation(xyz, scotopic, "painting", painting_ids=ids)
    view = estimate_adaptation(xyz, scotopic, "view", painting_ids=ids)
    assert painting.photopic_cd_m2 == pytest.approx(0.2)
    assert painting.scotopic_cd_m2 == pytest.approx(0.18)
    expected_view = float(np.exp(np.mean(np.log(luminance))))
    assert view.photopic_cd_m2 == pytest.approx(expected_view)
    with pytest.raises(ValueError, match="sees a painting"):
        estimate_adaptation(xyz, scotopic, "painting", painting_ids=np.zeros((h, w)))
    with pytest.raises(ValueError, match="sees a painting"):
        estimate_adaptation(xyz, scotopic, "painting")


@pytest.mark.parametrize("source", ["candle/beeswax", "lamp/olive-oil", "illuminant/D65"])
def test_render_png_white_balance_keeps_a_neutral_warm_not_blue_or_magenta(source):
    """A white wall under the source, adapted from the light's own white (``illuminant_xy``):
    under flames it stays a warm, weakly chromatic white (CIELAB hue 30-90 deg, chroma < 20);
    under D65 it is neutral."""
    import colour

    import abacus
    from lightsim.render import _white_balanced

    sd = abacus.get(source).spd.copy().align(colour.SpectralShape(360, 830, 1))
    wall = colour.sd_to_XYZ(sd, method="Integration")
    wall = wall / wall[1] * 20.0  # 20 cd/m^2
    xy = colour.XYZ_to_xy(wall)
    adapted = _white_balanced(np.tile(wall, (4, 4, 1)), tuple(xy))[0, 0]
    lab = colour.XYZ_to_Lab(adapted / adapted[1],
                            colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"])
    chroma, hue = np.hypot(lab[1], lab[2]), np.degrees(np.arctan2(lab[2], lab[1])) % 360
    if source == "illuminant/D65":
        assert chroma < 1.0
    else:
        assert 3.0 < chroma < 20.0 and 30.0 < hue < 90.0


def test_residual_white_keeps_the_cat16_temperature_on_the_path_of_warm_light():
    """D = 1: D65; D = 0: the source; between, the CCT of the CAT16 residual with a Duv between
    the two whites' (the CAT16 chord itself dips below the Planckian locus, to Duv -0.0048 for
    1900 K candlelight at D 0.84: a pink cast)."""
    import colour

    from lightsim.perception.cat16 import residual_white

    def cct_duv(xyz):
        return colour.uv_to_CCT(colour.xy_to_UCS_uv(colour.XYZ_to_xy(xyz)), method="Ohno 2013")

    source = colour.xy_to_XYZ([0.5385, 0.4121])
    d65 = np.array([0.95047, 1.0, 1.08883])
    np.testing.assert_allclose(residual_white(source, 1.0), d65, atol=2e-4)
    np.testing.assert_allclose(residual_white(source, 0.0), source / source[1], atol=2e-4)
    chord = adapt_CAT16(source, source, 0.84)
    cct, duv = cct_duv(residual_white(source, 0.84))
    assert cct == pytest.approx(cct_duv(chord)[0], rel=1e-3)
    assert cct_duv(chord)[1] < -0.004
    assert min(cct_duv(source)[1], cct_duv(d65)[1]) <= duv <= max(cct_duv(source)[1],
                                                                   cct_duv(d65)[1])
