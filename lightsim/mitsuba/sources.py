"""Mitsuba emitters of abacus entries: flames, lamps and distant sources, and the skies of a
site, date and hour (Hosek-Wilkie sun and sky, the CIE overcast sky, the Moon).

The abacus gives physical quantities only (spectra, photometric values, sun and Moon positions,
sky parameters); this module turns them into photometrically exact Mitsuba dicts. Mitsuba's
``sunsky`` radiance is absolute (W m^-2 sr^-1 nm^-1); its local frame has +Z up, which
``to_world`` maps onto the stage's up axis, and it reads ``sun_direction`` in world space.
"""

from __future__ import annotations

import math

import numpy as np

from lightsim.mitsuba import spectra

__all__ = ["SKY_EMITTERS", "sky_emitter", "sky_frame", "source_emitter", "sphere_radiance"]


def sphere_radiance(source, radius_m: float) -> np.ndarray:
    """Spectral radiance (W m^-2 sr^-1 nm^-1 on lightsim's grid) of a Lambertian sphere of
    ``radius_m`` that gives ``source``'s intensity (or flux) exactly."""
    quantity, value = source.photometric()
    if quantity == "luminous_intensity_cd":
        luminance = value / (math.pi * radius_m**2)
    elif quantity == "luminous_flux_lm":
        luminance = value / (4 * math.pi**2 * radius_m**2)
    else:
        raise ValueError(f"{source.name} is a distant source (lx), not an emitter with a size")
    return spectra.scaled_to_luminance(spectra.sd_to_array(source.spd), luminance)


def source_emitter(source, position=(0.0, 0.0, 0.0), direction=(0.0, -1.0, 0.0),
                   point: bool = False) -> dict:
    """A Mitsuba emitter (or emitting shape) dict of an abacus entry, photometrically exact.

    Flames and lamps become a sphere of the flame's horizontal projected area centred at
    ``position`` (metres; the flame centre), or a ``point`` of the same intensity; distant
    sources a ``directional`` emitter travelling along ``direction`` with their illuminance.
    """
    from abacus.source import equivalent_sphere_radius_m

    quantity, value = source.photometric()
    shape = spectra.sd_to_array(source.spd)
    if quantity == "illuminance_lx":
        return {"type": "directional", "direction": [float(c) for c in direction],
                "irradiance": spectra.mitsuba_spectrum(spectra.scaled_to_luminance(shape,
                                                                                   value))}
    if point:
        intensity = value if quantity == "luminous_intensity_cd" else value / (4 * math.pi)
        return {"type": "point", "position": [float(c) for c in position],
                "intensity": spectra.mitsuba_spectrum(
                    spectra.scaled_to_luminance(shape, intensity))}
    radius = equivalent_sphere_radius_m(source.geometry)
    return {"type": "sphere", "center": [float(c) for c in position], "radius": radius,
            "bsdf": {"type": "diffuse", "reflectance": 0.0},
            "emitter": {"type": "area",
                        "radiance": spectra.mitsuba_spectrum(sphere_radiance(source, radius))}}


def sky_frame(north: np.ndarray, up_axis: str, emitter_type: str = "sunsky"):
    """(east, north, up) world unit vectors and the Mitsuba ``to_world`` that puts an
    environment emitter's zenith on the stage's up axis and its azimuth on geographic north
    (:data:`abacus.daylight.SKY_LOCAL_FRAMES`)."""
    import mitsuba as mi

    from abacus.daylight import SKY_LOCAL_FRAMES

    up = np.array({"Y": [0.0, 1.0, 0.0], "Z": [0.0, 0.0, 1.0]}[up_axis])
    east = np.cross(north, up)
    directions = {"east": east, "north": north, "up": up, "south": -north}
    matrix = np.eye(4)
    matrix[:3, :3] = np.stack([directions[axis] for axis in SKY_LOCAL_FRAMES[emitter_type]],
                              axis=1)  # columns: images of local x, y, z
    return east, north, up, mi.ScalarTransform4f(matrix)


def _towards(elevation: float, azimuth: float, east, north, up) -> np.ndarray:
    from abacus.daylight import sun_direction_enu

    e, n, u = sun_direction_enu(elevation, azimuth)
    return e * east + n * north + u * up


def _sunsky(source, prim, info):
    from lightsim.usd.abacus_prims import north_of, sky_parameters, sun_for_prim

    p = sky_parameters(prim)
    instant, elevation, azimuth = sun_for_prim(prim, p)
    east, north, up, to_world = sky_frame(north_of(prim, info.up_axis), info.up_axis)
    emitter = {"type": "sunsky",
               "sun_direction": [float(c) for c in _towards(elevation, azimuth, east, north,
                                                            up)],
               "turbidity": float(p["turbidity"]), "albedo": float(p["ground_albedo"]),
               "to_world": to_world}
    facts = {"sun_elevation_deg": elevation, "sun_azimuth_deg": azimuth,
             "julian_day": instant.julian_day_ut, "calendar_note": instant.note,
             "gregorian_date": "%04d-%02d-%02d" % instant.gregorian_date,
             **{k: (v if isinstance(v, (int, float, str)) else str(v)) for k, v in p.items()}}
    return emitter, facts


def _overcast(source, prim, info):
    import mitsuba as mi

    from abacus.overcast import overcast_luminance_map, zenith_luminance_cd_m2
    from lightsim.usd.abacus_prims import north_of, overcast_illuminance_for_prim

    illuminance, facts = overcast_illuminance_for_prim(prim, source)
    relative = overcast_luminance_map()
    rgb = np.repeat(relative[:, :, None], 3, axis=2).astype(np.float32)
    # The map's own horizontal illuminance, integrated exactly as sampled, so that the
    # discretisation does not bias E_h.
    theta = (np.arange(relative.shape[0]) + 0.5) / relative.shape[0] * np.pi
    d_theta = np.pi / relative.shape[0]
    sampled = 2 * np.pi * np.sum(relative[:, 0] * np.cos(theta).clip(0) * np.sin(theta)) \
        * d_theta
    scale = illuminance / sampled / spectra.LUMINANCE_PER_FILM_Y
    _, _, _, to_world = sky_frame(north_of(prim, info.up_axis), info.up_axis, "envmap")
    emitter = {"type": "envmap", "bitmap": mi.Bitmap(rgb), "scale": float(scale),
               "to_world": to_world}
    return emitter, {"horizontal_illuminance_lx": illuminance,
                     "zenith_luminance_cd_m2": zenith_luminance_cd_m2(illuminance), **facts}


def _moon(source, prim, info):
    from lightsim.usd.abacus_prims import moon_for_prim, north_of, sky_parameters

    moon = moon_for_prim(prim, sky_parameters(prim))
    east, north, up, _ = sky_frame(north_of(prim, info.up_axis), info.up_axis)
    towards_moon = _towards(moon["moon_elevation_deg"], moon["moon_azimuth_deg"], east, north,
                            up)
    irradiance = spectra.scaled_to_luminance(spectra.sd_to_array(source.spd),
                                             moon["illuminance_normal_lx"])
    emitter = {"type": "directional", "direction": [float(-c) for c in towards_moon],
               "irradiance": spectra.mitsuba_spectrum(irradiance)}
    return emitter, {k: v for k, v in moon.items() if k != "instant"}


SKY_EMITTERS = {"sunsky": _sunsky, "overcast": _overcast, "moon": _moon}
"""``Source.sky_model`` -> ``emitter(source, prim, info) -> (Mitsuba dict, facts)``."""


def sky_emitter(source, prim, info):
    """(Mitsuba emitter dict, facts for the render report) of a sky-model abacus entry on a
    light prim (its site, date and hour from the prim's ``abacus:*`` attributes)."""
    return SKY_EMITTERS[source.sky_model](source, prim, info)
