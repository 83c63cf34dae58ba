"""Colorimetry derived from a source's spectrum (never stored): CCT, Duv, CRI Ra, TM-30,
S/P ratio and luminous efficacy of radiation.

* CCT and Duv: Ohno (2014) combined method, colour-science's ``uv_to_CCT_Ohno2013``, CIE 1960 uv.
* Ra: CIE 13.3-1995 general colour rendering index.
* Rf, Rg: ANSI/IES TM-30-18.
* S/P ratio: scotopic over photopic luminous quantity,
  ``1700 * integral(V' S) / (683 * integral(V S))`` (CIE 1951 V', CIE 1924/1931 V).
* LER: luminous efficacy of radiation, ``683 * integral(V S) / integral(S)`` over 360-830 nm, lm/W.

References
----------
Ohno, Y. (2014). Practical Use and Calculation of CCT and Duv. LEUKOS, 10(1), 47-55.
doi:10.1080/15502724.2014.839020
CIE 13.3-1995. Method of Measuring and Specifying Colour Rendering Properties of Light Sources.
ANSI/IES TM-30-18. IES Method for Evaluating Light Source Color Rendition.
CIE 015:2018 Colorimetry, 4th edition. doi:10.25039/TR.015.2018
"""

from __future__ import annotations

import numpy as np

from abacus.photometry import K_M, K_M_SCOTOPIC

__all__ = ["K_M", "K_M_SCOTOPIC", "WAVELENGTHS_NM", "cct_duv", "cri_ra", "tm30", "sp_ratio",
           "luminous_efficacy_of_radiation", "colorimetry", "on_grid"]

WAVELENGTHS_NM = np.arange(360.0, 831.0, 1.0)
"""The project's spectral grid, 360-830 nm by 1 nm (Mitsuba's visible range)."""


def on_grid(sd, outside: str = "zero") -> np.ndarray:
    """A colour ``SpectralDistribution`` sampled on :data:`WAVELENGTHS_NM`, float64; beyond
    its own range ``outside`` = "zero" (colorimetry) or "edge" (its end values, for emission)."""
    import colour

    sd = sd.copy()
    edge = None if outside == "edge" else 0.0
    sd.extrapolator_kwargs = {"method": "Constant", "left": edge, "right": edge}
    return sd.align(colour.SpectralShape(360, 830, 1)).values.astype(np.float64)


def _lef(name: str) -> np.ndarray:
    import colour

    table = (colour.colorimetry.SDS_LEFS_PHOTOPIC if name == "photopic"
             else colour.colorimetry.SDS_LEFS_SCOTOPIC)
    key = ("CIE 1924 Photopic Standard Observer" if name == "photopic"
           else "CIE 1951 Scotopic Standard Observer")
    return on_grid(table[key])


def cct_duv(sd) -> tuple[float, float]:
    """(CCT in K, Duv) of a spectral distribution (Ohno 2014)."""
    import colour

    with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
        xyz = colour.sd_to_XYZ(sd.copy().align(colour.SpectralShape(360, 780, 1)))
    uv = colour.UCS_to_uv(colour.XYZ_to_UCS(xyz))
    cct, duv = colour.temperature.uv_to_CCT_Ohno2013(uv)
    return float(cct), float(duv)


def cri_ra(sd) -> float:
    """CIE 13.3 general colour rendering index Ra."""
    import colour

    with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
        return float(colour.colour_rendering_index(sd.copy()))


def tm30(sd) -> tuple[float, float]:
    """(Rf, Rg) of ANSI/IES TM-30-18."""
    import colour

    with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
        spec = colour.quality.colour_fidelity_index_ANSIIESTM3018(sd.copy(), additional_data=True)
    return float(spec.R_f), float(spec.R_g)


def sp_ratio(sd) -> float:
    """Scotopic to photopic ratio S/P of the source."""
    values = on_grid(sd)
    scotopic = K_M_SCOTOPIC * np.trapezoid(values * _lef("scotopic"), WAVELENGTHS_NM)
    photopic = K_M * np.trapezoid(values * _lef("photopic"), WAVELENGTHS_NM)
    return float(scotopic / photopic)


def luminous_efficacy_of_radiation(sd) -> float:
    """LER, lm/W: 683 integral(V S) / integral(S) over 360-830 nm."""
    values = on_grid(sd)
    return float(K_M * np.trapezoid(values * _lef("photopic"), WAVELENGTHS_NM)
                 / np.trapezoid(values, WAVELENGTHS_NM))


def colorimetry(sd) -> dict:
    """Every derived quantity of a spectrum, as a JSON-ready dict."""
    cct, duv = cct_duv(sd)
    rf, rg = tm30(sd)
    return {"cct_K": cct, "duv": duv, "cri_ra": cri_ra(sd), "tm30_rf": rf, "tm30_rg": rg,
            "sp_ratio": sp_ratio(sd), "ler_lm_per_W": luminous_efficacy_of_radiation(sd)}
