"""The constants of photometry, defined once for the whole project.

Luminous quantities are radiometric ones weighted by a luminous efficiency function and scaled
by a maximum luminous efficacy: photopic ``K_m * integral(V L)``, scotopic
``K'_m * integral(V' L)``. The two scotopic figures below differ on purpose: CIE 015 rounds
K'_m to 1700 lm/W (the S/P ratios of lighting practice use it), while the CIE 191 mesopic
system fixes V'(555 nm) = 683 / 1699 so that photopic and scotopic luminance agree at 555 nm.

References
----------
CIE 015:2018 Colorimetry, 4th edition. doi:10.25039/TR.015.2018
CIE 191:2010 Recommended System for Mesopic Photometry Based on Visual Performance.
"""

from __future__ import annotations

__all__ = ["K_M", "K_M_SCOTOPIC", "V_PRIME_555"]

K_M = 683.0
"""Maximum luminous efficacy of photopic vision, lm/W (CIE 015:2018)."""

K_M_SCOTOPIC = 1700.0
"""Maximum luminous efficacy of scotopic vision, lm/W (CIE 1951, rounded as in CIE 015)."""

V_PRIME_555 = 683.0 / 1699.0
"""The scotopic efficiency V'(555 nm) of the CIE 191 mesopic system (K'_m = 1699 lm/W there)."""
