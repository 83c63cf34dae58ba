"""The flame patch (light from a flame's first surface, connected to every vertex) against
closed forms, and against path tracing's own estimate of the same light.

* A flame (a Lambertian sphere of radius r and radiance L) 5 cm above a Lambertian floor lights
  a ceiling 2.5 m up: directly, ``E = L pi r^2 / d^2``, and through the floor, the integral of
  the floor's luminance ``rho E_floor(s) / pi`` over the floor seen from the ceiling (a 1D
  quadrature, less the floor the flame itself hides). The floor's hot spot under the flame is
  what path tracing finds only by chance.
* A flame at the centre of an integrating sphere (every order of interreflection):
  ``L = rho E / (pi (1 - rho))``, and path tracing's mean of the same scene.
"""

import math

import numpy as np
import pytest
from scipy import integrate

RADIUS = 0.01
RADIANCE = 1000.0
HEIGHT = 0.05
CEILING = 2.5
RHO = 0.5


def _mi():
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    return mi


def _flame(mi, centre):
    return {"type": "sphere", "center": list(centre), "radius": RADIUS,
            "bsdf": {"type": "diffuse", "reflectance": 0.0},
            "emitter": {"type": "area", "radiance": {"type": "spectrum", "value": RADIANCE}}}


def _sensor(mi, origin, target, spp, fov=2.0, size=8):
    return {"type": "perspective", "fov": fov,
            "to_world": mi.ScalarTransform4f().look_at(origin=origin, target=target,
                                                      up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": size, "height": size,
                     "pixel_format": "luminance", "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": spp}}


def _floor_and_ceiling(spp, ceiling_bsdf=None, eye=(0.5, 0.0, 1.0), fov=2.0):
    mi = _mi()
    diffuse = {"type": "diffuse", "reflectance": {"type": "spectrum", "value": RHO}}
    return mi.load_dict({
        "type": "scene",
        "floor": {"type": "rectangle", "to_world": mi.ScalarTransform4f().scale(100.0),
                  "bsdf": diffuse},
        "ceiling": {"type": "rectangle", "bsdf": ceiling_bsdf or diffuse,
                    "to_world": mi.ScalarTransform4f().translate([0, 0, CEILING])
                    .rotate([1, 0, 0], 180).scale(100.0)},
        "flame": _flame(mi, (0.0, 0.0, HEIGHT)),
        "sensor": _sensor(mi, list(eye), [0.0, 0.0, CEILING], spp, fov=fov)})


def _render(scene, max_depth, flame_patch, seed=0, rr_depth=5):
    from lightsim.mitsuba.interior import interior_integrator

    mi = _mi()
    integrator = interior_integrator(max_depth, rr_depth, flame_patch=flame_patch)
    return np.array(mi.render(scene, integrator=integrator, seed=seed))[..., 0].astype(float)


def _bounce_over_direct():
    """E through the floor over E direct, at the ceiling point above the flame."""
    intensity = RADIANCE * math.pi * RADIUS**2

    def integrand(s):
        e_floor = intensity * HEIGHT / (s * s + HEIGHT**2) ** 1.5
        return RHO * e_floor / math.pi * CEILING**2 / (s * s + CEILING**2) ** 2 * 2 * math.pi * s

    # The flame hides the floor within s_hidden of its foot from the ceiling point above it.
    s_hidden = RADIUS * CEILING / math.sqrt((CEILING - HEIGHT) ** 2 - RADIUS**2)
    bounce = sum(integrate.quad(integrand, a, b, limit=200)[0]
                 for a, b in [(s_hidden, HEIGHT), (HEIGHT, 1.0), (1.0, 100.0)])
    return bounce / (intensity / (CEILING - HEIGHT) ** 2)


def test_the_ceiling_lit_through_the_floor_matches_the_quadrature():
    scene = _floor_and_ceiling(256)
    direct = _render(scene, 2, True).mean()
    one_bounce = _render(scene, 3, True).mean()
    assert one_bounce / direct - 1 == pytest.approx(_bounce_over_direct(), rel=0.01)


def test_the_flame_patch_finds_the_hot_spot_path_tracing_misses():
    """Equal samples, one bounce: per-pixel error at most a fifth of path tracing's."""
    scene = _floor_and_ceiling(64)
    expected = _render(_floor_and_ceiling(1024), 3, True, seed=7).mean()
    errors = {}
    for patch in (False, True):
        images = np.array([_render(scene, 3, patch, seed=s) for s in (1, 2, 3)])
        errors[patch] = np.sqrt(np.mean((images - expected) ** 2)) / expected
    assert errors[True] < 0.2 * errors[False]
    assert errors[True] < 0.1


def test_a_metal_ceiling_is_lit_alike_with_and_without_the_patch():
    """The ceiling a GGX conductor (no diffuse lobe), seen reflecting the floor's hot spot
    under the flame, one bounce: the flame patch on and off estimate the same light (within
    1.5 %, four seeds each): the patch's connection through a glossy lobe is weighted against
    path tracing's like a diffuse one's. Leaving the patch's density out of next-event
    estimation's weight at the floor makes it 40 % bright (tried)."""
    metal = {"type": "roughconductor", "material": "Ag", "alpha": 0.3, "distribution": "ggx"}
    scene = _floor_and_ceiling(256, metal, eye=(0.3, 0.0, 0.3), fov=6.0)
    with_patch = np.mean([_render(scene, 3, True, s).mean() for s in range(4)])
    without = np.mean([_render(scene, 3, False, s).mean() for s in range(4)])
    assert with_patch > 0 and with_patch == pytest.approx(without, rel=0.015)


@pytest.mark.parametrize("rho", [0.5, 0.8])
def test_an_integrating_sphere_lit_by_a_flame(rho):
    """Every order of interreflection: the closed form, and path tracing's mean within 0.1 %."""
    mi = _mi()
    scene = mi.load_dict({
        "type": "scene",
        "room": {"type": "sphere", "radius": 1.0, "flip_normals": True,
                 "bsdf": {"type": "diffuse", "reflectance": {"type": "spectrum", "value": rho}}},
        "flame": _flame(mi, (0.0, 0.0, 0.0)),
        "sensor": _sensor(mi, [0, 0.5, 0.5], [0, -1, 0.3], 128, fov=30.0, size=16)})
    with_patch = np.mean([_render(scene, -1, True, s, rr_depth=64).mean() for s in range(4)])
    without = np.mean([_render(scene, -1, False, s, rr_depth=64).mean() for s in range(4)])
    # The flame's own sphere absorbs r^2 / R^2 of the light crossing the room (1e-4): ignored.
    closed_form = rho * RADIANCE * RADIUS**2 / (1 - rho)
    assert with_patch == pytest.approx(without, rel=1e-3)
    # Exact but for the film's flat-spectrum Y (1.001) and wavelength sampling.
    assert with_patch == pytest.approx(closed_form, rel=3e-3)


def test_flames_are_the_spherical_area_lights_picked_by_flux():
    from lightsim.mitsuba.interior import scene_flames

    mi = _mi()
    scene = mi.load_dict({
        "type": "scene", "small": _flame(mi, (0, 0, 0)),
        "big": {**_flame(mi, (1, 0, 0)), "radius": 2 * RADIUS},
        "panel": {"type": "rectangle", "emitter": {"type": "area", "radiance": 1.0}},
        "point": {"type": "point", "position": [0, 1, 0], "intensity": 1.0}})
    flames = sorted(scene_flames(scene), key=lambda f: f.radius)
    assert [round(f.radius, 6) for f in flames] == [RADIUS, 2 * RADIUS]
    np.testing.assert_allclose([f.probability for f in flames], [0.2, 0.8], rtol=1e-5)
    np.testing.assert_allclose(flames[1].centre, (1, 0, 0), atol=1e-6)


def test_every_scene_is_rendered_by_the_interior_integrator():
    from lightsim.mitsuba.interior import assemble

    mi = _mi()
    scene, integrator = assemble({"type": "scene", "flame": _flame(mi, (0, 0, 0))})
    assert "flame patch" in integrator.to_string()
    assert "roulette below throughput 0.05" in integrator.to_string()
    scene, integrator = assemble({"type": "scene", "lamp": {"type": "point", "intensity": 1.0}},
                                 rr_threshold=None)
    assert "integrator" not in scene and "Mitsuba roulette" in integrator.to_string()
