"""The object every abacus entry is: a spectrum, a photometric quantity, geometry, flicker and
provenance, with its colorimetry derived on demand."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

__all__ = ["Source", "equivalent_sphere_radius_m"]


def equivalent_sphere_radius_m(geometry: dict) -> float:
    """Radius (m) of the sphere with the flame ellipsoid's horizontal projected area,
    ``sqrt(a c)`` for semi-axes a (width/2) and c (height/2)."""
    a = geometry.get("width_mm", 10.0) / 2000.0
    c = geometry.get("height_mm", geometry.get("width_mm", 10.0)) / 2000.0
    return math.sqrt(a * c)


@dataclass
class Source:
    """A light source of the catalogue.

    Attributes
    ----------
    name : str
        Stable name, ``family/variety``.
    kind : str
        ``flame``, ``illuminant``, ``led``, ``moon``, ``daylight``.
    spd : colour.SpectralDistribution
        Relative spectral power distribution (its scale carries no meaning).
    luminous_intensity_cd : float or None
        Luminous intensity in the horizontal direction, cd.
    luminous_flux_lm : float or None
        Total luminous flux, lm (used when no intensity is given).
    illuminance_lx : float or None
        Illuminance on a surface facing the source, lx (distant sources).
    geometry : dict
        Emitting shape and size, mm (``shape``, ``width_mm``, ``height_mm``,
        ``centre_above_wick_mm``).
    measured : bool
        True for measured spectra, False for models.
    assumed : tuple of str
        The numbers (``cct_K``, ``luminous_intensity_cd``, ``height_mm``, ``spd``...) that no
        publication reachable when the entry was written gives: placeholders, not data.
    provenance : str
        Where the spectrum and the numbers come from (full citations).
    flicker_regime, flicker_trend : str or None
        Defaults for :meth:`flicker`.
    flame_diameter_m : float or None
        Base diameter of large flames, m (sets the ``fire`` flicker frequency).
    parameters : dict
        Model parameters (temperature, exponent...).
    """

    name: str
    kind: str
    spd: object
    luminous_intensity_cd: float | None = None
    luminous_flux_lm: float | None = None
    illuminance_lx: float | None = None
    geometry: dict = field(default_factory=dict)
    measured: bool = False
    assumed: tuple = ()
    provenance: str = ""
    flicker_regime: str | None = None
    flicker_trend: str | None = None
    flame_diameter_m: float | None = None
    parameters: dict = field(default_factory=dict)

    sky_model: ClassVar[str | None] = None
    """``sunsky``, ``overcast`` or ``moon`` for the sources whose light depends on a site, date
    and hour (rendered by ``lightsim.mitsuba.sky``); None for the others."""

    # -- derived ----------------------------------------------------------------------------
    def colorimetry(self) -> dict:
        """CCT, Duv, Ra, TM-30 Rf/Rg, S/P ratio and LER, computed from ``spd``."""
        from abacus.colorimetry import colorimetry

        return colorimetry(self.spd)

    def flicker(self, duration_s: float, rate_hz: float = 60.0, seed: int = 0,
                regime: str | None = None, trend: str | None = "default") -> np.ndarray:
        """Relative intensity over time (mean 1), see :func:`abacus.flicker.flicker`."""
        from abacus.flicker import flicker

        regime = regime or self.flicker_regime
        if regime is None:
            raise ValueError(f"{self.name} does not flicker")
        return flicker(duration_s, rate_hz, seed, regime,
                       self.flicker_trend if trend == "default" else trend,
                       self.flame_diameter_m)

    def photometric(self) -> tuple[str, float]:
        """(quantity, value): ``luminous_intensity_cd``, ``luminous_flux_lm`` or
        ``illuminance_lx``, in that order of preference."""
        for key in ("luminous_intensity_cd", "luminous_flux_lm", "illuminance_lx"):
            value = getattr(self, key)
            if value is not None:
                return key, float(value)
        raise ValueError(f"{self.name} has no photometric quantity")

    def to_json(self) -> dict:
        """JSON-ready record: the entry, its photometric quantity and derived colorimetry."""
        record = {"name": self.name, "kind": self.kind, "measured": self.measured,
                  "assumed": list(self.assumed), "geometry": self.geometry,
                  "parameters": self.parameters, "flicker": self.flicker_regime,
                  "provenance": self.provenance}
        for key in ("luminous_intensity_cd", "luminous_flux_lm", "illuminance_lx"):
            if getattr(self, key) is not None:
                record[key] = getattr(self, key)
        record.update(self.colorimetry())
        return record
