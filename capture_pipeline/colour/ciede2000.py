"""CIEDE2000 colour difference, with the variant Metamorfoze prescribes (S_L = 1).

The standard formula (Luo, Cui and Rigg 2001; implementation notes and test data of Sharma, Wu
and Dalal 2005) weights lightness differences by S_L = 1 + 0.015 (L' - 50)^2 /
sqrt(20 + (L' - 50)^2), which forgives differences in light and dark tones. Metamorfoze, the
Dutch guideline for heritage imaging, evaluates with S_L = 1: a lightness error counts the same
at every lightness. ``unit_lightness_weight=True`` gives that variant; everything else is the
standard formula (checked against colour-science's implementation in the tests).

References
----------
Luo, M. R., Cui, G. and Rigg, B. (2001). The development of the CIE 2000 colour-difference
formula: CIEDE2000. Color Research & Application, 26(5), 340-350. doi:10.1002/col.1049
Sharma, G., Wu, W. and Dalal, E. N. (2005). The CIEDE2000 color-difference formula:
Implementation notes, supplementary test data, and mathematical observations. Color Research &
Application, 30(1), 21-30. doi:10.1002/col.20070
van Dormolen, H. (2012). Metamorfoze Preservation Imaging Guidelines, version 1.0. Metamorfoze.
"""

from __future__ import annotations

import numpy as np

__all__ = ["delta_E_CIE2000"]


def delta_E_CIE2000(lab_1, lab_2, unit_lightness_weight: bool = False) -> np.ndarray:
    """(...,) CIEDE2000 between (..., 3) CIELAB arrays; S_L = 1 if ``unit_lightness_weight``."""
    L1, a1, b1 = np.moveaxis(np.asarray(lab_1, dtype=np.float64), -1, 0)
    L2, a2, b2 = np.moveaxis(np.asarray(lab_2, dtype=np.float64), -1, 0)
    c_mean = (np.hypot(a1, b1) + np.hypot(a2, b2)) / 2
    g = 0.5 * (1 - np.sqrt(c_mean ** 7 / (c_mean ** 7 + 25.0 ** 7)))
    a1p, a2p = (1 + g) * a1, (1 + g) * a2
    c1p, c2p = np.hypot(a1p, b1), np.hypot(a2p, b2)
    h1p = np.degrees(np.arctan2(b1, a1p)) % 360
    h2p = np.degrees(np.arctan2(b2, a2p)) % 360
    chromatic = c1p * c2p != 0
    dh = h2p - h1p
    dh = np.where(dh > 180, dh - 360, np.where(dh < -180, dh + 360, dh))
    dh = np.where(chromatic, dh, 0.0)
    dL, dC = L2 - L1, c2p - c1p
    dH = 2 * np.sqrt(c1p * c2p) * np.sin(np.radians(dh / 2))
    L_mean, cp_mean = (L1 + L2) / 2, (c1p + c2p) / 2
    h_sum = h1p + h2p
    h_mean = np.where(np.abs(h1p - h2p) > 180,
                      np.where(h_sum < 360, (h_sum + 360) / 2, (h_sum - 360) / 2), h_sum / 2)
    h_mean = np.where(chromatic, h_mean, h_sum)
    t = (1 - 0.17 * np.cos(np.radians(h_mean - 30)) + 0.24 * np.cos(np.radians(2 * h_mean))
         + 0.32 * np.cos(np.radians(3 * h_mean + 6)) - 0.20 * np.cos(np.radians(4 * h_mean - 63)))
    rotation = 30 * np.exp(-(((h_mean - 275) / 25) ** 2))
    r_c = 2 * np.sqrt(cp_mean ** 7 / (cp_mean ** 7 + 25.0 ** 7))
    s_l = np.ones_like(L_mean) if unit_lightness_weight else \
        1 + 0.015 * (L_mean - 50) ** 2 / np.sqrt(20 + (L_mean - 50) ** 2)
    s_c = 1 + 0.045 * cp_mean
    s_h = 1 + 0.015 * cp_mean * t
    r_t = -np.sin(np.radians(2 * rotation)) * r_c
    return np.sqrt((dL / s_l) ** 2 + (dC / s_c) ** 2 + (dH / s_h) ** 2
                   + r_t * (dC / s_c) * (dH / s_h))
