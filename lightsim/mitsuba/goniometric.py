"""A point emitter whose intensity varies with direction as a measured luminaire's file says
(``goniometric``, a Mitsuba plugin written in Python).

The intensity toward a direction ``w`` (world, from the luminaire) is ``I(gamma, C) S(lambda)``:
``I`` the luminaire's luminous intensity (cd) looked up bilinearly on the regular grid of
:class:`abacus.luminaires.IntensityDistribution`, ``S`` the spectrum scaled to 1 cd
(``lightsim.mitsuba.spectra.scaled_to_luminance``), so the rendered luminous intensity is the
file's in every direction. The type C frame is the emitter's local frame: the nadir (gamma 0)
along local -Z (the direction UsdLux lights emit along), C = 0 along local +X and C = 90 along
+Y. A delta-position emitter: next-event estimation reaches it, BSDF sampling never does.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PLUGIN", "register", "goniometric_emitter"]

PLUGIN = "goniometric"
_REGISTERED: set = set()
_TABLES: dict = {}
"""Candela tables by key: Mitsuba's properties carry numbers and strings, not arrays."""


def register(mi) -> None:
    """Register the plugin with the current Mitsuba variant (once per variant)."""
    if mi.variant() in _REGISTERED:
        return
    import drjit as dr

    class Goniometric(mi.Emitter):
        def __init__(self, props):
            mi.Emitter.__init__(self, props)
            matrix = np.array(props.get("to_world").matrix, np.float64)
            self.position = mi.Point3f(*(float(v) for v in matrix[:3, 3]))
            # rows of the inverse rotation: world direction -> local (scale taken out)
            rotation = matrix[:3, :3] / np.linalg.norm(matrix[:3, :3], axis=0)
            self.rows = [tuple(float(v) for v in row) for row in np.linalg.inv(rotation)]
            self.spectrum = props.get("intensity")      # a spectrum texture of 1 cd
            table = _TABLES[props.get("table")]
            self.n_c, self.n_gamma = table.shape
            self.jit = dr.is_jit_v(mi.Float)
            self.table = mi.Float(table.ravel()) if self.jit else table
            self.gamma_step = math.radians(float(props.get("gamma_step_deg")))
            self.c_step = math.radians(float(props.get("c_step_deg")))
            self.m_flags = mi.EmitterFlags.DeltaPosition

        def _candela(self, w_world, active):
            x, y, z = (r[0] * w_world.x + r[1] * w_world.y + r[2] * w_world.z
                       for r in self.rows)
            cos_gamma = dr.clip(-z, -1.0, 1.0)
            gi = dr.clip(dr.acos(cos_gamma) / self.gamma_step, 0.0, self.n_gamma - 1.0)
            c = dr.atan2(y, x)
            ci = dr.select(c < 0, c + 2 * math.pi, c) / self.c_step
            g0 = dr.minimum(mi.UInt32(gi), self.n_gamma - 2)
            c0 = dr.minimum(mi.UInt32(ci), self.n_c - 2)
            tg, tc = gi - mi.Float(g0), ci - mi.Float(c0)

            def at(cc, gg):
                if not self.jit:                    # scalar variants: one ray at a time
                    return float(self.table[int(cc), int(gg)])
                return dr.gather(mi.Float, self.table, cc * self.n_gamma + gg, active)

            return dr.lerp(dr.lerp(at(c0, g0), at(c0, g0 + 1), tg),
                           dr.lerp(at(c0 + 1, g0), at(c0 + 1, g0 + 1), tg), tc)

        def _spectrum(self, wavelengths, active):
            si = dr.zeros(mi.SurfaceInteraction3f)
            si.wavelengths = wavelengths
            return self.spectrum.eval(si, active)

        def sample_direction(self, it, sample, active=True):
            ds = dr.zeros(mi.DirectionSample3f)
            offset = self.position - it.p
            dist2 = dr.squared_norm(offset)
            dist = dr.sqrt(dist2)
            ds.p, ds.d, ds.dist = self.position, offset / dist, dist
            ds.n = -ds.d
            ds.pdf, ds.delta = 1.0, True
            ds.time = it.time
            ds.emitter = mi.EmitterPtr(self)
            weight = self._spectrum(it.wavelengths, active) * (
                self._candela(-ds.d, active) / dist2)
            return ds, dr.select(active, weight, 0.0)

        def pdf_direction(self, it, ds, active=True):
            return mi.Float(0.0)

        def eval_direction(self, it, ds, active=True):
            return self._spectrum(it.wavelengths, active) * (
                self._candela(-ds.d, active) / dr.squared_norm(self.position - it.p))

        def eval(self, si, active=True):
            return mi.Spectrum(0.0)

        def sample_ray(self, time, wavelength_sample, sample2, sample3, active=True):
            si = dr.zeros(mi.SurfaceInteraction3f)
            wavelengths, spectral = self.spectrum.sample_spectrum(
                si, mi.sample_shifted(wavelength_sample), active)
            d = mi.warp.square_to_uniform_sphere(sample3)
            ray = mi.Ray3f(self.position, d, time, wavelengths)
            return ray, spectral * (self._candela(d, active) * 4 * math.pi)

        def sample_wavelengths(self, si, sample, active=True):
            return self.spectrum.sample_spectrum(si, mi.sample_shifted(sample), active)

        def traverse(self, callback):
            pass

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return f"Goniometric[{self.n_c} x {self.n_gamma} table]"

    mi.register_emitter(PLUGIN, lambda props: Goniometric(props))
    _REGISTERED.add(mi.variant())


def goniometric_emitter(mi, distribution, spectrum_1cd, to_world) -> dict:
    """The Mitsuba dict of a luminaire: ``distribution`` an
    :class:`abacus.luminaires.IntensityDistribution`, ``spectrum_1cd`` a Mitsuba spectrum dict
    of luminous intensity 1 cd, ``to_world`` the light prim's transform (nadir along -Z)."""
    from abacus.luminaires import C_STEP_DEG, GAMMA_STEP_DEG

    import hashlib

    register(mi)
    table = np.ascontiguousarray(distribution.candela, np.float32)
    key = hashlib.sha256(table.tobytes()).hexdigest()[:16]
    _TABLES[key] = table
    return {"type": PLUGIN, "to_world": to_world, "intensity": spectrum_1cd, "table": key,
            "gamma_step_deg": GAMMA_STEP_DEG, "c_step_deg": C_STEP_DEG}
