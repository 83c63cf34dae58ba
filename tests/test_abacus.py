"""abacus (first entries): names, photometric quantities, flame model, solar position."""

import math

import numpy as np
import pytest

import abacus
from abacus.flame import flame_temperature_for_cct, sd_flame
from abacus.solar_position import julian_day, solar_coordinates, sun_position
from lightsim.mitsuba import spectra


def test_unknown_name_suggests_the_nearest():
    with pytest.raises(KeyError, match="candle/beeswax"):
        abacus.get("candle/beswax")


def test_candle_spectrum_reaches_its_cct_and_carries_an_intensity():
    import colour

    candle = abacus.get("candle/beeswax")
    assert candle.luminous_intensity_cd > 0
    xyz = colour.sd_to_XYZ(candle.spd.copy().align(colour.SpectralShape(360, 780, 1)))
    cct = colour.temperature.uv_to_CCT_Ohno2013(colour.UCS_to_uv(colour.XYZ_to_UCS(xyz)))[0]
    assert cct == pytest.approx(1900.0, abs=5.0)
    assert spectra.luminance_of(candle.spd) > 0


def _cct(sd):
    import colour

    xyz = colour.sd_to_XYZ(sd.copy().align(colour.SpectralShape(360, 780, 1)))
    return colour.temperature.uv_to_CCT_Ohno2013(colour.UCS_to_uv(colour.XYZ_to_UCS(xyz)))[0]


def test_soot_emissivity_raises_the_cct_above_the_planck_temperature():
    """A 1900 K candle is a 1717 K Planck radiator seen through soot: its grey body has the CCT
    of its temperature, and the soot's lambda^-1.39 tilts 450 nm against 650 nm by exactly
    (450 / 650)^-1.39 on top of Planck's law (written out here)."""
    temperature = flame_temperature_for_cct(1900.0)
    assert temperature == pytest.approx(1717.4, abs=1.0)
    assert _cct(sd_flame(temperature)) == pytest.approx(1900.0, abs=2.0)
    assert _cct(sd_flame(temperature, alpha=0.0)) == pytest.approx(temperature, abs=2.0)
    c2 = 1.438777e-2  # m K, the second radiation constant

    def planck(nm):
        return (nm * 1e-9) ** -5 / math.expm1(c2 / (nm * 1e-9 * temperature))

    flame = sd_flame(temperature)
    assert flame[450] / flame[650] == pytest.approx(
        planck(450) / planck(650) * (450 / 650) ** -1.39, rel=3e-4)  # c2 rounded in colour


@pytest.mark.parametrize("date, calendar, expected", [
    ((1957, 10, 4.81), "gregorian", 2436116.31),   # Meeus (1998) example 7.a
    ((333, 1, 27.5), "julian", 1842713.0),         # Meeus (1998) example 7.b
    ((2000, 1, 1.5), "gregorian", 2451545.0),      # J2000.0
])
def test_julian_day_against_meeus(date, calendar, expected):
    assert julian_day(*date, calendar) == pytest.approx(expected, abs=1e-6)


def test_calendar_reform_is_continuous():
    assert julian_day(1582, 10, 4, "auto") + 1 == julian_day(1582, 10, 15, "auto")


def test_solar_coordinates_against_meeus_example_25a():
    """1992 October 13.0 TD: apparent RA 198.38083 deg, declination -7.78507 deg."""
    ra, dec = solar_coordinates(2448908.5)
    assert ra == pytest.approx(198.38083, abs=0.01)
    assert dec == pytest.approx(-7.78507, abs=0.01)


def test_sun_is_south_at_local_noon_and_high_in_june():
    longitude, latitude = 12.796, 41.963
    jd = julian_day(2024, 6, 20, "gregorian") + (12.0 - longitude / 15.0) / 24.0
    elevation, azimuth = sun_position(jd, latitude, longitude, refraction=False)
    assert azimuth == pytest.approx(180.0, abs=5.0)  # the equation of time moves it a little
    assert elevation == pytest.approx(90 - latitude + 23.44, abs=0.5)


# -- colorimetry ------------------------------------------------------------------------------

@pytest.mark.parametrize("name, cct, sp", [("illuminant/A", 2856.0, 1.41),
                                           ("illuminant/D65", 6504.0, 2.46)])
def test_cie_illuminants_colorimetry(name, cct, sp):
    """CCT of A and D65 (CIE 015), Ra 100 for both (they are the CIE 13.3 references), and the
    S/P ratios 1.41 and 2.46 of the lighting literature."""
    derived = abacus.get(name).colorimetry()
    assert derived["cct_K"] == pytest.approx(cct, abs=3.0)
    assert derived["cri_ra"] == pytest.approx(100.0, abs=0.1)
    assert derived["tm30_rf"] == pytest.approx(100.0, abs=0.1)
    assert derived["sp_ratio"] == pytest.approx(sp, abs=0.01)


def test_d65_luminous_efficacy_of_radiation_matches_an_independent_integral():
    import colour
    import numpy as np

    d65 = colour.SDS_ILLUMINANTS["D65"]
    v = colour.colorimetry.SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]
    w = np.arange(360, 781)
    expected = 683 * np.sum(d65[w] * v[w]) / np.sum(d65[w])
    from abacus.colorimetry import luminous_efficacy_of_radiation

    # abacus integrates to 830 nm (D65 extrapolated flat beyond 780 nm): a few per cent lower.
    assert luminous_efficacy_of_radiation(d65) == pytest.approx(expected, rel=0.15)
    assert luminous_efficacy_of_radiation(d65) < expected


def test_capture_led_stand_in_is_a_4000_k_high_cri_source():
    derived = abacus.get("led/relio-4000k").colorimetry()
    assert 3900 < derived["cct_K"] < 4200
    assert derived["cri_ra"] > 95


@pytest.mark.parametrize("name", ["candle/beeswax", "candle/tallow", "candle/paraffin"])
def test_candles_fall_in_the_published_cct_range_and_sp_ratio(name):
    from abacus.catalogue import CANDLE_CCT_RANGE_K

    derived = abacus.get(name).colorimetry()
    low, high = CANDLE_CCT_RANGE_K
    assert low - 0.5 <= derived["cct_K"] <= high + 0.5
    assert 0.8 <= derived["sp_ratio"] <= 0.9  # candlelight S/P of the literature


@pytest.mark.parametrize("name", sorted(abacus.catalogue.DATA_FLAMES))
def test_every_flame_number_is_cited_within_its_range_or_declared_assumed(name):
    row = abacus.catalogue.DATA_FLAMES[name]
    values = {"cct_K": row["cct_K"], "height_mm": row["geometry"]["height_mm"],
              **{k: row[k] for k in ("luminous_intensity_cd", "luminous_flux_lm") if k in row}}
    for key, value in values.items():
        assert (key in row["evidence"]) != (key in row["assumed"]), key
        if key in row["evidence"]:
            low, high, source = row["evidence"][key]
            assert low <= value <= high, (key, value, low, high)
            assert source
    source = abacus.get(name)
    assert source.assumed == tuple(row["assumed"])
    assert ("ASSUMED" in source.provenance) == bool(row["assumed"])
    assert source.to_json()["assumed"] == list(row["assumed"])


def test_candle_range_spans_the_flame_standards_of_photometry():
    """The unit comparisons behind the candle range: 1 Hefner candle = 0.903 cd = 0.886
    international candles; German paraffin standard candle = 1/0.833 Hefner; Berlin spermaceti
    candle = 1/0.814 Hefner; domestic candles 1.145-1.298 British (~international) candles."""
    hefner = 0.903
    international = hefner / 0.886
    standards = [hefner, hefner / 0.833, hefner / 0.814, 1.145 * international,
                 1.298 * international]
    low, high = abacus.catalogue.CANDLE_INTENSITY_RANGE_CD
    assert low == pytest.approx(min(standards), abs=0.005)
    assert high == pytest.approx(max(standards), abs=0.005)
    assert hefner / 0.833 == pytest.approx(1.084, abs=1e-3)


@pytest.mark.parametrize("name", sorted(abacus.catalogue.DATA_FLAMES))
def test_every_flame_model_reaches_its_target_cct(name):
    source = abacus.get(name)
    assert source.colorimetry()["cct_K"] == pytest.approx(source.parameters["target_cct_K"],
                                                          abs=2.0)
    assert "Hottel" in source.provenance


def test_show_json_has_the_documented_keys(capsys):
    import json

    from lightsim.cli import main

    assert main(["abacus", "show", "candle/beeswax", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    for key in ("name", "cct_K", "duv", "cri_ra", "sp_ratio", "luminous_intensity_cd",
                "provenance"):
        assert key in record
    assert main(["abacus", "show", "candle/beswax"]) == 2


def test_plot_and_export(tmp_path):
    from PIL import Image

    from lightsim.cli import main

    out = tmp_path / "spd.png"
    assert main(["abacus", "plot", "candle/beeswax", "illuminant/D65", "--out", str(out)]) == 0
    with Image.open(out) as image:
        assert image.size[0] > 400
    csv = tmp_path / "tallow.csv"
    assert main(["abacus", "export", "candle/tallow", "--csv", "--out", str(csv)]) == 0
    rows = [line for line in csv.read_text().splitlines() if not line.startswith("#")]
    assert rows[0] == "wavelength_nm,relative_power" and len(rows) == 1 + 471


# -- flicker ----------------------------------------------------------------------------------

def _welch(series, rate):
    from scipy.signal import welch

    return welch(series - series.mean(), fs=rate, nperseg=1024)


def test_still_air_flicker_statistics():
    series = abacus.get("candle/beeswax").flicker(600.0, 60.0, seed=7)
    assert series.std() == pytest.approx(0.01, rel=0.2)
    f, p = _welch(series, 60.0)
    assert p[f < 0.5].sum() / p.sum() > 0.5  # most power below 0.5 Hz


@pytest.mark.parametrize("regime, peak", [("draught", 5.0), ("bundle", 10.0)])
def test_draught_and_bundle_flicker_peaks(regime, peak):
    series = abacus.get("candle/beeswax").flicker(300.0, 120.0, seed=3, regime=regime,
                                                  trend=None)
    assert series.std() == pytest.approx(0.09, rel=0.2)
    f, p = _welch(series, 120.0)
    assert f[p.argmax()] == pytest.approx(peak, rel=0.2)


def test_fire_flicker_frequency_follows_the_flame_size():
    torch = abacus.get("torch/pitch")
    f, p = _welch(torch.flicker(300.0, 60.0, seed=1), 60.0)
    assert f[p.argmax()] == pytest.approx(1.5 / math.sqrt(torch.flame_diameter_m), rel=0.2)


def test_untrimmed_wick_fades_to_thirty_percent_in_twenty_minutes_and_seeds_repeat():
    import numpy as np

    tallow = abacus.get("candle/tallow")
    series = tallow.flicker(1500.0, 10.0, seed=11)
    assert series[:600].mean() == pytest.approx(1.0, abs=0.02)
    at_20_min = series[int(20 * 60 * 10) - 300:int(20 * 60 * 10)].mean()
    assert at_20_min == pytest.approx(0.30, rel=0.05)
    np.testing.assert_array_equal(series, tallow.flicker(1500.0, 10.0, seed=11))
    assert not np.array_equal(series, tallow.flicker(1500.0, 10.0, seed=12))
    with pytest.raises(ValueError, match="too low"):
        tallow.flicker(10.0, 1.0, seed=0, regime="draught")


# -- sun position against pvlib's NREL SPA ------------------------------------------------------

@pytest.mark.parametrize("site, date, hours_ut, calendar", [
    ((41.963, 12.796), (1572, 6, 15), 8.0, "julian"),      # Tivoli, 16th century (Julian)
    ((51.4779, 0.0), (1900, 12, 21), 12.0, "gregorian"),   # Greenwich, winter solstice
    ((-33.87, 151.21), (2024, 3, 20), 1.5, "gregorian"),   # Sydney, equinox morning
])
def test_sun_position_within_a_tenth_of_a_degree_of_pvlib_spa(site, date, hours_ut, calendar):
    pvlib = pytest.importorskip("pvlib")
    import numpy as np

    jd = julian_day(*date, calendar) + hours_ut / 24.0
    unixtime = (jd - 2440587.5) * 86400.0
    year = date[0]
    delta_t = 120.0 if year < 1600 else (-2.8 if year < 1950 else 69.0)
    reference = pvlib.spa.solar_position_numpy(
        np.array([unixtime]), site[0], site[1], 0.0, 1013.25, 12.0, delta_t, 0.5667, numthreads=1)
    # reference: theta, theta0, e, e0, phi (azimuth from north), ...
    apparent_elevation, azimuth = float(reference[2][0]), float(reference[4][0])
    elevation, our_azimuth = sun_position(jd, *site, refraction=True)
    assert elevation == pytest.approx(apparent_elevation, abs=0.1)
    assert (our_azimuth - azimuth + 180) % 360 - 180 == pytest.approx(0.0, abs=0.1)


def _relative(sd, wavelengths):
    import colour

    aligned = sd.copy().align(colour.SpectralShape(360, 830, 1))
    return aligned[wavelengths] / aligned[560.0]


@pytest.mark.parametrize("parametric, table, xy_tolerance", [
    ("illuminant/D@6500", "D65", 1e-5),  # without CIE 015's c2 scaling of the CCT: 4e-5 off
    ("illuminant/D@5000", "D50", 1e-5),
    ("illuminant/blackbody@2856", "A", 1e-4),  # 2848 K with the modern c2: 6e-4 off
])
def test_parametric_illuminants_reproduce_the_cie_tables(parametric, table, xy_tolerance):
    """D@6500 and D@5000 are D65 and D50 (CIE 015's c2 correction of the nominal CCT);
    Planck at 2856 K is illuminant A (2848 K with the old c2 = 1.435e-2)."""
    import colour

    wavelengths = np.arange(380.0, 781.0, 5.0)
    ours = _relative(abacus.get(parametric).spd, wavelengths)
    cie = _relative(colour.SDS_ILLUMINANTS[table], wavelengths)
    np.testing.assert_allclose(ours, cie, rtol=0.01)
    xy = colour.XYZ_to_xy(colour.sd_to_XYZ(abacus.get(parametric).spd))
    xy_cie = colour.XYZ_to_xy(colour.sd_to_XYZ(colour.SDS_ILLUMINANTS[table]))
    np.testing.assert_allclose(xy, xy_cie, atol=xy_tolerance)


@pytest.mark.parametrize("name, message", [
    ("illuminant/D@3000", "outside 4000-25000 K"), ("illuminant/D@26000", "outside"),
    ("illuminant/D", "write illuminant/D@VALUE"), ("illuminant/blackbody@warm", "VALUE"),
    ("illuminant/blackbody@500", "outside 1000-100000"),
])
def test_parametric_values_out_of_range_are_refused(name, message):
    with pytest.raises(ValueError, match=message):
        abacus.get(name)
    with pytest.raises(KeyError, match="illuminant/D@VALUE"):
        abacus.get("illuminant/Dx@5000")
