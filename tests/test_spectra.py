"""Spectra handed to Mitsuba and the photometric constants."""

import numpy as np
import pytest

from lightsim.mitsuba import spectra


def test_film_y_to_luminance_constant():
    """Mitsuba's hdrfilm divides Y by its own ybar integral (106.7502593): film Y of a flat
    spectrum seen directly, times LUMINANCE_PER_FILM_Y, is its CIE luminance to 0.03 %
    (colour's 106.857 as the factor would read 0.1 % high)."""
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 1},
        "sky": {"type": "constant", "radiance": {"type": "uniform",
                                                                   "value": 1.0}},
        "sensor": {"type": "perspective",
                   "film": {"type": "hdrfilm", "width": 64, "height": 64, "pixel_format": "xyz",
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 256}}})
    film_y = float(np.array(mi.render(scene))[..., 1].mean())
    flat = spectra.luminance(np.ones(spectra.WAVELENGTHS_NM.shape))  # 683 * 106.857 (CIE table)
    assert film_y * spectra.LUMINANCE_PER_FILM_Y == pytest.approx(flat, rel=3e-4)


def test_luminance_agrees_with_colour_science():
    """683 lm/W times the integral of V against colour-science's own luminous flux (its K_m and
    its CIE 1924 photopic table), for a flat and a Planck spectrum."""
    import colour

    wavelengths = spectra.WAVELENGTHS_NM
    planck = colour.colorimetry.planck_law(wavelengths * 1e-9, 2856.0) * 1e-9
    for values in (np.ones_like(wavelengths), planck):
        sd = colour.SpectralDistribution(values, wavelengths)
        assert spectra.luminance(values) == pytest.approx(colour.luminous_flux(sd), rel=1e-4)


def test_srgb_encoding_agrees_with_colour_science():
    from lightsim.display import srgb_encode
    import colour

    linear = np.concatenate([np.linspace(0.0, 0.004, 41), np.linspace(0.004, 1.0, 200)])
    np.testing.assert_allclose(srgb_encode(linear), colour.cctf_encoding(linear, "sRGB"),
                               atol=1e-7)


@pytest.mark.parametrize("rgb", [(1, 1, 1), (1, 0.2, 0.1), (0.0, 0.0, 1.0)])
def test_rgb_emission_has_the_usdlux_luminance(rgb):
    radiance = spectra.rgb_emission_spectrum(rgb, 250.0)
    assert spectra.luminance(radiance) == pytest.approx(250.0 * spectra.rgb_luminance(rgb))


def test_white_emission_is_d65_shaped():
    import colour

    radiance = spectra.rgb_emission_spectrum((1, 1, 1), 1.0)
    xyz = radiance @ spectra.cmfs_xyz()
    np.testing.assert_allclose(colour.XYZ_to_xy(xyz), (0.3127, 0.3290), atol=5e-4)


def test_invalid_spectra_are_refused():
    with pytest.raises(ValueError):
        spectra.mitsuba_spectrum(np.full(spectra.WAVELENGTHS_NM.size, np.nan))
    with pytest.raises(ValueError):
        spectra.mitsuba_spectrum(np.ones(10))
    with pytest.raises(ValueError):
        spectra.rgb_emission_spectrum((1, -1, 0), 1.0)
