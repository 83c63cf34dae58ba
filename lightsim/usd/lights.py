"""UsdLux lights to Mitsuba emitters, in absolute units.

Emission follows the UsdLux specification (the 2024 clarification of quantities and units):
``L = intensity * 2^exposure * color`` (times the luminance-normalised blackbody colour when
``enableColorTemperature``), in nits (cd/m^2) for area lights, divided by the world-space
surface area when ``normalize``; a DistantLight's illuminance is ``L * pi sin^2(angle/2)`` and
exactly ``intensity`` lux when normalised. USD lights emit along local -Z, Mitsuba's along +Z.

``treatAsPoint`` SphereLights become Mitsuba ``point`` emitters with the luminous intensity of the
sphere they stand for, ``I = L pi r^2`` (cd), so the hint never changes the light received far
away. A ``shaping:cone:angle`` on such a point becomes a ``spot``.

Mitsuba samples sphere lights through the cone they subtend in single precision: a sphere whose
(radius / distance)^2 falls near 1e-6 (a 5 mm flame seen from 3 m) loses a few per cent of its
light; ``treatAsPoint`` avoids it for such distant, tiny sources.

A SphereLight with a luminaire file in UsdLuxShapingAPI's ``asset inputs:shaping:ies:file`` (IES
LM-63 ``.ies`` or EULUMDAT ``.ldt``, :mod:`abacus.luminaires`) becomes a point at its centre
whose luminous intensity in every direction is the file's (cd, the type C frame's nadir along
the light's local -Z, C = 0 along +X; :mod:`lightsim.mitsuba.goniometric`); its spectrum comes
from ``asset abacus:spd`` (CSV or IES TM-27 XML), else from its ``abacus:source`` entry, else
from its UsdLux colour. UsdLux intensity, exposure and ``shaping:ies:normalize`` are then
ignored (the file's candela are absolute).

A light prim with ``string abacus:source`` takes that abacus entry's spectrum, scaled so that the
entry's luminous intensity (cd, along the light's reference direction) or flux (lm) is exact for
the prim's geometry; its UsdLux intensity and colour are then ignored (logged).

References
----------
Pixar / NVIDIA (2024). Clarification of UsdLux Quantities and Behavior. OpenUSD proposals,
``usdlux-clarification``.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from lightsim.errors import SceneError
from lightsim.mitsuba import spectra

__all__ = ["LIGHT_TYPES", "LightTranslator"]

LOGGER = logging.getLogger(__name__)

# Rotation of 180 degrees about X: Mitsuba's +Z emitters face USD's -Z.
_FLIP_Z = np.diag([1.0, -1.0, -1.0, 1.0])


def _mi_transform(mi, row_matrix: np.ndarray):
    """Mitsuba transform from a USD row-vector matrix."""
    return mi.ScalarTransform4f(np.ascontiguousarray(row_matrix.T))


def _frame(matrix):
    """Orthonormal rotation part and per-axis scales of a row-vector matrix."""
    axes = matrix[:3, :3]
    scales = np.linalg.norm(axes, axis=1)
    return axes / scales[:, None], scales


class LightTranslator:
    """Translate light prims into Mitsuba emitter dicts.

    Parameters
    ----------
    mi : module
    info : lightsim.usd.stage.StageInfo
    warn : callable(prim, message)
    """

    def __init__(self, mi, info, warn):
        self.mi = mi
        self.info = info
        self.warn = warn
        self.report: list[dict] = []

    # -- emission ---------------------------------------------------------------------------
    def _attr(self, prim, name, default):
        attr = prim.GetAttribute(name)
        value = attr.Get() if attr and attr.HasValue() else None
        return default if value is None else value

    def _usd_luminance_scalar(self, prim, size_factor: float) -> float:
        intensity = float(self._attr(prim, "inputs:intensity", 1.0))
        exposure = float(self._attr(prim, "inputs:exposure", 0.0))
        scalar = intensity * 2.0**exposure
        if bool(self._attr(prim, "inputs:normalize", False)):
            scalar /= size_factor
        if not math.isfinite(scalar) or scalar < 0:
            raise SceneError(f"intensity * 2^exposure = {scalar} must be finite and >= 0",
                             prim_path=str(prim.GetPath()), file=str(self.info.path))
        return scalar

    def _usd_spectrum(self, prim, scalar: float) -> np.ndarray:
        colour = [float(c) for c in self._attr(prim, "inputs:color", (1.0, 1.0, 1.0))]
        try:
            if bool(self._attr(prim, "inputs:enableColorTemperature", False)):
                temperature = float(self._attr(prim, "inputs:colorTemperature", 6500.0))
                return spectra.blackbody_emission_spectrum(temperature, colour, scalar)
            return spectra.rgb_emission_spectrum(colour, scalar)
        except ValueError as error:
            raise SceneError(str(error), prim_path=str(prim.GetPath()),
                             file=str(self.info.path)) from None

    def _abacus(self, prim):
        name = self._attr(prim, "abacus:source", "")
        if not name:
            return None
        import abacus

        try:
            source = abacus.get(str(name))
        except (KeyError, ValueError) as error:
            raise SceneError(str(error.args[0]), prim_path=str(prim.GetPath()),
                             file=str(self.info.path)) from None
        LOGGER.info("%s: abacus:source %s; UsdLux intensity and color are ignored",
                    prim.GetPath(), name)
        return source

    def _area_radiance(self, prim, area_m2: float, projected_m2: float) -> np.ndarray:
        """Spectral radiance of a Lambertian emitter of the given geometry."""
        source = self._abacus(prim)
        if source is None:
            return self._usd_spectrum(prim, self._usd_luminance_scalar(prim, area_m2))
        shape = spectra.sd_to_array(source.spd)
        if source.luminous_intensity_cd is not None:
            luminance = source.luminous_intensity_cd / projected_m2
        else:
            luminance = source.luminous_flux_lm / (math.pi * area_m2)
        return spectra.scaled_to_luminance(shape, luminance)

    def _record(self, prim, kind, spectrum, **extra):
        source = self._attr(prim, "abacus:source", "")
        self.report.append({"prim": str(prim.GetPath()), "mitsuba": kind,
                            "photometric": float(spectra.luminance(spectrum)),
                            "abacus_source": str(source) or None, **extra})

    # -- light types ------------------------------------------------------------------------
    def sphere(self, prim, matrix):
        rotation, scales = _frame(matrix)
        radius = float(self._attr(prim, "inputs:radius", 0.5)) * float(scales.max())
        if not np.allclose(scales, scales[0], rtol=1e-4):
            self.warn(prim, "non-uniform scale on a SphereLight: its largest scale is used")
        if radius <= 0:
            raise SceneError("SphereLight radius must be > 0", prim_path=str(prim.GetPath()),
                             file=str(self.info.path))
        centre = matrix[3, :3]
        luminaire = self._luminaire(prim, matrix)
        if luminaire is not None:
            return luminaire
        if bool(self._attr(prim, "treatAsPoint", False)):
            return self._point(prim, matrix, radius)
        radiance = self._area_radiance(prim, 4 * math.pi * radius**2, math.pi * radius**2)
        self._record(prim, "sphere", radiance, unit="cd/m^2", radius_m=radius)
        return {"type": "sphere", "center": [float(c) for c in centre], "radius": radius,
                "bsdf": {"type": "diffuse", "reflectance": 0.0},
                "emitter": {"type": "area", "radiance": spectra.mitsuba_spectrum(radiance)}}

    def _asset(self, prim, name):
        """Resolved path of an authored asset attribute, None when not authored."""
        attr = prim.GetAttribute(name)
        value = attr.Get() if attr and attr.HasAuthoredValue() else None
        if value is None or not value.path:
            return None
        if not value.resolvedPath:
            raise SceneError(f"{name} @{value.path}@ cannot be found; give a path relative "
                             "to the layer that authors it", prim_path=str(prim.GetPath()),
                             file=str(self.info.path))
        return value.resolvedPath

    def luminaire_of(self, prim):
        """(the luminaire file's path, its intensity distribution, the spectrum scaled to 1 cd
        (471,)) of a light with ``inputs:shaping:ies:file``, or None without one."""
        from abacus.luminaires import read_luminaire, read_spd

        path = self._asset(prim, "inputs:shaping:ies:file")
        if path is None:
            return None
        where = {"prim_path": str(prim.GetPath()), "file": str(self.info.path)}
        spd_path = self._asset(prim, "abacus:spd")
        try:
            distribution = read_luminaire(path)
            shape = (spectra.sd_to_array(read_spd(spd_path)) if spd_path is not None else None)
        except ValueError as error:
            raise SceneError(str(error), **where) from None
        if shape is None:
            source = self._abacus(prim)
            shape = (spectra.sd_to_array(source.spd) if source is not None
                     else self._usd_spectrum(prim, 1.0))
        return path, distribution, spectra.scaled_to_luminance(shape, 1.0)

    def _luminaire(self, prim, matrix):
        """The goniometric point of a light with a luminaire file, or None without one."""
        from lightsim.mitsuba.goniometric import goniometric_emitter

        found = self.luminaire_of(prim)
        if found is None:
            return None
        path, distribution, spectrum = found
        if self._attr(prim, "inputs:shaping:ies:angleScale", 0.0):
            self.warn(prim, "shaping:ies:angleScale is not applied: the file's angles are used")
        summary = distribution.summary()
        self._record(prim, "goniometric", spectrum * summary["peak_cd"], unit="cd (peak)",
                     luminaire=path, flux_lm=summary["flux_lm"],
                     beam_angle_deg=summary["beam_angle_deg"])
        return goniometric_emitter(self.mi, distribution, spectra.mitsuba_spectrum(spectrum),
                                   _mi_transform(self.mi, matrix))

    def _point_intensity(self, prim, radius):
        """Luminous-intensity spectrum of a SphereLight of ``radius`` m seen from afar."""
        source = self._abacus(prim)
        if source is None:
            scalar = self._usd_luminance_scalar(prim, 4 * math.pi * radius**2)
            return self._usd_spectrum(prim, scalar * math.pi * radius**2)
        shape = spectra.sd_to_array(source.spd)
        if source.luminous_intensity_cd is not None:
            return spectra.scaled_to_luminance(shape, source.luminous_intensity_cd)
        return spectra.scaled_to_luminance(shape, source.luminous_flux_lm / (4 * math.pi))

    def point_equivalent(self, prim, matrix):
        """(position (3,) m, luminous-intensity spectrum (471,)) of a SphereLight: the point
        light a real-time shader would use for it."""
        _, scales = _frame(matrix)
        radius = float(self._attr(prim, "inputs:radius", 0.5)) * float(scales.max())
        return matrix[3, :3].copy(), self._point_intensity(prim, radius)

    def _point(self, prim, matrix, radius):
        intensity = self._point_intensity(prim, radius)
        position = [float(c) for c in matrix[3, :3]]
        cone = prim.GetAttribute("inputs:shaping:cone:angle")
        angle = float(cone.Get()) if cone and cone.HasAuthoredValue() else 180.0
        if angle < 90.0:
            self._record(prim, "spot", intensity, unit="cd", cone_angle_deg=angle)
            softness = float(self._attr(prim, "inputs:shaping:cone:softness", 0.0))
            rotation, _ = _frame(matrix)
            axis = -rotation[2]
            to_world = self.mi.ScalarTransform4f().look_at(
                origin=position, target=[p + a for p, a in zip(position, axis)],
                up=[float(c) for c in (rotation[1] if abs(axis[1]) < 0.99 else rotation[0])])
            return {"type": "spot", "to_world": to_world, "cutoff_angle": angle,
                    "beam_width": angle * (1.0 - float(np.clip(softness, 0, 1))),
                    "intensity": spectra.mitsuba_spectrum(intensity)}
        if angle < 180.0:
            self.warn(prim, f"shaping:cone:angle {angle} >= 90 deg on a point is not rendered")
        self._record(prim, "point", intensity, unit="cd")
        return {"type": "point", "position": position,
                "intensity": spectra.mitsuba_spectrum(intensity)}

    def disk(self, prim, matrix):
        rotation, scales = _frame(matrix)
        radius = float(self._attr(prim, "inputs:radius", 0.5))
        area = math.pi * radius**2 * scales[0] * scales[1]
        radiance = self._area_radiance(prim, area, area)
        self._record(prim, "disk", radiance, unit="cd/m^2")
        local = np.diag([radius, radius, 1.0, 1.0]) @ _FLIP_Z
        return {"type": "disk", "to_world": _mi_transform(self.mi, local @ matrix),
                "bsdf": {"type": "diffuse", "reflectance": 0.0},
                "emitter": {"type": "area", "radiance": spectra.mitsuba_spectrum(radiance)}}

    def rect(self, prim, matrix):
        rotation, scales = _frame(matrix)
        width = float(self._attr(prim, "inputs:width", 1.0))
        height = float(self._attr(prim, "inputs:height", 1.0))
        area = width * height * scales[0] * scales[1]
        if prim.GetAttribute("inputs:texture:file") and \
                prim.GetAttribute("inputs:texture:file").HasAuthoredValue():
            self.warn(prim, "RectLight texture:file is not supported; emission is uniform")
        radiance = self._area_radiance(prim, area, area)
        self._record(prim, "rectangle", radiance, unit="cd/m^2")
        local = np.diag([width / 2, height / 2, 1.0, 1.0]) @ _FLIP_Z
        return {"type": "rectangle", "to_world": _mi_transform(self.mi, local @ matrix),
                "bsdf": {"type": "diffuse", "reflectance": 0.0},
                "emitter": {"type": "area", "radiance": spectra.mitsuba_spectrum(radiance)}}

    def cylinder(self, prim, matrix):
        rotation, scales = _frame(matrix)
        radius = float(self._attr(prim, "inputs:radius", 0.5)) * float(max(scales[1], scales[2]))
        length = float(self._attr(prim, "inputs:length", 1.0)) * float(scales[0])
        area = 2 * math.pi * radius * length
        radiance = self._area_radiance(prim, area, 2 * radius * length)
        self._record(prim, "cylinder", radiance, unit="cd/m^2")
        centre, axis = matrix[3, :3], rotation[0]
        return {"type": "cylinder", "radius": radius,
                "p0": [float(c) for c in centre - axis * length / 2],
                "p1": [float(c) for c in centre + axis * length / 2],
                "bsdf": {"type": "diffuse", "reflectance": 0.0},
                "emitter": {"type": "area", "radiance": spectra.mitsuba_spectrum(radiance)}}

    def distant(self, prim, matrix):
        source = self._abacus(prim)
        if source is not None and source.sky_model is not None:
            return self._sky(prim, source)  # the Moon of a date: its own direction
        rotation, _ = _frame(matrix)
        direction = -rotation[2]
        angle = float(self._attr(prim, "inputs:angle", 0.53))
        theta = min(math.radians(angle) / 2.0, math.pi)
        size = 1.0 if theta == 0 else (math.sin(theta) ** 2 * math.pi if theta <= math.pi / 2
                                       else (2 - math.sin(theta) ** 2) * math.pi)
        if angle > 1.0:
            self.warn(prim, f"angle {angle} deg is rendered as a parallel (0 deg) light with the "
                      "same illuminance")
        if source is None:
            luminance = self._usd_luminance_scalar(prim, size)
            irradiance = self._usd_spectrum(prim, luminance * size)
        else:
            if getattr(source, "illuminance_lx", None) is None:
                raise SceneError(f"abacus source {source.name} has no illuminance for a "
                                 "DistantLight", prim_path=str(prim.GetPath()))
            irradiance = spectra.scaled_to_luminance(spectra.sd_to_array(source.spd),
                                                     source.illuminance_lx)
        self._record(prim, "directional", irradiance, unit="lx")
        return {"type": "directional", "direction": [float(c) for c in direction],
                "irradiance": spectra.mitsuba_spectrum(irradiance)}

    def _sky(self, prim, source):
        from lightsim.mitsuba.sources import sky_emitter

        emitter, facts = sky_emitter(source, prim, self.info)
        self.report.append({"prim": str(prim.GetPath()), "mitsuba": emitter["type"], **facts})
        return emitter

    def dome(self, prim, matrix):
        source = self._abacus(prim)
        if source is not None and source.sky_model is not None:
            return self._sky(prim, source)
        texture = prim.GetAttribute("inputs:texture:file")
        asset = texture.Get() if texture and texture.HasAuthoredValue() else None
        scalar = self._usd_luminance_scalar(prim, 1.0)
        if asset is not None and asset.path:
            if not asset.resolvedPath:
                raise SceneError(f"DomeLight texture {asset.path!r} not found",
                                 prim_path=str(prim.GetPath()), file=asset.path)
            colour = [float(c) for c in self._attr(prim, "inputs:color", (1.0, 1.0, 1.0))]
            if not np.allclose(colour, 1.0):
                self.warn(prim, "inputs:color on a textured DomeLight is reduced to its luminance")
            rotation, _ = _frame(matrix)
            to_world = np.eye(4)
            to_world[:3, :3] = rotation
            # Mitsuba's envmap is calibrated so that RGB (1, 1, 1) has film Y = 1.
            scale = scalar * spectra.rgb_luminance(colour) / spectra.LUMINANCE_PER_FILM_Y
            self.report.append({"prim": str(prim.GetPath()), "mitsuba": "envmap",
                                "photometric": scalar, "unit": "cd/m^2 per texture unit"})
            return {"type": "envmap", "filename": asset.resolvedPath, "scale": scale,
                    "to_world": _mi_transform(self.mi, to_world)}
        radiance = self._usd_spectrum(prim, scalar)
        self._record(prim, "constant", radiance, unit="cd/m^2")
        return {"type": "constant", "radiance": spectra.mitsuba_spectrum(radiance)}


LIGHT_TYPES = {
    "SphereLight": LightTranslator.sphere,
    "DiskLight": LightTranslator.disk,
    "RectLight": LightTranslator.rect,
    "CylinderLight": LightTranslator.cylinder,
    "DistantLight": LightTranslator.distant,
    "DomeLight": LightTranslator.dome,
    "DomeLight_1": LightTranslator.dome,
}
"""Translators by UsdLux prim type: ``method(translator, prim, world_matrix) -> emitter dict``."""
