"""CIE 191:2010 mesopic photometry: the adaptation coefficient m and the mesopic luminance.

The system (MES2) weights photopic and scotopic luminous efficiency,
``M(m) V_mes(lambda) = m V(lambda) + (1 - m) V'(lambda)``, so that a stimulus of photopic
luminance L_p and scotopic luminance L_s (scotopic cd/m^2) has the mesopic luminance

    L_mes = (m L_p + (1 - m) L_s V'(lambda_0)) / (m + (1 - m) V'(lambda_0)),
    V'(lambda_0) = 683 / 1699 at lambda_0 = 555 nm,

with ``m = a + b log10(L_mes)`` (a = 0.7670, b = 0.3334), m = 1 from L_mes >= 5 cd/m^2 and
m = 0 at or below 0.005 cd/m^2. The standard solves the pair by fixed-point iteration; the
fixed point is found here by bisection on m, which converges for every S/P ratio (Melgosa et al.
2017 show the fixed-point iteration can fail at high S/P and high luminance).

References
----------
CIE 191:2010. Recommended System for Mesopic Photometry Based on Visual Performance. ISBN
978-3-901906-88-6.
Melgosa, M. et al. (2017). Improved computation of the adaptation coefficient in the CIE system
of mesopic photometry. Optics Express, 25(15), 17226-17237. doi:10.1364/OE.25.017226
"""

from __future__ import annotations

import numpy as np

from abacus.photometry import V_PRIME_555

__all__ = ["A_MES2", "B_MES2", "V_PRIME_555", "LOWER_LIMIT_CD_M2", "UPPER_LIMIT_CD_M2",
           "mesopic_luminance_from_m", "mesopic_adaptation_CIE191"]

A_MES2, B_MES2 = 0.7670, 0.3334
"""Coefficients of m = a + b log10(L_mes) (CIE 191:2010)."""
LOWER_LIMIT_CD_M2, UPPER_LIMIT_CD_M2 = 0.005, 5.0
"""Mesopic range of the system, photopic-equivalent luminance."""


def mesopic_luminance_from_m(m, photopic_cd_m2, scotopic_cd_m2):
    """``L_mes`` for a given adaptation coefficient (arrays broadcast)."""
    m = np.asarray(m, dtype=np.float64)
    return (m * photopic_cd_m2 + (1 - m) * scotopic_cd_m2 * V_PRIME_555) / (
        m + (1 - m) * V_PRIME_555)


def mesopic_adaptation_CIE191(photopic_cd_m2, scotopic_cd_m2, iterations: int = 60):
    """(L_mes, m) of the CIE 191 system for photopic and scotopic adaptation luminances.

    Parameters
    ----------
    photopic_cd_m2, scotopic_cd_m2 : float or ndarray
        Adaptation luminances (scotopic in scotopic cd/m^2: S/P ratio times L_p).
    iterations : int
        Bisection steps (60 resolve m to 1e-18).

    Returns
    -------
    (L_mes, m) with the shape of the inputs.
    """
    lp = np.asarray(photopic_cd_m2, dtype=np.float64)
    ls = np.asarray(scotopic_cd_m2, dtype=np.float64)
    lp, ls = np.broadcast_arrays(lp, ls)
    if np.any(lp < 0) or np.any(ls < 0):
        raise ValueError("adaptation luminances must be non-negative")

    def residual(m):
        lmes = np.maximum(mesopic_luminance_from_m(m, lp, ls), 1e-300)
        target = np.clip(A_MES2 + B_MES2 * np.log10(lmes), 0.0, 1.0)
        return m - target

    low, high = np.zeros_like(lp), np.ones_like(lp)
    # residual(0) <= 0 <= residual(1): m - clip(...) is monotone enough in m for bisection.
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        positive = residual(mid) > 0
        high = np.where(positive, mid, high)
        low = np.where(positive, low, mid)
    m = 0.5 * (low + high)
    return mesopic_luminance_from_m(m, lp, ls), m
