"""The visitor models against the low-light colour-appearance findings, on a ColorChecker lit by
every flame of the abacus from 100 to 0.03 cd/m^2 (Shin, Yaguchi & Shioiri 2004; Cao, Pokorny &
Smith 2004)."""

import numpy as np
import pytest

from lightsim.perception.chart import (BLUE_PATCH, GREY_PATCH, LEVELS_CD_M2, NEUTRALS, RED_PATCH,
                                       chart_appearances, chart_stimuli, flame_sources)

FLAMES = flame_sources()
MESOPIC_LEVELS = [level for level in LEVELS_CD_M2 if level <= 3.0]


def _warm(hue_deg):
    """Red-orange to yellow: what a tint of flame light may look like (not blue, cyan, magenta)."""
    return (hue_deg > 20.0) & (hue_deg < 100.0)


@pytest.fixture(scope="module")
def charts():
    return chart_appearances(FLAMES + ["illuminant/D65"])


def test_every_flame_of_the_abacus_is_on_the_chart():
    assert {"candle/beeswax", "candle/tallow", "lamp/olive-oil", "torch/pitch",
            "hearth/wood-fire"} <= set(FLAMES)


def test_stimuli_are_at_the_level_and_the_flame_is_the_source():
    import abacus

    spd = abacus.get("candle/tallow").spd
    xyz, scotopic, cones = chart_stimuli(spd, 0.3)
    assert xyz[0, GREY_PATCH, 1] == pytest.approx(0.3)
    assert xyz.shape == (1, 25, 3) and scotopic.shape == (1, 25) and cones.shape == (1, 25, 3)
    # The flame's S/P ratio is the source's own (abacus colorimetry).
    from abacus.colorimetry import sp_ratio

    assert scotopic[0, -1] / xyz[0, -1, 1] == pytest.approx(sp_ratio(spd), rel=5e-3)


@pytest.mark.parametrize("name", FLAMES)
def test_neutrals_under_a_flame_are_warm_or_grey_never_blue_cyan_or_magenta(charts, name):
    for level in LEVELS_CD_M2:
        shown = charts[name, level]
        chroma, hue = shown.chroma[NEUTRALS], shown.hue_deg[NEUTRALS]
        assert np.all(_warm(hue) | (chroma < 1.5)), (level, chroma, hue)
        assert chroma.max() < 20.0


@pytest.mark.parametrize("name", FLAMES + ["illuminant/D65"])
def test_chroma_falls_and_neutrals_approach_grey_as_the_level_falls(charts, name):
    """Shin et al.: chroma falls with the level and every match approaches neutral grey."""
    colourful = [charts[name, level].chroma[:18].mean() for level in LEVELS_CD_M2]
    assert all(a > b for a, b in zip(colourful, colourful[1:])), colourful
    assert colourful[-1] < 0.3 * colourful[0]
    neutral = [charts[name, level].chroma[NEUTRALS].max() for level in MESOPIC_LEVELS]
    if max(neutral) > 2.0:  # under white light they are grey throughout
        assert all(a >= b for a, b in zip(neutral, neutral[1:])), neutral
        assert neutral[-1] < 0.6 * neutral[0]


@pytest.mark.parametrize("name", FLAMES + ["illuminant/D65"])
def test_purkinje_bluish_surfaces_keep_their_lightness_against_reddish(charts, name):
    """Through the mesopic range the blue patch gains luminance against the red one (relative
    to their photopic ratio): at least 1.5x from 3 to 0.03 cd/m^2, every step upwards."""
    import abacus
    import colour

    xyz, _, _ = chart_stimuli(abacus.get(name).spd, 1.0)
    photometric = xyz[0, BLUE_PATCH, 1] / xyz[0, RED_PATCH, 1]
    ratios = []
    for level in MESOPIC_LEVELS:
        luminance = colour.Lab_to_XYZ(charts[name, level].lab)[:, 1]
        ratios.append(luminance[BLUE_PATCH] / luminance[RED_PATCH] / photometric)
    assert all(a < b for a, b in zip(ratios, ratios[1:])), ratios
    assert ratios[-1] > 1.5 * ratios[0]


def test_under_white_light_neutrals_stay_neutral_with_at_most_a_faint_green(charts):
    """Cao et al. (2004): rods brighten and desaturate; their hue shift is small and greenish."""
    for level in LEVELS_CD_M2:
        shown = charts["illuminant/D65", level]
        chroma, hue = shown.chroma[NEUTRALS], shown.hue_deg[NEUTRALS]
        assert chroma.max() < 2.5
        assert level > 3.0 or np.all((chroma < 1.0) | ((hue > 90.0) & (hue < 200.0))), (level, chroma, hue)


@pytest.mark.parametrize("name", FLAMES)
def test_flames_read_as_flames(charts, name):
    """The flame is the brightest thing on the chart and keeps a warm colour at every level
    (a channel-by-channel clip would show it white)."""
    for level in LEVELS_CD_M2:
        shown = charts[name, level]
        flame = shown.lab[-1]
        assert flame[0] > 90.0 and flame[0] >= shown.lab[:, 0].max() - 1e-6
        assert shown.chroma[-1] > 5.0 and _warm(shown.hue_deg[-1:]).all(), (level, flame)
        red, green, blue = shown.srgb[-1].astype(int)
        assert red == 255 and red > green > blue


README_BEESWAX = {
    # level cd/m^2: (most chromatic neutral C*ab, mean C*ab of the 18 colours, blue/red
    # luminance shown over photometric), the README's table
    100: (5.6, 45.2, 1.96), 10: (14.3, 42.4, 1.25), 3: (13.7, 36.5, 1.24), 1: (11.6, 28.7, 1.39),
    0.3: (9.3, 20.8, 1.72), 0.1: (7.5, 14.7, 2.12), 0.03: (5.6, 8.8, 2.55)}


def test_the_readme_table_of_the_beeswax_candle_holds(charts):
    """The README's beeswax figures within 15 % (the ratio's excess over 1 within 15 %)."""
    import abacus
    import colour

    xyz, _, _ = chart_stimuli(abacus.get("candle/beeswax").spd, 1.0)
    photometric = xyz[0, BLUE_PATCH, 1] / xyz[0, RED_PATCH, 1]
    for level, (neutral, colourful, blue_red) in README_BEESWAX.items():
        shown = charts["candle/beeswax", level]
        assert shown.chroma[NEUTRALS].max() == pytest.approx(neutral, rel=0.15), level
        assert shown.chroma[:18].mean() == pytest.approx(colourful, rel=0.15), level
        luminance = colour.Lab_to_XYZ(shown.lab)[:, 1]
        ratio = luminance[BLUE_PATCH] / luminance[RED_PATCH] / photometric
        assert ratio - 1 == pytest.approx(blue_red - 1, rel=0.15), (level, ratio)
