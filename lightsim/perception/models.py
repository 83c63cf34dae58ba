"""What a visitor sees: display images of absolute renders by photopic, mesopic and scotopic
vision, from the render's own XYZ and scotopic channels.

All models share one pipeline: an adaptation state (adapting luminance L_A, photopic and
scotopic; adapting white) → a perceived XYZ in cd/m^2 → Ward's (1994) scale factor from the
world adaptation to the display's → display XYZ relative to the display peak.

* ``photopic`` (L_A >= 5 cd/m^2): CAT16 chromatic adaptation to the adapting white with the
  CIECAM16 degree of adaptation D(L_A) (:mod:`lightsim.perception.cat16`).
* ``mesopic`` (0.005-5 cd/m^2): the CIE 191:2010 adaptation coefficient m and mesopic
  luminance L_mes from the adapting photopic and scotopic luminances
  (:mod:`lightsim.perception.mesopic`) set the level; the colours follow Kirk and O'Brien
  (2011, :mod:`lightsim.perception.kirk2011`): each pixel's rod excitation, from its *scotopic*
  channel, adds cone excitations through the opponent pathways (greener, bluer, lighter, and
  less saturated, more so the darker the pixel), weighted by the rod share 1 - m so that the
  model meets the photopic one at 5 cd/m^2. The gains see retinal illuminance (trolands, the
  pupil of :mod:`lightsim.perception.pupil` at L_mes). The image is exposed so that the
  adapting stimulus shows L_mes, then adapted with CAT16 to the illuminant's white (not to the
  rods' tint, which would cancel the Purkinje shift).
* ``scotopic`` (below 0.005 cd/m^2): rod vision only, achromatic and blue-shifted (Durand and
  Dorsey 2000; the tint of Krawczyk et al. 2005), luminance from the scotopic channel.
* ``exposure``: the plain photographic display image (normalising; for comparison only).

The rod response is always the rendered scotopic channel and the cone excitations the rendered
``cone.L/M/S`` channels, never a guess from RGB.

References
----------
Ward, G. (1994). A Contrast-Based Scalefactor for Luminance Display. Graphics Gems IV.
CIE 191:2010. Recommended System for Mesopic Photometry Based on Visual Performance.
Kirk, A. G. and O'Brien, J. F. (2011). Perceptually based tone mapping for low-light
conditions. ACM Transactions on Graphics, 30(4), 42:1-10. doi:10.1145/1964921.1964937
Krawczyk, G., Myszkowski, K. and Seidel, H.-P. (2005). Perceptual Effects in Real-time Tone
Mapping. Spring Conference on Computer Graphics, 195-202. doi:10.1145/1090122.1090154
Durand, F. and Dorsey, J. (2000). Interactive Tone Mapping. Eurographics Workshop on Rendering,
219-230. doi:10.1007/978-3-7091-6303-0_20
Li, C. et al. (2017). Comprehensive color solutions: CAM16, CAT16, and CAM16-UCS. Color Research
& Application, 42(6), 703-718. doi:10.1002/col.22131
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from lightsim.perception.cat16 import adapt_CAT16, degree_of_adaptation
from lightsim.perception.kirk2011 import (rod_cone_increments_Kirk2011,
                                          smith_pokorny_from_stockman_sharpe,
                                          xyz_from_smith_pokorny)
from lightsim.perception.mesopic import (LOWER_LIMIT_CD_M2, UPPER_LIMIT_CD_M2, V_PRIME_555,
                                         mesopic_adaptation_CIE191)
from lightsim.perception.pupil import pupil_area_mm2, pupil_diameter_StanleyDavies1995
from lightsim.perception.ward1994 import DISPLAY_MAX_CD_M2, scale_factor_Ward1994

__all__ = ["NIGHT_TINT_XYZ", "ADAPTATION_REGIONS", "Adaptation", "estimate_adaptation", "MODELS",
           "choose_model", "perceive"]

_NIGHT_TINT_RGB = np.array([1.05, 0.97, 1.27])
"""Blue tint of rod vision in linear Rec.709 (Krawczyk et al. 2005)."""


def _night_tint_xyz() -> np.ndarray:
    from lightsim.exr import XYZ_TO_REC709

    xyz = np.linalg.inv(XYZ_TO_REC709) @ _NIGHT_TINT_RGB
    return xyz / xyz[1]


NIGHT_TINT_XYZ = _night_tint_xyz()
"""XYZ (Y = 1) of the rod signal's colour."""


@dataclass
class Adaptation:
    """The visitor's adaptation state.

    Attributes
    ----------
    photopic_cd_m2, scotopic_cd_m2 : float
        Adapting luminances (log-average over the adaptation region, or given).
    white_xy : (float, float)
        Chromaticity of the adapting white.
    region : str
        Where it was measured (``view``, ``centre`` or ``given``).
    """

    photopic_cd_m2: float
    scotopic_cd_m2: float
    white_xy: tuple
    region: str


ADAPTATION_REGIONS = ("centre", "view", "painting")
"""Where the visitor's adaptation is measured: the central half of the view (where the camera
frames the painting), the whole view, or the pixels that see a painting (``painting.id``)."""


def estimate_adaptation(xyz: np.ndarray, scotopic: np.ndarray, region: str = "centre",
                        photopic_cd_m2: float | None = None,
                        painting_ids: np.ndarray | None = None,
                        white_xy=None) -> Adaptation:
    """Log-average luminances over ``region`` (``ADAPTATION_REGIONS``) and the adapting white:
    ``white_xy`` (the render's ``illuminant_xy``, the colour of the light on the paintings)
    when given, otherwise the grey world of the region (which a room of warm plaster biases).

    ``painting`` needs the render's (H, W) ``painting_ids`` (0 where no painting is seen).
    ``photopic_cd_m2`` overrides the measured photopic luminance (the scotopic one follows with
    the measured S/P ratio).
    """
    h, w = xyz.shape[:2]
    if region == "centre":
        window = (slice(h // 4, h - h // 4), slice(w // 4, w - w // 4))
    elif region == "view":
        window = (slice(None), slice(None))
    elif region == "painting":
        window = None if painting_ids is None else np.asarray(painting_ids) > 0
        if window is None or not window.any():
            raise ValueError("no pixel of the render sees a painting (no painting.id channel, "
                             "or the paintings are out of view); use --region centre or view")
    else:
        raise ValueError(f"adaptation region must be one of {ADAPTATION_REGIONS}, not "
                         f"{region!r}")
    y = np.clip(xyz[window][..., 1], 1e-9, None)
    ys = np.clip(scotopic[window], 1e-9, None)
    lp = float(np.exp(np.mean(np.log(y))))
    ls = float(np.exp(np.mean(np.log(ys))))
    mean = xyz[window].reshape(-1, 3).mean(axis=0)
    white = (float(mean[0] / mean.sum()), float(mean[1] / mean.sum())) if mean.sum() > 0 else (
        0.3127, 0.3290)
    if white_xy is not None:
        white = (float(white_xy[0]), float(white_xy[1]))
    if photopic_cd_m2 is not None:
        if photopic_cd_m2 <= 0:
            raise ValueError("--adaptation must be a positive luminance in cd/m^2")
        ls, lp, region = ls * photopic_cd_m2 / lp, float(photopic_cd_m2), "given"
    return Adaptation(lp, ls, white, region)


def _white_xyz(xy) -> np.ndarray:
    x, y = xy
    return np.array([x / y, 1.0, (1 - x - y) / y])


def photopic(xyz, scotopic, adaptation: Adaptation, cones=None) -> tuple[np.ndarray, dict]:
    degree = degree_of_adaptation(adaptation.photopic_cd_m2)
    adapted = adapt_CAT16(xyz, _white_xyz(adaptation.white_xy), degree)
    scale = scale_factor_Ward1994(adaptation.photopic_cd_m2)
    return adapted * scale / DISPLAY_MAX_CD_M2, {"degree_of_adaptation": degree,
                                                  "ward_scale": scale}


def _rod_xyz_increment(cones_sp_cd_m2, scotopic, pupil_mm2, rod_share):
    """XYZ (cd/m^2 scale) that the rods add, for Smith-Pokorny cones (..., 3) in cd/m^2."""
    increments = rod_cone_increments_Kirk2011(cones_sp_cd_m2 * pupil_mm2, scotopic * pupil_mm2)
    return (increments * (rod_share / pupil_mm2)) @ xyz_from_smith_pokorny().T


def mesopic(xyz, scotopic, adaptation: Adaptation, cones=None) -> tuple[np.ndarray, dict]:
    if cones is None:
        raise ValueError("the mesopic model needs the render's cone.L, cone.M and cone.S "
                         "channels (rod intrusion acts on cone excitations); render the scene "
                         "again with lightsim render")
    l_mes, m = mesopic_adaptation_CIE191(adaptation.photopic_cd_m2, adaptation.scotopic_cd_m2)
    m, l_mes = float(m), float(l_mes)
    pupil = float(pupil_area_mm2(l_mes))
    cones_sp = np.asarray(cones, np.float64) @ smith_pokorny_from_stockman_sharpe().T
    perceived = xyz + _rod_xyz_increment(cones_sp, np.asarray(scotopic), pupil, 1.0 - m)
    white = _white_xyz(adaptation.white_xy) * adaptation.photopic_cd_m2
    white_cones = np.linalg.solve(xyz_from_smith_pokorny(), white)
    white_perceived = white[1] + _rod_xyz_increment(
        white_cones, np.asarray(adaptation.scotopic_cd_m2), pupil, 1.0 - m)[1]
    degree = degree_of_adaptation(l_mes)
    adapted = adapt_CAT16(perceived, _white_xyz(adaptation.white_xy), degree)
    scale = scale_factor_Ward1994(max(l_mes, 1e-6)) * l_mes / white_perceived
    return adapted * scale / DISPLAY_MAX_CD_M2, {
        "m": m, "mesopic_adaptation_cd_m2": l_mes, "rod_share": 1.0 - m,
        "pupil_mm": float(pupil_diameter_StanleyDavies1995(l_mes)),
        "perceived_adaptation_cd_m2": float(white_perceived), "degree_of_adaptation": degree,
        "ward_scale": scale}


def scotopic_vision(xyz, scotopic, adaptation: Adaptation, cones=None) -> tuple[np.ndarray, dict]:
    # Rod luminance on the photopic-equivalent scale: L_s V'(555).
    rod = np.clip(scotopic, 0, None) * V_PRIME_555
    world = max(adaptation.scotopic_cd_m2 * V_PRIME_555, 1e-9)
    scale = scale_factor_Ward1994(world)
    return rod[..., None] * NIGHT_TINT_XYZ * scale / DISPLAY_MAX_CD_M2, {"ward_scale": scale}


def exposure(xyz, scotopic, adaptation: Adaptation, cones=None) -> tuple[np.ndarray, dict]:
    """Normalising photographic exposure: log-average luminance to 18 % of the display."""
    key = 0.18 / max(adaptation.photopic_cd_m2, 1e-12)
    return xyz * key, {"key_scale": key}


MODELS = {"photopic": photopic, "mesopic": mesopic, "scotopic": scotopic_vision,
          "exposure": exposure}
"""Model name -> ``model(xyz, scotopic, adaptation, cones) -> (display XYZ, parameters)``."""


def choose_model(adaptation: Adaptation) -> str:
    """``auto``: photopic from 5 cd/m^2, scotopic below 0.005 cd/m^2, mesopic between."""
    if adaptation.photopic_cd_m2 >= UPPER_LIMIT_CD_M2:
        return "photopic"
    if adaptation.photopic_cd_m2 <= LOWER_LIMIT_CD_M2:
        return "scotopic"
    return "mesopic"


def perceive(xyz: np.ndarray, scotopic: np.ndarray, model: str = "auto",
             adaptation: Adaptation | None = None,
             cones: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """Display XYZ (relative to the display peak) of an absolute render, and the parameters.

    Parameters
    ----------
    xyz : (H, W, 3) float, cd/m^2
    scotopic : (H, W) float, scotopic cd/m^2
    model : {"auto", "photopic", "mesopic", "scotopic", "exposure"}
    adaptation : Adaptation, optional
        Measured over the image centre when None.
    cones : (H, W, 3) float, optional
        The render's ``cone.L/M/S`` channels (Stockman-Sharpe, 683 lm/W scale); the mesopic
        model needs them.
    """
    adaptation = adaptation or estimate_adaptation(xyz, scotopic)
    name = choose_model(adaptation) if model == "auto" else model
    if name not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose auto or one of {sorted(MODELS)}")
    display, parameters = MODELS[name](np.asarray(xyz, np.float64),
                                       np.asarray(scotopic, np.float64), adaptation, cones)
    return display, {"model": name, "requested": model, "adaptation": asdict(adaptation),
                     **parameters}
