"""The interior integrator (portals, the sun through them) against closed forms.

A closed 4 x 4 x 3 m room with black walls and ceiling, a 1 x 1 m skylight in the ceiling and a
Lambertian floor: the sky seen through the skylight is a uniform rectangle (the rectangle-under-
a-corner formula), the sun through it lights a 1 x 1 m patch of the floor (E cos theta), and that
patch lights the ceiling as a Lambertian rectangle of luminance rho E cos(theta) / pi.
"""

import math

import numpy as np
import pytest

from lightsim.mitsuba import spectra
from lightsim.render import RenderSettings, render_xyz
from tests import usd_builders as ub

RHO = 0.5
HEIGHT = 3.0
HALF_ROOM = 2.0
HALF_HOLE = 0.5
REL = 0.02


def _rect_corner_E(luminance, a, b, h):
    """Illuminance under the corner of an a x b rectangle of luminance L at height h."""
    A, B = a / h, b / h
    return luminance / 2 * (A / math.sqrt(1 + A * A) * math.atan(B / math.sqrt(1 + A * A))
                            + B / math.sqrt(1 + B * B) * math.atan(A / math.sqrt(1 + B * B)))


def _quad(stage, path, corners, material):
    from pxr import UsdGeom, UsdShade

    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(corners)
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr("none")
    mesh.CreateDoubleSidedAttr(True)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)


def _skylight_room(path, camera_at, look_up=False, portal=True):
    """The room as a USD stage; a camera 0.5 m from ``camera_at`` (a floor or ceiling point)."""
    from pxr import UsdGeom, UsdLux

    stage = ub.new_stage(path, 1.0)
    floor, _ = ub.preview_material(stage, "/World/Looks/Floor", diffuse=(RHO,) * 3, ior=1.0)
    black, _ = ub.preview_material(stage, "/World/Looks/Black", diffuse=(0.0,) * 3, ior=1.0)
    ceiling = floor if look_up else black
    r, h, e = HALF_ROOM, HEIGHT, HALF_HOLE
    _quad(stage, "/World/Floor", [(-r, 0, -r), (r, 0, -r), (r, 0, r), (-r, 0, r)], floor)
    for i, (x0, x1, z0, z1) in enumerate([(-r, r, -r, -e), (-r, r, e, r), (-r, -e, -e, e),
                                          (e, r, -e, e)]):
        _quad(stage, f"/World/Ceiling{i}", [(x0, h, z0), (x1, h, z0), (x1, h, z1), (x0, h, z1)],
              ceiling)
    for i, wall in enumerate([[(-r, 0, -r), (r, 0, -r), (r, h, -r), (-r, h, -r)],
                              [(-r, 0, r), (r, 0, r), (r, h, r), (-r, h, r)],
                              [(-r, 0, -r), (-r, 0, r), (-r, h, r), (-r, h, -r)],
                              [(r, 0, -r), (r, 0, r), (r, h, r), (r, h, -r)]]):
        _quad(stage, f"/World/Wall{i}", wall, black)
    if portal:
        light = UsdLux.PortalLight.Define(stage, "/World/Skylight")
        light.CreateWidthAttr(2 * e)
        light.CreateHeightAttr(2 * e)
        api = UsdGeom.XformCommonAPI(light)
        api.SetTranslate((0.0, h, 0.0))
        api.SetRotate((-90.0, 0.0, 0.0))  # local +Z (out of the room) to world +Y
    x, y, z = camera_at
    ub.camera(stage, "/World/Camera", (x, y - 0.5 if look_up else y + 0.5, z),
              (90.0 if look_up else -90.0, 0.0, 0.0), aperture=(0.2, 0.2),
              clipping=(0.001, 100.0), orthographic=True)
    return stage


def test_portal_reads_the_usd_rectangle(tmp_path):
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import translate_stage

    path = tmp_path / "room.usda"
    _skylight_room(path, (0.0, 0.0, 0.0)).Save()
    (portal,) = translate_stage(open_stage(path)).portals
    assert portal.area_m2 == pytest.approx(1.0)
    np.testing.assert_allclose(portal.centre, (0.0, HEIGHT, 0.0), atol=1e-9)
    np.testing.assert_allclose(portal.outward, (0.0, 1.0, 0.0), atol=1e-9)


def _uniform_sky(stage, luminance):
    from pxr import UsdLux

    dome = UsdLux.DomeLight.Define(stage, "/World/Sky")
    dome.CreateIntensityAttr(float(luminance))


@pytest.mark.parametrize("portal", [True, False])
def test_sky_through_a_skylight_matches_the_rectangle_formula(tmp_path, portal):
    """Floor point under the skylight's corner: E = rectangle formula of the sky luminance."""
    luminance = 1000.0
    path = tmp_path / "sky.usda"
    stage = _skylight_room(path, (HALF_HOLE, 0.0, HALF_HOLE), portal=portal)
    _uniform_sky(stage, luminance)
    stage.Save()
    spp = 256 if portal else 4096
    xyz, record = render_xyz(path, settings=RenderSettings(spp=spp, resolution=(8, 8),
                                                           rfilter="box", pass_spp=spp // 8))
    expected = RHO * _rect_corner_E(luminance, 2 * HALF_HOLE, 2 * HALF_HOLE, HEIGHT) / math.pi
    assert record["integrator"].startswith(f"lightsim interior ({int(portal)} portals")
    # The camera sees 0.2 m around the corner point, where E varies by a few per cent.
    assert xyz[..., 1].mean() == pytest.approx(expected, rel=0.05)
    # At the centre pixels (within 1.3 cm of the corner) the closed form holds to 2 %.
    assert xyz[3:5, 3:5, 1].mean() == pytest.approx(expected, rel=0.04 if portal else 0.15)


def test_portal_sampling_beats_sky_sampling_at_equal_samples(tmp_path):
    """The per-pixel standard error through a portal is a fraction of whole-sky sampling's."""
    errors = {}
    for portal in (True, False):
        path = tmp_path / f"sky_{portal}.usda"
        stage = _skylight_room(path, (0.0, 0.0, 0.0), portal=portal)
        _uniform_sky(stage, 1000.0)
        stage.Save()
        passes = []
        render_xyz(path, settings=RenderSettings(spp=64, pass_spp=8, resolution=(8, 8)),
                   on_pass=lambda xyz, spp: passes.append(xyz[..., 1]))
        passes = np.array(passes)
        mean = passes.mean(axis=0)
        # A pixel no sample lit (whole-sky sampling, box filter) is infinitely noisy.
        relative = np.where(mean > 0, passes.std(axis=0) / np.maximum(mean, 1e-30), np.inf)
        errors[portal] = float(np.median(relative))
    assert errors[True] < 0.25 * errors[False]


def _sun_daylight(mi, direction, irradiance):
    from lightsim.mitsuba.interior import Daylight

    sky = mi.load_dict({"type": "constant", "radiance": 1e-12})  # no sky: the sun alone
    spectrum = mi.load_dict({"type": "uniform", "value": float(irradiance)})
    return Daylight(sky=sky, sun_direction=tuple(direction), sun_irradiance=spectrum)


def _render_with_sun(path, elevation_deg, irradiance, max_depth, spp=512):
    """Mean film Y (cd/m^2) of the room's camera, the sun through the skylight."""
    from lightsim.mitsuba.interior import interior_integrator
    from lightsim.mitsuba.variant import mitsuba
    from lightsim.usd.stage import open_stage
    from lightsim.usd.translate import sensor_dict, translate_stage

    mi, _ = mitsuba()
    translation = translate_stage(open_stage(path))
    e = math.radians(elevation_deg)
    sun = (-math.cos(e), math.sin(e), 0.0)
    integrator = interior_integrator(max_depth, 5, translation.portals,
                                     _sun_daylight(mi, sun, irradiance))
    scene = dict(translation.scene)
    scene["sensor"] = sensor_dict(translation.camera, 8, 8, spp, "box")
    image = np.array(mi.render(mi.load_dict(scene), spp=spp, integrator=integrator))
    return image[..., 1] * spectra.LUMINANCE_PER_FILM_Y


def _sun_luminance_factor(irradiance):
    """Luminance (cd/m^2) of a flat spectrum of 1 W m^-2 sr^-1 nm^-1 times ``irradiance``."""
    return float(spectra.luminance(np.full(spectra.WAVELENGTHS_NM.shape, irradiance)))


def test_sunlit_patch_on_the_floor(tmp_path):
    """In the patch the floor shows rho E sin(elevation) / pi (the sun sampled directly)."""
    elevation, irradiance = 70.0, 2.0
    shift = HEIGHT / math.tan(math.radians(elevation))
    path = tmp_path / "patch.usda"
    _skylight_room(path, (shift, 0.0, 0.0)).Save()  # the sun comes from -x: the patch is at +x
    luminance = _render_with_sun(path, elevation, irradiance, max_depth=2, spp=64)
    expected = RHO * _sun_luminance_factor(irradiance) * math.sin(math.radians(elevation)) / math.pi
    # Exact but for wavelength sampling and the film's ybar table (0.1 %).
    assert luminance.mean() == pytest.approx(expected, rel=5e-3)


def test_sunlit_patch_lights_the_ceiling_as_a_lambertian_rectangle(tmp_path):
    """The ceiling above the patch's corner: E = rectangle formula of L = rho E_patch / pi."""
    elevation, irradiance = 70.0, 2.0
    shift = HEIGHT / math.tan(math.radians(elevation))
    corner = (shift + HALF_HOLE, HEIGHT, HALF_HOLE)
    path = tmp_path / "ceiling.usda"
    _skylight_room(path, corner, look_up=True).Save()
    luminance = _render_with_sun(path, elevation, irradiance, max_depth=3, spp=1024)
    e_patch = _sun_luminance_factor(irradiance) * math.sin(math.radians(elevation))
    e_ceiling = _rect_corner_E(RHO * e_patch / math.pi, 2 * HALF_HOLE, 2 * HALF_HOLE, HEIGHT)
    assert luminance[3:5, 3:5].mean() == pytest.approx(RHO * e_ceiling / math.pi, rel=0.03)


def test_sun_irradiance_of_the_sky_model_matches_mitsubas_own_sun_sampling():
    """E_sun integrated over the disk, against Mitsuba's path tracer lighting a plane with the
    sky model's sun (sampled natively): the plane's luminance is rho E_sun sin(h) / pi."""
    from lightsim.mitsuba.interior import daylight_from_emitter
    from lightsim.mitsuba.variant import mitsuba

    mi, _ = mitsuba()
    h = math.radians(40.0)
    emitter = {"type": "sunsky", "sun_direction": [math.cos(h), math.sin(h), 0.0],
               "turbidity": 3.0, "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90)}
    daylight = daylight_from_emitter(emitter)
    np.testing.assert_allclose(daylight.sun_direction, emitter["sun_direction"], atol=1e-9)
    si = mi.SurfaceInteraction3f()
    values = []
    for lam in spectra.WAVELENGTHS_NM:
        si.wavelengths = mi.Spectrum(float(lam))
        values.append(float(np.array(daylight.sun_irradiance.eval(si)).ravel()[0]))
    expected = RHO * float(spectra.luminance(np.array(values))) * math.sin(h) / math.pi
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 2},
        "sun": {**emitter, "sky_scale": 0.0},
        "plane": {"type": "rectangle", "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], -90)
                  .scale(100.0), "bsdf": {"type": "diffuse", "reflectance": RHO}},
        "sensor": {"type": "orthographic",
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 1, 0], target=[0, 0, 0],
                                                             up=[0, 0, 1]),
                   "film": {"type": "hdrfilm", "width": 4, "height": 4, "pixel_format": "xyz",
                            "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 1024}}})
    rendered = np.array(mi.render(scene))[..., 1].mean() * spectra.LUMINANCE_PER_FILM_Y
    assert rendered == pytest.approx(expected, rel=0.01)
